"""The local costmap as a value: costs on costmap_2d's 0..255 scale over a grid placed in the world.

A :class:`CostGrid` is what the costmap hands over after each update (:meth:`Costmap.update
<sinav_core.costmap.Costmap.update>`, a snapshot later updates never change) and what every
consumer reads, in one process (fast mode) or from a nav_msgs/OccupancyGrid
(:mod:`sinav_core.ros.conversions`): the navigator its costs, the pre-processing and the
shared-intelligence policies its obstacle probabilities and blocked or lethal cells, the bag
recorder its published values. Each takes the geometry (size, resolution, origin) from the grid.

Published values are costmap_2d's translation (0 free, 1..98 for costs 1..252, 99 inscribed, 100
lethal, -1 unknown); a published value is read back as the lowest cost that publishes as it, so
that publishing a grid read from a message gives that message's values again. The obstacle
probability of a cell is its published value / 100 (docs/design.md, "Pre-processing").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FREE", "INSCRIBED", "LETHAL", "UNKNOWN", "CostGrid", "GridError", "changed_region"]

FREE = 0
INSCRIBED = 253
LETHAL = 254
UNKNOWN = 255


class GridError(ValueError):
    """A grid that cannot be used; the message names the field and the value."""


def _published_values() -> np.ndarray:
    """costmap_2d's published value (int8) of each cost 0..255."""
    table = np.empty(256, dtype=np.int8)
    table[FREE] = 0
    table[1:INSCRIBED] = 1 + (97 * (np.arange(1, INSCRIBED) - 1)) // 251
    table[INSCRIBED], table[LETHAL], table[UNKNOWN] = 99, 100, -1
    return table


def _costs_of_values() -> np.ndarray:
    """The cost (uint8) each published value -1..100 is read as (index value + 1): the lowest cost
    that publishes as that value."""
    values = np.arange(1, 99)
    table = np.empty(102, dtype=np.uint8)
    table[0], table[1] = UNKNOWN, FREE
    table[values + 1] = 1 + (251 * (values - 1) + 96) // 97
    table[100], table[101] = INSCRIBED, LETHAL
    return table


_PUBLISHED = _published_values()
_COSTS = _costs_of_values()


def _probability_table(unknown: float) -> np.ndarray:
    """Obstacle probability per cost value (256 entries): a look-up instead of arithmetic per cell."""
    values = _PUBLISHED.astype(float)
    return np.where(values < 0, unknown, values / 100.0)


