name: n5-obstacles-002
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [58.6, 75.3]
      size: [18.4, 7.8]
      yaw: 3.14
  - rectangle:
      center: [64.6, 170.2]
      size: [18.0, 18.2]
      yaw: 2.794
  - rectangle:
      center: [59.0, 10.2]
      size: [17.8, 8.8]
      yaw: 0.598
  - rectangle:
      center: [180.6, 112.0]
      size: [6.8, 6.0]
      yaw: 1.818
  - circle:
      center: [111.9, 18.8]
      radius: 5.01
  - circle:
      center: [37.4, 32.6]
      radius: 9.97
  - circle:
      center: [147.4, 5.6]
      radius: 6.72
  - rectangle:
      center: [71.3, 176.5]
      size: [14.6, 10.7]
      yaw: 2.055
  - circle:
      center: [140.3, 160.9]
      radius: 7.71
  - circle:
      center: [47.6, 73.3]
      radius: 3.72
agents:
- name: a0
  start: [177.0, 84.0, 3.141592653589793]
  goal: [40.0, 117.0, -0.7853981633974483]
- name: a1
  start: [39.0, 127.0, 0.0]
  goal: [37.0, 177.0, -2.356194490192345]
- name: a2
  start: [186.0, 132.0, -1.5707963267948966]
  goal: [98.0, 69.0, 0.0]
- name: a3
  start: [87.0, 167.0, 2.0344439357957027]
  goal: [86.0, 53.0, -0.4636476090008061]
- name: a4
  start: [106.0, 170.0, 1.1071487177940904]
  goal: [87.0, 143.0, 0.0]
