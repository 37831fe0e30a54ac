name: static_2
description: Huge obstacles around the robot (long cabinets and a big table), with corridors between them.
walls:
  - {name: wall_south, from: [-4, -4], to: [4, -4]}
  - {name: wall_north, from: [-4, 4], to: [4, 4]}
  - {name: wall_west, from: [-4, -4], to: [-4, 4]}
  - {name: wall_east, from: [4, -4], to: [4, 4]}
boxes:
  - {name: cabinet_north, center: [-0.3, 1.35], size: [2.6, 0.7]}
  - {name: cabinet_east, center: [1.45, -0.4], size: [0.7, 2.2]}
  - {name: table_southwest, center: [-1.3, -1.35], size: [1.8, 1.1]}
  - {name: crate_northeast, center: [1.7, 1.7], size: [0.9, 0.9], yaw: 0.5}
start: {center: [0.0, 0.0], size: [0.2, 0.2]}
goal: {center: [0.0, 0.0], size: [4.0, 4.0]}
