"""BIRCH's clustering-feature tree for 2-D points (Zhang, Ramakrishnan & Livny 1996), lean.

The algorithm and its rules are scikit-learn's ``Birch(n_clusters=None)``: each point descends the
tree to the subcluster whose centroid is nearest, joins it if the merged subcluster's radius stays
within ``threshold``, else starts a new one; a node holding more than ``branching_factor``
subclusters is split around its two farthest subclusters. sklearn does this with numpy calls on
arrays of a few elements plus its input validation, ~9 µs a point; here the clustering features are
plain Python floats (2-D only), ~2 µs a point, which is what puts the pre-processing under 2 ms.
The arithmetic is the same up to rounding (numpy's dot products fuse multiply-adds), so a point
equidistant from two centroids to the last bit may go the other way; on the benchmark costmaps the
subclusters are the same (``test_preprocessing.py`` compares them with sklearn's).
"""

from __future__ import annotations

import numpy as np

__all__ = ["birch_subclusters"]


class _Subcluster:
    """A clustering feature: count, linear sum, squared sum; its centroid and squared norm kept."""

    __slots__ = ("n", "lx", "ly", "ss", "cx", "cy", "sq", "child")

    def __init__(self, x: float, y: float) -> None:
        self.n, self.lx, self.ly, self.cx, self.cy = 1, x, y, x, y
        self.ss = self.sq = x * x + y * y
        self.child: _Node | None = None

    def add(self, other: _Subcluster) -> None:
        self.n += other.n
        self.lx += other.lx
        self.ly += other.ly
        self.ss += other.ss
        self.cx, self.cy = self.lx / self.n, self.ly / self.n
        self.sq = self.cx * self.cx + self.cy * self.cy

    def absorb(self, point: _Subcluster, threshold2: float) -> bool:
        """Take in ``point`` if the merged radius stays within the threshold (BIRCH's leaf rule)."""
        n, lx, ly, ss = self.n + point.n, self.lx + point.lx, self.ly + point.ly, self.ss + point.ss
        inverse = 1.0 / n   # sklearn's rounding: (1 / n) * sum here, sum / n in ``add``
        cx, cy = inverse * lx, inverse * ly
        sq = cx * cx + cy * cy
        if ss / n - sq > threshold2:
            return False
        self.n, self.lx, self.ly, self.ss, self.cx, self.cy, self.sq = n, lx, ly, ss, cx, cy, sq
        return True


class _Node:
    __slots__ = ("leaf", "subclusters")

    def __init__(self, leaf: bool, subclusters: list[_Subcluster] | None = None) -> None:
        self.leaf = leaf
        self.subclusters = subclusters or []


def _nearest(subclusters: list[_Subcluster], x: float, y: float) -> int:
    """Index of the centroid nearest (x, y): the least |c|^2 - 2 c.p, first on ties."""
    best, best_index = float("inf"), 0
    for i, s in enumerate(subclusters):
        d = s.sq - 2.0 * (s.cx * x + s.cy * y)
        if d < best:
            best, best_index = d, i
    return best_index


def _split(node: _Node) -> tuple[_Subcluster, _Subcluster]:
    """Split ``node`` around its two farthest subclusters; each other goes to the nearer of the two."""
    subs = node.subclusters
    far_d, far_i, far_j = -1.0, 0, 0
    for i, a in enumerate(subs):
        for j, b in enumerate(subs):
            d = (a.cx - b.cx) ** 2 + (a.cy - b.cy) ** 2
            if d > far_d:
                far_d, far_i, far_j = d, i, j
    a, b = subs[far_i], subs[far_j]
    halves = (_Subcluster(0.0, 0.0), _Subcluster(0.0, 0.0))
    for half in halves:   # empty features that the loop below fills
        half.n = 0
        half.child = _Node(node.leaf)
    for k, s in enumerate(subs):
        to_a = k == far_i or (s.cx - a.cx) ** 2 + (s.cy - a.cy) ** 2 < (s.cx - b.cx) ** 2 + (s.cy - b.cy) ** 2
        half = halves[0 if to_a else 1]
        half.child.subclusters.append(s)
        half.add(s)
    return halves


def _insert(node: _Node, point: _Subcluster, threshold2: float, branching_factor: int) -> bool:
    """Insert ``point`` below ``node``; True when ``node`` now holds too many subclusters."""
    subs = node.subclusters
    if not subs:
        subs.append(point)
        return False
    index = _nearest(subs, point.cx, point.cy)
    closest = subs[index]
    if closest.child is not None:
        if not _insert(closest.child, point, threshold2, branching_factor):
            closest.add(point)
            return False
        subs[index], second = _split(closest.child)
        subs.append(second)
        return len(subs) > branching_factor
    if closest.absorb(point, threshold2):
        return False
    subs.append(point)
    return len(subs) > branching_factor


def _leaves(node: _Node) -> list[_Subcluster]:
    if node.leaf:
        return node.subclusters
    return [leaf for s in node.subclusters for leaf in _leaves(s.child)]


def birch_subclusters(points: np.ndarray, threshold: float, branching_factor: int = 50) -> np.ndarray:
    """The centroids (K, 2) of the leaf subclusters after inserting ``points`` (N, 2) in order."""
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"points must be (N, 2), got shape {points.shape}")
    if threshold <= 0 or branching_factor < 2:
        raise ValueError(f"threshold must be > 0 and branching_factor >= 2, got {threshold}, {branching_factor}")
    threshold2 = threshold * threshold
    root = _Node(leaf=True)
    for x, y in points.tolist():
        if _insert(root, _Subcluster(x, y), threshold2, branching_factor):
            root = _Node(leaf=False, subclusters=list(_split(root)))
    return np.array([(s.cx, s.cy) for s in _leaves(root)], dtype=float).reshape(-1, 2)
