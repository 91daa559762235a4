name: n2-obstacles-003
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [192.5, 28.4]
      size: [13.0, 7.8]
      yaw: 1.557
  - circle:
      center: [184.5, 184.1]
      radius: 7.15
  - circle:
      center: [88.7, 85.9]
      radius: 5.36
  - circle:
      center: [45.4, 96.4]
      radius: 4.17
  - circle:
      center: [171.2, 66.7]
      radius: 9.35
  - rectangle:
      center: [45.9, 0.8]
      size: [18.8, 9.8]
      yaw: 0.586
  - circle:
      center: [42.6, 138.9]
      radius: 9.89
  - circle:
      center: [174.6, 187.0]
      radius: 3.28
  - circle:
      center: [102.6, 197.0]
      radius: 5.04
  - rectangle:
      center: [25.9, 150.9]
      size: [7.7, 19.2]
      yaw: 2.603
  - circle:
      center: [52.9, 198.7]
      radius: 9.85
  - rectangle:
      center: [140.4, 157.3]
      size: [16.6, 17.0]
      yaw: 1.589
  - circle:
      center: [110.6, 13.1]
      radius: 8.09
  - rectangle:
      center: [151.5, 22.1]
      size: [18.5, 15.5]
      yaw: 0.168
agents:
- name: a0
  start: [54.0, 66.0, 2.356194490192345]
  goal: [35.0, 72.0, 0.7853981633974483]
- name: a1
  start: [155.0, 94.0, -2.677945044588987]
  goal: [64.0, 151.0, -0.4636476090008061]
