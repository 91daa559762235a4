name: n5-obstacles-003
map:
  size: [200.0, 200.0]
  obstacles:
  - circle:
      center: [134.8, 78.5]
      radius: 2.86
  - circle:
      center: [140.7, 116.9]
      radius: 4.94
  - circle:
      center: [66.2, 181.0]
      radius: 4.55
  - circle:
      center: [198.6, 17.0]
      radius: 7.35
  - rectangle:
      center: [22.0, 170.7]
      size: [11.4, 15.9]
      yaw: 1.368
  - rectangle:
      center: [178.0, 44.9]
      size: [7.8, 12.6]
      yaw: 2.189
  - rectangle:
      center: [34.1, 95.9]
      size: [18.0, 5.4]
      yaw: 2.299
  - rectangle:
      center: [62.0, 100.9]
      size: [7.0, 9.3]
      yaw: 0.765
  - circle:
      center: [8.7, 135.9]
      radius: 5.3
  - rectangle:
      center: [0.4, 177.9]
      size: [8.3, 18.6]
      yaw: 1.336
  - rectangle:
      center: [18.0, 156.4]
      size: [10.4, 6.7]
      yaw: 1.659
  - circle:
      center: [8.3, 156.8]
      radius: 8.32
agents:
- name: a0
  start: [21.0, 89.0, -2.356194490192345]
  goal: [78.0, 175.0, -0.4636476090008061]
- name: a1
  start: [38.0, 124.0, -2.0344439357957027]
  goal: [41.0, 186.0, -1.1071487177940904]
- name: a2
  start: [14.0, 73.0, 0.0]
  goal: [92.0, 153.0, 0.4636476090008061]
- name: a3
  start: [101.0, 35.0, 2.356194490192345]
  goal: [164.0, 81.0, -0.4636476090008061]
- name: a4
  start: [107.0, 155.0, 2.356194490192345]
  goal: [176.0, 88.0, 1.1071487177940904]