@dataclass(frozen=True)
class CostGrid:
    """``costs[row, col]`` (uint8, rows = y: OccupancyGrid order; read-only) with cell (0, 0)'s
    lower-left corner at ``origin`` (world, the costmap's frame) and square cells of ``resolution`` m."""

    costs: np.ndarray
    resolution: float
    origin: tuple[float, float]

    def __post_init__(self) -> None:
        costs = np.asarray(self.costs)
        if costs.ndim != 2 or costs.size == 0:
            raise GridError(f"grid costs must be a non-empty 2-D array, got shape {costs.shape}")
        if costs.dtype != np.uint8:
            if not np.issubdtype(costs.dtype, np.integer) or costs.min() < 0 or costs.max() > 255:
                raise GridError(f"grid costs must be integers 0..255, got {costs.dtype} "
                                f"in [{costs.min()}, {costs.max()}]")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise GridError(f"grid resolution must be > 0, got {self.resolution}")
        if len(self.origin) != 2 or not all(math.isfinite(v) for v in self.origin):
            raise GridError(f"grid origin must be finite, got {tuple(self.origin)}")
        costs = costs.astype(np.uint8)          # a copy: nobody else holds it
        costs.flags.writeable = False
        object.__setattr__(self, "costs", costs)
        object.__setattr__(self, "resolution", float(self.resolution))
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))

    @classmethod
    def unknown(cls, size: int, resolution: float, origin: tuple[float, float]) -> CostGrid:
        """A ``size`` x ``size`` grid of unknown cells."""
        return cls(np.full((size, size), UNKNOWN, dtype=np.uint8), resolution, origin)

    @classmethod
    def from_occupancy(cls, data, width: int, height: int, resolution: float,
                       origin: tuple[float, float]) -> CostGrid:
        """A grid from published values (an OccupancyGrid's data, row-major, rows = y)."""
        if width <= 0 or height <= 0:
            raise GridError(f"grid width/height must be > 0, got {width} x {height}")
        values = np.asarray(data).ravel()
        if values.size != width * height:
            raise GridError(f"grid data length {values.size} != width x height = {width} x {height} "
                            f"= {width * height}")
        if values.dtype.kind not in "iu":
            values = values.astype(float)
            if np.any(values != np.round(values)):   # NaN among them
                raise GridError("grid values must be -1 (unknown) or 0..100, got non-integers")
        if np.any((values < -1) | (values > 100)):
            raise GridError("grid values must be -1 (unknown) or 0..100")
        return cls(_COSTS[values.astype(np.int64) + 1].reshape(height, width), resolution, origin)

    # --- values --------------------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) = (height, width) in cells."""
        return self.costs.shape

    def occupancy(self) -> np.ndarray:
        """Published values (int8, rows = y): 0 free, 1..98, 99 inscribed, 100 lethal, -1 unknown."""
        return _PUBLISHED[self.costs]

    def probabilities(self, unknown: float = 0.0) -> np.ndarray:
        """Obstacle probability per cell: the published value / 100; unknown cells ``unknown``."""
        return _probability_table(unknown)[self.costs]

    def at_least(self, probability: float, unknown: float = 0.0) -> np.ndarray:
        """Cells whose obstacle probability (as ``probabilities``) is at least ``probability``."""
        return (_probability_table(unknown) >= probability)[self.costs]

    def blocked(self) -> np.ndarray:
        """Inscribed or lethal cells: where the robot's centre cannot be (unknown is not blocked)."""
        return (self.costs >= INSCRIBED) & (self.costs != UNKNOWN)

    # --- geometry ------------------------------------------------------------------------------------

    def world_to_cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(col, row) indices of world points; they may fall outside the grid."""
        return (np.floor((np.asarray(x) - self.origin[0]) / self.resolution).astype(int),
                np.floor((np.asarray(y) - self.origin[1]) / self.resolution).astype(int))

    def cell_to_world(self, col, row) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of cell centres."""
        return (self.origin[0] + (np.asarray(col) + 0.5) * self.resolution,
                self.origin[1] + (np.asarray(row) + 0.5) * self.resolution)

    def contains(self, col, row) -> np.ndarray:
        """Whether cells (col, row) lie on the grid."""
        rows, cols = self.shape
        col, row = np.asarray(col), np.asarray(row)
        return (col >= 0) & (col < cols) & (row >= 0) & (row < rows)

    def costs_at(self, x, y) -> np.ndarray:
        """Costs at world points (int32), UNKNOWN off the grid."""
        col, row = self.world_to_cell(x, y)
        inside = self.contains(col, row)
        values = np.full(np.shape(x), UNKNOWN, dtype=np.int32)
        values[inside] = self.costs[row[inside], col[inside]]
        return values

    def cost_at(self, x: float, y: float) -> int:
        """The cost at one world point, UNKNOWN off the grid."""
        col, row = self.world_to_cell(x, y)
        return int(self.costs[row, col]) if self.contains(col, row) else UNKNOWN

    def require_inside(self, point: tuple[float, float]) -> None:
        """Raise GridError unless ``point`` (the robot) lies on the grid: a costmap that does not
        contain the robot (a 10 x 10-cell scrap, another robot's window) says nothing about its
        surroundings, and a state computed from it would read as "all clear"."""
        rows, cols = self.shape
        col = (point[0] - self.origin[0]) / self.resolution
        row = (point[1] - self.origin[1]) / self.resolution
        if not (0 <= col < cols and 0 <= row < rows):
            raise GridError(f"grid ({cols} x {rows} cells of {self.resolution} m at {self.origin}) does not "
                            f"contain the robot at ({point[0]:.2f}, {point[1]:.2f})")


def changed_region(before: CostGrid, after: CostGrid) -> tuple[int, int, int, int] | None:
    """The bounding box (x, y, width, height, in cells) of the cells whose published values differ
    between two grids of the same geometry and origin (what costmap_2d sends on costmap_updates),
    None when none differ. A ValueError when the grids do not lie on the same cells."""
    if (before.shape, before.resolution, before.origin) != (after.shape, after.resolution, after.origin):
        raise ValueError(f"grids on different cells: {before.shape} at {before.resolution} m from {before.origin} "
                         f"and {after.shape} at {after.resolution} m from {after.origin}")
    rows, cols = np.nonzero(before.occupancy() != after.occupancy())
    if rows.size == 0:
        return None
    return int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1)
