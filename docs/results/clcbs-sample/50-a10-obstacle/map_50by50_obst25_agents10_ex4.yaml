name: map_50by50_obst25_agents10_ex4
map:
  size: [350.0, 350.0]
  obstacles:
  - circle:
      center: [3.5567, 32.29324]
      radius: 5.6
  - circle:
      center: [33.28983, 71.2985]
      radius: 5.6
  - circle:
      center: [253.0563, 199.0212]
      radius: 5.6
  - circle:
      center: [60.67425, 337.7297]
      radius: 5.6
  - circle:
      center: [222.0253, 281.344]
      radius: 5.6
  - circle:
      center: [269.7772, 337.5491]
      radius: 5.6
  - circle:
      center: [113.5302, 182.133]
      radius: 5.6
  - circle:
      center: [295.7864, 210.6146]
      radius: 5.6
  - circle:
      center: [42.99568, 209.1124]
      radius: 5.6
  - circle:
      center: [107.4059, 76.2209]
      radius: 5.6
  - circle:
      center: [155.5547, 8.67006]
      radius: 5.6
  - circle:
      center: [337.4497, 17.46423]
      radius: 5.6
  - circle:
      center: [195.4001, 227.9298]
      radius: 5.6
  - circle:
      center: [138.18, 269.2977]
      radius: 5.6
  - circle:
      center: [38.93512, 59.78476]
      radius: 5.6
  - circle:
      center: [57.21863, 42.49182]
      radius: 5.6
  - circle:
      center: [92.078, 90.5086]
      radius: 5.6
  - circle:
      center: [113.7899, 345.1343]
      radius: 5.6
  - circle:
      center: [289.5298, 174.4645]
      radius: 5.6
  - circle:
      center: [332.864, 161.5551]
      radius: 5.6
  - circle:
      center: [105.8085, 252.6412]
      radius: 5.6
  - circle:
      center: [149.1042, 219.338]
      radius: 5.6
  - circle:
      center: [84.7742, 94.8906]
      radius: 5.6
  - circle:
      center: [79.9526, 127.7703]
      radius: 5.6
  - circle:
      center: [304.003, 187.3585]
      radius: 5.6
agents:
- name: agent0
  start: [185.0, 49.0, 0.0]
  goal: [77.0, 67.0, -1.5707963267948966]
- name: agent1
  start: [42.0, 150.0, 1.5707963267948966]
  goal: [179.0, 112.0, 3.141592653589793]
- name: agent2
  start: [224.0, 32.0, -1.5707963267948966]
  goal: [283.0, 56.0, 0.0]
- name: agent3
  start: [221.0, 329.0, 3.141592653589793]
  goal: [329.0, 297.0, 1.5707963267948966]
- name: agent4
  start: [213.0, 182.0, 0.0]
  goal: [119.0, 235.0, -1.5707963267948966]
- name: agent5
  start: [84.0, 248.0, 1.5707963267948966]
  goal: [81.0, 210.0, 3.141592653589793]
- name: agent6
  start: [259.0, 312.0, -1.5707963267948966]
  goal: [290.0, 252.0, 0.0]
- name: agent7
  start: [172.0, 315.0, 3.141592653589793]
  goal: [161.0, 241.0, 1.5707963267948966]
- name: agent8
  start: [325.0, 189.0, 0.0]
  goal: [301.0, 102.0, -1.5707963267948966]
- name: agent9
  start: [35.0, 24.0, 1.5707963267948966]
  goal: [130.0, 126.0, 3.141592653589793]
