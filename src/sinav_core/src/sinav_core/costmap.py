"""A rolling local costmap from laser and sonar, with costmap_2d's semantics (docs/design.md).

The window is aligned with the odom axes and centred on the robot (costmap_2d's ``rolling_window``):
its origin snaps to whole cells, so rolling shifts the grid by whole cells and never resamples it.

Per update:
1. roll the window to the robot (cells that enter the window are unknown);
2. clear: every cell inside a beam's field of view and closer than its range (and than the
   ray-trace range) becomes free. This is done in polar form for all cells at once — the beam a
   cell falls in is found from its bearing — instead of walking each ray;
3. mark: beam end points closer than the obstacle range become lethal;
4. inflate: costs decay exponentially with the distance to the nearest lethal cell.

The :class:`Costmap` is the engine; what it hands over after each update is a
:class:`~sinav_core.costgrid.CostGrid` (costmap_2d's 0..255 costs: 254 lethal, 253 inscribed, 255
unknown, with the window's geometry), which the navigator, the pre-processing and the ROS
conversions read. Sensor readings of +inf (no return) clear
up to the ray-trace range (or the sensor's range_max if shorter), like costmap_2d's ``inf_is_valid: true``, so obstacles that moved away
disappear even when nothing is behind them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from sinav_core.costgrid import FREE, INSCRIBED, LETHAL, UNKNOWN, CostGrid
from sinav_sim.robot import RobotParams
from sinav_sim.se2 import wrap_angle

__all__ = ["CostmapParams", "Observation", "Costmap", "GLOBAL_WIDTH", "SONAR_MARK_RANGE", "footprint_polygon",
           "global_costmap_params", "sonar_reading"]

CLEARING_NEIGHBOURS = 2   # beams on each side whose reach also bounds a cell's clearing
#: costmap_2d's footprint_padding [m]: the inscribed radius is the robot's radius plus this.
FOOTPRINT_PADDING = 0.005


@dataclass(frozen=True)
class CostmapParams:
    width_m: float = 4.0
    resolution: float = 0.025
    obstacle_range: float = 3.0        # mark hits closer than this [m]
    raytrace_range: float = 4.0        # clear up to this [m]
    inscribed_radius: float = RobotParams.radius + FOOTPRINT_PADDING   # [m]
    inflation_radius: float = 0.55     # [m]
    cost_scaling_factor: float = 5.0
    update_rate: float = 5.0           # [Hz] (used by the nodes and the fast-mode stack)

    @property
    def cells(self) -> int:
        return int(round(self.width_m / self.resolution))


#: The global costmap's window [m]: rolling like the local one and fed by the same sensors
#: (docs/design.md "Global costmap").
GLOBAL_WIDTH = 10.0


def global_costmap_params(local: CostmapParams) -> CostmapParams:
    """The global costmap's parameters: the local costmap's in a GLOBAL_WIDTH window that marks
    obstacles up to 4.5 m and clears up to 5 m away (what the laser sees inside the window, so
    that the walls of a room are known before the robot reaches them), updated at half the local
    rate (6x the cells; the controller checks its arcs against the local costmap anyway)."""
    return replace(local, width_m=GLOBAL_WIDTH, obstacle_range=GLOBAL_WIDTH / 2 - 0.5, raytrace_range=GLOBAL_WIDTH / 2,
                   update_rate=local.update_rate / 2)


@dataclass(frozen=True)
class Observation:
    """A fan of range readings from one sensor pose, in the costmap's (odom) frame."""

    origin: tuple[float, float]
    angle_min: float            # world angle of the first beam
    angle_increment: float
    ranges: np.ndarray          # metres; +inf = no return within range_max
    range_min: float
    range_max: float
    mark: bool = True           # False: only clear (e.g. a sonar cone, whose echo direction is unknown)
    clear: bool = True          # False: only mark

    def __post_init__(self) -> None:
        if not (math.isfinite(self.origin[0]) and math.isfinite(self.origin[1]) and math.isfinite(self.angle_min)):
            raise ValueError(f"observation pose not finite: origin {self.origin}, angle_min {self.angle_min}")
        if np.ndim(self.ranges) != 1 or len(self.ranges) == 0:
            raise ValueError(f"observation ranges must be a non-empty 1-D array, got shape {np.shape(self.ranges)}")
        last_angle = self.angle_min + self.angle_increment * (len(self.ranges) - 1)
        if not (math.isfinite(last_angle) and (self.angle_increment > 0 or len(self.ranges) == 1)):
            raise ValueError(f"observation angle_increment must be > 0 and finite, got {self.angle_increment} "
                             f"(last beam at {last_angle} rad)")
        if math.isnan(self.range_min) or math.isnan(self.range_max):
            raise ValueError(f"observation range limits must not be NaN: {self.range_min}, {self.range_max}")


