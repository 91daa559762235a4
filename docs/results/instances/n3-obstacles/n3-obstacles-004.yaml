name: n3-obstacles-004
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [84.4, 30.1]
      radius: 9.35
  - circle:
      center: [133.2, 122.9]
      radius: 5.29
  - circle:
      center: [147.3, 127.0]
      radius: 7.22
  - rectangle:
      center: [84.2, 111.9]
      size: [16.4, 9.9]
      yaw: 0.088
  - rectangle:
      center: [193.7, 139.8]
      size: [10.5, 13.7]
      yaw: 0.81
  - circle:
      center: [198.2, 159.5]
      radius: 7.52
  - rectangle:
      center: [147.7, 63.2]
      size: [16.9, 7.3]
      yaw: 1.313
  - circle:
      center: [194.0, 163.4]
      radius: 7.53
  - rectangle:
      center: [11.5, 51.1]
      size: [17.0, 15.7]
      yaw: 0.732
  - circle:
      center: [103.0, 55.1]
      radius: 5.51
  - rectangle:
      center: [44.4, 63.2]
      size: [11.8, 15.7]
      yaw: 1.642
  - circle:
      center: [141.2, 64.4]
      radius: 6.32
  - rectangle:
      center: [12.3, 33.7]
      size: [5.7, 9.1]
      yaw: 2.185
agents:
- name: a0
  start: [190.0, 180.0, -2.677945044588987]
  goal: [42.0, 82.0, 0.7853981633974483]
- name: a1
  start: [168.0, 73.0, 2.0344439357957027]
  goal: [70.0, 173.0, -0.7853981633974483]
- name: a2
  start: [54.0, 140.0, 2.677945044588987]
  goal: [152.0, 180.0, 3.141592653589793]
