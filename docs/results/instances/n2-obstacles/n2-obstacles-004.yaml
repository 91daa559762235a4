name: n2-obstacles-004
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [197.3, 145.8]
      size: [5.3, 17.9]
      yaw: 1.587
  - rectangle:
      center: [124.8, 120.3]
      size: [19.6, 19.0]
      yaw: 0.889
  - circle:
      center: [23.6, 148.7]
      radius: 8.07
  - circle:
      center: [100.7, 132.3]
      radius: 6.6
  - circle:
      center: [45.2, 39.2]
      radius: 7.79
  - circle:
      center: [125.5, 153.1]
      radius: 8.34
  - circle:
      center: [22.3, 132.4]
      radius: 6.52
  - circle:
      center: [8.2, 17.5]
      radius: 4.25
  - rectangle:
      center: [142.1, 9.4]
      size: [19.7, 19.0]
      yaw: 2.069
  - rectangle:
      center: [91.9, 98.7]
      size: [16.1, 14.5]
      yaw: 1.218
  - circle:
      center: [60.4, 73.0]
      radius: 6.84
  - circle:
      center: [129.4, 131.6]
      radius: 8.11
  - rectangle:
      center: [94.4, 27.2]
      size: [10.7, 16.4]
      yaw: 3.031
  - rectangle:
      center: [138.2, 95.1]
      size: [16.4, 18.9]
      yaw: 2.47
agents:
- name: a0
  start: [195.0, 97.0, -2.0344439357957027]
  goal: [58.0, 96.0, 2.356194490192345]
- name: a1
  start: [30.0, 97.0, 3.141592653589793]
  goal: [18.0, 70.0, -2.677945044588987]
