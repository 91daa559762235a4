name: n5-obstacles-001
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [143.0, 108.0]
      size: [15.6, 16.4]
      yaw: 2.881
  - circle:
      center: [137.5, 62.2]
      radius: 8.58
  - rectangle:
      center: [104.0, 163.4]
      size: [16.6, 10.1]
      yaw: 0.194
  - rectangle:
      center: [55.1, 1.7]
      size: [17.8, 6.4]
      yaw: 1.785
  - circle:
      center: [27.0, 64.4]
      radius: 6.92
  - circle:
      center: [88.1, 188.3]
      radius: 4.81
  - rectangle:
      center: [13.2, 162.5]
      size: [14.7, 18.1]
      yaw: 2.488
  - rectangle:
      center: [114.5, 13.9]
      size: [18.5, 18.0]
      yaw: 0.476
  - circle:
      center: [69.3, 33.9]
      radius: 8.71
  - circle:
      center: [5.6, 32.9]
      radius: 8.95
agents:
- name: a0
  start: [63.0, 97.0, 0.7853981633974483]
  goal: [128.0, 50.0, 3.141592653589793]
- name: a1
  start: [91.0, 61.0, 1.1071487177940904]
  goal: [112.0, 124.0, -1.1071487177940904]
- name: a2
  start: [173.0, 128.0, 0.7853981633974483]
  goal: [169.0, 158.0, -0.7853981633974483]
- name: a3
  start: [107.0, 149.0, 0.7853981633974483]
  goal: [40.0, 93.0, -0.4636476090008061]
- name: a4
  start: [124.0, 189.0, -0.7853981633974483]
  goal: [38.0, 28.0, -2.677945044588987]
