name: n3-obstacles-001
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [74.0, 18.1]
      size: [7.3, 6.2]
      yaw: 2.849
  - circle:
      center: [135.8, 82.0]
      radius: 5.75
  - rectangle:
      center: [160.1, 111.2]
      size: [8.5, 16.5]
      yaw: 0.962
  - rectangle:
      center: [112.3, 139.3]
      size: [11.9, 15.8]
      yaw: 2.809
  - circle:
      center: [114.3, 182.1]
      radius: 6.41
  - rectangle:
      center: [68.8, 72.7]
      size: [10.8, 9.2]
      yaw: 2.761
  - circle:
      center: [74.9, 164.8]
      radius: 7.88
  - circle:
      center: [175.9, 132.2]
      radius: 6.05
  - rectangle:
      center: [190.9, 174.5]
      size: [7.3, 6.8]
      yaw: 1.98
  - circle:
      center: [7.9, 100.8]
      radius: 3.08
  - circle:
      center: [4.2, 20.0]
      radius: 5.91
agents:
- name: a0
  start: [166.0, 118.0, -0.7853981633974483]
  goal: [9.0, 160.0, -0.4636476090008061]
- name: a1
  start: [106.0, 152.0, 0.0]
  goal: [150.0, 128.0, 2.356194490192345]
- name: a2
  start: [34.0, 92.0, 2.356194490192345]
  goal: [146.0, 190.0, 2.677945044588987]
