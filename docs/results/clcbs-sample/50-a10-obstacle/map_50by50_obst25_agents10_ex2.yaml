name: map_50by50_obst25_agents10_ex2
map:
  size: [350.0, 350.0]
  obstacles:
  - circle:
      center: [266.0826, 204.8949]
      radius: 5.6
  - circle:
      center: [264.7274, 128.8763]
      radius: 5.6
  - circle:
      center: [211.1445, 265.1544]
      radius: 5.6
  - circle:
      center: [292.3823, 96.5468]
      radius: 5.6
  - circle:
      center: [144.4149, 285.4124]
      radius: 5.6
  - circle:
      center: [57.98093, 173.999]
      radius: 5.6
  - circle:
      center: [22.98674, 4.038321]
      radius: 5.6
  - circle:
      center: [179.648, 287.3626]
      radius: 5.6
  - circle:
      center: [315.2107, 308.3927]
      radius: 5.6
  - circle:
      center: [290.8437, 87.0737]
      radius: 5.6
  - circle:
      center: [180.5636, 106.61]
      radius: 5.6
  - circle:
      center: [69.40241, 105.4557]
      radius: 5.6
  - circle:
      center: [198.8679, 267.3083]
      radius: 5.6
  - circle:
      center: [172.0047, 106.9145]
      radius: 5.6
  - circle:
      center: [300.902, 327.2724]
      radius: 5.6
  - circle:
      center: [289.7468, 216.9846]
      radius: 5.6
  - circle:
      center: [182.1673, 204.4742]
      radius: 5.6
  - circle:
      center: [345.8609, 43.31166]
      radius: 5.6
  - circle:
      center: [119.6286, 288.2432]
      radius: 5.6
  - circle:
      center: [139.8579, 264.0428]
      radius: 5.6
  - circle:
      center: [223.6556, 197.8389]
      radius: 5.6
  - circle:
      center: [88.0425, 246.6422]
      radius: 5.6
  - circle:
      center: [184.0048, 167.0879]
      radius: 5.6
  - circle:
      center: [226.0832, 124.8485]
      radius: 5.6
  - circle:
      center: [254.1616, 56.64701]
      radius: 5.6
agents:
- name: agent0
  start: [283.0, 63.0, 0.0]
  goal: [315.0, 109.0, -1.5707963267948966]
- name: agent1
  start: [140.0, 24.0, 1.5707963267948966]
  goal: [193.0, 49.0, 3.141592653589793]
- name: agent2
  start: [28.0, 81.0, -1.5707963267948966]
  goal: [59.0, 210.0, 0.0]
- name: agent3
  start: [137.0, 224.0, 3.141592653589793]
  goal: [287.0, 150.0, 1.5707963267948966]
- name: agent4
  start: [136.0, 119.0, 0.0]
  goal: [189.0, 228.0, -1.5707963267948966]
- name: agent5
  start: [287.0, 297.0, 1.5707963267948966]
  goal: [165.0, 252.0, 3.141592653589793]
- name: agent6
  start: [147.0, 172.0, -1.5707963267948966]
  goal: [227.0, 42.0, 0.0]
- name: agent7
  start: [249.0, 301.0, 3.141592653589793]
  goal: [308.0, 241.0, 1.5707963267948966]
- name: agent8
  start: [318.0, 196.0, 0.0]
  goal: [259.0, 95.0, -1.5707963267948966]
- name: agent9
  start: [98.0, 10.0, 1.5707963267948966]
  goal: [60.0, 21.0, 3.141592653589793]
