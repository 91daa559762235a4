name: n4-obstacles-002
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [74.9, 16.0]
      size: [15.0, 13.0]
      yaw: 1.859
  - circle:
      center: [173.5, 55.3]
      radius: 4.21
  - circle:
      center: [26.5, 15.7]
      radius: 9.34
  - circle:
      center: [17.8, 159.0]
      radius: 6.42
  - circle:
      center: [53.5, 71.1]
      radius: 3.21
  - rectangle:
      center: [122.3, 163.4]
      size: [5.5, 19.6]
      yaw: 2.915
  - circle:
      center: [81.8, 99.4]
      radius: 7.69
  - rectangle:
      center: [21.2, 101.8]
      size: [14.5, 17.9]
      yaw: 1.012
  - circle:
      center: [107.3, 6.0]
      radius: 4.57
  - circle:
      center: [114.9, 46.4]
      radius: 9.8
  - rectangle:
      center: [179.9, 57.3]
      size: [8.6, 19.2]
      yaw: 1.649
  - circle:
      center: [19.9, 71.2]
      radius: 4.97
  - circle:
      center: [60.6, 4.1]
      radius: 6.8
agents:
- name: a0
  start: [170.0, 108.0, -0.7853981633974483]
  goal: [54.0, 31.0, -2.677945044588987]
- name: a1
  start: [100.0, 194.0, -2.356194490192345]
  goal: [143.0, 100.0, 0.4636476090008061]
- name: a2
  start: [124.0, 87.0, 2.356194490192345]
  goal: [105.0, 145.0, 1.1071487177940904]
- name: a3
  start: [92.0, 112.0, 2.0344439357957027]
  goal: [46.0, 179.0, 2.0344439357957027]
