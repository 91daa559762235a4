name: n3-obstacles-003
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [100.7, 90.6]
      size: [9.8, 16.4]
      yaw: 2.366
  - circle:
      center: [27.0, 43.5]
      radius: 4.78
  - circle:
      center: [86.9, 180.3]
      radius: 5.47
  - circle:
      center: [11.6, 115.0]
      radius: 3.63
  - rectangle:
      center: [24.5, 99.5]
      size: [18.9, 6.4]
      yaw: 2.635
  - rectangle:
      center: [33.9, 130.9]
      size: [15.9, 18.6]
      yaw: 0.636
  - circle:
      center: [67.7, 97.6]
      radius: 4.82
  - circle:
      center: [96.4, 34.8]
      radius: 4.54
  - rectangle:
      center: [166.5, 71.9]
      size: [8.4, 11.1]
      yaw: 2.462
  - rectangle:
      center: [92.6, 183.9]
      size: [12.4, 18.0]
      yaw: 1.425
  - circle:
      center: [84.3, 195.9]
      radius: 9.46
  - rectangle:
      center: [62.7, 57.8]
      size: [10.9, 5.4]
      yaw: 2.757
  - circle:
      center: [45.1, 6.1]
      radius: 9.23
agents:
- name: a0
  start: [195.0, 77.0, -1.5707963267948966]
  goal: [92.0, 45.0, -2.356194490192345]
- name: a1
  start: [67.0, 6.0, 0.0]
  goal: [60.0, 157.0, 0.0]
- name: a2
  start: [31.0, 77.0, -1.5707963267948966]
  goal: [98.0, 130.0, 0.7853981633974483]
