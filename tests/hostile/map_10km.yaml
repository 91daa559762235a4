map: {size: [10000, 10000]}
agents:
  - {name: a, start: [100, 100, 0.0], goal: [9900, 100, 0.0]}
  - {name: b, start: [100, 200, 0.0], goal: [9900, 200, 0.0]}
