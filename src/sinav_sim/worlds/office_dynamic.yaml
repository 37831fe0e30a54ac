name: office_dynamic
description: >
  The office training world with three people walking back and forth across its open floor
  (for training with moving obstacles; otherwise identical to office, 10 x 8 m): desks along the walls with chairs, a central table
  island with a narrow passage, shelves, a bin, a pillar, and open floor in the middle.
walls:
  - {name: wall_south, from: [-5, -4], to: [5, -4]}
  - {name: wall_north, from: [-5, 4], to: [5, 4]}
  - {name: wall_west, from: [-5, -4], to: [-5, 4]}
  - {name: wall_east, from: [5, -4], to: [5, 4]}
  - {name: partition, from: [1.5, 4], to: [1.5, 2.2], thickness: 0.08}
boxes:
  - {name: desk_nw, center: [-3.8, 3.55], size: [1.6, 0.8]}
  - {name: desk_n, center: [-1.6, 3.55], size: [1.6, 0.8]}
  - {name: desk_ne, center: [3.6, 3.55], size: [1.6, 0.8]}
  - {name: desk_sw, center: [-3.8, -3.55], size: [1.6, 0.8]}
  - {name: desk_s, center: [-0.9, -3.55], size: [1.6, 0.8]}
  - {name: desk_w, center: [-4.55, 0.3], size: [0.8, 1.6]}
  - {name: shelf_e, center: [4.75, -1.0], size: [0.4, 2.4]}
  - {name: shelf_se, center: [3.2, -3.75], size: [2.0, 0.4]}
  - {name: table_a, center: [0.4, 0.9], size: [1.2, 0.8]}
  - {name: table_b, center: [0.4, -0.7], size: [1.2, 0.8]}
  - {name: cabinet, center: [-2.2, -1.6], size: [0.6, 0.5], yaw: 0.4}
  - {name: printer, center: [2.9, 1.1], size: [0.7, 0.6], yaw: -0.3}
cylinders:
  - {name: chair_nw, center: [-3.6, 2.75], radius: 0.25}
  - {name: chair_n, center: [-1.4, 2.8], radius: 0.25}
  - {name: chair_ne, center: [3.4, 2.8], radius: 0.25}
  - {name: chair_sw, center: [-3.9, -2.75], radius: 0.25}
  - {name: chair_s, center: [-0.6, -2.8], radius: 0.25}
  - {name: chair_w, center: [-3.75, 0.1], radius: 0.25}
  - {name: pillar, center: [2.4, -1.5], radius: 0.2}
  - {name: bin, center: [-1.9, 0.9], radius: 0.18}
  - {name: plant, center: [4.5, 3.5], radius: 0.3}
moving:
  - {name: person_north, shape: cylinder, radius: 0.25, path: [[-3.0, 1.9], [2.2, 1.9]], speed: 0.3, mode: pingpong}
  - {name: person_west, shape: cylinder, radius: 0.25, path: [[-1.0, -2.0], [-1.0, 1.6]], speed: 0.25, mode: pingpong}
  - {name: person_east, shape: cylinder, radius: 0.25, path: [[1.8, -2.6], [1.8, 0.2]], speed: 0.35, mode: pingpong}
start: {center: [0.0, 0.0], size: [8.6, 6.6]}
goal: {center: [0.0, 0.0], size: [8.6, 6.6]}
