name: n4-obstacles-000
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [55.7, 126.3]
      size: [18.4, 12.5]
      yaw: 0.729
  - rectangle:
      center: [116.0, 30.8]
      size: [17.1, 17.2]
      yaw: 1.818
  - rectangle:
      center: [129.1, 147.5]
      size: [17.8, 10.9]
      yaw: 2.787
  - rectangle:
      center: [31.4, 67.5]
      size: [11.1, 8.4]
      yaw: 0.34
  - circle:
      center: [68.9, 175.9]
      radius: 4.02
  - circle:
      center: [6.9, 93.3]
      radius: 3.6
  - rectangle:
      center: [61.0, 92.7]
      size: [14.6, 6.5]
      yaw: 0.413
  - rectangle:
      center: [20.8, 51.2]
      size: [5.2, 9.7]
      yaw: 0.787
  - rectangle:
      center: [153.2, 93.6]
      size: [15.5, 7.0]
      yaw: 0.12
  - circle:
      center: [63.3, 71.7]
      radius: 5.33
  - circle:
      center: [165.1, 42.2]
      radius: 4.39
agents:
- name: a0
  start: [130.0, 188.0, -1.1071487177940904]
  goal: [53.0, 37.0, 0.4636476090008061]
- name: a1
  start: [74.0, 72.0, -0.4636476090008061]
  goal: [59.0, 147.0, -2.356194490192345]
- name: a2
  start: [175.0, 124.0, 0.7853981633974483]
  goal: [66.0, 13.0, 3.141592653589793]
- name: a3
  start: [10.0, 107.0, -1.1071487177940904]
  goal: [36.0, 49.0, 2.356194490192345]
