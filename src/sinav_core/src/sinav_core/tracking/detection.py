"""Obstacle detections from one laser scan: the scan's points split into segments where
neighbouring points lie far apart, each short segment an object.

A segment that lies on a circle (a person, a round table) is fitted as one, seen from one side: a
laser sees only the near half, whose points' mean lies ~0.6 r in front of the centre, so the mean
is not the centre. Any other segment is fitted with a rectangle (L-shape fitting by the closeness
criterion, Zhang et al. 2017, "Efficient L-shape fitting for vehicle detection using laser
scanners"): its orientation, the extents seen along both sides and which ends of them may hide
more of the box (an end of the segment next to a nearer object or at the edge of the field of view,
and the far side of a box seen by one face); the tracker remembers the largest extents a track has
shown, to place the centre of a box seen in part.

Segments longer than ``max_extent`` are walls, not objects, and are dropped.

A sonar echo (:func:`sonar_detections`) is the nearest surface somewhere in the sonar's cone: it
is taken for the near side of an object of ``sonar_radius`` on the cone's axis, uncertain across
the cone (the tracker places it by the radius its track has shown). The sonars look behind the
robot, outside the laser's field of view: a person walking up from behind is tracked from them.

A :class:`ScanView` keeps a scan's geometry, to ask later whether it saw *through* a place
(:meth:`ScanView.seen_through`): the laser's beam towards it went on beyond it. Points of an object
where an earlier scan saw free space (and, optionally, an object's earlier points where the scan
now sees free space) are the free-space violation evidence of motion (Wang, Thorpe and Thrun 2003): a static
surface's points always lie on or behind what earlier scans saw, and stay where the beams end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sinav_core.params import param

__all__ = ["ONE_FACE", "ConeView", "Detection", "DetectionParams", "ScanView", "SensorView", "SonarReading",
           "scan_detections", "sonar_detections"]

#: [m] a beam must reach this far beyond a place to have seen through it (5 x the range noise)
_SEEN_THROUGH_MARGIN = 0.05


@dataclass(frozen=True)
class DetectionParams:
    gap: float = param(0.15, "neighbouring points farther apart than this start a new segment [m]")
    min_points: int = param(3, "points a segment needs to be an object")
    max_extent: float = param(2.3, "longer segments (end to end) are walls, not objects [m]")
    max_range: float = param(5.0, "farther points are ignored [m]")
    min_radius: float = param(0.1, "smallest footprint radius the fit may give [m]")
    max_radius: float = param(0.6, "largest radius a segment may have to be fitted as a circle [m]")
    circle_rms: float = param(0.015, "a segment is a circle when its points lie this close to the fit [m] (RMS)")
    range_std: float = param(0.01, "the laser's range noise: a circle's centre is no surer than its fit at this "
                                   "residual [m]")
    sonar_radius: float = param(0.25, "a sonar echo is taken for the near side of an object this big on the "
                                      "cone's axis, until its track has shown its size [m]")
    concave_depth: float = param(0.05, "a segment whose points lie this far beyond the line between its ends (away "
                                       "from the sensor) is two objects, split there: a convex object's outline "
                                       "bulges towards the sensor, two side by side meet in a notch [m]")

    def __post_init__(self) -> None:
        if min(self.gap, self.max_extent, self.max_range, self.sonar_radius, self.range_std, self.concave_depth) <= 0:
            raise ValueError("parameters 'gap', 'max_extent', 'max_range', 'sonar_radius', 'range_std' and "
                             "'concave_depth' must be > 0")
        if not 0 < self.min_radius <= self.max_radius:
            raise ValueError(f"need 0 < min_radius <= max_radius, got {self.min_radius}, {self.max_radius}")
        if self.min_points < 2:
            raise ValueError(f"parameter 'min_points' must be >= 2, got {self.min_points}")


@dataclass(frozen=True)
class Detection:
    position: tuple[float, float]      # fitted footprint centre, in the scan's frame (odom)
    radius: float                      # [m] (for a rectangle: half its larger seen extent)
    points: int
    sensor: tuple[float, float] = (0.0, 0.0)          # where the scan was taken from
    yaw: float | None = None                          # a rectangle's orientation in [0, pi/2); None: a circle
    extent: tuple[float, float] = (0.0, 0.0)          # a rectangle's seen extents along yaw and yaw + pi/2
    # per axis (yaw, yaw + pi/2): whether the box may reach beyond the seen points at its (lower, upper) end
    open_ends: tuple[tuple[bool, bool], tuple[bool, bool]] = ((False, False), (False, False))
    outline: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), compare=False, repr=False)   # the points
    cone: float = 0.0               # a sonar echo: its cone's half opening [rad]; 0 for a laser detection
    # a circle's: its centre's 2 x 2 covariance from the fit; None: the tracker's measurement_std
    covariance: np.ndarray | None = field(default=None, compare=False, repr=False)


class ScanView(NamedTuple):
    """One scan's geometry in the odom frame: beam i points at ``angle_min + i * angle_increment``
    from ``origin``; a range that is not finite, not positive or beyond ``max_range`` saw nothing
    up to ``max_range``."""

    origin: tuple[float, float]
    angle_min: float
    angle_increment: float
    ranges: np.ndarray
    max_range: float

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        """For points (K, 2): whether each lies inside the field of view, within range, where the
        beams nearest its bearing (it and its two neighbours) all reached beyond it by
        ``_SEEN_THROUGH_MARGIN``."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        offset = points - np.asarray(self.origin)
        distance = np.hypot(offset[:, 0], offset[:, 1])
        bearing = np.arctan2(offset[:, 1], offset[:, 0]) - self.angle_min
        beam = np.rint(np.mod(bearing, 2 * math.pi) / self.angle_increment).astype(int)
        count = len(self.ranges)
        inside = (beam >= 1) & (beam < count - 1) & (distance + _SEEN_THROUGH_MARGIN < self.max_range)
        ranges = np.where(np.isfinite(self.ranges) & (self.ranges > 0), self.ranges, np.inf)
        ranges = np.minimum(ranges, self.max_range)
        near = np.clip(beam[:, None] + np.arange(-1, 2)[None], 0, count - 1)
        return inside & (ranges[near].min(axis=1) > distance + _SEEN_THROUGH_MARGIN)


