"""A move_base-like navigator: a state machine over the global planner and the local controller.

One :class:`Navigator` holds one goal at a time (in the costmap's odom frame). ``replan`` runs the
global planner (at the planner rate, after costmap updates); ``control`` runs at the controller rate
and returns the velocity command. Both read the latest :class:`~sinav_core.costgrid.CostGrid` they
are given, and take the window's geometry from it. The outcome is SUCCEEDED or ABORTED with a reason (goal in an
obstacle, no path, no progress, timeout); a new goal simply replaces the old one, and the robot
keeps its velocity across the change (no stop-and-go on preemption).

The planning is :mod:`sinav_core.planner.global_planner` (navfn-like Dijkstra), the control
:mod:`sinav_core.planner.local_controller` (DWA with base_local_planner-style critics, go-to-point
for close goals with a free line, turning in place); this module only decides which runs when.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from scipy import ndimage

from sinav_core.costgrid import INSCRIBED, UNKNOWN, CostGrid
from sinav_core.planner.global_planner import GridGraph, Plan
from sinav_core.planner.local_controller import (DwaController, go_to_point, plan_heading_error, rotate_in_place,
                                                 segment_free)
from sinav_core.planner.params import NavParams
from sinav_sim.se2 import wrap_angle

__all__ = ["NavParams", "NavStatus", "Navigator"]


def _check_finite(what: str, values: tuple[float, ...]) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} not finite: {tuple(values)}")


class NavStatus(enum.Enum):
    IDLE = "idle"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"


class Navigator:
    """move_base's state machine for one goal: set_goal, then ``replan`` and ``control`` at their
    rates until the status leaves ACTIVE (``reason`` says why)."""

    def __init__(self, params: NavParams | None = None) -> None:
        self.params = params or NavParams()
        self.graph: GridGraph | None = None     # for the geometry of the last grid planned on
        self.controller = DwaController(self.params)
        self.status = NavStatus.IDLE
        self.reason = ""
        self.goal: tuple[float, float, float] | None = None
        self.plan: Plan | None = None
        self.path_xy = np.zeros((0, 2))

    # --- goals -----------------------------------------------------------------------------------------

    def set_goal(self, x: float, y: float, yaw: float, now: float) -> None:
        """A new goal (odom frame); replaces any current one without stopping the robot."""
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"goal not finite: ({x}, {y}, {yaw})")
        self.goal = (float(x), float(y), float(yaw))
        self.status, self.reason = NavStatus.ACTIVE, ""
        self.plan, self.path_xy = None, np.zeros((0, 2))
        self._goal_time = now
        self._goal_free_time = now
        self._last_plan_time = now
        self._best_remaining = math.inf
        self._progress_time = now
        self.controller.reset()

    def cancel(self) -> None:
        self.goal, self.plan, self.path_xy = None, None, np.zeros((0, 2))
        self.status, self.reason = NavStatus.IDLE, ""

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

    @staticmethod
    def _beyond(grid: CostGrid, distance: float) -> str:
        """For an abort: that the goal lies beyond the costmap window, where nothing is known (the
        window is the navigator's whole map, so "outside the map" is all it can say)."""
        half = grid.shape[0] * grid.resolution / 2
        return f"; the goal is {distance:.1f} m away, outside the {2 * half:.0f} m costmap window" if distance > half else ""

    def _finish(self, status: NavStatus, reason: str) -> None:
        self.status, self.reason = status, reason
        self.plan = None

    # --- planning --------------------------------------------------------------------------------------

    def _goal_cell(self, grid: CostGrid, robot: tuple[float, float, float]) -> tuple[tuple[int, int], bool]:
        """The goal's cell, or for a goal beyond the window the point where the robot->goal line
        leaves the window, pulled ``window_margin`` inside; and whether the goal is beyond it."""
        gx, gy, _ = self.goal
        ox, oy = grid.origin
        size = grid.shape[0]
        lo = self.params.window_margin
        hi = size * grid.resolution - self.params.window_margin
        rx, ry = robot[0] - ox, robot[1] - oy
        dx, dy = gx - ox - rx, gy - oy - ry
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
    def _nearest_passable(grid: CostGrid, cell: tuple[int, int]) -> tuple[int, int]:
        blocked = grid.blocked()
        if not blocked[cell[1], cell[0]] or blocked.all():
            return cell
        _, (rows, cols) = ndimage.distance_transform_edt(blocked, return_indices=True)
        return int(cols[cell[1], cell[0]]), int(rows[cell[1], cell[0]])

    def replan(self, now: float, robot: tuple[float, float, float], grid: CostGrid) -> None:
        """Plan from the robot to the goal on ``grid``; abort per the rules above."""
        if self.status is not NavStatus.ACTIVE:
            return
        _check_finite("robot pose", robot)
        graph = self.prepare(grid)
        if math.hypot(self.goal[0] - robot[0], self.goal[1] - robot[1]) <= self.params.direct_range \
                and segment_free(grid, robot, self.goal):
            return   # go-to-point control needs no plan (see control)
        if not grid.contains(*grid.world_to_cell(robot[0], robot[1])):
            # A costmap from before a jump of the odometry: wait for one around the robot.
            self.plan = None
            if now - self._last_plan_time > self.params.planner_patience:
                self._finish(NavStatus.ABORTED, f"robot outside the costmap window for "
                                                f"{self.params.planner_patience:.1f} s; no plan")
            return
        goal_cell, beyond_window = self._goal_cell(grid, robot)
        if beyond_window:
            # Only an intermediate target: steer to the passable cell nearest to it.
            goal_cell = self._nearest_passable(grid, goal_cell)
        goal_cost = int(grid.costs[goal_cell[1], goal_cell[0]])
        if goal_cost >= INSCRIBED and goal_cost != UNKNOWN:
            # A moving obstacle may only pass over the goal: give it a moment before giving up.
            if now - self._goal_free_time >= self.params.goal_blocked_patience:
                what = "an obstacle" if goal_cost > INSCRIBED else "the inscribed radius of an obstacle"
                self._finish(NavStatus.ABORTED, f"goal in {what} (cost {goal_cost}) for "
                                                f"{self.params.goal_blocked_patience:.1f} s; not reachable")
            self.plan = None
            return
        self._goal_free_time = now
        factor = self.params.planner_downsample
        n = graph.size
        costs = grid.costs.copy()
        costs[costs == UNKNOWN] = 0
        coarse = costs.reshape(n, factor, n, factor).max(axis=(1, 3))
        start_cell = tuple(int(v) // factor for v in grid.world_to_cell(robot[0], robot[1]))
        plan = graph.plan(coarse, start_cell, (goal_cell[0] // factor, goal_cell[1] // factor), grid.origin)
        if plan is None:
            if now - self._last_plan_time > self.params.planner_patience:
                self._finish(NavStatus.ABORTED, f"no path to the goal for {self.params.planner_patience:.1f} s")
            return
        self.plan = plan
        # The route itself may change (a passage turned out closed): progress counts along the new one.
        remaining = plan.cost_to_go(robot[0], robot[1])
        if math.isfinite(remaining) and remaining > self._best_remaining + self.params.route_change:
            self._best_remaining, self._progress_time = remaining, now
        self._last_plan_time = now
        self.path_xy = plan.waypoints()
        self.path_xy[-1] = self.goal[:2]

    # --- control ---------------------------------------------------------------------------------------

    def control(self, now: float, robot: tuple[float, float, float], velocity: tuple[float, float],
                grid: CostGrid) -> tuple[float, float]:
        """The velocity command for this control period on ``grid`` (0, 0 when idle or finished)."""
        p = self.params
        if self.status is not NavStatus.ACTIVE:
            return 0.0, 0.0
        _check_finite("robot pose", robot)
        _check_finite("robot velocity", velocity)
        gx, gy, gyaw = self.goal
        distance = math.hypot(gx - robot[0], gy - robot[1])
        if p.goal_timeout and now - self._goal_time > p.goal_timeout:
            self._finish(NavStatus.ABORTED, f"timeout: goal not reached in {p.goal_timeout:.1f} s")
            return 0.0, 0.0
        if distance <= p.xy_goal_tolerance:
            yaw_error = wrap_angle(gyaw - robot[2])
            if p.yaw_goal_tolerance >= math.pi or abs(yaw_error) <= p.yaw_goal_tolerance:
                self._finish(NavStatus.SUCCEEDED, "goal reached")
                return 0.0, 0.0
            return rotate_in_place(p, yaw_error, velocity)
        # Progress is measured along the plan (cost-to-go), not as the crow flies: going around an
        # obstacle may take the robot away from the goal for a while.
        remaining = self.plan.cost_to_go(robot[0], robot[1]) if self.plan is not None else distance
        if not math.isfinite(remaining):
            remaining = distance
        if remaining < self._best_remaining - 0.05:
            self._best_remaining, self._progress_time = remaining, now
        elif now - self._progress_time > p.progress_timeout:
            self._finish(NavStatus.ABORTED, f"no progress for {p.progress_timeout:.1f} s (blocked){self._beyond(grid, distance)}")
            return 0.0, 0.0
        if distance <= p.direct_range and segment_free(grid, robot, self.goal):
            return go_to_point(p, robot, (gx, gy), velocity, distance)
        if self.plan is None:
            return rotate_in_place(p, 0.0, velocity)
        # Facing away from the plan, every arc looks alike to the critics (the gradient vanishes at
        # the antipode): turn in place towards the plan first, as move_base's planners do.
        heading_error = plan_heading_error(self.path_xy, robot, p.lookahead)
        if abs(heading_error) > p.rotate_to_plan_angle and velocity[0] < 0.15:
            return rotate_in_place(p, heading_error, velocity)
        return self.controller.command(grid, now, robot, velocity, self.plan, (gx, gy), distance)
