"""Global planning: Dijkstra from the goal over the 8-connected grid of a costmap (like navfn), which
yields both the path and a navigation function (cost-to-go of every cell) that the local controller
uses as its progress critic. :class:`CostmapPlanner` plans on a costmap (the global one, or the
local window), :class:`GridGraph` is the search.

Edge weight = step length x (1 + cost_factor x cost / 252) of the cell the edge enters; cells at or
above the inscribed cost are impassable, unknown cells count as free (navfn's ``allow_unknown``).
The search runs outwards from the goal and stops at a cost ``search_limit`` (relative to the
straight-line distance), so short subgoals cost little. The
8-neighbour graph is built once; each plan only overwrites its edge weights, and scipy's compiled
Dijkstra does the search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from sinav_core.costgrid import INSCRIBED, LETHAL, UNKNOWN, CostGrid
from sinav_core.planner.params import NavParams

__all__ = ["BLOCKED", "CostmapPlanner", "GridGraph", "NO_PATH", "OUTSIDE", "Plan", "PlanAttempt"]

#: Why a plan could not be made (PlanAttempt.failure).
OUTSIDE = "start outside the costmap"
BLOCKED = "goal blocked"
NO_PATH = "no path"

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass(frozen=True)
class Plan:
    """One search's path and navigation function, placed in the world by ``origin`` and ``resolution``."""

    cells: np.ndarray          # (K, 2) (col, row) from start to goal
    potential: np.ndarray      # (n, n) cost-to-go in metres, rows = y (unreached cells: see _fill_unreached)
    goal_cell: tuple[int, int]
    origin: tuple[float, float]   # world coordinates of the lower-left corner of cell (0, 0)
    resolution: float             # [m] per cell

    def waypoints(self) -> np.ndarray:
        """The path's cell centres in world coordinates, (K, 2)."""
        return self.origin + (self.cells + 0.5) * self.resolution

    def potential_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The navigation function (cost-to-go [m]) at world points, bilinearly interpolated between
        cell centres (so that the controller's critics see progress within a cell); inf outside the
        planned area."""
        n = self.potential.shape[0]
        u = (np.asarray(x, dtype=float) - self.origin[0]) / self.resolution - 0.5
        v = (np.asarray(y, dtype=float) - self.origin[1]) / self.resolution - 0.5
        inside = (u >= -0.5) & (u <= n - 0.5) & (v >= -0.5) & (v <= n - 0.5)
        u, v = np.clip(u, 0.0, n - 1.0), np.clip(v, 0.0, n - 1.0)
        c0, r0 = np.minimum(u.astype(int), n - 2), np.minimum(v.astype(int), n - 2)
        fu, fv = u - c0, v - r0
        grid = self.potential
        value = ((1 - fu) * (1 - fv) * grid[r0, c0] + fu * (1 - fv) * grid[r0, c0 + 1]
                 + (1 - fu) * fv * grid[r0 + 1, c0] + fu * fv * grid[r0 + 1, c0 + 1])
        return np.where(inside, value, np.inf)

    def cost_to_go(self, x: float, y: float) -> float:
        """:meth:`potential_at` of one point."""
        return float(self.potential_at(np.array([x]), np.array([y]))[0])


class GridGraph:
    """The 8-connected graph of an n x n grid, with per-plan edge weights from costs."""

    def __init__(self, size: int, resolution: float, cost_factor: float = 3.0, search_factor: float = 4.0,
                 search_margin: float = 1.5, unreached_slope: float = 3.0) -> None:
        self.size, self.resolution, self.cost_factor = size, resolution, cost_factor
        self.unreached_slope = unreached_slope
        self.search_factor, self.search_margin = search_factor, search_margin
        count = size * size
        row, col = np.divmod(np.arange(count), size)
        sources, targets, lengths = [], [], []
        for dr, dc in _NEIGHBOURS:
            rr, cc = row + dr, col + dc
            ok = (rr >= 0) & (rr < size) & (cc >= 0) & (cc < size)
            sources.append(np.flatnonzero(ok))
            targets.append((rr * size + cc)[ok])
            lengths.append(np.full(int(ok.sum()), np.hypot(dr, dc) * resolution))
        sources, targets, lengths = map(np.concatenate, (sources, targets, lengths))
        order = np.lexsort((targets, sources))
        self._targets, self._lengths = targets[order], lengths[order]
        indptr = np.searchsorted(sources[order], np.arange(count + 1))
        # One sparse matrix whose weights each plan overwrites (building it again costs more than
        # the weights themselves on a 200 x 200 grid).
        self._graph = csr_matrix((self._lengths.copy(), self._targets, indptr), shape=(count, count))

    def plan(self, costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
             origin: tuple[float, float] = (0.0, 0.0), escape_radius_cells: int = 4) -> Plan | None:
        """Cheapest path from ``start`` to ``goal`` (both (col, row)) on a grid whose cell (0, 0) has
        its lower-left corner at ``origin`` (world); None if there is none.

        Impassable cells within ``escape_radius_cells`` of the start are made passable (but costly),
        so that a robot that ended up inside the inflation can still leave it."""
        n = self.size
        flat = costs.ravel()
        blocked = (flat >= INSCRIBED) & (flat != UNKNOWN)
        sc, sr = start
        r0, r1 = max(sr - escape_radius_cells, 0), sr + escape_radius_cells + 1
        c0, c1 = max(sc - escape_radius_cells, 0), sc + escape_radius_cells + 1
        near = np.zeros((n, n), dtype=bool)
        near[r0:r1, c0:c1] = True
        blocked[near.ravel() & (flat != LETHAL)] = False
        entry = 1.0 + self.cost_factor * np.minimum(np.where(flat == UNKNOWN, 0, flat), 252) / 252.0
        entry[blocked] = np.inf
        graph = self._graph
        np.multiply(self._lengths, entry[self._targets], out=graph.data)
        goal_index = goal[1] * n + goal[0]
        straight = np.hypot(start[0] - goal[0], start[1] - goal[1]) * self.resolution
        limit = self.search_factor * straight + self.search_margin
        distance, predecessor = dijkstra(graph, indices=goal_index, return_predecessors=True, limit=limit)
        start_index = sr * n + sc
        if not np.isfinite(distance[start_index]):
            return None
        path = [start_index]
        while path[-1] != goal_index:
            path.append(int(predecessor[path[-1]]))
        rows, cols = np.divmod(np.array(path), n)
        return Plan(np.stack([cols, rows], axis=1), self._fill_unreached(distance.reshape(n, n)), goal,
                    origin, self.resolution)

    def _fill_unreached(self, potential: np.ndarray) -> np.ndarray:
        """Give cells the search did not reach (obstacles, their inflation, beyond the limit) the
        potential of the nearest reached cell plus a steep slope, so that the controller's critics
        see a gradient everywhere rather than a wall of infinities next to narrow passages."""
        reached = np.isfinite(potential)
        if reached.all():
            return potential
        distance, (rows, cols) = ndimage.distance_transform_edt(~reached, return_indices=True)
        return np.where(reached, potential, potential[rows, cols] + self.unreached_slope * distance * self.resolution)


@dataclass(frozen=True)
class PlanAttempt:
    """One planning request's outcome: the plan, or why there is none."""

    plan: Plan | None
    failure: str = ""            # "" when planned, else OUTSIDE, BLOCKED or NO_PATH
    goal_cost: int = 0           # the cost of the cell planned to
    beyond: bool = False         # the goal lies beyond the window: the plan ends where the line to it leaves it


class CostmapPlanner:
    """navfn on a costmap: plans from a start to a goal on a grid's costs, in cells
    ``planner_downsample`` costmap cells wide (max-pooled costs; unknown counts as free). A goal
    beyond the grid is planned to the passable cell nearest to where the start -> goal line leaves
    it (``window_margin`` inside), so a rolling window leads the robot towards it. The search graph
    is kept for the geometry of the last grid planned on."""

    def __init__(self, params: NavParams) -> None:
        self.params = params
        self.graph: GridGraph | None = None

    def prepare(self, grid: CostGrid) -> GridGraph:
        """The planning graph for ``grid``'s window (built again when its size or resolution
        changed); a ValueError names a window the planner cannot use."""
        rows, cols = grid.shape
        factor = self.params.planner_downsample
        if rows != cols or rows % factor:
            raise ValueError(f"costmap {cols}x{rows} at {grid.resolution} m: the planner needs a square window "
                             f"whose size planner_downsample {factor} divides")
        size, resolution = rows // factor, grid.resolution * factor
        if self.graph is None or (self.graph.size, self.graph.resolution) != (size, resolution):
            self.graph = GridGraph(size, resolution, self.params.cost_factor)
        return self.graph

    def goal_cell(self, grid: CostGrid, start: tuple[float, float],
                  goal: tuple[float, float]) -> tuple[tuple[int, int], bool]:
        """The goal's cell, or for a goal beyond the grid the point where the start -> goal line
        leaves it, pulled ``window_margin`` inside; and whether the goal is beyond it."""
        ox, oy = grid.origin
        size = grid.shape[0]
        lo = self.params.window_margin
        hi = size * grid.resolution - self.params.window_margin
        rx, ry = start[0] - ox, start[1] - oy
        dx, dy = goal[0] - ox - rx, goal[1] - oy - ry
        scale = 1.0
        for p, d in ((rx, dx), (ry, dy)):
            if d > 0 and p + d > hi:
                scale = min(scale, (hi - p) / d)
            elif d < 0 and p + d < lo:
                scale = min(scale, (lo - p) / d)
        col, row = grid.world_to_cell(ox + rx + scale * dx, oy + ry + scale * dy)
        cell = int(np.clip(col, 0, size - 1)), int(np.clip(row, 0, size - 1))
        return cell, scale < 1.0

    @staticmethod
    def nearest_passable(grid: CostGrid, cell: tuple[int, int]) -> tuple[int, int]:
        """``cell``, or the passable cell nearest to it when it is blocked."""
        blocked = grid.blocked()
        if not blocked[cell[1], cell[0]] or blocked.all():
            return cell
        _, (rows, cols) = ndimage.distance_transform_edt(blocked, return_indices=True)
        return int(cols[cell[1], cell[0]]), int(rows[cell[1], cell[0]])

    def plan(self, grid: CostGrid, start: tuple[float, float], goal: tuple[float, float]) -> PlanAttempt:
        """Plan from ``start`` to ``goal`` (world points in the grid's frame)."""
        graph = self.prepare(grid)
        if not grid.contains(*grid.world_to_cell(start[0], start[1])):
            return PlanAttempt(None, OUTSIDE)
        goal_cell, beyond = self.goal_cell(grid, start, goal)
        if beyond:
            # Only an intermediate target: the passable cell nearest to it.
            goal_cell = self.nearest_passable(grid, goal_cell)
        goal_cost = int(grid.costs[goal_cell[1], goal_cell[0]])
        if goal_cost >= INSCRIBED and goal_cost != UNKNOWN:
            return PlanAttempt(None, BLOCKED, goal_cost, beyond)
        factor, n = self.params.planner_downsample, graph.size
        costs = grid.costs.copy()
        costs[costs == UNKNOWN] = 0
        coarse = costs.reshape(n, factor, n, factor).max(axis=(1, 3))
        start_cell = tuple(int(v) // factor for v in grid.world_to_cell(start[0], start[1]))
        plan = graph.plan(coarse, start_cell, (goal_cell[0] // factor, goal_cell[1] // factor), grid.origin)
        return PlanAttempt(plan, "" if plan is not None else NO_PATH, goal_cost, beyond)
