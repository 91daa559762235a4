name: n3-obstacles-002
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [65.4, 197.3]
      size: [19.1, 18.6]
      yaw: 0.474
  - rectangle:
      center: [142.2, 164.7]
      size: [19.0, 12.3]
      yaw: 0.287
  - circle:
      center: [77.5, 20.5]
      radius: 7.26
  - rectangle:
      center: [142.1, 19.2]
      size: [14.2, 15.2]
      yaw: 2.489
  - circle:
      center: [169.2, 133.0]
      radius: 5.94
  - circle:
      center: [48.8, 91.8]
      radius: 4.76
  - circle:
      center: [97.2, 83.9]
      radius: 3.04
  - rectangle:
      center: [69.4, 162.6]
      size: [6.2, 8.1]
      yaw: 1.176
  - circle:
      center: [62.3, 53.3]
      radius: 7.01
  - rectangle:
      center: [23.0, 0.5]
      size: [15.2, 5.0]
      yaw: 2.623
  - rectangle:
      center: [21.7, 19.1]
      size: [8.5, 16.7]
      yaw: 3.009
  - rectangle:
      center: [101.7, 92.3]
      size: [12.4, 13.2]
      yaw: 1.561
  - circle:
      center: [180.5, 35.6]
      radius: 3.33
  - circle:
      center: [124.7, 104.5]
      radius: 3.67
  - rectangle:
      center: [98.0, 34.4]
      size: [7.9, 10.6]
      yaw: 1.338
agents:
- name: a0
  start: [38.0, 176.0, -2.0344439357957027]
  goal: [117.0, 11.0, -0.4636476090008061]
- name: a1
  start: [178.0, 178.0, -2.677945044588987]
  goal: [197.0, 138.0, -2.0344439357957027]
- name: a2
  start: [28.0, 130.0, 2.356194490192345]
  goal: [141.0, 149.0, -2.356194490192345]
