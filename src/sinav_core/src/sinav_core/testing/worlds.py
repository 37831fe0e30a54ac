"""Small worlds for tests, written where a test wants them, and a shared-intelligence run in one
recorded as a ROS1 bag."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sinav_core.si.experiment import ExperimentParams, RunResult

__all__ = ["FROM_BEHIND", "PACING_HALL", "SMALL_ROOM", "from_behind", "pacing_hall", "record_small_room",
           "small_room"]

#: A 6 x 4 m room with one box and two targets 2.0 and 2.6 m apart: the shared-intelligence
#: experiment reaches both without a collision in about 10 s of simulated time.
SMALL_ROOM = """\
name: small_room
description: a 6 x 4 m room with one box and two targets
walls:
  - {name: wall_south, from: [-3, -2], to: [3, -2]}
  - {name: wall_north, from: [-3, 2], to: [3, 2]}
  - {name: wall_west, from: [-3, -2], to: [-3, 2]}
  - {name: wall_east, from: [3, -2], to: [3, 2]}
boxes:
  - {name: box_1, center: [0.5, 1.0], size: [0.6, 0.6]}
start: {center: [-2.0, -1.0], size: [0.0, 0.0], yaw: [0.0, 0.0]}
targets:
  - [0.0, -1.0]
  - [1.8, 0.6]
"""


#: An 8 x 5 m hall with one target across it and a person pacing across the way at x = 0 (0.4 m/s):
#: from the world's start the person walks up x = 0 as the robot drives there, so a robot that does
#: not give way hits them.
PACING_HALL = """\
name: pacing_hall
description: an 8 x 5 m hall, a target across it and a person pacing across the way
walls:
  - {name: wall_south, from: [-4, -2.5], to: [4, -2.5]}
  - {name: wall_north, from: [-4, 2.5], to: [4, 2.5]}
  - {name: wall_west, from: [-4, -2.5], to: [-4, 2.5]}
  - {name: wall_east, from: [4, -2.5], to: [4, 2.5]}
moving:
  - {name: person, shape: cylinder, radius: 0.25, path: [[0.0, -2.0], [0.0, 2.0]], speed: 0.4, mode: pingpong}
start: {center: [-2.5, 0.0], size: [0.01, 0.01], yaw: [0.0, 0.0]}
targets:
  - [2.5, 0.0]
"""


#: A 6 x 4 m room, the robot at the origin facing +x and a person walking up behind it along -x at
#: 0.3 m/s (from x = -3 to -0.75, then back): outside the laser's 220 degrees, within the sonars'
#: 1 m from t = 5.2 s to the turn at t = 7.5 s.
FROM_BEHIND = """\
name: from_behind
description: a person walks up behind a standing robot and back
walls:
  - {name: wall_south, from: [-4, -2], to: [2, -2]}
  - {name: wall_north, from: [-4, 2], to: [2, 2]}
  - {name: wall_west, from: [-4, -2], to: [-4, 2]}
  - {name: wall_east, from: [2, -2], to: [2, 2]}
moving:
  - {name: person, shape: cylinder, radius: 0.25, path: [[-3.0, 0.05], [-0.75, 0.05]], speed: 0.3, mode: pingpong}
start: {center: [0.0, 0.0], size: [0.0, 0.0], yaw: [0.0, 0.0]}
"""


def from_behind(folder: Path) -> Path:
    """FROM_BEHIND written to ``folder/from_behind.yaml``."""
    path = folder / "from_behind.yaml"
    path.write_text(FROM_BEHIND)
    return path


def pacing_hall(folder: Path) -> Path:
    """PACING_HALL written to ``folder/pacing_hall.yaml``."""
    path = folder / "pacing_hall.yaml"
    path.write_text(PACING_HALL)
    return path


def small_room(folder: Path) -> Path:
    """SMALL_ROOM written to ``folder/small_room.yaml``."""
    path = folder / "small_room.yaml"
    path.write_text(SMALL_ROOM)
    return path


def record_small_room(folder: Path, bz2: bool = False) -> tuple[ExperimentParams, RunResult, Path]:
    """The shared-intelligence run (system si, seed 0) in SMALL_ROOM recorded as ``folder/run.bag``:
    the experiment parameters, the result and the bag."""
    from sinav_core.bags import BagRecorder
    from sinav_core.si.experiment import ExperimentParams, run_si

    params = ExperimentParams(world=str(small_room(folder)))
    path = folder / "run.bag"
    with BagRecorder(path, bz2=bz2) as recorder:
        run = run_si("si", seed=0, params=params, recorder=recorder)
    return params, run, path
