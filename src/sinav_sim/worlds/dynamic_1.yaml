name: dynamic_1
description: The robot surrounded by moving obstacles (people-sized cylinders and carts) on loops and back-and-forth paths.
walls:
  - {name: wall_south, from: [-4, -4], to: [4, -4]}
  - {name: wall_north, from: [-4, 4], to: [4, 4]}
  - {name: wall_west, from: [-4, -4], to: [-4, 4]}
  - {name: wall_east, from: [4, -4], to: [4, 4]}
cylinders:
  - {name: pillar, center: [-2.2, 2.2], radius: 0.2}
moving:
  - {name: person_1, shape: cylinder, radius: 0.25, path: [[1.2, -1.5], [1.2, 1.5]], speed: 0.35, mode: pingpong}
  - {name: person_2, shape: cylinder, radius: 0.25, path: [[-1.5, 1.1], [1.5, 1.1]], speed: 0.3, mode: pingpong}
  - {name: person_3, shape: cylinder, radius: 0.25, path: [[-1.2, 1.4], [-1.2, -1.6]], speed: 0.25, mode: pingpong}
  - {name: walker_loop, shape: cylinder, radius: 0.22, path: [[-1.8, -1.8], [1.8, -1.8], [1.8, 1.9], [-1.8, 1.9]], speed: 0.4, mode: loop}
  - {name: cart, shape: box, size: [0.6, 0.4], path: [[1.0, -1.2], [-1.3, -1.2]], speed: 0.2, mode: pingpong}
start: {center: [0.0, 0.0], size: [0.2, 0.2]}
goal: {center: [0.0, 0.0], size: [4.0, 4.0]}
