"""A move_base-like navigator: a state machine over the global planner and the local controller.

One :class:`Navigator` holds one goal at a time (in the costmaps' odom frame). ``replan`` runs the
global planner on the grid it is given — the global costmap's (the local window's when there is
none) — at the planner rate, after costmap updates; ``control`` runs at the controller rate and
returns the velocity command, checked against the local costmap's grid it is given and following
the global plan's navigation function. Both take the geometry from the
:class:`~sinav_core.costgrid.CostGrid`. A failure
(goal in an obstacle, no path, no progress) runs move_base's recovery behaviours
(:mod:`sinav_core.planner.recovery`) before the goal is ABORTED with the reason; waiting for a
tracked moving obstacle (one standing on the goal, or one the robot gives way to) is none; the other
outcomes are SUCCEEDED and ABORTED on a timeout. A new goal simply replaces the old one, and the
robot keeps its velocity across the change (no stop-and-go on preemption).

The planning is :mod:`sinav_core.planner.global_planner` (navfn-like Dijkstra), the control
:mod:`sinav_core.planner.local_controller` (DWA with base_local_planner-style critics, go-to-point
for close goals with a free line, turning in place); this module only decides which runs when.
"""

from __future__ import annotations

import enum
import math

from collections import Counter
from collections.abc import Callable

import numpy as np

from sinav_core.costgrid import INSCRIBED, CostGrid
from sinav_core.planner.global_planner import BLOCKED, NO_PATH, OUTSIDE, CostmapPlanner, Plan
from sinav_core.planner.local_controller import (DwaController, go_to_point, plan_heading_error, rotate_in_place,
                                                 segment_free)
from sinav_core.planner.moving import MovingObstacleGuard, MovingObstacles, without_movers
from sinav_core.planner.params import NavParams
from sinav_core.planner.recovery import ROTATE_RECOVERY, InPlaceRotation, recovery_behaviours
from sinav_sim.se2 import wrap_angle

__all__ = ["NavParams", "NavStatus", "Navigator"]


def _check_finite(what: str, values: tuple[float, ...]) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} not finite: {tuple(values)}")


#: [m] the global planner plans through moving obstacles: the cells within the robot's radius and
#: this of one's outline are free for it (planner.moving.without_movers)
MOVER_PLANNING_MARGIN = 0.15


#: [m] a tracked moving obstacle this near the robot's footprint at the goal is why the goal is
#: blocked (its tracked outline can be smaller than the costmap's): the navigator waits for it
MOVER_BLOCKING_REACH = 0.3


class NavStatus(enum.Enum):
    IDLE = "idle"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"


