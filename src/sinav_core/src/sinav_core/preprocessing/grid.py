"""The costmap as an occupancy-probability grid (p = value / 100), validated."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PreprocessingError", "ProbabilityGrid"]


class PreprocessingError(ValueError):
    """Input the pre-processing cannot use; the message names the field and the value."""


@dataclass(frozen=True)
class ProbabilityGrid:
    """p[row, col] in [0, 1] (rows = y), with the geometry of the OccupancyGrid it came from.

    Unknown cells (-1) take ``unknown_probability`` (default 0: unknown space is not an obstacle, as
    the planner treats it; the laser sees everything the robot drives towards)."""

    p: np.ndarray
    resolution: float
    origin: tuple[float, float]

    @classmethod
    def from_occupancy(cls, data, width: int, height: int, resolution: float, origin: tuple[float, float],
                       unknown_probability: float = 0.0) -> ProbabilityGrid:
        if width <= 0 or height <= 0:
            raise PreprocessingError(f"grid width/height must be > 0, got {width} x {height}")
        values = np.asarray(data, dtype=float).ravel()
        if values.size != width * height:
            raise PreprocessingError(f"grid data length {values.size} != width x height = {width} x {height} "
                                     f"= {width * height}")
        if not (math.isfinite(resolution) and resolution > 0):
            raise PreprocessingError(f"grid resolution must be > 0, got {resolution}")
        if not all(math.isfinite(v) for v in origin):
            raise PreprocessingError(f"grid origin must be finite, got {tuple(origin)}")
        if np.any(np.isnan(values)) or np.any((values < -1) | (values > 100)):
            raise PreprocessingError("grid values must be -1 (unknown) or 0..100")
        p = np.where(values < 0, unknown_probability, values / 100.0).reshape(height, width)
        return cls(p, float(resolution), (float(origin[0]), float(origin[1])))

    def require_inside(self, point: tuple[float, float]) -> None:
        """Raise PreprocessingError unless ``point`` (the robot) lies on the grid: a costmap that
        does not contain the robot (a 10 x 10-cell scrap, another robot's window) says nothing
        about its surroundings, and a state computed from it would read as "all clear"."""
        height, width = self.p.shape
        col = (point[0] - self.origin[0]) / self.resolution
        row = (point[1] - self.origin[1]) / self.resolution
        if not (0 <= col < width and 0 <= row < height):
            raise PreprocessingError(f"grid ({width} x {height} cells of {self.resolution} m at {self.origin}) does not "
                                     f"contain the robot at ({point[0]:.2f}, {point[1]:.2f})")

    def occupied_points(self, threshold: float) -> np.ndarray:
        """World (x, y) of the cell centres with p >= threshold, as an (N, 2) array."""
        if not 0.0 < threshold <= 1.0:
            raise PreprocessingError(f"threshold must be in (0, 1], got {threshold}")
        rows, cols = np.nonzero(self.p >= threshold)
        return np.stack([self.origin[0] + (cols + 0.5) * self.resolution,
                         self.origin[1] + (rows + 0.5) * self.resolution], axis=1)
