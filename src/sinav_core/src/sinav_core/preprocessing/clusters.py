"""Clustering the occupied cells into obstacles, and the per-cluster features of the state.

Algorithms (scikit-learn), parameters in metres:
- ``birch`` (default): BIRCH with subcluster radius ``birch_threshold``; its subclusters are merged
  by single linkage closer than ``merge_distance`` (one obstacle = one cluster).
- ``dbscan``: eps ``dbscan_eps``, ``dbscan_min_samples``.
- ``meanshift``: bandwidth ``meanshift_bandwidth`` (bin seeding).

Speed: the occupied cells are first pooled into ``pool`` x ``pool`` blocks (one point per occupied
block at its cells' mean), which cuts BIRCH's per-sample cost; the closest point of each cluster is
then taken over the full-resolution cells of its blocks, so pooling never moves a closest point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sinav_core.preprocessing.grid import PreprocessingError, ProbabilityGrid

__all__ = ["ALGORITHMS", "Cluster", "ClusterParams", "find_clusters"]

ALGORITHMS = ("birch", "dbscan", "meanshift")


@dataclass(frozen=True)
class ClusterParams:
    algorithm: str = "birch"
    threshold: float = 0.30             # occupancy probability for "occupied"
    pool: int = 4                       # cells per block side before clustering (1 = no pooling)
    birch_threshold: float = 0.15       # [m]
    merge_distance: float = 0.4         # [m] single-linkage merge of BIRCH subcluster centres
                                        # (neighbouring subclusters of one object lie ~2 radii apart)
    dbscan_eps: float = 0.12            # [m]
    dbscan_min_samples: int = 2
    meanshift_bandwidth: float = 0.5    # [m]

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise PreprocessingError(f"clustering algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}")
        if self.pool < 1:
            raise PreprocessingError(f"pool must be >= 1, got {self.pool}")


@dataclass(frozen=True)
class Cluster:
    closest_point: tuple[float, float]
    centroid: tuple[float, float]
    size: int                 # occupied cells
    distance: float           # robot -> closest point [m]


def _labels(points: np.ndarray, params: ClusterParams) -> np.ndarray:
    from sklearn.cluster import DBSCAN, AgglomerativeClustering, Birch, MeanShift

    if len(points) == 1:
        return np.zeros(1, dtype=int)
    if params.algorithm == "birch":
        birch = Birch(threshold=params.birch_threshold, n_clusters=None).fit(points)
        centres = birch.subcluster_centers_
        if len(centres) == 1:
            return np.zeros(len(points), dtype=int)
        merge = AgglomerativeClustering(n_clusters=None, distance_threshold=params.merge_distance, linkage="single")
        return merge.fit_predict(centres)[birch.labels_]
    if params.algorithm == "dbscan":
        labels = DBSCAN(eps=params.dbscan_eps, min_samples=params.dbscan_min_samples).fit_predict(points)
        # Noise points (-1) are still obstacles: each becomes its own cluster.
        noise = labels < 0
        labels[noise] = labels.max() + 1 + np.arange(int(noise.sum()))
        return labels
    return MeanShift(bandwidth=params.meanshift_bandwidth, bin_seeding=True).fit_predict(points)


def find_clusters(grid: ProbabilityGrid, robot: tuple[float, float], params: ClusterParams | None = None) -> list[Cluster]:
    """Clusters of the occupied cells, nearest first."""
    params = params or ClusterParams()
    cells = grid.occupied_points(params.threshold)
    if len(cells) == 0:
        return []
    block_size = grid.resolution * params.pool
    block_key = np.floor((cells - grid.origin) / block_size).astype(int)
    blocks, cell_block = np.unique(block_key, axis=0, return_inverse=True)
    cell_block = cell_block.ravel()
    counts = np.bincount(cell_block)
    block_points = np.stack([np.bincount(cell_block, cells[:, 0]), np.bincount(cell_block, cells[:, 1])], axis=1)
    block_points /= counts[:, None]
    cell_label = _labels(block_points, params)[cell_block]
    offsets = cells - np.asarray(robot, dtype=float)
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    clusters = []
    for label in np.unique(cell_label):
        members = np.flatnonzero(cell_label == label)
        nearest = members[np.argmin(distance[members])]
        clusters.append(Cluster(closest_point=(float(cells[nearest, 0]), float(cells[nearest, 1])),
                                centroid=tuple(float(v) for v in cells[members].mean(axis=0)),
                                size=int(members.size), distance=float(distance[nearest])))
    return sorted(clusters, key=lambda c: c.distance)
