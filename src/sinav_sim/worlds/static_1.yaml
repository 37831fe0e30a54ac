name: static_1
description: Four objects, none too close to the robot, in an 8 x 8 m room; the robot starts at the centre.
walls:
  - {name: wall_south, from: [-4, -4], to: [4, -4]}
  - {name: wall_north, from: [-4, 4], to: [4, 4]}
  - {name: wall_west, from: [-4, -4], to: [-4, 4]}
  - {name: wall_east, from: [4, -4], to: [4, 4]}
boxes:
  - {name: box_ne, center: [1.3, 1.2], size: [0.5, 0.5], yaw: 0.3}
  - {name: box_sw, center: [-1.4, -1.1], size: [0.6, 0.4]}
cylinders:
  - {name: drum_nw, center: [-1.2, 1.5], radius: 0.25}
  - {name: drum_se, center: [1.5, -1.3], radius: 0.3}
start: {center: [0.0, 0.0], size: [0.2, 0.2]}
goal: {center: [0.0, 0.0], size: [4.0, 4.0]}
