"""Local control: a dynamic-window controller scored by critics, and go-to-point for close goals.

The dynamic window approach (Fox, Burgard and Thrun 1997), structured like ROS navigation's
base_local_planner: a trajectory generator (:func:`dynamic_window` + :func:`generate_arcs`: velocity
pairs reachable within one control period, rolled out as constant-velocity arcs for ``sim_time``),
an admissibility test against the costmap (:func:`admissible`: the arc counts up to its first
inscribed or lethal step and must leave room to brake), one function per cost term ("critic", as
base_local_planner's ObstacleCostFunction and MapGridCostFunctions), and :func:`select_best`.
Instead of DWA's heading and distance terms the critics read the global planner's navigation
function (:meth:`Plan.potential_at`), as base_local_planner does with its path and goal distance
grids; an arc's critics are evaluated at its end point. :class:`DwaController` adds the two things
that need memory: creeping out of the inscribed radius and noticing that it stands boxed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sinav_core.costgrid import INSCRIBED, UNKNOWN, CostGrid
from sinav_core.planner.global_planner import Plan
from sinav_core.planner.params import NavParams
from sinav_sim.se2 import wrap_angle

if TYPE_CHECKING:
    from sinav_core.planner.moving import MovingObstacleGuard, MovingObstacles

__all__ = ["Arcs", "DwaController", "admissible", "arc_ends", "dynamic_window", "generate_arcs",
           "go_to_point", "goal_distance_cost", "lookahead_cost", "obstacle_cost",
           "plan_heading_error", "potential_cost", "rotate_in_place", "segment_free", "select_best"]

#: The highest cost below inscribed (costmap_2d's scale): the obstacle critic's unit.
_MAX_FREE_COST = float(INSCRIBED - 1)
#: Weights of the look-ahead and goal distance critics relative to the potential at the arc's end [1].
LOOKAHEAD_SCALE = 0.5
GOAL_DISTANCE_SCALE = 0.5
#: [s] a braking arc keeps this much room beyond the stopping time (v / acc_lim_x).
BRAKING_MARGIN = 0.3


@dataclass(frozen=True)
class Arcs:
    """Constant (v, w) rollouts from one pose: S samples x T steps of ``sim_step`` seconds."""

    v: np.ndarray     # (S,) [m/s]
    w: np.ndarray     # (S,) [rad/s]
    x: np.ndarray     # (S, T) [m]
    y: np.ndarray     # (S, T) [m]
    yaw: np.ndarray   # (S, T) [rad]


# --- trajectory generation -------------------------------------------------------------------------


def dynamic_window(params: NavParams, velocity: tuple[float, float], v_cap: float) -> tuple[np.ndarray, np.ndarray]:
    """The (v, w) samples reachable from ``velocity`` within one control period under the
    acceleration limits (Fox et al.'s dynamic window), speeds up to ``v_cap`` (only ``v_cap`` when
    braking to it takes longer: the cap wins); the turn rate nearest to 0 (straight where the window
    allows) is always among them. Flat arrays of equal length."""
    p, dt = params, 1.0 / params.controller_frequency
    v_lo = max(p.min_vel_x, velocity[0] - p.acc_lim_x * dt)
    v_hi = min(v_cap, velocity[0] + p.acc_lim_x * dt)
    v_lo = min(v_lo, v_hi)
    w_lo = max(-p.max_vel_theta, velocity[1] - p.acc_lim_theta * dt)
    w_hi = min(p.max_vel_theta, velocity[1] + p.acc_lim_theta * dt)
    vs = np.linspace(v_lo, v_hi, p.vx_samples)
    ws = np.unique(np.concatenate([np.linspace(w_lo, w_hi, p.vth_samples), [np.clip(0.0, w_lo, w_hi)]]))
    v, w = (a.ravel() for a in np.meshgrid(vs, ws))
    return v, w


def generate_arcs(robot: tuple[float, float, float], v: np.ndarray, w: np.ndarray, sim_time: float,
                  sim_step: float) -> Arcs:
    """The arcs driven at constant (v, w) from ``robot`` for ``sim_time``, sampled every ``sim_step``
    (closed form; straight lines where |w| < 1e-6)."""
    steps = int(round(sim_time / sim_step))
    t = sim_step * np.arange(1, steps + 1)
    yaw = robot[2] + w[:, None] * t[None]
    small = np.abs(w) < 1e-6
    safe_w = np.where(small, 1.0, w)[:, None]
    x = np.where(small[:, None], robot[0] + v[:, None] * t * math.cos(robot[2]),
                 robot[0] + v[:, None] / safe_w * (np.sin(yaw) - math.sin(robot[2])))
    y = np.where(small[:, None], robot[1] + v[:, None] * t * math.sin(robot[2]),
                 robot[1] - v[:, None] / safe_w * (np.cos(yaw) - math.cos(robot[2])))
    return Arcs(v, w, x, y, yaw)


# --- admissibility ---------------------------------------------------------------------------------


def admissible(costs: np.ndarray, v: np.ndarray, limit: int, params: NavParams) -> tuple[np.ndarray, np.ndarray]:
    """For arcs with per-step ``costs`` (S, T) driven at speeds ``v``: how many steps each keeps to
    costs <= ``limit`` before its first step above it (the arc counts up to there), and whether that
    leaves room to brake from ``v`` (plus BRAKING_MARGIN) — Fox et al.'s admissible velocities."""
    steps = costs.shape[1]
    collide = costs > limit
    safe_steps = np.where(collide.any(axis=1), np.argmax(collide, axis=1), steps)
    needed = np.minimum(np.ceil((v / params.acc_lim_x + BRAKING_MARGIN) / params.sim_step), steps).astype(int)
    return safe_steps, safe_steps >= needed


