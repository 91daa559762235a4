format: ompl-mamp-scenario/9
map: {size: [100, 100]}
agents:
  - {name: a, start: [10, 20, 0.0], goal: [60, 20, 0.0]}
