"""Vectorized 2D geometry of a world's obstacles: ray casting (laser, sonar) and clearance.

The laser needs 667 rays at 10 Hz and the simulator must run at >= 300x real time with it, so rays
are not tested against every edge: each edge or circle only covers the beams inside the angle it
subtends from the sensor, and only those (beam, shape) pairs are intersected (about a thousand
instead of beams x edges). At these sizes numpy's cost is its per-call overhead, not the element
count, so the cast is written for few calls: the per-shape constants are made once per scene
instant, the segment pairs come before the circle pairs (slices, not masks), and shapes out of
range are dropped first (the sonars' 1.25 m fan usually sees none).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sinav_sim.world import Box, Circle, World

__all__ = ["Fan", "Scene"]

_TWO_PI = 2.0 * math.pi


@dataclass
class _Shapes:
    """Obstacles as arrays: box edges (segments) and circles, with the name of each."""

    segments: np.ndarray      # (M, 4): x0, y0, x1, y1
    segment_owner: np.ndarray  # (M,) index into names
    circles: np.ndarray       # (K, 3): x, y, r
    circle_owner: np.ndarray  # (K,)
    box_center: np.ndarray    # (B, 2)
    box_half: np.ndarray      # (B, 2)
    box_rot: np.ndarray       # (B, 2): cos(yaw), sin(yaw)
    box_owner: np.ndarray     # (B,)



class Fan(NamedTuple):
    """Rays from one point: ``count`` of them at world angles ``angle_min + i * angle_increment``."""

    origin: tuple[float, float]
    angle_min: float
    angle_increment: float
    count: int
    max_range: float


class _Rays(NamedTuple):
    """The obstacles as the ray cast reads them: segments, then circles."""

    start: np.ndarray    # (2, M): x0, y0 of each segment
    edge: np.ndarray     # (2, M): x1 - x0, y1 - y0
    circles: np.ndarray  # (3, K): x, y, r
    bounds: np.ndarray   # (3, M + K): a bounding circle of each shape (x, y, r), to drop far ones
    owners: np.ndarray   # (M + K,): index into Scene.names

    @staticmethod
    def of(shapes: _Shapes) -> _Rays:
        seg = shapes.segments
        edge = (seg[:, 2:] - seg[:, :2]).T
        half = np.hypot(edge[0], edge[1]) / 2
        bounds = np.concatenate([np.stack([seg[:, 0] + edge[0] / 2, seg[:, 1] + edge[1] / 2, half + 1e-9]),
                                 shapes.circles.T], axis=1)
        return _Rays(seg[:, :2].T, edge, shapes.circles.T, bounds,
                     np.concatenate([shapes.segment_owner, shapes.circle_owner]))


class _Placed:
    """Moving shapes placed at new centres without re-deriving them: a box's corners are its corners
    about the origin plus the centre, the same sums :meth:`Box.corners` makes, so the arrays are
    bit-identical to building them anew. The rays are kept in arrays of their own, with the static
    obstacles' part filled once, and the moving part overwritten in place by :meth:`rays_at` (at
    these sizes numpy's per-call cost dominates, and a few slice writes cost less than joining
    new arrays)."""

    def __init__(self, shapes: list[Box | Circle], offset: int, static: _Rays) -> None:
        self.boxes = np.array([i for i, s in enumerate(shapes) if isinstance(s, Box)], dtype=int)
        self.circles = np.array([i for i, s in enumerate(shapes) if isinstance(s, Circle)], dtype=int)
        # corners() adds the centre to local @ R; a zero centre leaves local @ R exactly.
        self.template = _shapes([(shapes[i], (0.0, 0.0)) for i in self.boxes],
                                [(shapes[i], (0.0, 0.0)) for i in self.circles],
                                list(offset + self.boxes), list(offset + self.circles))
        m, k = static.start.shape[1], static.circles.shape[1]
        segments = self.template.segments
        # Every edge of a box lies inside the box's circumscribed circle: its bound in the cast.
        self.box_of_edge = np.repeat(self.boxes, 4)
        edge_bounds = np.zeros((3, len(self.box_of_edge)))
        edge_bounds[2] = np.repeat([math.hypot(*shapes[i].size) / 2 + 1e-9 for i in self.boxes], 4)
        circles = self.template.circles.T
        self._corner_start = segments[:, :2].T.copy()
        self._segments = slice(m, m + len(self.box_of_edge))
        self._circle_columns = slice(k, k + len(self.circles))
        self._circle_bounds = slice(m + len(self.box_of_edge) + k, None)
        # Moving an edge does not change its direction: the edges are the template's, set once.
        self._rays = _Rays(np.concatenate([static.start, self._corner_start], axis=1),
                           np.concatenate([static.edge, (segments[:, 2:] - segments[:, :2]).T], axis=1),
                           np.concatenate([static.circles, circles], axis=1),
                           np.concatenate([static.bounds[:, :m], edge_bounds, static.bounds[:, m:], circles], axis=1),
                           np.concatenate([static.owners[:m], self.template.segment_owner, static.owners[m:],
                                           self.template.circle_owner]))

    def rays_at(self, centers: np.ndarray) -> _Rays:
        """The static obstacles' rays and these shapes' at ``centers`` (one row per shape). The
        arrays are reused: the result is valid until the next call."""
        rays = self._rays
        if len(self.boxes):
            corner_center = centers[self.box_of_edge].T
            rays.start[:, self._segments] = self._corner_start + corner_center
            rays.bounds[:2, self._segments] = corner_center
        if len(self.circles):
            circle_center = centers[self.circles].T
            rays.circles[:2, self._circle_columns] = circle_center
            rays.bounds[:2, self._circle_bounds] = circle_center
        return rays

    def at(self, centers: np.ndarray) -> _Shapes:
        t = self.template
        box_centers = centers[self.boxes]
        per_corner = np.repeat(box_centers, 4, axis=0)
        circles = t.circles.copy()
        circles[:, :2] = centers[self.circles]
        return _Shapes(segments=t.segments + np.hstack([per_corner, per_corner]), segment_owner=t.segment_owner,
                       circles=circles, circle_owner=t.circle_owner, box_center=box_centers, box_half=t.box_half,
                       box_rot=t.box_rot, box_owner=t.box_owner)


def _shapes(boxes: list[tuple[Box, tuple[float, float]]], circles: list[tuple[Circle, tuple[float, float]]],
            owners_box: list[int], owners_circle: list[int]) -> _Shapes:
    segments = np.zeros((4 * len(boxes), 4))
    for i, (box, center) in enumerate(boxes):
        corners = box.corners(center)
        segments[4 * i:4 * i + 4, :2] = corners
        segments[4 * i:4 * i + 4, 2:] = np.roll(corners, -1, axis=0)
    return _Shapes(
        segments=segments,
        segment_owner=np.repeat(np.asarray(owners_box, dtype=int), 4),
        circles=np.array([[*center, c.radius] for c, center in circles], dtype=float).reshape(-1, 3),
        circle_owner=np.asarray(owners_circle, dtype=int),
        box_center=np.array([center for _, center in boxes], dtype=float).reshape(-1, 2),
        box_half=np.array([(b.size[0] / 2, b.size[1] / 2) for b, _ in boxes], dtype=float).reshape(-1, 2),
        box_rot=np.array([(math.cos(b.yaw), math.sin(b.yaw)) for b, _ in boxes], dtype=float).reshape(-1, 2),
        box_owner=np.asarray(owners_box, dtype=int),
    )


def _rotation(angle: float) -> np.ndarray:
    """The 2 x 2 rotation by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


