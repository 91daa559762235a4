map: {size: [.nan, 100]}
agents:
  - {name: a, start: [.inf, 20, 0], goal: [60, -.inf, .nan]}
