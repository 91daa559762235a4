# Two tractor-trailers among a circle, a rotated rectangle and a polygon. 80 m x 80 m.
name: obstacles
map:
  size: [80, 80]
  obstacles:
    - circle: {center: [40, 35], radius: 4}
    - rectangle: {center: [20, 45], size: [8, 4], yaw: 0.3}
    - polygon: [[55, 30], [65, 32], [60, 40]]
agents:
  - name: t1
    start: [15, 20, 0.0]
    goal: [50, 50, 1.5707963267948966]
  - name: t2
    start: [65, 20, 3.141592653589793]
    goal: [35, 62, 3.141592653589793]
