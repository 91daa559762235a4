# Two tractor-trailers crossing at right angles, 70 m x 70 m: the smallest case where one must
# wait for the other (the paper-faithful CBS does not solve it in 30 s; the improved one at the root).
name: crossing2
map:
  size: [70, 70]
agents:
  - name: east
    start: [5, 35, 0.0]
    goal: [48, 35, 0.0]
  - name: north
    start: [30, 5, 1.5707963267948966]
    goal: [30, 48, 1.5707963267948966]
