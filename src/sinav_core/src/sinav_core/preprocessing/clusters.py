"""Clustering the occupied cells into obstacles, and the per-cluster features of the state.

Algorithms, parameters in metres:
- ``birch`` (default): BIRCH with subcluster radius ``birch_threshold`` (sklearn's algorithm, our
  lean 2-D implementation: ``birch.py``); its subclusters are merged by single linkage closer than
  ``merge_distance`` (one obstacle = one cluster).
- ``dbscan`` (scikit-learn): eps ``dbscan_eps``, ``dbscan_min_samples``.
- ``meanshift`` (scikit-learn): bandwidth ``meanshift_bandwidth`` (bin seeding).

Speed: the occupied cells are first pooled into ``pool`` x ``pool`` blocks (one point per occupied
block at its cells' mean): BIRCH inserts samples one by one in Python, so this is what makes it
real-time. The closest point of each cluster is then taken over the full-resolution cells
of its blocks, so pooling never moves a closest point (it can only merge objects closer than a
block, which the inflated costmap has merged already).

Boundary: ``closest_point`` takes the cluster's cell nearest to the robot; ``alpha_shape`` (the
thesis' alternative) the nearest point on the outline of the cluster's alpha shape.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sinav_core.costgrid import CostGrid
from sinav_core.preprocessing.birch import birch_subclusters

__all__ = ["ALGORITHMS", "BOUNDARIES", "Cluster", "ClusterParams", "PreprocessingError", "describe_clusters",
           "find_clusters", "label_cells"]

ALGORITHMS = ("birch", "dbscan", "meanshift")
BOUNDARIES = ("closest_point", "alpha_shape")


class PreprocessingError(ValueError):
    """Input the pre-processing cannot use; the message names the field and the value."""


@dataclass(frozen=True)
class ClusterParams:
    algorithm: str = "birch"
    threshold: float = 0.30             # occupancy probability (published value / 100) for "occupied"
    unknown_probability: float = 0.0    # the probability unknown cells count as (0: unknown space is
                                        # not an obstacle, as for the planner)
    boundary: str = "closest_point"     # or "alpha_shape": nearest point of the cluster's alpha-shape outline
    pool: int = 10                      # cells per block side before clustering (1 = no pooling)
    birch_threshold: float = 0.25       # [m] BIRCH subcluster radius
    merge_distance: float = 0.6         # [m] single-linkage merge of BIRCH subcluster centres
                                        # (neighbouring subclusters of one object lie ~2 radii apart)
    alpha_radius: float = 0.05          # [m] alpha-shape triangles must have a smaller circumradius
    dbscan_eps: float = 0.3             # [m] (> the diagonal between neighbouring blocks, 0.28 m)
    dbscan_min_samples: int = 2
    meanshift_bandwidth: float = 0.5    # [m]

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise PreprocessingError(f"clustering algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}")
        if self.pool < 1:
            raise PreprocessingError(f"pool must be >= 1, got {self.pool}")
        if self.boundary not in BOUNDARIES:
            raise PreprocessingError(f"boundary must be one of {BOUNDARIES}, got {self.boundary!r}")
        if not 0.0 <= self.unknown_probability <= 1.0:
            raise PreprocessingError(f"unknown_probability must be in [0, 1], got {self.unknown_probability}")


@dataclass(frozen=True)
class Cluster:
    closest_point: tuple[float, float]
    centroid: tuple[float, float]
    size: int                 # occupied cells
    distance: float           # robot -> closest point [m]


def _pairwise(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])


def _single_linkage(points: np.ndarray, distance: float) -> np.ndarray:
    """Single-linkage clusters cut at ``distance``: the connected components of the graph joining
    points closer than it (AgglomerativeClustering(linkage="single", distance_threshold=distance)'s
    partition, without building the tree), numbered in the order of their first point. A walk in
    Python: on a few dozen points scipy's sparse graph costs ten times more."""
    neighbours = [np.flatnonzero(row).tolist() for row in _pairwise(points, points) < distance]
    labels = [-1] * len(points)
    component = 0
    for seed in range(len(points)):
        if labels[seed] >= 0:
            continue
        labels[seed], frontier = component, [seed]
        while frontier:
            for j in neighbours[frontier.pop()]:
                if labels[j] < 0:
                    labels[j] = component
                    frontier.append(j)
        component += 1
    return np.array(labels)


