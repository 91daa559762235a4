name: map_50by50_obst25_agents10_ex5
map:
  size: [350.0, 350.0]
  obstacles:
  - circle:
      center: [254.7776, 346.4867]
      radius: 5.6
  - circle:
      center: [349.5408, 143.9718]
      radius: 5.6
  - circle:
      center: [74.9952, 82.1072]
      radius: 5.6
  - circle:
      center: [340.3057, 302.0087]
      radius: 5.6
  - circle:
      center: [129.5203, 348.068]
      radius: 5.6
  - circle:
      center: [36.14611, 54.42857]
      radius: 5.6
  - circle:
      center: [156.3289, 162.9229]
      radius: 5.6
  - circle:
      center: [57.87453, 182.0329]
      radius: 5.6
  - circle:
      center: [60.60362, 320.1527]
      radius: 5.6
  - circle:
      center: [267.8067, 166.4257]
      radius: 5.6
  - circle:
      center: [57.70632, 342.2937]
      radius: 5.6
  - circle:
      center: [74.5528, 232.0423]
      radius: 5.6
  - circle:
      center: [339.598, 128.3338]
      radius: 5.6
  - circle:
      center: [291.5626, 323.3223]
      radius: 5.6
  - circle:
      center: [232.953, 72.506]
      radius: 5.6
  - circle:
      center: [268.5445, 137.7306]
      radius: 5.6
  - circle:
      center: [68.99242, 268.0853]
      radius: 5.6
  - circle:
      center: [281.7031, 143.9879]
      radius: 5.6
  - circle:
      center: [0.1921416, 272.0088]
      radius: 5.6
  - circle:
      center: [95.9966, 129.7121]
      radius: 5.6
  - circle:
      center: [184.1413, 76.4057]
      radius: 5.6
  - circle:
      center: [295.0661, 242.0152]
      radius: 5.6
  - circle:
      center: [258.4393, 5.669461]
      radius: 5.6
  - circle:
      center: [212.1679, 176.2453]
      radius: 5.6
  - circle:
      center: [172.095, 269.8745]
      radius: 5.6
agents:
- name: agent0
  start: [122.0, 49.0, 0.0]
  goal: [63.0, 207.0, -1.5707963267948966]
- name: agent1
  start: [266.0, 325.0, 1.5707963267948966]
  goal: [102.0, 308.0, 3.141592653589793]
- name: agent2
  start: [147.0, 277.0, -1.5707963267948966]
  goal: [129.0, 112.0, 0.0]
- name: agent3
  start: [158.0, 217.0, 3.141592653589793]
  goal: [49.0, 262.0, 1.5707963267948966]
- name: agent4
  start: [87.0, 154.0, 0.0]
  goal: [259.0, 193.0, -1.5707963267948966]
- name: agent5
  start: [252.0, 24.0, 1.5707963267948966]
  goal: [179.0, 182.0, 3.141592653589793]
- name: agent6
  start: [28.0, 326.0, -1.5707963267948966]
  goal: [31.0, 161.0, 0.0]
- name: agent7
  start: [284.0, 98.0, 3.141592653589793]
  goal: [238.0, 87.0, 1.5707963267948966]
- name: agent8
  start: [199.0, 63.0, 0.0]
  goal: [329.0, 165.0, -1.5707963267948966]
- name: agent9
  start: [273.0, 269.0, 1.5707963267948966]
  goal: [235.0, 259.0, 3.141592653589793]