def footprint_polygon(x: float, y: float, radius: float, points: int = 16) -> np.ndarray:
    """The round footprint of ``radius`` at (x, y) as a polygon (points x 2), as costmap_2d makes
    one from ``robot_radius`` (16 points)."""
    angles = 2 * np.pi * np.arange(points) / points
    return np.stack([x + radius * np.cos(angles), y + radius * np.sin(angles)], axis=1)


#: Sonar echoes farther than this do not mark: across a 0.5 rad cone the echo's direction is uncertain
#: by about range x 0.25 m, which at 0.5 m is one robot-radius worth of phantom obstacle at most.
SONAR_MARK_RANGE = 0.5


def sonar_reading(origin: tuple[float, float], heading: float, value: float, fov: float, range_min: float,
                  range_max: float, beams: int = 5) -> list[Observation]:
    """One sonar reading as a fan of equal ranges across its cone that only clears, plus its axis,
    which marks readings up to SONAR_MARK_RANGE: the echo may come from anywhere in the cone, so
    marking the whole arc (or far echoes) would paint phantom obstacles beside the real one."""
    if not (fov > 0 and math.isfinite(fov)):
        raise ValueError(f"sonar field_of_view must be a positive number, got {fov}")
    ranges = np.full(beams, value)
    return [Observation(origin, heading - fov / 2, fov / (beams - 1), ranges, range_min, range_max, mark=False),
            Observation(origin, heading, 1.0, ranges[:1], range_min, min(range_max, SONAR_MARK_RANGE), clear=False)]