Subclusters = Callable[[np.ndarray, float], np.ndarray]   # BIRCH: (points, threshold) -> centres (K, 2)


def _labels(points: np.ndarray, params: ClusterParams, subclusters: Subclusters) -> np.ndarray:
    from sklearn.cluster import DBSCAN, MeanShift

    if len(points) == 1:
        return np.zeros(1, dtype=int)
    if params.algorithm == "birch":
        # Each point is labelled by its nearest subcluster centre, as sklearn's Birch labels.
        centres = subclusters(points, params.birch_threshold)
        if len(centres) == 1:
            return np.zeros(len(points), dtype=int)
        return _single_linkage(centres, params.merge_distance)[np.argmin(_pairwise(points, centres), axis=1)]
    if params.algorithm == "dbscan":
        labels = DBSCAN(eps=params.dbscan_eps, min_samples=params.dbscan_min_samples).fit_predict(points)
        # Noise points (-1) are still obstacles: each becomes its own cluster.
        noise = labels < 0
        labels[noise] = labels.max() + 1 + np.arange(int(noise.sum()))
        return labels
    return MeanShift(bandwidth=params.meanshift_bandwidth, bin_seeding=True).fit_predict(points)


def _alpha_boundary(points: np.ndarray, alpha_radius: float) -> np.ndarray:
    """Boundary edges (K, 2, 2) of the alpha shape of ``points``: Delaunay triangles with a
    circumradius below ``alpha_radius`` form the shape; edges used by exactly one are its boundary."""
    from scipy.spatial import Delaunay, QhullError

    if len(points) < 3:
        return np.stack([points, np.roll(points, -1, axis=0)], axis=1) if len(points) == 2 else np.zeros((0, 2, 2))
    try:
        triangles = Delaunay(points).simplices
    except QhullError:   # collinear cells: the segment through them is the boundary
        order = np.argsort(points[:, 0] + points[:, 1])
        return points[order][[0, -1]][None]
    a, b, c = (points[triangles[:, i]] for i in range(3))
    ab, bc, ca = (np.hypot(*(u - v).T) for u, v in ((a, b), (b, c), (c, a)))
    area2 = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    circumradius = ab * bc * ca / np.maximum(2.0 * area2, 1e-12)
    kept = triangles[circumradius < alpha_radius]
    if len(kept) == 0:   # cells too far apart for any triangle: each cell is its own outline
        return np.repeat(points[:, None], 2, axis=1)
    edges = np.sort(np.concatenate([kept[:, [0, 1]], kept[:, [1, 2]], kept[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(edges[:, 0] * len(points) + edges[:, 1], return_counts=True)
    boundary = unique[counts == 1]
    return np.stack([points[boundary // len(points)], points[boundary % len(points)]], axis=1)


def _closest_on_segments(segments: np.ndarray, robot: np.ndarray) -> tuple[np.ndarray, float]:
    start, direction = segments[:, 0], segments[:, 1] - segments[:, 0]
    length2 = np.maximum((direction ** 2).sum(axis=1), 1e-12)
    u = np.clip(((robot - start) * direction).sum(axis=1) / length2, 0.0, 1.0)
    candidates = start + u[:, None] * direction
    distance = np.hypot(*(candidates - robot).T)
    i = int(np.argmin(distance))
    return candidates[i], float(distance[i])


def label_cells(grid: CostGrid, params: ClusterParams,
                subclusters: Subclusters = birch_subclusters) -> tuple[np.ndarray, np.ndarray]:
    """The occupied cells' centres (N, 2) and their cluster labels (0 .. K-1). ``subclusters`` is the
    BIRCH implementation (the benchmark compares sklearn's)."""
    if not 0.0 < params.threshold <= 1.0:
        raise PreprocessingError(f"threshold must be in (0, 1], got {params.threshold}")
    rows, cols = np.nonzero(grid.at_least(params.threshold, params.unknown_probability))
    cells = np.stack(grid.cell_to_world(cols, rows), axis=1)
    if rows.size == 0:
        return cells, np.zeros(0, dtype=int)
    # Pool into blocks by integer block id, numbered in id order (counting, no sort).
    blocks_per_row = grid.shape[1] // params.pool + 1
    block_id = (rows // params.pool) * blocks_per_row + cols // params.pool
    occupied = np.bincount(block_id) > 0
    cell_block = (np.cumsum(occupied) - 1)[block_id]
    counts = np.bincount(cell_block)
    block_points = np.stack([np.bincount(cell_block, cells[:, 0]), np.bincount(cell_block, cells[:, 1])], axis=1)
    block_points /= counts[:, None]
    _, block_labels = np.unique(_labels(block_points, params, subclusters), return_inverse=True)
    return cells, block_labels.ravel()[cell_block]


def _nearest_per_label(distance: np.ndarray, labels: np.ndarray, count: int) -> np.ndarray:
    """Per label, the index of its first cell at the least distance (as argmin), without sorting."""
    least = np.full(count, np.inf)
    np.minimum.at(least, labels, distance)
    hits = np.flatnonzero(distance == least[labels])
    nearest = np.empty(count, dtype=int)
    nearest[labels[hits[::-1]]] = hits[::-1]   # the last write wins: the first hit of each label
    return nearest


def describe_clusters(cells: np.ndarray, labels: np.ndarray, robot: tuple[float, float],
                      params: ClusterParams) -> list[Cluster]:
    """One Cluster per label, in label order; ``labels`` are 0 .. K-1, each used (as ``label_cells``
    gives them)."""
    robot_xy = np.asarray(robot, dtype=float)
    distance = np.hypot(cells[:, 0] - robot_xy[0], cells[:, 1] - robot_xy[1])
    sizes = np.bincount(labels)
    # Sums in cell order, as ``mean`` over each cluster's cells adds them: the same centroids.
    centroids = np.stack([np.bincount(labels, cells[:, 0]), np.bincount(labels, cells[:, 1])], axis=1) / sizes[:, None]
    if params.boundary == "alpha_shape":
        order = np.argsort(labels, kind="stable")
        closest, nearest_distance = [], []
        for members in np.split(order, np.cumsum(sizes)[:-1]):
            outline = (_alpha_boundary(cells[members], params.alpha_radius) if members.size > 1
                       else np.repeat(cells[members][:, None], 2, axis=1))
            point, d = _closest_on_segments(outline, robot_xy)
            closest.append(point)
            nearest_distance.append(d)
        closest_points = np.array(closest)
    else:
        nearest = _nearest_per_label(distance, labels, len(sizes))
        closest_points, nearest_distance = cells[nearest], distance[nearest]
    return [Cluster(closest_point=(float(p[0]), float(p[1])), centroid=(float(c[0]), float(c[1])), size=int(n),
                    distance=float(d))
            for p, c, n, d in zip(closest_points.tolist(), centroids.tolist(), sizes.tolist(),
                                  np.asarray(nearest_distance).tolist())]


def find_clusters(grid: CostGrid, robot: tuple[float, float], params: ClusterParams | None = None) -> list[Cluster]:
    """Clusters of the occupied cells, nearest first."""
    params = params or ClusterParams()
    cells, labels = label_cells(grid, params)
    if labels.size == 0:
        return []
    return sorted(describe_clusters(cells, labels, robot, params), key=lambda c: c.distance)
