name: n5-obstacles-000
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [196.9, 70.7]
      size: [6.0, 10.0]
      yaw: 2.733
  - circle:
      center: [144.3, 20.4]
      radius: 8.21
  - rectangle:
      center: [118.6, 51.4]
      size: [8.3, 10.3]
      yaw: 0.563
  - circle:
      center: [65.7, 57.9]
      radius: 4.44
  - circle:
      center: [156.1, 36.7]
      radius: 4.52
  - circle:
      center: [133.9, 172.9]
      radius: 5.23
  - rectangle:
      center: [39.5, 5.2]
      size: [18.2, 13.7]
      yaw: 2.381
  - rectangle:
      center: [59.9, 93.7]
      size: [17.9, 19.9]
      yaw: 0.67
  - circle:
      center: [131.2, 29.3]
      radius: 8.81
  - rectangle:
      center: [190.3, 113.9]
      size: [13.6, 13.7]
      yaw: 0.402
  - rectangle:
      center: [38.8, 197.1]
      size: [15.7, 19.9]
      yaw: 0.221
  - circle:
      center: [68.8, 82.1]
      radius: 4.4
agents:
- name: a0
  start: [87.0, 55.0, -2.0344439357957027]
  goal: [62.0, 191.0, -1.5707963267948966]
- name: a1
  start: [4.0, 4.0, 0.7853981633974483]
  goal: [16.0, 37.0, -0.7853981633974483]
- name: a2
  start: [168.0, 95.0, 2.677945044588987]
  goal: [45.0, 38.0, 2.0344439357957027]
- name: a3
  start: [80.0, 24.0, -2.0344439357957027]
  goal: [36.0, 114.0, -1.5707963267948966]
- name: a4
  start: [92.0, 89.0, -2.677945044588987]
  goal: [26.0, 45.0, 3.141592653589793]
