"""Obstacle detections from one laser scan: the scan's points split into segments where
neighbouring points lie far apart, each small segment an object whose footprint centre is fitted
as a circle seen from one side (a laser sees only the near half of a person or a cart: the mean of
the points lies ~0.6 r in front of the centre, so the mean is not the centre).

Segments longer than ``max_extent`` are walls or furniture edges, not objects, and are dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sinav_core.params import param

__all__ = ["Detection", "DetectionParams", "scan_detections"]


@dataclass(frozen=True)
class DetectionParams:
    gap: float = param(0.15, "neighbouring points farther apart than this start a new segment [m]")
    min_points: int = param(3, "points a segment needs to be an object")
    max_extent: float = param(0.9, "longer segments (end to end) are walls, not objects [m]")
    max_range: float = param(5.0, "farther points are ignored [m]")
    min_radius: float = param(0.1, "smallest footprint radius the fit may give [m]")
    max_radius: float = param(0.45, "largest footprint radius the fit may give [m]")

    def __post_init__(self) -> None:
        if self.gap <= 0 or self.max_extent <= 0 or self.max_range <= 0:
            raise ValueError("parameters 'gap', 'max_extent' and 'max_range' must be > 0")
        if not 0 < self.min_radius <= self.max_radius:
            raise ValueError(f"need 0 < min_radius <= max_radius, got {self.min_radius}, {self.max_radius}")
        if self.min_points < 2:
            raise ValueError(f"parameter 'min_points' must be >= 2, got {self.min_points}")


@dataclass(frozen=True)
class Detection:
    position: tuple[float, float]      # fitted footprint centre, in the scan's frame (odom)
    radius: float                      # [m]
    points: int


def _fit_centre(points: np.ndarray, sensor: np.ndarray, radius: float) -> np.ndarray:
    """The centre c minimising sum (|p - c| - radius)^2, started behind the points' mean as seen
    from the sensor (Gauss-Newton; a few steps converge for an arc this short)."""
    mean = points.mean(axis=0)
    away = mean - sensor
    centre = mean + away / max(float(np.hypot(*away)), 1e-9) * radius * 0.6
    for _ in range(5):
        offset = centre - points
        distance = np.maximum(np.hypot(offset[:, 0], offset[:, 1]), 1e-9)
        jacobian = offset / distance[:, None]
        residual = distance - radius
        step, *_ = np.linalg.lstsq(jacobian, -residual, rcond=None)
        centre = centre + step
        if float(np.hypot(*step)) < 1e-4:
            break
    return centre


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
    detections = []
    for start, end in zip(starts, ends):
        segment = points[start:end]
        if len(segment) < params.min_points:
            continue
        extent = float(np.hypot(*(segment[-1] - segment[0])))
        if extent > params.max_extent:
            continue
        radius = float(np.clip(extent / 2, params.min_radius, params.max_radius))
        centre = _fit_centre(segment, sensor, radius)
        detections.append(Detection((float(centre[0]), float(centre[1])), radius, len(segment)))
    return detections
