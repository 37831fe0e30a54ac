name: dynamic_2
description: Large moving objects (trolleys and a long cart) sweeping slowly around the robot.
walls:
  - {name: wall_south, from: [-4, -4], to: [4, -4]}
  - {name: wall_north, from: [-4, 4], to: [4, 4]}
  - {name: wall_west, from: [-4, -4], to: [-4, 4]}
  - {name: wall_east, from: [4, -4], to: [4, 4]}
boxes:
  - {name: cabinet, center: [-2.8, -2.6], size: [1.2, 0.6]}
moving:
  - {name: trolley_north, shape: box, size: [1.4, 0.8], path: [[-1.5, 1.5], [1.5, 1.5]], speed: 0.25, mode: pingpong}
  - {name: trolley_east, shape: box, size: [0.8, 1.4], path: [[1.6, -1.3], [1.6, 1.0]], speed: 0.2, mode: pingpong}
  - {name: long_cart, shape: box, size: [2.0, 0.7], path: [[1.2, -1.6], [-1.2, -1.6]], speed: 0.15, mode: pingpong}
  - {name: round_table, shape: cylinder, radius: 0.5, path: [[-1.6, 0.8], [-1.6, -0.6]], speed: 0.15, mode: pingpong}
start: {center: [0.0, 0.0], size: [0.2, 0.2]}
goal: {center: [0.0, 0.0], size: [4.0, 4.0]}
