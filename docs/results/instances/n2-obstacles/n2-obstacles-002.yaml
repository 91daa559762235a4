name: n2-obstacles-002
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [167.7, 160.6]
      size: [15.5, 15.1]
      yaw: 2.986
  - circle:
      center: [80.3, 96.7]
      radius: 5.41
  - rectangle:
      center: [118.5, 16.4]
      size: [19.9, 12.2]
      yaw: 2.865
  - circle:
      center: [94.9, 59.9]
      radius: 6.11
  - rectangle:
      center: [45.4, 106.7]
      size: [13.9, 10.8]
      yaw: 2.176
  - circle:
      center: [183.6, 67.5]
      radius: 4.94
  - circle:
      center: [165.2, 137.2]
      radius: 9.93
  - circle:
      center: [152.8, 162.6]
      radius: 9.18
  - rectangle:
      center: [125.0, 130.5]
      size: [11.4, 9.4]
      yaw: 2.216
  - circle:
      center: [191.7, 63.0]
      radius: 8.86
  - rectangle:
      center: [161.4, 162.0]
      size: [15.8, 5.6]
      yaw: 2.709
  - rectangle:
      center: [146.7, 45.0]
      size: [15.9, 14.7]
      yaw: 0.824
agents:
- name: a0
  start: [117.0, 72.0, -0.7853981633974483]
  goal: [26.0, 112.0, -1.1071487177940904]
- name: a1
  start: [131.0, 35.0, -2.677945044588987]
  goal: [142.0, 171.0, 2.356194490192345]