def arc_ends(arcs: Arcs, safe_steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, yaw) of each arc's last step before ``safe_steps`` (its first pose if there is none)."""
    last = np.maximum(safe_steps - 1, 0)
    rows = np.arange(len(arcs.v))
    return arcs.x[rows, last], arcs.y[rows, last], arcs.yaw[rows, last]


# --- critics: each returns its weighted cost per arc, inf rejects ----------------------------------


def obstacle_cost(costs: np.ndarray, safe_steps: np.ndarray, valid: np.ndarray, scale: float) -> np.ndarray:
    """base_local_planner's ObstacleCostFunction: ``scale`` x the highest cost met along the arc's
    counted steps, per 252 (the highest free cost); inf for an arc that is not admissible."""
    met = np.where(np.arange(costs.shape[1])[None] < safe_steps[:, None], costs, 0).max(axis=1)
    return np.where(valid, scale * met / _MAX_FREE_COST, np.inf)


def potential_cost(plan: Plan, end_x: np.ndarray, end_y: np.ndarray) -> np.ndarray:
    """The navigation function at the arc's end: the cost-to-go along the global plan [m] (the
    progress term; base_local_planner's path and goal distance grids play this part)."""
    return plan.potential_at(end_x, end_y)


def goal_distance_cost(end_x: np.ndarray, end_y: np.ndarray, goal: tuple[float, float]) -> np.ndarray:
    """GOAL_DISTANCE_SCALE x the straight-line distance from the arc's end to the goal point: the
    plan's potential only reaches down to the goal's coarse cell, this term to the goal itself."""
    return GOAL_DISTANCE_SCALE * np.hypot(end_x - goal[0], end_y - goal[1])


def lookahead_cost(plan: Plan, end_x: np.ndarray, end_y: np.ndarray, end_yaw: np.ndarray,
                   lookahead: float | np.ndarray) -> np.ndarray:
    """LOOKAHEAD_SCALE x the navigation function ``lookahead`` metres ahead of the arc's end
    (base_local_planner's forward point): rewards ending up facing down the gradient. Weighed at
    half, so that standing short of the goal never ties with reaching it."""
    return LOOKAHEAD_SCALE * plan.potential_at(end_x + lookahead * np.cos(end_yaw), end_y + lookahead * np.sin(end_yaw))


def select_best(score: np.ndarray) -> int | None:
    """The index of the cheapest arc, None if every one is rejected (non-finite score)."""
    score = np.where(np.isfinite(score), score, np.inf)
    best = int(np.argmin(score))
    return best if np.isfinite(score[best]) else None


# --- simple motions --------------------------------------------------------------------------------


def rotate_in_place(params: NavParams, yaw_error: float, velocity: tuple[float, float]) -> tuple[float, float]:
    """Brake within the acceleration limit while turning towards ``yaw_error`` (P-control, gain 2)."""
    p, dt = params, 1.0 / params.controller_frequency
    target = float(np.clip(2.0 * yaw_error, -p.max_vel_theta, p.max_vel_theta))
    w = float(np.clip(target, velocity[1] - p.acc_lim_theta * dt, velocity[1] + p.acc_lim_theta * dt))
    v = max(0.0, velocity[0] - p.acc_lim_x * dt)
    return v, w


def go_to_point(params: NavParams, robot: tuple[float, float, float], goal: tuple[float, float],
                velocity: tuple[float, float], distance: float) -> tuple[float, float]:
    """Go-to-point for a close goal with a free straight line (a subgoal): turn to it, then drive at
    a speed proportional to the ``distance``. Sampled rollouts cannot hit a 2 cm tolerance."""
    p, dt = params, 1.0 / params.controller_frequency
    error = wrap_angle(math.atan2(goal[1] - robot[1], goal[0] - robot[0]) - robot[2])
    if abs(error) > p.direct_turn_angle:
        return rotate_in_place(p, error, velocity)
    v = min(p.max_vel_x, max(p.direct_min_vel, p.approach_gain * distance))
    v = float(np.clip(v, velocity[0] - p.acc_lim_x * dt, velocity[0] + p.acc_lim_x * dt))
    w = float(np.clip(2.5 * error, -p.max_vel_theta, p.max_vel_theta))
    w = float(np.clip(w, velocity[1] - p.acc_lim_theta * dt, velocity[1] + p.acc_lim_theta * dt))
    return max(v, 0.0), w


