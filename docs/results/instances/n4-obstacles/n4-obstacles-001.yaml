name: n4-obstacles-001
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [7.8, 57.6]
      radius: 3.23
  - rectangle:
      center: [127.3, 64.1]
      size: [13.2, 7.2]
      yaw: 2.006
  - circle:
      center: [79.3, 103.9]
      radius: 3.11
  - rectangle:
      center: [73.2, 168.1]
      size: [8.1, 19.2]
      yaw: 2.233
  - rectangle:
      center: [195.9, 32.5]
      size: [7.9, 9.2]
      yaw: 2.962
  - rectangle:
      center: [114.6, 123.2]
      size: [8.9, 19.4]
      yaw: 0.286
  - rectangle:
      center: [40.1, 59.6]
      size: [8.6, 15.3]
      yaw: 2.0
  - rectangle:
      center: [162.0, 67.8]
      size: [11.6, 16.5]
      yaw: 1.569
  - circle:
      center: [57.1, 35.5]
      radius: 8.45
  - rectangle:
      center: [196.3, 187.3]
      size: [19.8, 10.0]
      yaw: 2.521
  - circle:
      center: [143.7, 191.3]
      radius: 3.95
  - rectangle:
      center: [3.3, 24.5]
      size: [5.1, 14.5]
      yaw: 1.039
  - circle:
      center: [31.3, 45.1]
      radius: 4.34
agents:
- name: a0
  start: [185.0, 169.0, 2.356194490192345]
  goal: [28.0, 174.0, -1.1071487177940904]
- name: a1
  start: [40.0, 133.0, 2.0344439357957027]
  goal: [145.0, 177.0, 0.0]
- name: a2
  start: [148.0, 89.0, -2.677945044588987]
  goal: [150.0, 117.0, -2.677945044588987]
- name: a3
  start: [35.0, 153.0, 1.1071487177940904]
  goal: [123.0, 37.0, -1.1071487177940904]
