name: static_3
description: >
  The robot surrounded by obstacles (the hardest): a ring of chairs, a bin and boxes about 1 m
  around it with two ways out (north-east, about 0.85 m wide, and south-west), and more obstacles
  behind the ring.
walls:
  - {name: wall_south, from: [-4, -4], to: [4, -4]}
  - {name: wall_north, from: [-4, 4], to: [4, 4]}
  - {name: wall_west, from: [-4, -4], to: [-4, 4]}
  - {name: wall_east, from: [4, -4], to: [4, 4]}
boxes:
  - {name: box_e, center: [1.05, -0.1], size: [0.4, 0.7]}
  - {name: box_w, center: [-1.05, 0.1], size: [0.4, 0.8]}
  - {name: box_n, center: [-0.1, 1.1], size: [0.8, 0.4]}
  - {name: crate_far_ne, center: [1.9, 1.6], size: [0.6, 0.6], yaw: 0.4}
  - {name: crate_far_sw, center: [-1.8, -1.7], size: [0.7, 0.5], yaw: -0.2}
cylinders:
  - {name: chair_nw, center: [-0.8, 0.95], radius: 0.22}
  - {name: chair_se, center: [0.8, -0.9], radius: 0.22}
  - {name: bin_s, center: [0.0, -1.15], radius: 0.2}
  - {name: drum_far_se, center: [1.8, -1.7], radius: 0.3}
  - {name: drum_far_nw, center: [-1.9, 1.6], radius: 0.3}
start: {center: [0.0, 0.0], size: [0.1, 0.1]}
goal: {center: [0.0, 0.0], size: [4.0, 4.0]}
