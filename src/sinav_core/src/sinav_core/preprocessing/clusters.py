"""Clustering the occupied cells into obstacles, and the per-cluster features of the state.

Algorithms (scikit-learn), parameters in metres:
- ``birch`` (default): BIRCH with subcluster radius ``birch_threshold``; its subclusters are merged
  by single linkage closer than ``merge_distance`` (one obstacle = one cluster).
- ``dbscan``: eps ``dbscan_eps``, ``dbscan_min_samples``.
- ``meanshift``: bandwidth ``meanshift_bandwidth`` (bin seeding).

Speed: the occupied cells are first pooled into ``pool`` x ``pool`` blocks (one point per occupied
block at its cells' mean): sklearn's BIRCH inserts samples one by one in Python, so this is what
makes it real-time. The closest point of each cluster is then taken over the full-resolution cells
of its blocks, so pooling never moves a closest point (it can only merge objects closer than a
block, which the inflated costmap has merged already).

Boundary: ``closest_point`` takes the cluster's cell nearest to the robot; ``alpha_shape`` (the
thesis' alternative) the nearest point on the outline of the cluster's alpha shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sinav_core.costgrid import CostGrid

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
    partition, without building the tree)."""
    from scipy.sparse.csgraph import connected_components

    return connected_components(_pairwise(points, points) < distance, directed=False)[1]


def _labels(points: np.ndarray, params: ClusterParams) -> np.ndarray:
    from sklearn.cluster import DBSCAN, Birch, MeanShift

    if len(points) == 1:
        return np.zeros(1, dtype=int)
    if params.algorithm == "birch":
        # Birch's own labels are each point's nearest subcluster centre; its pairwise-argmin
        # machinery costs more than the clustering itself on these few points (threads and
        # checks), so they are taken here, with the same nearest-centre rule.
        centres = Birch(threshold=params.birch_threshold, n_clusters=None, compute_labels=False).fit(points) \
            .subcluster_centers_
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


def label_cells(grid: CostGrid, params: ClusterParams) -> tuple[np.ndarray, np.ndarray]:
    """The occupied cells' centres (N, 2) and their cluster labels (0 .. K-1)."""
    if not 0.0 < params.threshold <= 1.0:
        raise PreprocessingError(f"threshold must be in (0, 1], got {params.threshold}")
    rows, cols = np.nonzero(grid.probabilities(params.unknown_probability) >= params.threshold)
    cells = np.stack(grid.cell_to_world(cols, rows), axis=1)
    if rows.size == 0:
        return cells, np.zeros(0, dtype=int)
    # Pool into blocks by integer block id (1-D unique is fast; unique rows are not).
    blocks_per_row = grid.shape[1] // params.pool + 1
    _, cell_block = np.unique((rows // params.pool) * blocks_per_row + cols // params.pool, return_inverse=True)
    counts = np.bincount(cell_block)
    block_points = np.stack([np.bincount(cell_block, cells[:, 0]), np.bincount(cell_block, cells[:, 1])], axis=1)
    block_points /= counts[:, None]
    _, labels = np.unique(_labels(block_points, params)[cell_block], return_inverse=True)
    return cells, labels.ravel()


def describe_clusters(cells: np.ndarray, labels: np.ndarray, robot: tuple[float, float],
                      params: ClusterParams) -> list[Cluster]:
    """One Cluster per label, in label order."""
    robot_xy = np.asarray(robot, dtype=float)
    distance = np.hypot(cells[:, 0] - robot_xy[0], cells[:, 1] - robot_xy[1])
    order = np.argsort(labels, kind="stable")
    bounds = np.flatnonzero(np.r_[True, np.diff(labels[order]) != 0, True])
    clusters = []
    for begin, end in zip(bounds[:-1], bounds[1:]):
        members = order[begin:end]
        if params.boundary == "alpha_shape":
            outline = (_alpha_boundary(cells[members], params.alpha_radius) if members.size > 1
                       else np.repeat(cells[members][:, None], 2, axis=1))
            point, nearest_distance = _closest_on_segments(outline, robot_xy)
            closest = (float(point[0]), float(point[1]))
        else:
            nearest = members[np.argmin(distance[members])]
            closest, nearest_distance = (float(cells[nearest, 0]), float(cells[nearest, 1])), float(distance[nearest])
        clusters.append(Cluster(closest_point=closest, centroid=tuple(float(v) for v in cells[members].mean(axis=0)),
                                size=int(members.size), distance=nearest_distance))
    return clusters


def find_clusters(grid: CostGrid, robot: tuple[float, float], params: ClusterParams | None = None) -> list[Cluster]:
    """Clusters of the occupied cells, nearest first."""
    params = params or ClusterParams()
    cells, labels = label_cells(grid, params)
    if labels.size == 0:
        return []
    return sorted(describe_clusters(cells, labels, robot, params), key=lambda c: c.distance)