class Navigator:
    """move_base's state machine for one goal: set_goal, then ``replan`` and ``control`` at their
    rates until the status leaves ACTIVE (``reason`` says why).

    ``clear_costmaps(distance)`` is how the reset recovery behaviours ask the owner of the costmaps
    to clear the obstacles farther than ``distance`` from the robot (without it they only wait
    another patience period)."""

    def __init__(self, params: NavParams | None = None, clear_costmaps: Callable[[float], None] | None = None) -> None:
        self._use(params or NavParams())
        self.clear_costmaps = clear_costmaps
        self.status = NavStatus.IDLE
        self.reason = ""
        self.goal: tuple[float, float, float] | None = None
        self.plan: Plan | None = None
        self.path_xy = np.zeros((0, 2))
        self.goal_blocked = False     # the last plan failed on the goal's cost
        #: The recovery behaviours run for the current goal: (time, name, the failure that caused it).
        self.recovery_log: list[tuple[float, str, str]] = []
        self._recovery_index = 0      # the next recovery behaviour to try
        self._rotation: InPlaceRotation | None = None
        self._plan_grid: CostGrid | None = None   # the last grid planned on
        #: The tracked moving obstacles (odom frame) the navigator gives way to; None: none known.
        self.movers: MovingObstacles | None = None

    def reconfigure(self, params: NavParams) -> None:
        """Other parameters from the next cycle on (dynamic_reconfigure), the goal kept: the
        planner, controller and recovery behaviours are made again from them, the controller's
        standing-still clock carried over, and the goal's recovery sequence goes on after the
        behaviours already tried. ``global_planning`` and ``moving_obstacles`` decide what the
        owner subscribes to: they cannot change."""
        for name in ("global_planning", "moving_obstacles"):
            if getattr(params, name) != getattr(self.params, name):
                raise ValueError(f"parameter '{name}' cannot be changed while running")
        stuck_since = self.controller.stuck_since
        self._use(params)
        self.controller.stuck_since = stuck_since
        tried = Counter(name for _, name, _ in self.recovery_log)
        self._recovery_index = 0
        for behaviour in self.recoveries:
            if not tried[behaviour.name]:
                break
            tried[behaviour.name] -= 1
            self._recovery_index += 1

    def _use(self, params: NavParams) -> None:
        self.params = params
        self.planner = CostmapPlanner(params)
        self.guard = MovingObstacleGuard(params)
        self.controller = DwaController(params, self.guard)
        self.recoveries = recovery_behaviours(params)

    def observe_moving_obstacles(self, movers: MovingObstacles | None) -> None:
        """The tracker's latest moving obstacles (ignored unless ``moving_obstacles`` is on)."""
        self.movers = movers if self.params.moving_obstacles else None

    def _fresh_movers(self, now: float) -> MovingObstacles | None:
        """The moving obstacles, if they are current at ``now`` (MovingObstacles.current_at)."""
        return self.movers if self.movers is not None and self.movers.current_at(now) else None

    def set_goal(self, x: float, y: float, yaw: float, now: float) -> None:
        """A new goal (odom frame); replaces any current one without stopping the robot."""
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"goal not finite: ({x}, {y}, {yaw})")
        self.goal = (float(x), float(y), float(yaw))
        self.status, self.reason = NavStatus.ACTIVE, ""
        self.plan, self.path_xy = None, np.zeros((0, 2))
        self.goal_blocked = False
        self._goal_time = now
        self._recovery_index, self.recovery_log, self._rotation, self._plan_grid = 0, [], None, None
        self._restart_clocks(now, math.inf)
        self.controller.reset()

    def cancel(self) -> None:
        self.goal, self.plan, self.path_xy = None, None, np.zeros((0, 2))
        self.status, self.reason = NavStatus.IDLE, ""
        self._rotation = None

    def _restart_clocks(self, now: float, remaining: float) -> None:
        """Each failure gets its full patience from ``now``; progress counts from ``remaining``."""
        self._goal_free_time = self._last_plan_time = self._progress_time = now
        self._best_remaining = remaining

    def _mover_at(self, now: float, movers: MovingObstacles, point: tuple[float, float]) -> bool:
        """Whether a moving obstacle's outline is within ``MOVER_BLOCKING_REACH`` of the robot's
        footprint at ``point`` now: what makes the costmap's cost there."""
        if not len(movers):
            return False
        gap = movers.distance(now, np.zeros(1), np.array([[point[0]]]), np.array([[point[1]]]))
        return float(gap[0, 0]) <= self.params.robot_radius + MOVER_BLOCKING_REACH

    @staticmethod
    def _outside(grid: CostGrid, distance: float) -> str:
        """For an abort: that the goal lies beyond the map planned on, where nothing is known."""
        width = grid.shape[0] * grid.resolution
        return f"; the goal is {distance:.1f} m away, outside the {width:.0f} x {width:.0f} m costmap planned on"

    def _finish(self, status: NavStatus, reason: str) -> None:
        self.status, self.reason = status, reason
        self.plan, self._rotation = None, None

    def _remaining(self, robot: tuple[float, float, float]) -> float:
        """How far the robot still has to go: along the plan (cost-to-go) when there is one, else
        as the crow flies. Going around an obstacle may take the robot away from the goal for a while."""
        distance = math.hypot(self.goal[0] - robot[0], self.goal[1] - robot[1])
        remaining = self.plan.cost_to_go(robot[0], robot[1]) if self.plan is not None else distance
        return remaining if math.isfinite(remaining) else distance

    def _fail(self, now: float, robot: tuple[float, float, float], reason: str) -> None:
        """A failure: the next recovery behaviour, or ABORTED once none is left. A goal outside
        the map planned on gets none: clearing obstacles cannot tell whether it can be reached,
        it only sends the robot exploring again."""
        if self._rotation is not None:
            return   # failures during a rotation recovery do not count; the clocks restart after it
        distance = math.hypot(self.goal[0] - robot[0], self.goal[1] - robot[1])
        grid = self._plan_grid
        outside = grid is not None and self.planner.goal_cell(grid, robot[:2], self.goal[:2])[1]
        if outside or self._recovery_index == len(self.recoveries):
            tried = ", ".join(r.name for r in self.recoveries[:self._recovery_index])
            after = f"; also after the recovery behaviours ({tried})" if tried else ""
            self._finish(NavStatus.ABORTED, f"{reason}{self._outside(grid, distance) if outside else ''}{after}")
            return
        recovery = self.recoveries[self._recovery_index]
        self._recovery_index += 1
        self.recovery_log.append((now, recovery.name, reason))
        if recovery.name == ROTATE_RECOVERY:
            self._rotation = InPlaceRotation(self.params, robot[2], now)
        elif self.clear_costmaps is not None:
            self.clear_costmaps(recovery.reset_distance)
        self._restart_clocks(now, self._remaining(robot))

    # --- planning --------------------------------------------------------------------------------------

    def replan(self, now: float, robot: tuple[float, float, float], grid: CostGrid) -> None:
        """Plan from the robot to the goal on ``grid``; fail per the rules above."""
        if self.status is not NavStatus.ACTIVE:
            return
        _check_finite("robot pose", robot)
        self.goal_blocked = False
        movers = self._fresh_movers(now)
        if movers is not None:
            grid = without_movers(grid, movers, now, self.params.robot_radius + MOVER_PLANNING_MARGIN)
        self.planner.prepare(grid)
        if math.hypot(self.goal[0] - robot[0], self.goal[1] - robot[1]) <= self.params.direct_range \
                and segment_free(grid, robot, self.goal):
            return   # go-to-point control needs no plan (see control)
        self._plan_grid = grid
        attempt = self.planner.plan(grid, robot[:2], self.goal[:2])
        if attempt.failure == OUTSIDE:
            # A costmap from before a jump of the odometry: wait for one around the robot.
            self.plan = None
            if now - self._last_plan_time > self.params.planner_patience:
                self._finish(NavStatus.ABORTED, f"robot outside the costmap window for "
                                                f"{self.params.planner_patience:.1f} s; no plan")
            return
        if attempt.failure == BLOCKED:
            self.goal_blocked = True
            # A moving obstacle may only pass over the goal: give it a moment before giving up,
            # and wait as long as a tracked one stands there (it is not the map's obstacle).
            self.plan = None
            if movers is not None and self._mover_at(now, movers, self.goal[:2]):
                self._goal_free_time = now
            elif now - self._goal_free_time >= self.params.goal_blocked_patience:
                what = "an obstacle" if attempt.goal_cost > INSCRIBED else "the inscribed radius of an obstacle"
                self._fail(now, robot, f"goal in {what} (cost {attempt.goal_cost}) for "
                                       f"{self.params.goal_blocked_patience:.1f} s; not reachable")
            return
        self._goal_free_time = now
        if attempt.failure == NO_PATH:
            if now - self._last_plan_time > self.params.planner_patience:
                self._fail(now, robot, f"no path to the goal for {self.params.planner_patience:.1f} s")
            return
        plan = attempt.plan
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
        """The velocity command for this control period on ``grid`` (0, 0 when idle or finished),
        giving way to the moving obstacles last observed (when ``moving_obstacles`` is on)."""
        if self.status is not NavStatus.ACTIVE:
            return 0.0, 0.0
        _check_finite("robot pose", robot)
        _check_finite("robot velocity", velocity)
        movers = self._fresh_movers(now)
        command = self._command(now, robot, velocity, grid, movers)
        if movers is None or self.status is not NavStatus.ACTIVE:
            return command
        return self.guard.filter(now, robot, velocity, command, grid, movers)

    def _command(self, now: float, robot: tuple[float, float, float], velocity: tuple[float, float],
                 grid: CostGrid, movers: MovingObstacles | None) -> tuple[float, float]:
        """The navigation's own command (see control)."""
        p = self.params
        gx, gy, gyaw = self.goal
        distance = math.hypot(gx - robot[0], gy - robot[1])
        if p.goal_timeout and now - self._goal_time > p.goal_timeout:
            self._finish(NavStatus.ABORTED, f"timeout: goal not reached in {p.goal_timeout:.1f} s")
            return 0.0, 0.0
        if self._rotation is not None:
            command = self._rotation.command(now, robot, velocity)
            if command is not None:
                return command
            self._rotation = None
            self._restart_clocks(now, self._remaining(robot))
        if distance <= p.xy_goal_tolerance:
            yaw_error = wrap_angle(gyaw - robot[2])
            if p.yaw_goal_tolerance >= math.pi or abs(yaw_error) <= p.yaw_goal_tolerance:
                self._finish(NavStatus.SUCCEEDED, "goal reached")
                return 0.0, 0.0
            return rotate_in_place(p, yaw_error, velocity)
        remaining = self._remaining(robot)
        if remaining < self._best_remaining - 0.05:
            self._best_remaining, self._progress_time = remaining, now
        elif movers is not None and (self.guard.evading or self.controller.gave_way):
            self._progress_time = now    # waiting for a moving obstacle is not being blocked
        elif now - self._progress_time > p.progress_timeout:
            self._fail(now, robot, f"no progress for {p.progress_timeout:.1f} s (blocked)")
            return (0.0, 0.0) if self.status is not NavStatus.ACTIVE else rotate_in_place(p, 0.0, velocity)
        if distance <= p.direct_range and segment_free(grid, robot, self.goal):
            return go_to_point(p, robot, (gx, gy), velocity, distance)
        if self.plan is None:
            # The cost on a blocked goal may be the mark of something that has moved on where the
            # laser does not look (behind the robot): face the goal while waiting, so that the scan
            # clears the mark or shows what is there.
            turn = wrap_angle(math.atan2(gy - robot[1], gx - robot[0]) - robot[2]) if self.goal_blocked else 0.0
            return rotate_in_place(p, turn, velocity)
        # Facing away from the plan, every arc looks alike to the critics (the gradient vanishes at
        # the antipode): turn in place towards the plan first, as move_base's planners do.
        heading_error = plan_heading_error(self.path_xy, robot, p.lookahead)
        if abs(heading_error) > p.rotate_to_plan_angle and velocity[0] < 0.15:
            return rotate_in_place(p, heading_error, velocity)
        return self.controller.command(grid, now, robot, velocity, self.plan, (gx, gy), distance, movers)