class Scene:
    """The world's obstacles at one instant: static ones fixed, moving ones placed by :meth:`set_time`."""

    def __init__(self, world: World) -> None:
        self.world = world
        statics: list[Box | Circle] = [*world.boxes, *world.circles]
        self.names: list[str] = [s.name for s in statics] + [m.name for m in world.moving]
        self._static = self._collect([(s, s.center) for s in statics], offset=0)
        self._static_rays = _Rays.of(self._static)
        self._moving = _Placed([m.shape for m in world.moving], len(statics), self._static_rays)
        self._directions: dict[tuple[float, int], np.ndarray] = {}
        self.set_time(0.0)

    @staticmethod
    def _collect(placed: list[tuple[Box | Circle, tuple[float, float]]], offset: int) -> _Shapes:
        boxes = [(s, c) for s, c in placed if isinstance(s, Box)]
        circles = [(s, c) for s, c in placed if isinstance(s, Circle)]
        owner = {id(s): offset + i for i, (s, _) in enumerate(placed)}
        return _shapes(boxes, circles, [owner[id(s)] for s, _ in boxes], [owner[id(s)] for s, _ in circles])

    def set_time(self, t: float) -> None:
        """Place the moving obstacles where they are ``t`` seconds after the world's start."""
        self.time = t
        self._positions: list[tuple[float, float]] | None = None
        self._moving_now: _Shapes | None = None
        self._shapes_now: _Shapes | None = None if self.world.moving else self._static
        self._rays_now: _Rays | None = None if self.world.moving else self._static_rays

    @property
    def moving_positions(self) -> list[tuple[float, float]]:
        """Centre of each moving obstacle now (computed when first asked for)."""
        if self._positions is None:
            self._positions = [m.position(self.time) for m in self.world.moving]
        return self._positions

    def _moving_shapes(self) -> _Shapes:
        if self._moving_now is None:
            self._moving_now = self._moving.at(np.array(self.moving_positions, dtype=float))
        return self._moving_now

    @property
    def shapes(self) -> _Shapes:
        """All obstacles as arrays at the current time (built on demand: physics ticks do not need them)."""
        if self._shapes_now is None:
            moving = self._moving_shapes()
            self._shapes_now = _Shapes(*(np.concatenate([getattr(self._static, f), getattr(moving, f)])
                                         for f in _Shapes.__dataclass_fields__))
        return self._shapes_now

    @property
    def rays(self) -> _Rays:
        """The obstacles at the current time as the ray cast reads them."""
        if self._rays_now is None:
            self._rays_now = self._moving.rays_at(np.array(self.moving_positions, dtype=float))
        return self._rays_now

    # --- ray casting ----------------------------------------------------------------------------------

    def cast(self, origin: tuple[float, float], angle_min: float, angle_increment: float, count: int,
             max_range: float) -> np.ndarray:
        """Ranges of ``count`` rays from ``origin`` at world angles ``angle_min + i * angle_increment``,
        ``inf`` where a ray hits nothing within ``max_range``."""
        return self.cast_fans([Fan(origin, angle_min, angle_increment, count, max_range)])[0]

    def cast_fans(self, fans: list[Fan]) -> list[np.ndarray]:
        """:meth:`cast` for several fans at once (the laser and the sonars of one tick): one pass over
        the obstacles, so the fixed cost of the numpy calls is paid once."""
        ranges, _ = self._cast(fans, want_owners=False)
        ends = list(itertools.accumulate(f.count for f in fans))
        return [ranges[end - f.count:end] for f, end in zip(fans, ends)]

    def cast_owners(self, origin: tuple[float, float], angle_min: float, angle_increment: float, count: int,
                    max_range: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`cast` and the index (into :attr:`names`) of the obstacle each ray hit, -1 for none."""
        return self._cast([Fan(origin, angle_min, angle_increment, count, max_range)], want_owners=True)

    def _cast(self, fans: list[Fan], want_owners: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """The rays of all fans, one after the other. Works on (fan, shape) pairs whose shape is within
        the fan's reach: segment pairs first, then circle pairs, each in fan order."""
        rays = self.rays
        counts = [f.count for f in fans]
        # One row per fan: origin x, origin y, angle_min, angle_increment, count, max_range, offset.
        table = np.array([(*f.origin, f.angle_min, f.angle_increment, f.count, f.max_range, offset)
                          for f, offset in zip(fans, itertools.accumulate(counts, initial=0))])
        ranges = np.empty(sum(counts))
        ranges.fill(np.inf)
        owners = np.full(len(ranges), -1) if want_owners else None
        (x0, y0), (ex, ey), (cx, cy, r) = rays.start, rays.edge, rays.circles
        m = len(x0)
        reach = (np.hypot(rays.bounds[0] - table[:, :1], rays.bounds[1] - table[:, 1:2])
                 - rays.bounds[2] <= table[:, 5:6])
        seg_fan, seg = np.nonzero(reach[:, :m])
        circ_fan, circ = np.nonzero(reach[:, m:])
        m = len(seg)
        fan = np.concatenate([seg_fan, circ_fan])
        if not len(fan):
            return ranges, owners
        ox, oy, angle_min = table[fan, :3].T

        # Each shape's angular interval seen from the origin, as [start, start + width] with the start
        # measured from angle_min in [0, 2 pi); culled shapes get an empty interval.
        ex, ey = ex[seg], ey[seg]
        px, py = x0[seg] - ox[:m], y0[seg] - oy[:m]
        cross = px * ey - py * ex
        a0 = np.arctan2(py, px)
        # The signed angle from the edge's start to its end as seen from the origin, in (-pi, pi].
        turn = np.arctan2(cross, px * (px + ex) + py * (py + ey))
        cx, cy, r = cx[circ] - ox[m:], cy[circ] - oy[m:], r[circ]
        d = np.hypot(cx, cy)
        inside = d <= r
        half = np.where(inside, math.pi, np.arcsin(np.minimum(r / np.maximum(d, 1e-12), 1.0)))
        start = np.concatenate([a0 + np.minimum(turn, 0.0), np.arctan2(cy, cx) - half])
        width = np.concatenate([np.abs(turn), 2 * half])
        # Box corners run counter-clockwise, so an edge whose outward normal (ey, -ex) points away from
        # the origin is a back face: the box's front edges are always hit first. Shapes beyond
        # max_range were dropped above (by bounding circle; hits past max_range are dropped below).
        width[:m][cross >= 0] = -1.0
        start = (start - angle_min) % _TWO_PI
        # An interval may wrap past 2 pi: its second piece starts at start - 2 pi. Pieces are ordered
        # segments (both pieces), then circles, so each kind's pairs are one slice.
        shape_id = np.arange(len(fan))
        shape_id = np.concatenate([shape_id[:m], shape_id[:m], shape_id[m:], shape_id[m:]])
        start = np.concatenate([start[:m], start[:m] - _TWO_PI, start[m:], start[m:] - _TWO_PI])
        piece = table[fan[shape_id]]
        width, increment = width[shape_id], piece[:, 3]
        i0 = np.maximum(np.ceil(start / increment) - 1, 0)
        i1 = np.minimum(np.floor((start + width) / increment) + 1, piece[:, 4] - 1)
        i1[width < 0] = -1
        spans = np.maximum(i1 - i0 + 1, 0).astype(int)
        ends = np.cumsum(spans)
        total = int(ends[-1])
        if total == 0:
            return ranges, owners
        sid = np.repeat(shape_id, spans)
        beam = np.repeat((i0 + piece[:, 6]).astype(int) - ends + spans, spans) + np.arange(total)
        # Directions per beam, then per pair: angle_min + beam * angle_increment, as each fan's
        # directions about angle 0 rotated by angle_min (cheaper than the cosines and sines).
        directions = np.concatenate([_rotation(f.angle_min) @ self._fan_directions(f.angle_increment, f.count)
                                     for f in fans], axis=1)
        dx, dy = directions[0][beam], directions[1][beam]
        n_seg = int(ends[2 * m - 1]) if m else 0

        s_id, s_dx, s_dy = sid[:n_seg], dx[:n_seg], dy[:n_seg]
        denom = s_dx * ey[s_id] - s_dy * ex[s_id]
        # A ray parallel to an edge gives NaN here, which fails the u test below.
        denom[np.abs(denom) < 1e-12] = np.nan
        t_seg = cross[s_id] / denom
        u = (px[s_id] * s_dy - py[s_id] * s_dx) / denom
        t_seg[~((u >= -1e-9) & (u <= 1 + 1e-9) & (t_seg >= 0))] = np.inf

        c_id, c_dx, c_dy = sid[n_seg:] - m, dx[n_seg:], dy[n_seg:]
        b = cx[c_id] * c_dx + cy[c_id] * c_dy
        disc = b * b - (d ** 2 - r ** 2)[c_id]
        t_circ = np.where(inside[c_id], 0.0, b - np.sqrt(np.maximum(disc, 0.0)))
        t_circ[(disc < 0) | (t_circ < 0)] = np.inf

        t = np.concatenate([t_seg, t_circ])
        np.minimum.at(ranges, beam, t)
        ranges[ranges > np.repeat(table[:, 5], counts)] = np.inf
        if want_owners:
            nearest = np.isfinite(t) & (t == ranges[beam])
            owners[beam[nearest]] = rays.owners[np.concatenate([seg, circ + len(x0)])][sid[nearest]]
        return ranges, owners

    def _fan_directions(self, increment: float, count: int) -> np.ndarray:
        """Unit vectors (2, count) at angles ``i * increment``, made once per fan shape."""
        key = (increment, count)
        if key not in self._directions:
            theta = np.arange(count) * increment
            self._directions[key] = np.stack([np.cos(theta), np.sin(theta)])
        return self._directions[key]

    # --- clearance -------------------------------------------------------------------------------------

    def clearance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance from each point (P x 2) to the nearest obstacle surface (0 inside one), and its index."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        shapes = self.shapes
        best = np.full(len(points), np.inf)
        owner = np.full(len(points), -1)
        if len(shapes.box_center):
            rel = points[:, None, :] - shapes.box_center[None]
            c, s = shapes.box_rot[None, :, 0], shapes.box_rot[None, :, 1]
            local = np.stack([rel[..., 0] * c + rel[..., 1] * s, -rel[..., 0] * s + rel[..., 1] * c], axis=-1)
            excess = np.abs(local) - shapes.box_half[None]
            dist = np.hypot(*np.maximum(excess, 0.0).transpose(2, 0, 1))
            i = np.argmin(dist, axis=1)
            best, owner = dist[np.arange(len(points)), i], shapes.box_owner[i]
        if len(shapes.circles):
            dist = np.maximum(np.hypot(points[:, None, 0] - shapes.circles[None, :, 0],
                                       points[:, None, 1] - shapes.circles[None, :, 1]) - shapes.circles[None, :, 2], 0.0)
            i = np.argmin(dist, axis=1)
            closer = dist[np.arange(len(points)), i] < best
            best = np.where(closer, dist[np.arange(len(points)), i], best)
            owner = np.where(closer, shapes.circle_owner[i], owner)
        return best, owner
