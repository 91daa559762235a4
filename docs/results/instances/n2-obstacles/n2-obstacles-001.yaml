name: n2-obstacles-001
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [110.3, 11.4]
      size: [12.4, 5.8]
      yaw: 1.037
  - rectangle:
      center: [146.8, 177.3]
      size: [19.3, 6.6]
      yaw: 0.746
  - rectangle:
      center: [166.5, 194.5]
      size: [14.7, 18.0]
      yaw: 1.039
  - rectangle:
      center: [27.7, 71.9]
      size: [15.4, 5.4]
      yaw: 2.592
  - rectangle:
      center: [128.4, 110.0]
      size: [11.1, 8.9]
      yaw: 0.097
  - circle:
      center: [41.2, 116.0]
      radius: 5.41
  - rectangle:
      center: [124.3, 119.3]
      size: [15.7, 10.7]
      yaw: 2.952
  - rectangle:
      center: [134.1, 62.8]
      size: [10.7, 5.0]
      yaw: 1.995
  - circle:
      center: [13.6, 153.4]
      radius: 8.61
  - circle:
      center: [54.4, 74.6]
      radius: 6.44
  - rectangle:
      center: [43.0, 20.4]
      size: [19.4, 18.2]
      yaw: 1.702
  - circle:
      center: [26.1, 79.8]
      radius: 8.02
  - rectangle:
      center: [67.3, 194.4]
      size: [8.0, 11.9]
      yaw: 2.609
  - rectangle:
      center: [165.8, 141.8]
      size: [12.7, 17.3]
      yaw: 2.971
agents:
- name: a0
  start: [38.0, 91.0, 2.356194490192345]
  goal: [136.0, 42.0, 2.356194490192345]
- name: a1
  start: [123.0, 80.0, 2.677945044588987]
  goal: [99.0, 62.0, 1.5707963267948966]
