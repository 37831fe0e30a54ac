"""Vectorized 2D geometry of a world's obstacles: ray casting (laser, sonar) and clearance.

The laser needs ~667 rays at 10 Hz and the simulator must run at >= 100x real time, so rays are not
tested against every edge: each edge or circle only covers the beams inside the angle it subtends
from the sensor, and only those (beam, shape) pairs are intersected (a few thousand instead of
beams x edges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sinav_sim.se2 import wrap_angle
from sinav_sim.world import Box, Circle, World

__all__ = ["Scene"]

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


class Scene:
    """The world's obstacles at one instant: static ones fixed, moving ones placed by :meth:`set_time`."""

    def __init__(self, world: World) -> None:
        self.world = world
        statics: list[Box | Circle] = [*world.boxes, *world.circles]
        self.names: list[str] = [s.name for s in statics] + [m.name for m in world.moving]
        self._static = self._collect([(s, s.center) for s in statics], offset=0)
        self._moving_offset = len(statics)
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
        self.moving_positions = [m.position(t) for m in self.world.moving]
        self._shapes_now: _Shapes | None = None if self.world.moving else self._static

    @property
    def shapes(self) -> _Shapes:
        """All obstacles as arrays at the current time (built on demand: physics ticks do not need them)."""
        if self._shapes_now is None:
            moving = self._collect([(m.shape, p) for m, p in zip(self.world.moving, self.moving_positions)],
                                   offset=self._moving_offset)
            self._shapes_now = _Shapes(*(np.concatenate([getattr(self._static, f), getattr(moving, f)])
                                         for f in _Shapes.__dataclass_fields__))
        return self._shapes_now

    # --- ray casting ----------------------------------------------------------------------------------

    def cast(self, origin: tuple[float, float], angle_min: float, angle_increment: float, count: int,
             max_range: float) -> tuple[np.ndarray, np.ndarray]:
        """Ranges of ``count`` rays from ``origin`` at world angles ``angle_min + i * angle_increment``.

        Returns (ranges, owner) with ``inf`` / -1 where a ray hits nothing within ``max_range``."""
        ox, oy = origin
        shapes = self.shapes
        seg, circ = shapes.segments, shapes.circles
        m = len(seg)

        # Each shape's angular interval seen from the origin, as [start, start + width] with the start
        # measured from angle_min in [0, 2 pi); culled shapes get an empty interval.
        px, py = seg[:, 0] - ox, seg[:, 1] - oy
        ex, ey = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
        u_near = np.clip(-(px * ex + py * ey) / np.maximum(ex * ex + ey * ey, 1e-12), 0.0, 1.0)
        # Box corners run counter-clockwise, so an edge whose outward normal (ey, -ex) points away from
        # the origin is a back face: the box's front edges are always hit first.
        seg_far = (np.hypot(px + u_near * ex, py + u_near * ey) > max_range) | (px * ey - py * ex >= 0)
        a0 = np.arctan2(py, px)
        turn = wrap_angle(np.arctan2(py + ey, px + ex) - a0)
        cx, cy, r = circ[:, 0] - ox, circ[:, 1] - oy, circ[:, 2]
        d = np.hypot(cx, cy)
        inside = d <= r
        half = np.where(inside, math.pi, np.arcsin(np.minimum(r / np.maximum(d, 1e-12), 1.0)))
        start = np.concatenate([a0 + np.minimum(turn, 0.0), np.arctan2(cy, cx) - half])
        width = np.concatenate([np.abs(turn), 2 * half])
        width[np.concatenate([seg_far, d - r > max_range])] = -1.0
        start = (start - angle_min) % _TWO_PI
        # An interval may wrap past 2 pi: its second piece starts at start - 2 pi.
        start = np.concatenate([start, start - _TWO_PI])
        width = np.concatenate([width, width])
        i0 = np.maximum(np.ceil(start / angle_increment).astype(int) - 1, 0)
        i1 = np.minimum(np.floor((start + width) / angle_increment).astype(int) + 1, count - 1)
        i1[width < 0] = -1
        spans = np.maximum(i1 - i0 + 1, 0)
        total = int(spans.sum())
        ranges = np.full(count, np.inf)
        owners = np.full(count, -1)
        if total == 0:
            return ranges, owners
        sid = np.repeat(np.arange(spans.size) % (m + len(circ)), spans)
        beam = np.repeat(i0 - np.cumsum(spans) + spans, spans) + np.arange(total)
        theta = angle_min + beam * angle_increment
        dx, dy = np.cos(theta), np.sin(theta)

        is_seg = sid < m
        s_id, s_dx, s_dy = sid[is_seg], dx[is_seg], dy[is_seg]
        denom = s_dx * ey[s_id] - s_dy * ex[s_id]
        denom[np.abs(denom) < 1e-12] = np.nan
        t_seg = (px[s_id] * ey[s_id] - py[s_id] * ex[s_id]) / denom
        u = (px[s_id] * s_dy - py[s_id] * s_dx) / denom
        t_seg[~((u >= -1e-9) & (u <= 1 + 1e-9) & (t_seg >= 0))] = np.inf

        c_id, c_dx, c_dy = sid[~is_seg] - m, dx[~is_seg], dy[~is_seg]
        b = cx[c_id] * c_dx + cy[c_id] * c_dy
        disc = b * b - (d[c_id] ** 2 - r[c_id] ** 2)
        t_circ = np.where(inside[c_id], 0.0, b - np.sqrt(np.maximum(disc, 0.0)))
        t_circ[(disc < 0) | (t_circ < 0)] = np.inf

        t = np.empty(total)
        t[is_seg], t[~is_seg] = t_seg, t_circ
        t[np.isnan(t) | (t > max_range)] = np.inf
        np.minimum.at(ranges, beam, t)
        nearest = np.isfinite(t) & (t == ranges[beam])
        owners[beam[nearest]] = np.concatenate([shapes.segment_owner, shapes.circle_owner])[sid[nearest]]
        return ranges, owners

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
