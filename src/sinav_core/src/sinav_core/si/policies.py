"""The shared-intelligence policy grids and their fusion (thesis §4.1, eqs. 4.1-4.6).

Every policy is a float32 grid over the local costmap window (same geometry, rows = y), each cell
in [0, 1]: how good that cell would be as the next subgoal. Fusion multiplies them, normalises,
and takes the best cell; ties go to the cell furthest from the robot (eq. 4.6).

- obstacle avoidance (4.1): p_o = 1 - exp(-lambda d_o) where d_o > s_r, else 0; d_o is the distance
  from the cell to the nearest lethal cell (scipy's exact Euclidean distance transform), s_r the
  robot's radius plus a margin. Cells not connected to the robot through cells with d_o > s_r also
  score 0 (``reachable_only``), so the subgoal never lies behind a wall or a gap the robot barely
  fits through. Beyond the thesis, the cells a tracked moving obstacle will sweep over the next
  ``moving_horizon`` seconds count as lethal too (its predicted occupancy), so the subgoal is not
  chosen where a person or a trolley is about to be, nor beyond their path;
- distance (4.2): p_d = exp(-c (d_r - d_min)) on d_min <= d_r <= d_max, 0 outside, with
  c = (ln 4 + 1.5 ln 3) / (d_max - d_min): Tukey's upper fence Q3 + 1.5 IQR of the unit
  exponential mapped onto d_max, so p_d falls to exp(-3.03) ~ 0.05 at d_max;
- direction (4.3): exp(-(phi - theta)^2 / (2 sigma_d^2)), phi the cell's bearing from the robot,
  theta the heading, the difference wrapped to [-pi, pi];
- user (4.4) and RL: a Gaussian attractor exp(-|cell - point|^2 / (2 sigma^2)) around the user's
  intent point u_i or the RL subgoal; a uniform grid (no influence) when there is none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from sinav_core.costgrid import LETHAL, CostGrid
from sinav_sim.se2 import wrap_angle

__all__ = ["Fused", "Window", "attractor_policy", "direction_policy", "distance_policy", "fuse",
           "obstacle_policy", "reachable_cells", "uniform_policy"]

#: Relative tolerance under which two fused values count as tied.
TIE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Window:
    """The cell centres of a grid as offsets from the robot: the geometry every policy needs."""

    grid: CostGrid
    robot: tuple[float, float]
    dx: np.ndarray          # (1, cols) cell centre x - robot x [m]; broadcasts against dy
    dy: np.ndarray          # (rows, 1)
    distance: np.ndarray    # (rows, cols) |cell - robot| [m]

    @classmethod
    def around(cls, grid: CostGrid, robot: tuple[float, float]) -> Window:
        rows, cols = grid.shape
        xs = (grid.origin[0] + (np.arange(cols, dtype=np.float32) + 0.5) * grid.resolution) - np.float32(robot[0])
        ys = (grid.origin[1] + (np.arange(rows, dtype=np.float32) + 0.5) * grid.resolution) - np.float32(robot[1])
        dx, dy = xs[None, :], ys[:, None]
        return cls(grid, (float(robot[0]), float(robot[1])), dx, dy, np.hypot(dx, dy))

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """(row, col) of the cell holding world point (x, y), None outside the window."""
        col, row = self.grid.world_to_cell(x, y)
        return (int(row), int(col)) if self.grid.contains(col, row) else None

    def point_of(self, row: int, col: int) -> tuple[float, float]:
        return self.robot[0] + float(self.dx[0, col]), self.robot[1] + float(self.dy[row, 0])


def uniform_policy(window: Window) -> np.ndarray:
    return np.ones_like(window.distance)


def reachable_cells(window: Window, clear: np.ndarray) -> np.ndarray:
    """Cells of ``clear`` connected (4-connected) to the robot's; a robot outside ``clear`` (close
    to an obstacle) starts from the nearest clear cell."""
    if not clear.any():
        return clear
    labels, _ = ndimage.label(clear)
    start = window.cell_of(*window.robot)
    if start is None:
        return clear
    if not clear[start]:
        start = _nearest_true(clear, start)
    return labels == labels[start]


def _nearest_true(mask: np.ndarray, cell: tuple[int, int], reach: int = 24) -> tuple[int, int]:
    """The True cell of ``mask`` nearest to ``cell`` (searched within ``reach`` cells first: a full
    distance transform costs as much as the rest of the decision)."""
    r0, c0 = max(cell[0] - reach, 0), max(cell[1] - reach, 0)
    rows, cols = np.nonzero(mask[r0:cell[0] + reach + 1, c0:cell[1] + reach + 1])
    if rows.size == 0:
        rows, cols = np.nonzero(mask)
        r0 = c0 = 0
    rows, cols = rows + r0, cols + c0
    i = int(np.argmin((rows - cell[0]) ** 2 + (cols - cell[1]) ** 2))
    return int(rows[i]), int(cols[i])


def obstacle_policy(window: Window, lam: float, safety_radius: float, reachable_only: bool = True,
                    predicted: np.ndarray | None = None) -> np.ndarray:
    """Eq. 4.1 on the distance from each cell to the nearest lethal cell; with ``reachable_only``
    also 0 where the robot cannot get through cells farther than ``safety_radius`` from obstacles.
    ``predicted`` (a boolean grid): cells that count as lethal too, where moving obstacles will be."""
    lethal = window.grid.costs == LETHAL
    if predicted is not None:
        lethal = lethal | predicted
    if not lethal.any():
        return uniform_policy(window)
    d_o = ndimage.distance_transform_edt(~lethal).astype(np.float32) * np.float32(window.grid.resolution)
    clear = d_o > safety_radius
    policy = np.where(clear, 1.0 - np.exp(-lam * d_o), 0.0).astype(np.float32)
    if reachable_only:
        policy[~reachable_cells(window, clear)] = 0.0
    return policy


def distance_policy(window: Window, d_min: float, d_max: float) -> np.ndarray:
    """Eq. 4.2 with the Tukey-fence decay constant."""
    c = (math.log(4.0) + 1.5 * math.log(3.0)) / (d_max - d_min)
    d = window.distance
    return np.where((d >= d_min) & (d <= d_max), np.exp(-c * (d - d_min)), 0.0).astype(np.float32)


def direction_policy(window: Window, heading: float, sigma: float) -> np.ndarray:
    """Eq. 4.3 (unnormalised: the fusion normalises the product anyway)."""
    error = wrap_angle(np.arctan2(window.dy, window.dx) - heading)
    return np.exp(-(error ** 2) / (2.0 * sigma ** 2)).astype(np.float32)


def attractor_policy(window: Window, point: tuple[float, float] | None, sigma: float) -> np.ndarray:
    """A Gaussian around ``point`` (world frame); uniform when there is no point."""
    if point is None:
        return uniform_policy(window)
    ex = window.dx - np.float32(point[0] - window.robot[0])
    ey = window.dy - np.float32(point[1] - window.robot[1])
    return np.exp(-(ex ** 2 + ey ** 2) / (2.0 * sigma ** 2)).astype(np.float32)


@dataclass(frozen=True)
class Fused:
    grid: np.ndarray                      # the normalised product (sums to 1; all 0 when nothing is allowed)
    maximum: float                        # its largest value
    cell: tuple[int, int] | None          # (row, col) of the subgoal; None when every cell scores 0


def fuse(window: Window, policies: list[np.ndarray]) -> Fused:
    """Eqs. 4.5-4.6: product, normalisation, argmax; ties to the cell furthest from the robot."""
    product = policies[0].astype(np.float64)
    for policy in policies[1:]:
        product *= policy
    total = float(product.sum())
    if not total > 0.0:
        return Fused(np.zeros_like(window.distance), 0.0, None)
    fused = (product / total).astype(np.float32)
    best = float(product.max())
    tied = product >= best * (1.0 - TIE_TOLERANCE)
    candidates = np.where(tied, window.distance, -1.0)
    row, col = np.unravel_index(int(np.argmax(candidates)), candidates.shape)
    return Fused(fused, best / total, (int(row), int(col)))
