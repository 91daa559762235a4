# One tractor-trailer: drive east, then turn north. 80 m x 60 m, no obstacles.
name: single
map:
  size: [80, 60]
agents:
  - name: t1
    start: [12, 12, 0.0]
    goal: [55, 35, 1.5707963267948966]