class ConeView(NamedTuple):
    """A sonar reading's geometry in the odom frame: nothing nearer than ``range`` (or
    ``max_range``, for +inf: no echo) anywhere in the cone of ``fov`` around ``heading``. A range
    of -inf (REP 117: something too close to measure), zero or less saw nothing free."""

    origin: tuple[float, float]
    heading: float
    fov: float
    range: float
    max_range: float

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        """For points (K, 2): whether each lies inside the cone, nearer than its echo by
        ``_SEEN_THROUGH_MARGIN``."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        offset = points - np.asarray(self.origin)
        distance = np.hypot(offset[:, 0], offset[:, 1])
        bearing = np.arctan2(offset[:, 1], offset[:, 0]) - self.heading
        inside = np.abs(np.arctan2(np.sin(bearing), np.cos(bearing))) <= self.fov / 2 + 1e-9
        free = math.inf if self.range == math.inf else self.range if math.isfinite(self.range) and self.range > 0 \
            else 0.0
        return inside & (distance + _SEEN_THROUGH_MARGIN < min(free, self.max_range))


class SensorView(NamedTuple):
    """Several scans taken together (the laser and the sonars of one update): a place is seen
    through when any of them saw through it."""

    scans: tuple[ScanView | ConeView | SensorView, ...]

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        seen = np.zeros(len(points), dtype=bool)
        for scan in self.scans:
            seen |= scan.seen_through(points)
        return seen


class SonarReading(NamedTuple):
    """One sonar's range in the odom frame: the nearest echo inside a cone of ``fov`` around
    ``heading`` from ``origin``. An echo is a finite range in (0, ``range_max``); +inf or at
    least ``range_max`` is none within range; -inf (too close to measure), zero or less says
    nothing (no object and no free space: :class:`ConeView`)."""

    origin: tuple[float, float]
    heading: float
    range: float
    fov: float
    range_max: float

    @property
    def echo(self) -> bool:
        return math.isfinite(self.range) and 0 < self.range < self.range_max

    def check(self) -> None:
        """Raises ValueError for a reading no detection can use (a pose not finite, a cone not in (0, pi))."""
        if not (math.isfinite(self.origin[0]) and math.isfinite(self.origin[1]) and math.isfinite(self.heading)
                and math.isfinite(self.fov) and 0 < self.fov < math.pi):
            raise ValueError(f"sonar reading not usable: origin {self.origin}, heading {self.heading}, fov {self.fov}")

    def view(self) -> ConeView:
        return ConeView(self.origin, self.heading, self.fov, self.range, self.range_max)


#: points on a sonar echo's arc (its outline)
_ECHO_ARC_POINTS = 7


def sonar_detections(readings: list[SonarReading], params: DetectionParams | None = None) -> list[Detection]:
    """One round detection per sonar echo (see the module): centred ``sonar_radius`` beyond the
    echo on the cone's axis. Its outline is the arc at the echo's range across the cone: the
    surface that echoed lies somewhere on it, so only an arc that an earlier scan saw through
    everywhere is evidence that something moved there."""
    radius = (params or DetectionParams()).sonar_radius
    detections = []
    for r in readings:
        r.check()
        if not r.echo:
            continue
        angles = r.heading + np.linspace(-r.fov / 2, r.fov / 2, _ECHO_ARC_POINTS)
        arc = np.asarray(r.origin) + r.range * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        centre = np.asarray(r.origin) + (r.range + radius) * np.array([math.cos(r.heading), math.sin(r.heading)])
        detections.append(Detection((float(centre[0]), float(centre[1])), radius, 1, r.origin,
                                    outline=arc, cone=r.fov / 2))
    return detections


#: a segment's end point within this of a side of its rectangle lies on that side [m]
_ON_SIDE = 0.05
#: a rectangle seen thinner than this along an axis is one face: its far side is hidden [m]
ONE_FACE = 0.1


def _circle(points: np.ndarray, sensor: np.ndarray, params: DetectionParams
            ) -> tuple[np.ndarray, float, np.ndarray] | None:
    """(centre, radius, the centre's 2 x 2 covariance) when the points lie on a circle of a
    plausible radius, else None. Algebraic fit (Kasa) to start, then the geometric fit of centre
    and radius together (Gauss-Newton), started behind the points' mean as seen from the sensor:
    the algebraic fit's radius comes out short on the arc a laser sees, more so the noisier and
    shorter the arc (a 0.5 m table's by 7 cm, its centre as much too near), the geometric one's not."""
    x, y = points[:, 0], points[:, 1]
    design = np.stack([x, y, np.ones_like(x)], axis=1)
    (a, b, c), *_ = np.linalg.lstsq(design, x * x + y * y, rcond=None)
    radius = math.sqrt(max(c + (a / 2) ** 2 + (b / 2) ** 2, 0.0))
    if not params.min_radius <= radius <= params.max_radius:
        return None
    mean = points.mean(axis=0)
    away = mean - sensor
    centre = mean + away / max(float(np.hypot(*away)), 1e-9) * radius * 0.6
    for _ in range(8):
        offset = centre - points
        distance = np.maximum(np.hypot(offset[:, 0], offset[:, 1]), 1e-9)
        jacobian = np.concatenate([offset / distance[:, None], -np.ones((len(points), 1))], axis=1)
        step, *_ = np.linalg.lstsq(jacobian, radius - distance, rcond=None)
        centre, radius = centre + step[:2], radius + float(step[2])
        if float(np.linalg.norm(step)) < 1e-4:
            break
    if not params.min_radius <= radius <= params.max_radius:
        return None
    residual = np.hypot(*(points - centre).T) - radius
    rms = float(np.sqrt(np.mean(residual ** 2)))
    if rms > params.circle_rms:
        return None
    # The fit's covariance, sigma^2 (J^T J)^-1, at the residuals' RMS (no better than the range
    # noise): a short arc leaves the radius, and with it the centre's range, uncertain.
    covariance = max(rms, params.range_std) ** 2 * np.linalg.pinv(jacobian.T @ jacobian)[:2, :2]
    return centre, radius, covariance


#: Orientations tried by the rectangle fit: 2 degree steps over a quarter turn.
_YAWS = np.radians(np.arange(0.0, 90.0, 2.0))


def _rectangle(points: np.ndarray) -> tuple[np.ndarray, float, tuple[float, float]]:
    """(centre, yaw in [0, pi/2), extents) of the rectangle that hugs the points best: the
    orientation where the points lie closest to the rectangle's nearer sides (closeness criterion)."""
    c, s = np.cos(_YAWS), np.sin(_YAWS)
    u = points[:, 0, None] * c + points[:, 1, None] * s          # (n, yaws)
    v = -points[:, 0, None] * s + points[:, 1, None] * c
    du = np.minimum(u - u.min(axis=0), u.max(axis=0) - u)
    dv = np.minimum(v - v.min(axis=0), v.max(axis=0) - v)
    closeness = np.sum(1.0 / np.maximum(np.minimum(du, dv), 0.01), axis=0)
    k = int(np.argmax(closeness))
    uc, vc = (u[:, k].min() + u[:, k].max()) / 2, (v[:, k].min() + v[:, k].max()) / 2
    centre = np.array([uc * c[k] - vc * s[k], uc * s[k] + vc * c[k]])
    extent = (float(np.ptp(u[:, k])), float(np.ptp(v[:, k])))
    return centre, float(_YAWS[k]), extent


def _open_ends(segment: np.ndarray, hidden: tuple[bool, bool], sensor: np.ndarray, centre: np.ndarray,
               yaw: float, extent: tuple[float, float]) -> tuple[tuple[bool, bool], tuple[bool, bool]]:
    """Per axis of a rectangle, whether its (lower, upper) side may lie beyond the seen points: a
    side at a segment end point that is ``hidden`` (occluded or at the field of view's edge), or,
    for a box seen by one face, the side away from the sensor."""
    ends = []
    for axis, seen in zip((np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])), extent):
        along = (segment[[0, -1]] - centre) @ axis
        if seen < ONE_FACE:
            far_upper = float((centre - sensor) @ axis) >= 0
            ends.append((not far_upper, far_upper))
            continue
        ends.append(tuple(any(h and abs(a - bound) <= _ON_SIDE for a, h in zip(along, hidden))
                          for bound in (-seen / 2, seen / 2)))
    return ends[0], ends[1]


