name: map_100by100_obst50_agents25_ex0
map:
  size: [350.0, 350.0]
  obstacles:
  - circle:
      center: [299.7582, 162.38635]
      radius: 2.8
  - circle:
      center: [1.7023615, 294.28875]
      radius: 2.8
  - circle:
      center: [261.1602, 276.283]
      radius: 2.8
  - circle:
      center: [113.9705, 64.93725]
      radius: 2.8
  - circle:
      center: [224.9863, 64.2719]
      radius: 2.8
  - circle:
      center: [172.64555, 236.5062]
      radius: 2.8
  - circle:
      center: [144.6088, 173.5587]
      radius: 2.8
  - circle:
      center: [287.0434, 50.1249]
      radius: 2.8
  - circle:
      center: [181.5086, 48.88975]
      radius: 2.8
  - circle:
      center: [95.7614, 5.82526]
      radius: 2.8
  - circle:
      center: [5.67511, 183.785]
      radius: 2.8
  - circle:
      center: [37.48675, 300.36545]
      radius: 2.8
  - circle:
      center: [301.11515, 320.53105]
      radius: 2.8
  - circle:
      center: [35.3892, 28.299285]
      radius: 2.8
  - circle:
      center: [116.34315, 177.6957]
      radius: 2.8
  - circle:
      center: [278.49185, 66.1017]
      radius: 2.8
  - circle:
      center: [340.08205, 280.19425]
      radius: 2.8
  - circle:
      center: [10.39031, 251.24225]
      radius: 2.8
  - circle:
      center: [206.47725, 124.36095]
      radius: 2.8
  - circle:
      center: [316.17985, 81.46355]
      radius: 2.8
  - circle:
      center: [188.63285, 138.8254]
      radius: 2.8
  - circle:
      center: [317.96975, 333.24165]
      radius: 2.8
  - circle:
      center: [312.3841, 255.01315]
      radius: 2.8
  - circle:
      center: [33.36648, 143.89235]
      radius: 2.8
  - circle:
      center: [303.9029, 129.12795]
      radius: 2.8
  - circle:
      center: [149.71775, 309.5778]
      radius: 2.8
  - circle:
      center: [312.91295, 187.2045]
      radius: 2.8
  - circle:
      center: [259.94325, 264.0281]
      radius: 2.8
  - circle:
      center: [157.73555, 295.33245]
      radius: 2.8
  - circle:
      center: [292.32735, 274.0787]
      radius: 2.8
  - circle:
      center: [123.0285, 220.8192]
      radius: 2.8
  - circle:
      center: [340.1804, 113.1102]
      radius: 2.8
  - circle:
      center: [151.01345, 0.5707065]
      radius: 2.8
  - circle:
      center: [14.35266, 7.49049]
      radius: 2.8
  - circle:
      center: [124.9318, 330.5323]
      radius: 2.8
  - circle:
      center: [88.9539, 313.56465]
      radius: 2.8
  - circle:
      center: [119.3577, 56.92365]
      radius: 2.8
  - circle:
      center: [296.8063, 81.74145]
      radius: 2.8
  - circle:
      center: [311.9368, 330.17285]
      radius: 2.8
  - circle:
      center: [225.63415, 265.8397]
      radius: 2.8
  - circle:
      center: [109.30045, 25.351865]
      radius: 2.8
  - circle:
      center: [225.4175, 72.2134]
      radius: 2.8
  - circle:
      center: [212.55605, 135.36075]
      radius: 2.8
  - circle:
      center: [336.2415, 20.291775]
      radius: 2.8
  - circle:
      center: [80.6932, 278.56885]
      radius: 2.8
  - circle:
      center: [294.37065, 203.7217]
      radius: 2.8
  - circle:
      center: [149.38805, 284.55105]
      radius: 2.8
  - circle:
      center: [316.8319, 300.4015]
      radius: 2.8
  - circle:
      center: [285.12155, 331.1847]
      radius: 2.8
  - circle:
      center: [307.8922, 60.05335]
      radius: 2.8
agents:
- name: agent0
  start: [155.0, 105.0, 0.0]
  goal: [49.0, 225.0, 1.5707963267948966]
- name: agent1
  start: [203.0, 95.0, 1.5707963267948966]
  goal: [49.0, 125.0, -1.5707963267948966]
- name: agent2
  start: [284.0, 97.0, -1.5707963267948966]
  goal: [153.0, 161.0, 3.141592653589793]
- name: agent3
  start: [258.0, 25.0, 3.141592653589793]
  goal: [85.0, 18.0, 0.0]
- name: agent4
  start: [260.0, 340.0, 0.0]
  goal: [343.0, 197.0, 1.5707963267948966]
- name: agent5
  start: [60.0, 190.0, 1.5707963267948966]
  goal: [224.0, 241.0, -1.5707963267948966]
- name: agent6
  start: [28.0, 80.0, -1.5707963267948966]
  goal: [153.0, 11.0, 3.141592653589793]
- name: agent7
  start: [328.0, 21.0, 3.141592653589793]
  goal: [242.0, 108.0, 0.0]
- name: agent8
  start: [183.0, 336.0, 0.0]
  goal: [116.0, 193.0, 1.5707963267948966]
- name: agent9
  start: [193.0, 8.0, 1.5707963267948966]
  goal: [102.0, 101.0, -1.5707963267948966]
- name: agent10
  start: [322.0, 73.0, -1.5707963267948966]
  goal: [213.0, 144.0, 3.141592653589793]
- name: agent11
  start: [160.0, 49.0, 3.141592653589793]
  goal: [162.0, 217.0, 0.0]
- name: agent12
  start: [197.0, 200.0, 0.0]
  goal: [88.0, 288.0, 1.5707963267948966]
- name: agent13
  start: [242.0, 141.0, 1.5707963267948966]
  goal: [315.0, 104.0, -1.5707963267948966]
- name: agent14
  start: [249.0, 265.0, -1.5707963267948966]
  goal: [136.0, 343.0, 3.141592653589793]
- name: agent15
  start: [283.0, 168.0, 3.141592653589793]
  goal: [165.0, 280.0, 0.0]
- name: agent16
  start: [120.0, 276.0, 0.0]
  goal: [88.0, 183.0, 1.5707963267948966]
- name: agent17
  start: [60.0, 298.0, 1.5707963267948966]
  goal: [168.0, 325.0, -1.5707963267948966]
- name: agent18
  start: [326.0, 248.0, -1.5707963267948966]
  goal: [342.0, 333.0, 3.141592653589793]
- name: agent19
  start: [300.0, 312.0, 3.141592653589793]
  goal: [326.0, 144.0, 0.0]
- name: agent20
  start: [151.0, 248.0, 0.0]
  goal: [242.0, 319.0, 1.5707963267948966]
- name: agent21
  start: [308.0, 260.0, 1.5707963267948966]
  goal: [284.0, 125.0, -1.5707963267948966]
- name: agent22
  start: [56.0, 265.0, -1.5707963267948966]
  goal: [181.0, 161.0, 3.141592653589793]
- name: agent23
  start: [265.0, 203.0, 3.141592653589793]
  goal: [256.0, 56.0, 0.0]
- name: agent24
  start: [295.0, 228.0, 0.0]
  goal: [130.0, 225.0, 1.5707963267948966]
