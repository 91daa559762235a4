name: n3-obstacles-000
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [187.1, 80.2]
      radius: 2.68
  - rectangle:
      center: [84.3, 160.7]
      size: [11.9, 12.5]
      yaw: 2.581
  - circle:
      center: [174.2, 26.4]
      radius: 5.07
  - rectangle:
      center: [38.7, 52.2]
      size: [16.3, 5.4]
      yaw: 2.463
  - circle:
      center: [95.1, 182.4]
      radius: 9.9
  - circle:
      center: [195.7, 63.4]
      radius: 9.69
  - rectangle:
      center: [56.9, 157.4]
      size: [14.1, 17.5]
      yaw: 0.238
  - circle:
      center: [130.3, 116.9]
      radius: 3.64
  - rectangle:
      center: [143.6, 24.4]
      size: [15.0, 7.2]
      yaw: 0.118
  - rectangle:
      center: [62.6, 22.2]
      size: [8.3, 8.9]
      yaw: 0.629
  - rectangle:
      center: [55.6, 192.5]
      size: [12.3, 8.8]
      yaw: 2.785
  - circle:
      center: [30.2, 92.3]
      radius: 4.65
  - circle:
      center: [153.3, 99.0]
      radius: 8.74
  - circle:
      center: [100.1, 191.9]
      radius: 2.72
agents:
- name: a0
  start: [161.0, 75.0, 0.0]
  goal: [59.0, 56.0, -2.0344439357957027]
- name: a1
  start: [87.0, 114.0, -1.5707963267948966]
  goal: [96.0, 79.0, -2.677945044588987]
- name: a2
  start: [167.0, 120.0, 0.0]
  goal: [3.0, 117.0, 1.5707963267948966]
