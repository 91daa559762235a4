# Four tractor-trailers crossing at a junction (right-hand lanes), 80 m x 80 m.
# Poses are (x3, y3, theta3) of the semitrailer axle; the truck front is ~18.8 m ahead of it.
# All poses are lattice poses (1 m grid, headings 0, pi/2, pi, -pi/2 written in full precision).
name: crossing4
map:
  size: [80, 80]
  obstacles:
    - circle: {center: [14, 14], radius: 5}
    - rectangle: {center: [66, 66], size: [10, 6], yaw: 0.4}
agents:
  - name: east
    start: [15, 44, 0.0]
    goal: [49, 44, 0.0]
  - name: west
    start: [65, 36, 3.141592653589793]
    goal: [31, 36, 3.141592653589793]
  - name: north
    start: [44, 15, 1.5707963267948966]
    goal: [44, 49, 1.5707963267948966]
  - name: south
    start: [36, 65, -1.5707963267948966]
    goal: [36, 31, -1.5707963267948966]
