"""A move_base-like navigator: global plan on the local costmap + a DWA-style local controller.

One :class:`Navigator` holds one goal at a time (in the costmap's odom frame). ``replan`` runs the
global planner (at the planner rate, after costmap updates); ``control`` runs at the controller rate
and returns the velocity command. The outcome is SUCCEEDED or ABORTED with a reason (goal in an
obstacle, no path, no progress, timeout); a new goal simply replaces the old one, and the robot
keeps its velocity across the change (no stop-and-go on preemption).

Local controller (dynamic window, Fox et al. 1997): velocity pairs reachable within one control
period are rolled out for ``sim_time`` seconds; rollouts whose centre line enters inscribed or
lethal cost are discarded; the rest are scored by the navigation function (cost-to-go of the
global planner) at the rollout's end and at a point ``lookahead`` metres ahead of it (rewarding
facing down the gradient), plus the highest obstacle cost met.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from sinav_core.costmap import INSCRIBED, UNKNOWN, Costmap
from sinav_core.planner.global_planner import GridGraph, Plan

__all__ = ["NavParams", "NavStatus", "Navigator"]


class NavStatus(enum.Enum):
    IDLE = "idle"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"


@dataclass(frozen=True)
class NavParams:
    controller_frequency: float = 10.0   # [Hz]
    planner_frequency: float = 5.0       # [Hz]
    xy_goal_tolerance: float = 0.1       # [m]
    yaw_goal_tolerance: float = 0.2      # [rad]; >= pi ignores the goal orientation
    max_vel_x: float = 0.6               # [m/s]
    min_vel_x: float = 0.0               # [m/s] (no reversing by default)
    escape_vel_x: float = 0.15           # [m/s] speed limit while inside the inscribed radius
    creep_after: float = 2.0             # [s] standing still before creeping through inscribed cost
    max_vel_theta: float = 1.5           # [rad/s]
    acc_lim_x: float = 1.0               # [m/s^2] (TIAGo's limit)
    acc_lim_theta: float = 2.09          # [rad/s^2]
    sim_time: float = 1.5                # rollout horizon [s]
    sim_step: float = 0.1                # rollout resolution [s]
    vx_samples: int = 7
    vth_samples: int = 15
    lookahead: float = 0.3               # [m]
    rotate_to_plan_angle: float = 1.2    # [rad] turn in place first when the plan is further off the heading
    direct_range: float = 0.0            # [m] go-to-point control for goals this close with a free line (0: off)
    direct_turn_angle: float = 0.35      # [rad] go-to-point: turn in place first beyond this heading error
    direct_min_vel: float = 0.05         # [m/s] go-to-point: slowest approach speed
    occdist_scale: float = 0.1           # weight of the highest cost met [m per 252 cost]
    cost_factor: float = 3.0             # planner: how much cost lengthens an edge
    planner_downsample: int = 2          # plan on cells this many costmap cells wide (max-pooled costs)
    approach_gain: float = 1.2           # speed limit near the goal: v <= gain x distance
    planner_patience: float = 2.0        # [s] without a path before aborting
    goal_blocked_patience: float = 3.0   # [s] with the goal inside inscribed/lethal cost before aborting
    progress_timeout: float = 8.0        # [s] without 5 cm of progress (along the plan) before aborting
    route_change: float = 0.3            # [m] a plan this much longer than the best so far restarts the progress clock
    goal_timeout: float = 0.0            # [s] per goal, 0 = none
    window_margin: float = 0.15          # goals beyond the window are pulled this far inside [m]


def _wrap(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


class Navigator:
    def __init__(self, costmap: Costmap, params: NavParams | None = None) -> None:
        self.costmap = costmap
        self.params = params or NavParams()
        factor = self.params.planner_downsample
        if costmap.size % factor:
            raise ValueError(f"planner_downsample {factor} does not divide the costmap size {costmap.size}")
        self.graph = GridGraph(costmap.size // factor, costmap.resolution * factor, self.params.cost_factor)
        self._plan_origin = (0.0, 0.0)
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
        self._stuck_since: float | None = None
        self._now = now

    def cancel(self) -> None:
        self.goal, self.plan, self.path_xy = None, None, np.zeros((0, 2))
        self.status, self.reason = NavStatus.IDLE, ""

    def _finish(self, status: NavStatus, reason: str) -> None:
        self.status, self.reason = status, reason
        self.plan = None

    # --- planning --------------------------------------------------------------------------------------

    def _goal_cell(self, robot: tuple[float, float, float]) -> tuple[tuple[int, int], bool]:
        """The goal's cell, or for a goal beyond the window the point where the robot->goal line
        leaves the window, pulled ``window_margin`` inside; and whether the goal is beyond it."""
        gx, gy, _ = self.goal
        ox, oy = self.costmap.origin
        lo = self.params.window_margin
        hi = self.costmap.size * self.costmap.resolution - self.params.window_margin
        rx, ry = robot[0] - ox, robot[1] - oy
        dx, dy = gx - ox - rx, gy - oy - ry
        scale = 1.0
        for p, d in ((rx, dx), (ry, dy)):
            if p + d > hi:
                scale = min(scale, (hi - p) / d)
            elif p + d < lo:
                scale = min(scale, (lo - p) / d)
        col, row = self.costmap.world_to_cell(ox + rx + scale * dx, oy + ry + scale * dy)
        cell = int(np.clip(col, 0, self.costmap.size - 1)), int(np.clip(row, 0, self.costmap.size - 1))
        return cell, scale < 1.0

    def _nearest_passable(self, cell: tuple[int, int]) -> tuple[int, int]:
        costs = self.costmap.costs
        blocked = (costs >= INSCRIBED) & (costs != UNKNOWN)
        if not blocked[cell[1], cell[0]] or blocked.all():
            return cell
        _, (rows, cols) = ndimage.distance_transform_edt(blocked, return_indices=True)
        return int(cols[cell[1], cell[0]]), int(rows[cell[1], cell[0]])

    def replan(self, now: float, robot: tuple[float, float, float]) -> None:
        """Plan from the robot to the goal on the current costmap; abort per the rules above."""
        if self.status is not NavStatus.ACTIVE:
            return
        if math.hypot(self.goal[0] - robot[0], self.goal[1] - robot[1]) <= self.params.direct_range \
                and self._segment_free(robot):
            return   # go-to-point control needs no plan (see _direct)
        goal_cell, beyond_window = self._goal_cell(robot)
        if beyond_window:
            # Only an intermediate target: steer to the passable cell nearest to it.
            goal_cell = self._nearest_passable(goal_cell)
        goal_cost = int(self.costmap.costs[goal_cell[1], goal_cell[0]])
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
        n = self.graph.size
        costs = self.costmap.costs.copy()
        costs[costs == UNKNOWN] = 0
        coarse = costs.reshape(n, factor, n, factor).max(axis=(1, 3))
        start_cell = tuple(int(v) // factor for v in self.costmap.world_to_cell(robot[0], robot[1]))
        plan = self.graph.plan(coarse, start_cell, (goal_cell[0] // factor, goal_cell[1] // factor))
        if plan is None:
            if now - self._last_plan_time > self.params.planner_patience:
                self._finish(NavStatus.ABORTED, f"no path to the goal for {self.params.planner_patience:.1f} s")
            return
        self.plan = plan
        self._plan_origin = self.costmap.origin
        # The route itself may change (a passage turned out closed): progress counts along the new one.
        remaining = float(self.potential_at(np.array([robot[0]]), np.array([robot[1]]))[0])
        if math.isfinite(remaining) and remaining > self._best_remaining + self.params.route_change:
            self._best_remaining, self._progress_time = remaining, now
        self._last_plan_time = now
        self.path_xy = self._plan_origin + (plan.cells + 0.5) * self.graph.resolution
        self.path_xy[-1] = self.goal[:2]

    def potential_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The current plan's cost-to-go [m] at world points, bilinearly interpolated between cell
        centres (so that the critics see progress within a cell); inf outside the planned area."""
        resolution, n = self.graph.resolution, self.graph.size
        u = (np.asarray(x, dtype=float) - self._plan_origin[0]) / resolution - 0.5
        v = (np.asarray(y, dtype=float) - self._plan_origin[1]) / resolution - 0.5
        inside = (u >= -0.5) & (u <= n - 0.5) & (v >= -0.5) & (v <= n - 0.5)
        u, v = np.clip(u, 0.0, n - 1.0), np.clip(v, 0.0, n - 1.0)
        c0, r0 = np.minimum(u.astype(int), n - 2), np.minimum(v.astype(int), n - 2)
        fu, fv = u - c0, v - r0
        grid = self.plan.potential
        value = ((1 - fu) * (1 - fv) * grid[r0, c0] + fu * (1 - fv) * grid[r0, c0 + 1]
                 + (1 - fu) * fv * grid[r0 + 1, c0] + fu * fv * grid[r0 + 1, c0 + 1])
        return np.where(inside, value, np.inf)

    # --- control ---------------------------------------------------------------------------------------

    def control(self, now: float, robot: tuple[float, float, float], velocity: tuple[float, float]) -> tuple[float, float]:
        """The velocity command for this control period (0, 0 when idle or finished)."""
        p = self.params
        if self.status is not NavStatus.ACTIVE:
            return 0.0, 0.0
        self._now = now
        gx, gy, gyaw = self.goal
        distance = math.hypot(gx - robot[0], gy - robot[1])
        if p.goal_timeout and now - self._goal_time > p.goal_timeout:
            self._finish(NavStatus.ABORTED, f"timeout: goal not reached in {p.goal_timeout:.1f} s")
            return 0.0, 0.0
        if distance <= p.xy_goal_tolerance:
            yaw_error = float(_wrap(gyaw - robot[2]))
            if p.yaw_goal_tolerance >= math.pi or abs(yaw_error) <= p.yaw_goal_tolerance:
                self._finish(NavStatus.SUCCEEDED, "goal reached")
                return 0.0, 0.0
            return self._rotate(yaw_error, velocity)
        # Progress is measured along the plan (cost-to-go), not as the crow flies: going around an
        # obstacle may take the robot away from the goal for a while.
        remaining = float(self.potential_at(np.array([robot[0]]), np.array([robot[1]]))[0]) if self.plan else distance
        if not math.isfinite(remaining):
            remaining = distance
        if remaining < self._best_remaining - 0.05:
            self._best_remaining, self._progress_time = remaining, now
        elif now - self._progress_time > p.progress_timeout:
            self._finish(NavStatus.ABORTED, f"no progress for {p.progress_timeout:.1f} s (blocked)")
            return 0.0, 0.0
        if distance <= p.direct_range and self._segment_free(robot):
            return self._direct(robot, velocity, distance)
        if self.plan is None:
            return self._rotate(0.0, velocity)
        # Facing away from the plan, every arc looks alike to the critics (the gradient vanishes at
        # the antipode): turn in place towards the plan first, as move_base's planners do.
        heading_error = self._plan_heading_error(robot)
        if abs(heading_error) > p.rotate_to_plan_angle and velocity[0] < 0.15:
            return self._rotate(heading_error, velocity)
        return self._dwa(robot, velocity, distance)

    def _segment_free(self, robot: tuple[float, float, float]) -> bool:
        """Whether the straight line from the robot to the goal stays below inscribed cost."""
        t = np.linspace(0.0, 1.0, 12)
        costs = self._lookup_costs(robot[0] + t * (self.goal[0] - robot[0]), robot[1] + t * (self.goal[1] - robot[1]))
        return bool(np.all((costs < INSCRIBED) | (costs == UNKNOWN)))

    def _direct(self, robot: tuple[float, float, float], velocity: tuple[float, float],
                distance: float) -> tuple[float, float]:
        """Go-to-point for a close goal with a free straight line (a subgoal): turn to it, then drive
        at a speed proportional to the distance. Sampling rollouts cannot hit a 2 cm tolerance."""
        p, dt = self.params, 1.0 / self.params.controller_frequency
        error = float(_wrap(math.atan2(self.goal[1] - robot[1], self.goal[0] - robot[0]) - robot[2]))
        if abs(error) > p.direct_turn_angle:
            return self._rotate(error, velocity)
        v = min(p.max_vel_x, max(p.direct_min_vel, p.approach_gain * distance))
        v = float(np.clip(v, velocity[0] - p.acc_lim_x * dt, velocity[0] + p.acc_lim_x * dt))
        w = float(np.clip(2.5 * error, -p.max_vel_theta, p.max_vel_theta))
        w = float(np.clip(w, velocity[1] - p.acc_lim_theta * dt, velocity[1] + p.acc_lim_theta * dt))
        return max(v, 0.0), w

    def _plan_heading_error(self, robot: tuple[float, float, float]) -> float:
        """Angle from the robot's heading to the plan point ``lookahead`` metres ahead along the plan."""
        offsets = self.path_xy - np.asarray(robot[:2])
        far = np.flatnonzero(np.hypot(offsets[:, 0], offsets[:, 1]) >= self.params.lookahead)
        target = offsets[far[0]] if far.size else offsets[-1]
        if not np.any(target):
            return 0.0
        return float(_wrap(math.atan2(target[1], target[0]) - robot[2]))

    def _rotate(self, yaw_error: float, velocity: tuple[float, float]) -> tuple[float, float]:
        p, dt = self.params, 1.0 / self.params.controller_frequency
        target = float(np.clip(2.0 * yaw_error, -p.max_vel_theta, p.max_vel_theta))
        w = float(np.clip(target, velocity[1] - p.acc_lim_theta * dt, velocity[1] + p.acc_lim_theta * dt))
        v = max(0.0, velocity[0] - p.acc_lim_x * dt)
        return v, w

    def _dwa(self, robot: tuple[float, float, float], velocity: tuple[float, float], distance: float) -> tuple[float, float]:
        p, dt = self.params, 1.0 / self.params.controller_frequency
        v_cap = min(p.max_vel_x, max(0.1, p.approach_gain * distance))
        start_cost = self.costmap.cost_at(robot[0], robot[1])
        # Inside the inscribed radius already (an obstacle came into view), or boxed in for a while
        # (sensor noise can close a narrow passage's free corridor): creep, accepting inscribed cost.
        escaping = INSCRIBED <= start_cost < UNKNOWN or self._stuck_since is not None and \
            self._now - self._stuck_since > p.creep_after
        if escaping:
            # Already within the inscribed radius (an obstacle came into view): creep out, do not race.
            v_cap = min(v_cap, p.escape_vel_x)
        v_lo = max(p.min_vel_x, velocity[0] - p.acc_lim_x * dt)
        v_hi = min(v_cap, velocity[0] + p.acc_lim_x * dt)
        v_lo = min(v_lo, v_hi)
        w_lo = max(-p.max_vel_theta, velocity[1] - p.acc_lim_theta * dt)
        w_hi = min(p.max_vel_theta, velocity[1] + p.acc_lim_theta * dt)
        vs = np.linspace(v_lo, v_hi, p.vx_samples)
        ws = np.unique(np.concatenate([np.linspace(w_lo, w_hi, p.vth_samples), [np.clip(0.0, w_lo, w_hi)]]))
        v, w = (a.ravel() for a in np.meshgrid(vs, ws))
        steps = int(round(p.sim_time / p.sim_step))
        t = p.sim_step * np.arange(1, steps + 1)
        # Constant (v, w) arcs from the robot pose: S samples x T steps.
        yaw = robot[2] + w[:, None] * t[None]
        small = np.abs(w) < 1e-6
        safe_w = np.where(small, 1.0, w)[:, None]
        x = np.where(small[:, None], robot[0] + v[:, None] * t * math.cos(robot[2]),
                     robot[0] + v[:, None] / safe_w * (np.sin(yaw) - math.sin(robot[2])))
        y = np.where(small[:, None], robot[1] + v[:, None] * t * math.sin(robot[2]),
                     robot[1] - v[:, None] / safe_w * (np.cos(yaw) - math.cos(robot[2])))
        costs = self._lookup_costs(x, y)
        costs[costs == UNKNOWN] = 0
        limit = INSCRIBED if escaping else INSCRIBED - 1
        # A rollout counts up to its first step in inscribed/lethal cost; it is admissible if that
        # leaves the robot room to brake from its speed (plus a margin).
        collide = costs > limit
        safe_steps = np.where(collide.any(axis=1), np.argmax(collide, axis=1), steps)
        needed = np.minimum(np.ceil((v / p.acc_lim_x + 0.3) / p.sim_step), steps).astype(int)
        valid = safe_steps >= needed
        last = np.maximum(safe_steps - 1, 0)
        rows = np.arange(len(v))
        end_x, end_y, end_yaw = x[rows, last], y[rows, last], yaw[rows, last]
        met = np.where(np.arange(steps)[None] < safe_steps[:, None], costs, 0).max(axis=1)
        # Near the goal the look-ahead point would overshoot it: shorten it, and weigh it at half,
        # so that standing short of the goal never ties with reaching it.
        lookahead = min(p.lookahead, distance)
        ahead = self.potential_at(end_x + lookahead * np.cos(end_yaw), end_y + lookahead * np.sin(end_yaw))
        at_end = self.potential_at(end_x, end_y) + 0.5 * np.hypot(end_x - self.goal[0], end_y - self.goal[1])
        score = at_end + 0.5 * ahead + p.occdist_scale * met / 252.0
        score[~valid | ~np.isfinite(score)] = np.inf
        best = int(np.argmin(score))
        if not np.isfinite(score[best]) or v[best] < 0.02 and abs(w[best]) < 0.05:
            if self._stuck_since is None:
                self._stuck_since = self._now
            if not np.isfinite(score[best]):
                # Nothing admissible: brake, and turn towards the plan if we can.
                return self._rotate(0.0, velocity)
        else:
            self._stuck_since = None
        return float(v[best]), float(w[best])

    def _lookup_costs(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        col, row = self.costmap.world_to_cell(x, y)
        inside = self.costmap.in_window(col, row)
        values = np.full(np.shape(x), UNKNOWN, dtype=np.int32)
        values[inside] = self.costmap.costs[row[inside], col[inside]]
        return values
