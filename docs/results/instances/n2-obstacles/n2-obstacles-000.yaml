name: n2-obstacles-000
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [138.8, 127.0]
      radius: 7.54
  - rectangle:
      center: [22.9, 179.3]
      size: [13.4, 16.2]
      yaw: 1.011
  - rectangle:
      center: [25.0, 198.1]
      size: [5.1, 18.7]
      yaw: 0.792
  - circle:
      center: [20.9, 116.8]
      radius: 5.5
  - rectangle:
      center: [149.9, 3.2]
      size: [18.3, 7.5]
      yaw: 2.623
  - circle:
      center: [111.8, 155.2]
      radius: 4.16
  - rectangle:
      center: [127.6, 149.3]
      size: [8.3, 14.2]
      yaw: 0.583
  - rectangle:
      center: [136.0, 117.0]
      size: [8.4, 14.5]
      yaw: 1.13
  - rectangle:
      center: [65.5, 160.8]
      size: [13.4, 16.1]
      yaw: 3.025
  - circle:
      center: [48.8, 64.4]
      radius: 5.82
  - circle:
      center: [72.9, 80.8]
      radius: 6.0
  - circle:
      center: [34.1, 124.5]
      radius: 9.41
  - circle:
      center: [15.1, 39.0]
      radius: 9.75
  - circle:
      center: [168.5, 47.8]
      radius: 7.9
  - rectangle:
      center: [87.9, 80.0]
      size: [9.3, 15.9]
      yaw: 0.794
agents:
- name: a0
  start: [97.0, 41.0, -0.7853981633974483]
  goal: [99.0, 182.0, -2.0344439357957027]
- name: a1
  start: [63.0, 17.0, -2.677945044588987]
  goal: [88.0, 109.0, -2.677945044588987]
