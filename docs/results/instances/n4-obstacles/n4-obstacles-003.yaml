name: n4-obstacles-003
map:
  size: [200.0, 200.0]
  obstacles:
  - rectangle:
      center: [18.8, 171.5]
      size: [14.4, 15.7]
      yaw: 0.324
  - rectangle:
      center: [173.2, 1.1]
      size: [13.7, 9.7]
      yaw: 2.284
  - circle:
      center: [179.8, 16.0]
      radius: 5.54
  - circle:
      center: [12.1, 77.4]
      radius: 9.44
  - circle:
      center: [85.0, 73.1]
      radius: 8.04
  - rectangle:
      center: [88.7, 126.9]
      size: [13.3, 15.5]
      yaw: 0.953
  - rectangle:
      center: [199.3, 162.7]
      size: [11.7, 7.9]
      yaw: 1.422
  - rectangle:
      center: [200.0, 60.0]
      size: [5.8, 6.4]
      yaw: 0.434
  - rectangle:
      center: [24.3, 151.9]
      size: [17.0, 11.2]
      yaw: 0.921
  - rectangle:
      center: [108.1, 12.8]
      size: [7.0, 10.6]
      yaw: 2.173
  - rectangle:
      center: [163.1, 115.6]
      size: [15.8, 9.6]
      yaw: 1.928
agents:
- name: a0
  start: [29.0, 16.0, 0.0]
  goal: [56.0, 161.0, 1.5707963267948966]
- name: a1
  start: [110.0, 76.0, 0.7853981633974483]
  goal: [61.0, 176.0, 0.4636476090008061]
- name: a2
  start: [11.0, 43.0, -0.7853981633974483]
  goal: [153.0, 76.0, -1.1071487177940904]
- name: a3
  start: [65.0, 174.0, -2.677945044588987]
  goal: [140.0, 40.0, -0.7853981633974483]
