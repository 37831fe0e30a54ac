"""The RL state (DESIGN.md §6): goal offset, then the N = 6 nearest clusters, nearest first.

- 8 elements: (dx_goal, dy_goal, l_1 .. l_6), l_i = distance to cluster i's closest point;
- 14 elements: (dx_goal, dy_goal, dx_1 .. dx_6, dy_1 .. dy_6).
Offsets are world-aligned (the costmap is aligned with odom). Missing clusters are padded as
obstacles at l_max (they add no repulsion); distances are clipped to l_max, and a padded or far
cluster's offset is its direction scaled to l_max (padding: straight "ahead" along +x).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sinav_core.preprocessing.clusters import Cluster
from sinav_core.preprocessing.grid import PreprocessingError

__all__ = ["L_MAX", "N_CLUSTERS", "build_state"]

L_MAX = 2.0
N_CLUSTERS = 6


def build_state(robot: tuple[float, float], goal: tuple[float, float], clusters: Sequence[Cluster],
                size: int = 14, l_max: float = L_MAX, n_clusters: int = N_CLUSTERS) -> np.ndarray:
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