def _convex_pieces(points: np.ndarray, sensor: np.ndarray, depth: float, start: int, end: int
                   ) -> list[tuple[int, int]]:
    """The segment ``points[start:end]`` as (start, end) pieces none of whose points lies more than
    ``depth`` beyond the line between its ends as seen from ``sensor``: each split at its deepest
    point (which both halves keep), until every piece is convex towards the sensor. (Two trolleys
    side by side, one's face and the other's meeting in a corner that points away from the robot,
    came out as one box between them, standing, while both moved.)"""
    first, last = points[start], points[end - 1]
    chord = last - first
    length = float(np.hypot(*chord))
    if end - start < 3 or length < 1e-9:
        return [(start, end)]
    normal = np.array([-chord[1], chord[0]]) / length
    if float((first - sensor) @ normal) < 0:      # the normal points away from the sensor
        normal = -normal
    beyond = (points[start + 1:end - 1] - first) @ normal
    k = int(np.argmax(beyond))
    if beyond[k] <= depth:
        return [(start, end)]
    corner = start + 1 + k
    return _convex_pieces(points, sensor, depth, start, corner + 1) + _convex_pieces(points, sensor, depth, corner, end)


def scan_detections(origin: tuple[float, float], angle_min: float, angle_increment: float, ranges: np.ndarray,
                    params: DetectionParams | None = None) -> list[Detection]:
    """Objects in a scan whose first beam points at world angle ``angle_min`` from ``origin``."""
    params = params or DetectionParams()
    ranges = np.asarray(ranges, dtype=float)
    if ranges.size == 0:
        return []
    if not (math.isfinite(origin[0]) and math.isfinite(origin[1]) and math.isfinite(angle_min)
            and math.isfinite(angle_increment)):
        raise ValueError(f"scan pose not finite: origin {origin}, angle_min {angle_min}, "
                         f"angle_increment {angle_increment}")
    angles = angle_min + angle_increment * np.arange(ranges.size)
    valid = np.isfinite(ranges) & (ranges > 0) & (ranges <= params.max_range)
    index = np.flatnonzero(valid)
    if index.size < params.min_points:
        return []
    sensor = np.array(origin, dtype=float)
    points = sensor + ranges[index, None] * np.stack([np.cos(angles[index]), np.sin(angles[index])], axis=1)
    # A segment breaks at a gap between neighbouring points or at a missing beam between them.
    jumps = (np.hypot(*np.diff(points, axis=0).T) > params.gap) | (np.diff(index) > 1)
    starts = np.concatenate([[0], np.flatnonzero(jumps) + 1])
    ends = np.concatenate([starts[1:], [index.size]])

    def hidden(beam: int, beside: int) -> bool:
        """A segment's end may hide more of the object: the field of view ends there, or the beam
        beside it sees something nearer."""
        return not 0 <= beside < ranges.size or bool(valid[beside] and ranges[beside] < ranges[beam])

    detections = []
    pieces = [(piece, (start, end)) for start, end in zip(starts, ends)
              for piece in _convex_pieces(points, sensor, params.concave_depth, start, end)]
    for (start, end), whole in pieces:
        segment = points[start:end]
        span = float(np.hypot(*(segment[-1] - segment[0])))
        if len(segment) < params.min_points or span > params.max_extent:
            continue
        # (a chord longer than the largest circle's diameter is no circle's)
        circle = _circle(segment, sensor, params) if span <= 2 * params.max_radius else None
        if circle is not None:
            centre, radius, covariance = circle
            detections.append(Detection((float(centre[0]), float(centre[1])), radius, len(segment),
                                        (float(sensor[0]), float(sensor[1])), outline=segment,
                                        covariance=covariance))
            continue
        centre, yaw, extent = _rectangle(segment)
        first, last = int(index[start]), int(index[end - 1])
        # (where a segment was split, either object may hide more of the other)
        cut = (start != whole[0] or hidden(first, first - 1), end != whole[1] or hidden(last, last + 1))
        detections.append(Detection((float(centre[0]), float(centre[1])), max(extent) / 2, len(segment),
                                    (float(sensor[0]), float(sensor[1])), yaw, extent,
                                    _open_ends(segment, cut, sensor, centre, yaw, extent), segment))
    return detections
