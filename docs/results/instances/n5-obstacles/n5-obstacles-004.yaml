name: n5-obstacles-004
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [59.6, 27.7]
      radius: 8.77
  - rectangle:
      center: [29.2, 162.9]
      size: [18.2, 19.8]
      yaw: 3.097
  - circle:
      center: [26.8, 60.4]
      radius: 8.72
  - rectangle:
      center: [195.7, 53.6]
      size: [10.5, 10.3]
      yaw: 1.383
  - circle:
      center: [109.7, 28.5]
      radius: 8.75
  - rectangle:
      center: [139.1, 164.3]
      size: [5.9, 13.8]
      yaw: 0.527
  - circle:
      center: [8.9, 193.4]
      radius: 7.99
  - rectangle:
      center: [12.0, 55.0]
      size: [12.9, 15.7]
      yaw: 1.027
  - rectangle:
      center: [197.6, 174.0]
      size: [7.4, 8.2]
      yaw: 1.587
  - rectangle:
      center: [12.3, 138.9]
      size: [19.8, 15.8]
      yaw: 1.992
  - circle:
      center: [114.8, 200.0]
      radius: 6.44
  - rectangle:
      center: [15.5, 42.9]
      size: [17.0, 14.9]
      yaw: 1.04
agents:
- name: a0
  start: [13.0, 80.0, 0.4636476090008061]
  goal: [41.0, 115.0, 0.7853981633974483]
- name: a1
  start: [56.0, 120.0, 2.0344439357957027]
  goal: [175.0, 42.0, -1.1071487177940904]
- name: a2
  start: [115.0, 118.0, 0.0]
  goal: [132.0, 38.0, -1.1071487177940904]
- name: a3
  start: [180.0, 132.0, 3.141592653589793]
  goal: [192.0, 124.0, 1.5707963267948966]
- name: a4
  start: [114.0, 131.0, 3.141592653589793]
  goal: [105.0, 87.0, -0.7853981633974483]