def segment_free(grid: CostGrid, start: tuple[float, ...], end: tuple[float, ...]) -> bool:
    """Whether the straight line between two points stays below inscribed cost (unknown counts as free)."""
    t = np.linspace(0.0, 1.0, 12)
    costs = grid.costs_at(start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1]))
    return bool(np.all((costs < INSCRIBED) | (costs == UNKNOWN)))


def plan_heading_error(path_xy: np.ndarray, robot: tuple[float, float, float], lookahead: float) -> float:
    """Angle from the robot's heading to the first path point ``lookahead`` metres away (the last
    one if none is); 0 when the robot stands on it."""
    offsets = path_xy - np.asarray(robot[:2])
    far = np.flatnonzero(np.hypot(offsets[:, 0], offsets[:, 1]) >= lookahead)
    target = offsets[far[0]] if far.size else offsets[-1]
    if not np.any(target):
        return 0.0
    return wrap_angle(math.atan2(target[1], target[0]) - robot[2])


# --- the controller --------------------------------------------------------------------------------


class DwaController:
    """The dynamic window controller for one goal at a time (:meth:`reset` on a new goal)."""

    def __init__(self, params: NavParams, guard: MovingObstacleGuard | None = None) -> None:
        self.params = params
        self.guard = guard          # checks arcs against moving obstacles (None: they are not given way to)
        self.stuck_since: float | None = None   # when the best arc last became standing still (or none)
        #: Whether the last command left out arcs the costmap admits because of moving obstacles.
        self.gave_way = False

    def reset(self) -> None:
        self.stuck_since = None
        self.gave_way = False

    def command(self, grid: CostGrid, now: float, robot: tuple[float, float, float], velocity: tuple[float, float],
                plan: Plan, goal: tuple[float, float], distance: float,
                movers: MovingObstacles | None = None) -> tuple[float, float]:
        """The best admissible (v, w) on ``grid`` towards ``goal`` (``distance`` away) along ``plan``;
        with ``movers``, only arcs that keep clear of their predictions (driven, then stood at
        their end until the guard's horizon: the robot waits rather than stops in a person's path)."""
        p = self.params
        v_cap = min(p.max_vel_x, max(0.1, p.approach_gain * distance))
        start_cost = grid.cost_at(robot[0], robot[1])
        # Inside the inscribed radius already (an obstacle came into view), or boxed in for a while
        # (sensor noise can close a narrow passage's free corridor): creep, accepting inscribed cost.
        escaping = INSCRIBED <= start_cost < UNKNOWN or self.stuck_since is not None and \
            now - self.stuck_since > p.creep_after
        if escaping:
            v_cap = min(v_cap, p.escape_vel_x)
        arcs = generate_arcs(robot, *dynamic_window(p, velocity, v_cap), p.sim_time, p.sim_step)
        costs = grid.costs_at(arcs.x, arcs.y)
        costs[costs == UNKNOWN] = 0
        safe_steps, valid = admissible(costs, arcs.v, INSCRIBED if escaping else INSCRIBED - 1, p)
        end_x, end_y, end_yaw = arc_ends(arcs, safe_steps)
        if self.guard is not None and movers is not None:
            counted = np.arange(arcs.x.shape[1])[None] < safe_steps[:, None]
            clear = self.guard.clear_of(now, robot, movers, np.where(counted, arcs.x, end_x[:, None]),
                                        np.where(counted, arcs.y, end_y[:, None]))
            self.gave_way = clear is not None and bool((valid & ~clear).any())
            if clear is not None:
                valid &= clear
        # Near the goal the look-ahead point would overshoot it: shorten it, to each arc end's
        # distance (the robot's distance puts it behind the goal for arcs that get closer, and a
        # goal in an obstacle's inflation, where the potential rises steeply behind it, then looks
        # better stood short of).
        to_goal = np.hypot(end_x - goal[0], end_y - goal[1]) if p.lookahead_to_goal else distance
        lookahead = np.minimum(p.lookahead, to_goal)
        score = (potential_cost(plan, end_x, end_y) + goal_distance_cost(end_x, end_y, goal)
                 + lookahead_cost(plan, end_x, end_y, end_yaw, lookahead)
                 + obstacle_cost(costs, safe_steps, valid, p.occdist_scale))
        best = select_best(score)
        if best is None or arcs.v[best] < 0.02 and abs(arcs.w[best]) < 0.05:
            if self.stuck_since is None:
                self.stuck_since = now
        else:
            self.stuck_since = None
        if best is None:
            # Nothing admissible: brake, and stop turning.
            return rotate_in_place(p, 0.0, velocity)
        return float(arcs.v[best]), float(arcs.w[best])
