name: si_experiment
description: >
  Shared-intelligence experiment: a 12 x 8 m hall with tables (two of them moving slowly) and 7
  target positions the operator must visit in order, starting at the south-west corner.
walls:
  - {name: wall_south, from: [-6, -4], to: [6, -4]}
  - {name: wall_north, from: [-6, 4], to: [6, 4]}
  - {name: wall_west, from: [-6, -4], to: [-6, 4]}
  - {name: wall_east, from: [6, -4], to: [6, 4]}
boxes:
  - {name: table_1, center: [-3.0, -1.2], size: [1.4, 0.8]}
  - {name: table_2, center: [-3.0, 2.0], size: [1.4, 0.8]}
  - {name: table_3, center: [0.0, 0.4], size: [0.8, 1.6]}
  - {name: table_4, center: [3.2, -1.8], size: [1.4, 0.8], yaw: 0.5}
  - {name: table_5, center: [3.6, 2.2], size: [1.2, 1.2]}
cylinders:
  - {name: round_table_1, center: [-0.6, -2.5], radius: 0.45}
  - {name: round_table_2, center: [1.6, 2.9], radius: 0.45}
moving:
  - {name: moving_table_1, shape: box, size: [1.0, 0.6], path: [[-1.6, 2.2], [-1.6, 0.2]], speed: 0.1, mode: pingpong}
  - {name: moving_table_2, shape: box, size: [1.0, 0.6], path: [[1.7, -0.6], [1.7, 1.2]], speed: 0.08, mode: pingpong}
start: {center: [-5.0, -3.0], size: [0.2, 0.2], yaw: [0.0, 0.0]}
goal: {center: [0.0, 0.0], size: [11.0, 7.0]}
targets:
  - [-4.6, 0.4]
  - [-4.0, 3.2]
  - [-0.8, 3.2]
  - [0.7, -1.3]
  - [0.8, -3.2]
  - [4.8, -3.0]
  - [4.9, 0.6]
