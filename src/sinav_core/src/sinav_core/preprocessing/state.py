"""The RL state (docs/design.md, "Pre-processing"): goal offset, then the N = 6 nearest clusters,
nearest first.

- 8 elements: (dx_goal, dy_goal, l_1 .. l_6), l_i = distance to cluster i's closest point;
- 14 elements: (dx_goal, dy_goal, dx_1 .. dx_6, dy_1 .. dy_6).
Offsets are world-aligned (the costmap is aligned with odom). Missing clusters are padded as
obstacles at l_max (they add no repulsion); distances are clipped to l_max, and a padded or far
cluster's offset is its direction scaled to l_max (padding: straight "ahead" along +x).

Beyond the thesis, the *sector state* (2 + K elements): the goal offset, then for each of K equal
world-aligned angular sectors around the robot (sector 0 starts at -pi, counter-clockwise) the
distance to the nearest blocked cell (inscribed or lethal cost: where a subgoal counts as a collision),
l_max where none is nearer. Six closest points cannot say where a wall is *not* (a subgoal 30 cm
from every closest point may still be in a wall's inscribed band); the sectors can
(docs/training.md).

Beyond the thesis too, the *mover features* (``movers`` = M > 0) append to either state, for the M
tracked moving obstacles nearest the robot (the tracker's reports, ``/sinav/tracks``), nearest
first, (dx, dy, vx, vy): the offset of the obstacle's centre predicted to the state's time (clipped
to l_max along its direction, as cluster offsets) and its velocity [m/s], world-aligned; missing
ones are padded as (l_max, 0, 0, 0), a still obstacle far ahead. One costmap snapshot cannot say
that an obstacle moves; these say where it goes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sinav_core.costgrid import CostGrid
from sinav_core.params import FieldError, param
from sinav_core.preprocessing.clusters import Cluster, PreprocessingError
from sinav_core.tracking.tracker import Tracks

__all__ = ["L_MAX", "MOVER_FEATURES", "N_CLUSTERS", "StateParams", "build_sector_state", "build_state",
           "check_state_size", "mover_features", "rl_state", "sector_ranges"]

L_MAX = 2.0
N_CLUSTERS = 6
MOVER_FEATURES = 4   # dx, dy, vx, vy per tracked moving obstacle


def check_state_size(state_size: int, sectors: int, movers: int = 0) -> None:
    """FieldError unless the pre-processing makes states of ``state_size`` with ``sectors`` and
    ``movers``: 2 + sectors, else 8 (cluster distances) or 14 (cluster offsets); + 4 per mover."""
    extra = MOVER_FEATURES * movers
    allowed = (2 + sectors + extra,) if sectors else (2 + N_CLUSTERS + extra, 2 + 2 * N_CLUSTERS + extra)
    if state_size not in allowed:
        plus = f" + {MOVER_FEATURES} x movers" if movers else ""
        how = f" (2 + sectors{plus})" if sectors else (f" ({2 + N_CLUSTERS} or {2 + 2 * N_CLUSTERS}{plus})" if movers else "")
        raise FieldError("state_size", f"must be {' or '.join(map(str, allowed))}{how}, got {state_size!r}")


@dataclass(frozen=True)
class StateParams:
    """The RL state the pre-processing makes (the node's ~state_size and ~sectors)."""

    state_size: int = param(2 + 2 * N_CLUSTERS, "RL state size on /sinav/clusters (14 or 8 cluster states, 2 + sectors)")
    sectors: int = param(0, "0: the cluster state; N: the N-sector state", at_least=0)
    movers: int = param(0, "N > 0: the N nearest tracked moving obstacles' (dx, dy, vx, vy) appended (needs "
                           "/sinav/tracks)", at_least=0)

    def __post_init__(self) -> None:
        check_state_size(self.state_size, self.sectors, self.movers)


def build_state(robot: tuple[float, float], goal: tuple[float, float], clusters: Sequence[Cluster],
                size: int = 2 + 2 * N_CLUSTERS, l_max: float = L_MAX, n_clusters: int = N_CLUSTERS) -> np.ndarray:
    if size not in (2 + n_clusters, 2 + 2 * n_clusters):
        raise PreprocessingError(f"state size must be {2 + n_clusters} or {2 + 2 * n_clusters}, got {size}")
    if not all(math.isfinite(v) for v in (*robot, *goal)):
        raise PreprocessingError(f"robot {tuple(robot)} and goal {tuple(goal)} must be finite")
    nearest = sorted(clusters, key=lambda c: c.distance)[:n_clusters]
    offsets = np.tile([l_max, 0.0], (n_clusters, 1))
    for i, cluster in enumerate(nearest):
        dx, dy = cluster.closest_point[0] - robot[0], cluster.closest_point[1] - robot[1]
        length = math.hypot(dx, dy)
        scale = min(1.0, l_max / length) if length > 0 else 1.0
        offsets[i] = (dx * scale, dy * scale)
    goal_offset = [goal[0] - robot[0], goal[1] - robot[1]]
    if size == 2 + n_clusters:
        return np.array(goal_offset + list(np.hypot(offsets[:, 0], offsets[:, 1])), dtype=np.float32)
    return np.array(goal_offset + list(offsets[:, 0]) + list(offsets[:, 1]), dtype=np.float32)


def sector_ranges(grid: CostGrid, robot: tuple[float, float], sectors: int, l_max: float = L_MAX) -> np.ndarray:
    """Per sector, the distance from ``robot`` to the nearest edge of a blocked cell (inscribed or
    lethal; cell centre distance minus half a cell), clipped to [0, l_max]."""
    if sectors < 1:
        raise PreprocessingError(f"sectors must be >= 1, got {sectors}")
    rows, cols = np.nonzero(grid.blocked())
    points = np.stack(grid.cell_to_world(cols, rows), axis=1) - np.asarray(robot, dtype=float)
    distance = np.hypot(points[:, 0], points[:, 1]) - grid.resolution / 2
    near = distance < l_max
    points, distance = points[near], distance[near]
    index = np.floor((np.arctan2(points[:, 1], points[:, 0]) + math.pi) / (2 * math.pi / sectors)).astype(int) % sectors
    ranges = np.full(sectors, l_max)
    np.minimum.at(ranges, index, np.maximum(distance, 0.0))
    return ranges


def build_sector_state(robot: tuple[float, float], goal: tuple[float, float], ranges: np.ndarray) -> np.ndarray:
    if not all(math.isfinite(v) for v in (*robot, *goal)):
        raise PreprocessingError(f"robot {tuple(robot)} and goal {tuple(goal)} must be finite")
    return np.array([goal[0] - robot[0], goal[1] - robot[1], *ranges], dtype=np.float32)


def mover_features(robot: tuple[float, float], now: float, tracks: Tracks | None,
                   count: int, l_max: float = L_MAX) -> np.ndarray:
    """(dx, dy, vx, vy) of the ``count`` moving ``tracks`` (the time of their scan, the reports) nearest
    ``robot`` at ``now``, nearest first, padded with (l_max, 0, 0, 0); see the module docstring."""
    features = np.tile(np.array([l_max, 0.0, 0.0, 0.0]), (count, 1))
    if tracks is not None:
        stamp, reports = tracks
        ahead = now - stamp
        rows = sorted(((r.x + r.vx * ahead - robot[0], r.y + r.vy * ahead - robot[1], r.vx, r.vy)
                       for r in reports if r.moving), key=lambda row: math.hypot(row[0], row[1]))
        for i, (dx, dy, vx, vy) in enumerate(rows[:count]):
            length = math.hypot(dx, dy)
            scale = min(1.0, l_max / length) if length > 0 else 1.0
            features[i] = (dx * scale, dy * scale, vx, vy)
    return features.ravel()


def rl_state(grid: CostGrid, robot: tuple[float, float], goal: tuple[float, float],
             clusters: Sequence[Cluster], state_size: int, sectors: int = 0, movers: int = 0,
             tracks: Tracks | None = None, now: float = 0.0) -> np.ndarray:
    """The state an agent config asks for: the cluster state (``sectors`` = 0) or the sector state,
    then with ``movers`` > 0 the mover features of ``tracks`` at ``now`` (None: none seen yet)."""
    base_size = state_size - MOVER_FEATURES * movers
    if sectors:
        if base_size != 2 + sectors:
            raise PreprocessingError(f"state size must be 2 + sectors + {MOVER_FEATURES} x movers = "
                                     f"{2 + sectors + MOVER_FEATURES * movers}, got {state_size}")
        state = build_sector_state(robot, goal, sector_ranges(grid, robot, sectors))
    else:
        state = build_state(robot, goal, clusters, base_size)
    if not movers:
        return state
    return np.concatenate([state, mover_features(robot, now, tracks, movers).astype(np.float32)])
