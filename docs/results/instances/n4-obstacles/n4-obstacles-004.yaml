name: n4-obstacles-004
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [121.0, 19.8]
      size: [18.3, 7.6]
      yaw: 2.524
  - rectangle:
      center: [2.7, 30.7]
      size: [12.8, 10.6]
      yaw: 3.068
  - circle:
      center: [75.1, 46.9]
      radius: 6.1
  - rectangle:
      center: [184.2, 110.7]
      size: [19.5, 12.7]
      yaw: 1.003
  - circle:
      center: [137.2, 149.0]
      radius: 5.81
  - circle:
      center: [134.2, 52.6]
      radius: 9.75
  - rectangle:
      center: [28.0, 166.7]
      size: [17.7, 13.2]
      yaw: 1.042
  - rectangle:
      center: [53.9, 138.8]
      size: [7.0, 18.5]
      yaw: 1.754
  - circle:
      center: [156.8, 148.7]
      radius: 3.89
  - rectangle:
      center: [14.3, 107.3]
      size: [15.2, 12.7]
      yaw: 1.76
  - rectangle:
      center: [43.0, 134.5]
      size: [13.2, 19.4]
      yaw: 1.748
  - circle:
      center: [33.0, 114.7]
      radius: 5.75
  - circle:
      center: [115.7, 45.3]
      radius: 5.48
  - circle:
      center: [165.2, 192.9]
      radius: 4.22
agents:
- name: a0
  start: [78.0, 177.0, 0.0]
  goal: [125.0, 106.0, -2.356194490192345]
- name: a1
  start: [88.0, 158.0, 1.1071487177940904]
  goal: [122.0, 147.0, 3.141592653589793]
- name: a2
  start: [165.0, 45.0, 1.5707963267948966]
  goal: [72.0, 165.0, 0.0]
- name: a3
  start: [85.0, 27.0, -0.4636476090008061]
  goal: [122.0, 129.0, 0.4636476090008061]