class Costmap:
    """The rolling window's engine: marks and clears obstacles, inflates them, and hands over a
    :class:`CostGrid` snapshot after each update (``grid``: the latest)."""

    def __init__(self, params: CostmapParams | None = None) -> None:
        self.params = params or CostmapParams()
        n = self.params.cells
        self.size = n
        self.resolution = self.params.resolution
        self.obstacles = np.full((n, n), UNKNOWN, dtype=np.uint8)   # UNKNOWN / FREE / LETHAL only
        self.origin_cell = (0, 0)   # world cell index of cell (0, 0) (x, y)
        self.grid = CostGrid.unknown(n, self.resolution, self.origin)
        #: Cell centres along either axis relative to the origin, in float32 (see _clear).
        self._centres = ((np.arange(n) + 0.5) * self.resolution).astype(np.float32)
        self._kernel = self._inflation_table()
        self._cell_indices = np.indices((n, n), dtype=np.int32)
        squared = np.arange(2 * n * n + 1)
        self._cost_of_squared_distance = self._kernel[np.minimum(np.rint(np.sqrt(squared) * 8).astype(int),
                                                                 len(self._kernel) - 1)]

    @property
    def origin(self) -> tuple[float, float]:
        """World coordinates of the lower-left corner of cell (0, 0)."""
        return self.origin_cell[0] * self.resolution, self.origin_cell[1] * self.resolution

    # --- updates ---------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget every obstacle: the grid becomes unknown (the window stays where it is)."""
        self.obstacles = np.full_like(self.obstacles, UNKNOWN)
        self.grid = CostGrid.unknown(self.size, self.resolution, self.origin)

    def clear_outside(self, x: float, y: float, distance: float) -> CostGrid:
        """Forget the obstacles outside the square of half-width ``distance`` round (x, y)
        (clear_costmap_recovery's rule: those cells become unknown); returns the grid inflated again."""
        col, row = self.grid.world_to_cell(x, y)
        reach = int(math.floor(distance / self.resolution))
        keep = np.zeros_like(self.obstacles, dtype=bool)
        keep[max(row - reach, 0):max(row + reach + 1, 0), max(col - reach, 0):max(col + reach + 1, 0)] = True
        self.obstacles = np.where(keep, self.obstacles, UNKNOWN).astype(np.uint8)
        return self._inflate()

    def restore(self, grid: CostGrid) -> CostGrid:
        """Continue from a published costmap (e.g. the first of a recording that began mid-run):
        its lethal and unknown cells as they are, every other cell free (the cell under an
        inscribed cost is not published; it is read as free). Returns the inflated grid."""
        if grid.shape != (self.size, self.size) or not math.isclose(grid.resolution, self.resolution, rel_tol=1e-6):
            raise ValueError(f"costmap {grid.shape[1]}x{grid.shape[0]} at {grid.resolution} m does not match this "
                             f"costmap's {self.size}x{self.size} at {self.resolution} m")
        costs = grid.costs
        self.obstacles = np.where(costs == LETHAL, LETHAL, np.where(costs == UNKNOWN, UNKNOWN, FREE)).astype(np.uint8)
        self.origin_cell = (int(round(grid.origin[0] / self.resolution)), int(round(grid.origin[1] / self.resolution)))
        return self._inflate()

    def roll_to(self, x: float, y: float) -> None:
        """Centre the window on (x, y): the robot's cell becomes (size/2, size/2)."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"robot position not finite: ({x}, {y})")
        half = self.size // 2
        new = (int(math.floor(x / self.resolution)) - half, int(math.floor(y / self.resolution)) - half)
        dx, dy = new[0] - self.origin_cell[0], new[1] - self.origin_cell[1]
        if (dx, dy) == (0, 0):
            return
        shifted = np.full_like(self.obstacles, UNKNOWN)
        n = self.size
        if abs(dx) < n and abs(dy) < n:
            src_x, dst_x = slice(max(dx, 0), n + min(dx, 0)), slice(max(-dx, 0), n + min(-dx, 0))
            src_y, dst_y = slice(max(dy, 0), n + min(dy, 0)), slice(max(-dy, 0), n + min(-dy, 0))
            shifted[dst_y, dst_x] = self.obstacles[src_y, src_x]
        self.obstacles = shifted
        self.origin_cell = new

    def update(self, robot_xy: tuple[float, float], observations: list[Observation]) -> CostGrid:
        """Roll, clear and mark with every observation, then inflate; returns the new grid."""
        self.roll_to(*robot_xy)
        for observation in observations:
            if observation.clear:
                self._clear(observation)
        for observation in observations:
            if observation.mark:
                self._mark(observation)
        return self._inflate()

    def _clear(self, obs: Observation) -> None:
        p = self.params
        clear_max = min(p.raytrace_range, obs.range_max)
        # Only the cells within clear_max of the sensor can be cleared: work on that sub-window.
        ox, oy = self.origin
        n, res = self.size, self.resolution
        (c0, c1), (r0, r1) = ((min(max(math.floor((o - clear_max - w0) / res), 0), n),
                               min(max(math.ceil((o + clear_max - w0) / res) + 1, 0), n))
                              for o, w0 in ((obs.origin[0], ox), (obs.origin[1], oy)))
        if c1 <= c0 or r1 <= r0:
            return
        # A free cell stays free: only the others (unknown, lethal) need the per-cell geometry,
        # after the first updates a minority of the window.
        window = self.obstacles[r0:r1, c0:c1]
        cells = np.flatnonzero(window != FREE)     # (2-D nonzero and divmod cost 10x these)
        if not len(cells):
            return
        rows = cells // (c1 - c0)
        cols = cells - rows * (c1 - c0)
        # float32 halves the cost of the per-cell trigonometry; cell geometry needs no more precision.
        rel_x = self._centres[c0 + cols] + np.float32(ox - obs.origin[0])
        rel_y = self._centres[r0 + rows] + np.float32(oy - obs.origin[1])
        distance = np.hypot(rel_x, rel_y)
        count = len(obs.ranges)
        beam = np.rint(wrap_angle(np.arctan2(rel_y, rel_x) - obs.angle_min)
                       / (obs.angle_increment if count > 1 else 1.0)).astype(int)
        in_fan = (beam >= 0) & (beam < count)
        # +inf: no return, clear all the way; -inf (REP 117: too close to measure) and NaN: nothing
        reach = np.where(np.isfinite(obs.ranges), np.minimum(obs.ranges, clear_max),
                         np.where(obs.ranges == np.inf, clear_max, 0.0))
        # A cell takes the shortest reach of its beam and the neighbours on either side: a beam that
        # grazes past an obstacle's corner must not clear the corner's cell (it would erode edges
        # seen at shallow angles, and the robot would cut corners).
        k = CLEARING_NEIGHBOURS
        padded = np.concatenate([np.repeat(reach[:1], k), reach, np.repeat(reach[-1:], k)])
        reach = padded[:count].copy()
        for i in range(1, 2 * k + 1):
            np.minimum(reach, padded[i:i + count], out=reach)
        # Stop a cell short of the hit so the hit's own cell is never cleared (cells outside the
        # fan read a clipped beam's reach, and in_fan drops them).
        free = in_fan & (distance < reach.take(beam, mode="clip") - self.resolution)
        window[rows[free], cols[free]] = FREE

    def _mark(self, obs: Observation) -> None:
        ranges = np.asarray(obs.ranges, dtype=float)
        angles = obs.angle_min + obs.angle_increment * np.arange(len(ranges))
        hit = np.isfinite(ranges) & (ranges >= obs.range_min) & (ranges <= min(obs.range_max, self.params.obstacle_range))
        ox, oy = self.origin
        col = np.floor((obs.origin[0] + ranges[hit] * np.cos(angles[hit]) - ox) / self.resolution).astype(int)
        row = np.floor((obs.origin[1] + ranges[hit] * np.sin(angles[hit]) - oy) / self.resolution).astype(int)
        inside = (col >= 0) & (col < self.size) & (row >= 0) & (row < self.size)
        self.obstacles[row[inside], col[inside]] = LETHAL

    def _inflation_table(self) -> np.ndarray:
        """Cost for each distance in cells (index = distance in 1/8 cell steps) up to the inflation radius."""
        p = self.params
        steps = np.arange(int(math.ceil(p.inflation_radius / self.resolution * 8)) + 2) / 8 * self.resolution
        cost = np.where(steps <= p.inscribed_radius, INSCRIBED,
                        np.floor((INSCRIBED - 1) * np.exp(-p.cost_scaling_factor * (steps - p.inscribed_radius))))
        cost[0] = LETHAL
        cost[steps > p.inflation_radius] = FREE
        return cost.astype(np.uint8)

    def _inflate(self) -> CostGrid:
        """The costs from the obstacles: the new ``grid``."""
        lethal = self.obstacles == LETHAL
        unknown = self.obstacles == UNKNOWN
        if not lethal.any():
            costs = np.where(unknown, UNKNOWN, FREE)
        else:
            # The nearest lethal cell of every cell (scipy's exact Euclidean feature transform), then
            # the cost straight from the squared distance in cells, an integer: one table lookup
            # instead of the square root, scaling and rounding per cell.
            nearest = ndimage.distance_transform_edt(~lethal, return_distances=False, return_indices=True)
            offset = nearest - self._cell_indices
            inflated = self._cost_of_squared_distance[offset[0] * offset[0] + offset[1] * offset[1]]
            # costmap_2d keeps unknown cells unknown unless inflation makes them (at least) inscribed.
            costs = np.where(unknown & (inflated < INSCRIBED), UNKNOWN, inflated)
        self.grid = CostGrid(costs, self.resolution, self.origin)
        return self.grid
