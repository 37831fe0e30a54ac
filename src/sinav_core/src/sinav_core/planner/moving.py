"""Giving way to moving obstacles: their constant-velocity predictions, a check of the navigator's
commands against them, and the planning grid without them.

The costmap shows where an obstacle *is*; a person crossing the robot's path, or walking at a
robot that waits, is somewhere else a second later. The tracker (:mod:`sinav_core.tracking`) gives
each moving obstacle a position and a velocity; here they are predicted at constant velocity, as
teb_local_planner predicts costmap_converter's dynamic obstacles (:class:`MovingObstacles`).

- :meth:`MovingObstacleGuard.clear_of` tells which rollouts keep ``moving_obstacle_clearance``
  from every prediction over ``moving_obstacle_horizon``, the robot standing at a rollout's end once
  it is driven. The local controller admits only those arcs: it slows or waits short of a person's
  path instead of stopping in it.
- :meth:`MovingObstacleGuard.filter` checks every command the navigator gives (an arc, a turn in
  place, a recovery rotation, a stop) the same way, held for the controller's ``sim_time``. A clear
  command goes out unchanged, so without moving obstacles nearby the navigation is the plain one.
  Otherwise the guard rolls out target velocities over the whole range (reversing down to
  ``evade_vel_x``) and turn-then-drive escapes, each reached within the acceleration limits, held,
  and stopped by the costmap like the controller's arcs. Of the clear ones it keeps those whose end
  the robot could stand at longest (out of the obstacles' way, not just ahead of them) and takes
  the target nearest the command; when the predictions' spread leaves none clear, it judges without
  it; when still none is clear, it takes the one whose footprint first touches an obstacle's
  predicted outline itself latest (none best: a person faster than the robot reverses walks into
  it however long it keeps the clearance), then the one that keeps the most room: the robot gets
  out of the way of what would run into it. The command
  sent is the rollout's first step towards that target (one ``sim_step``: the control period with
  the default 10 Hz).
- :func:`without_movers` frees the movers' cells for the global planner; :func:`occupied_by_movers`
  gives the cells they will sweep (the shared intelligence's obstacle policy avoids them).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sinav_core.costgrid import FREE, INSCRIBED, UNKNOWN, CostGrid
from sinav_core.planner.local_controller import admissible
from sinav_core.planner.params import NavParams

__all__ = ["MovingObstacleGuard", "MovingObstacles", "occupied_by_movers", "without_movers"]

#: [s] moving obstacles observed longer ago than this are not given way to (the tracker stopped)
STALE_MOVERS = 1.0
#: [s] moving obstacles stamped this far after ``now`` still count (clock granularity), not more
_FUTURE_TOLERANCE = 0.05
#: target speeds and turn rates the guard tries (besides the command itself)
_SPEED_SAMPLES = 9
_TURN_SAMPLES = 11
#: [m] the most a prediction grows by its velocity's uncertainty (``MovingObstacles.spread``)
_LARGEST_SPREAD = 0.3
#: headings (relative to the robot's) the guard tries turning to before driving off [rad]
_ESCAPE_HEADINGS = np.radians([45.0, 90.0, 135.0, 180.0, -45.0, -90.0, -135.0])
#: how many horizons beyond the first an escape's end is checked for how long it stays clear
#: (reversing at 0.2 m/s before a trolley at 0.25 stays clear for 6 s of a 1.3 m gap, not for 9)
_STAND_HORIZONS = 2
#: [s] escapes whose ends stay clear this much less long than the best one's count as long
_STANDING_TIE = 0.5
#: a turn to a heading drives off once this close to it [rad]
_HEADING_TOLERANCE = 0.3


@dataclass(frozen=True)
class MovingObstacles:
    """Moving obstacles at ``time`` in the navigator's (odom) frame, to be predicted at constant
    velocity: each is a rounded rectangle — half extents along ``yaw`` and across it, grown by
    ``radius`` (a circle has half extents 0), and further, ``spread`` [m/s] per second ahead up to
    ``_LARGEST_SPREAD``: its velocity's standard deviation, so that a track whose velocity is in
    doubt (just after a person turned back) is given more room the further ahead it is predicted.
    Arrays of equal length N."""

    time: float
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    yaw: np.ndarray
    half_length: np.ndarray
    half_width: np.ndarray
    radius: np.ndarray
    spread: np.ndarray

    @classmethod
    def none(cls, time: float = 0.0) -> "MovingObstacles":
        empty = np.zeros(0)
        return cls(time, *(empty,) * 9)

    @classmethod
    def of(cls, time: float, rows: list[tuple[float, ...]]) -> "MovingObstacles":
        """From rows (x, y, vx, vy, yaw, half_length, half_width, radius, spread), one per obstacle."""
        columns = np.array(rows, dtype=float).reshape(-1, 9).T
        return cls(time, *columns)

    def __len__(self) -> int:
        return len(self.x)

    def current_at(self, now: float) -> bool:
        """Whether these were observed within STALE_MOVERS before ``now`` (and not after it)."""
        return -_FUTURE_TOLERANCE <= now - self.time <= STALE_MOVERS

    def subset(self, index) -> "MovingObstacles":
        """The obstacles ``index`` (a boolean mask or a slice) selects."""
        return dataclasses.replace(self, **{f.name: getattr(self, f.name)[index]
                                            for f in dataclasses.fields(self) if f.name != "time"})

    def without_spread(self) -> "MovingObstacles":
        """The same predictions, not grown by their velocities' doubt."""
        return dataclasses.replace(self, spread=np.zeros_like(self.spread))

    def distance(self, at: float, t: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """The smallest distance from the points (px, py) [(S, T)] to any obstacle's outline,
        each point at ``at`` + ``t`` [(T,)] seconds and every obstacle moved on to that time
        and grown by its spread (at most 0 inside one)."""
        ahead = (at - self.time) + t                                         # (T,)
        cx = self.x[:, None] + self.vx[:, None] * ahead[None]                # (N, T)
        cy = self.y[:, None] + self.vy[:, None] * ahead[None]
        dx, dy = px[None] - cx[:, None], py[None] - cy[:, None]             # (N, S, T)
        c, s = np.cos(self.yaw)[:, None, None], np.sin(self.yaw)[:, None, None]
        along = np.maximum(np.abs(c * dx + s * dy) - self.half_length[:, None, None], 0.0)
        across = np.maximum(np.abs(c * dy - s * dx) - self.half_width[:, None, None], 0.0)
        spread = np.minimum(self.spread[:, None] * np.maximum(ahead, 0.0)[None], _LARGEST_SPREAD)    # (N, T)
        grown = self.radius[:, None] + spread
        return (np.hypot(along, across) - grown[:, None, :]).min(axis=0)


def without_movers(grid: CostGrid, movers: MovingObstacles, now: float, reach: float) -> CostGrid:
    """``grid`` with the cells within ``reach`` of a moving obstacle's predicted outline at ``now``
    set free: what the global planner plans on. A person in a corridor is a reason to wait (the
    guard's and the controller's job), not to plan a detour around the place they will have left."""
    if not len(movers):
        return grid
    costs = grid.costs.copy()
    costs[occupied_by_movers(grid, movers, now, reach) & (costs != UNKNOWN)] = FREE
    return CostGrid(costs, grid.resolution, grid.origin)


def occupied_by_movers(grid: CostGrid, movers: MovingObstacles, now: float, reach: float,
                       ahead: tuple[float, ...] = (0.0,)) -> np.ndarray:
    """The cells of ``grid`` (rows, cols) within ``reach`` of a moving obstacle's outline predicted
    at any of the times ``now`` + ``ahead`` [s]: with several times, the space it sweeps."""
    rows, cols = grid.shape
    occupied = np.zeros((rows, cols), dtype=bool)
    for i in range(len(movers)):
        one = movers.subset(slice(i, i + 1))
        extent = reach + movers.radius[i] + _LARGEST_SPREAD + math.hypot(movers.half_length[i], movers.half_width[i])
        for t in ahead:
            late = now + t - movers.time
            x, y = movers.x[i] + movers.vx[i] * late, movers.y[i] + movers.vy[i] * late
            (c0, c1), (r0, r1) = grid.world_to_cell(np.array([x - extent, x + extent]),
                                                    np.array([y - extent, y + extent]))
            c0, r0, c1, r1 = max(int(c0), 0), max(int(r0), 0), min(int(c1) + 1, cols), min(int(r1) + 1, rows)
            if c0 >= c1 or r0 >= r1:
                continue
            cx, cy = grid.cell_to_world(*np.meshgrid(np.arange(c0, c1), np.arange(r0, r1)))
            near = one.distance(now + t, np.zeros(1), cx.reshape(-1, 1), cy.reshape(-1, 1)).reshape(cx.shape) <= reach
            occupied[r0:r1, c0:c1] |= near
    return occupied


def _rollouts(robot: tuple[float, float, float], velocity: tuple[float, float], v: np.ndarray, w: np.ndarray,
              heading: np.ndarray, params: NavParams, steps: int) -> tuple[np.ndarray, ...]:
    """Unicycle rollouts (S, steps) from ``velocity`` within the acceleration limits. A sample with
    a NaN ``heading`` drives towards its target velocity (v, w) and holds it; one with a heading
    (relative to the robot's) turns in place to it first, then drives straight at ``v``. Also
    returns the first step's (v, w) of each."""
    p, dt = params, params.sim_step
    x = np.empty((len(v), steps))
    y = np.empty_like(x)
    px, py, yaw = np.full(len(v), robot[0]), np.full(len(v), robot[1]), np.full(len(v), robot[2])
    cur_v, cur_w = np.full(len(v), velocity[0]), np.full(len(v), velocity[1])
    turning = ~np.isnan(heading)
    goal_yaw = robot[2] + np.nan_to_num(heading)
    first_v = first_w = None
    for k in range(steps):
        error = np.arctan2(np.sin(goal_yaw - yaw), np.cos(goal_yaw - yaw))
        want_w = np.where(turning, np.clip(2.5 * error, -p.max_vel_theta, p.max_vel_theta), w)
        want_v = np.where(turning & (np.abs(error) > _HEADING_TOLERANCE), 0.0, v)
        cur_v = np.clip(want_v, cur_v - p.acc_lim_x * dt, cur_v + p.acc_lim_x * dt)
        cur_w = np.clip(want_w, cur_w - p.acc_lim_theta * dt, cur_w + p.acc_lim_theta * dt)
        if k == 0:
            first_v, first_w = cur_v, cur_w
        yaw = yaw + cur_w * dt
        px, py = px + cur_v * dt * np.cos(yaw), py + cur_v * dt * np.sin(yaw)
        x[:, k], y[:, k] = px, py
    return x, y, first_v, first_w


class MovingObstacleGuard:
    """Checks the navigator's commands against predicted moving obstacles (see the module)."""

    def __init__(self, params: NavParams) -> None:
        self.params = params
        self._steps = max(1, int(round(params.moving_obstacle_horizon / params.sim_step)))
        self._held = max(1, min(self._steps, int(round(params.sim_time / params.sim_step))))
        self._t = params.sim_step * np.arange(1, self._steps + 1)
        p = params
        # standing still (and turning in place) among them: waiting is often the way to give way
        speeds = np.union1d(np.linspace(p.evade_vel_x, p.max_vel_x, _SPEED_SAMPLES), [0.0])
        turns = np.linspace(-p.max_vel_theta, p.max_vel_theta, _TURN_SAMPLES)
        v, w = (a.ravel() for a in np.meshgrid(speeds, turns))
        escape_v = np.repeat([p.max_vel_x / 2, p.max_vel_x], len(_ESCAPE_HEADINGS))
        #: (v, w, heading) of each sample: a velocity to hold (heading NaN), or a turn, then straight on
        self._targets = (np.concatenate([v, escape_v]), np.concatenate([w, np.zeros_like(escape_v)]),
                         np.concatenate([np.full(len(v), np.nan), np.tile(_ESCAPE_HEADINGS, 2)]))
        #: Whether the last command checked was replaced (a moving obstacle in its way).
        self.evading = False

    def _relevant(self, now: float, robot: tuple[float, float, float], movers: MovingObstacles) -> MovingObstacles | None:
        """The obstacles that could come within reach over the horizon (None if there are none)."""
        p = self.params
        if not len(movers):
            return None
        ahead = now - movers.time
        cx, cy = movers.x + movers.vx * ahead, movers.y + movers.vy * ahead
        reach = (np.hypot(movers.vx, movers.vy) + p.max_vel_x) * p.moving_obstacle_horizon + p.robot_radius \
            + p.moving_obstacle_clearance + movers.radius + _LARGEST_SPREAD \
            + np.hypot(movers.half_length, movers.half_width)
        near = np.hypot(cx - robot[0], cy - robot[1]) <= reach
        if not near.any():
            return None
        return movers.subset(near)

    @staticmethod
    def _stop_at_costmap(grid: CostGrid, x: np.ndarray, y: np.ndarray, v: np.ndarray, robot: tuple[float, float, float],
                         limit: int, params: NavParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rollouts (at speeds ``v``) with every step from the first one above ``limit`` cost
        on held at the step before (the robot stops short of the obstacle), and whether each
        leaves room to brake (the controller's admissibility)."""
        costs = grid.costs_at(x, y)
        costs[costs == UNKNOWN] = 0
        safe_steps, room = admissible(costs, np.abs(v), limit, params)
        held = np.arange(x.shape[1])[None] >= safe_steps[:, None]
        last = np.maximum(safe_steps - 1, 0)[:, None]
        rows = np.arange(len(x))[:, None]
        stop_x = np.where(safe_steps[:, None] > 0, x[rows, last], robot[0])
        stop_y = np.where(safe_steps[:, None] > 0, y[rows, last], robot[1])
        return np.where(held, stop_x, x), np.where(held, stop_y, y), room

    def clear_of(self, now: float, robot: tuple[float, float, float], movers: MovingObstacles | None,
                 x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
        """For rollouts (S, T) of ``sim_step`` steps after which the robot stands at their last
        point until the horizon: whether each keeps ``moving_obstacle_clearance`` from every
        predicted obstacle. None when no moving obstacle is within reach (all are clear)."""
        movers = None if movers is None else self._relevant(now, robot, movers)
        if movers is None:
            return None
        x, y = x[:, :self._steps], y[:, :self._steps]
        stand = self._steps - x.shape[1]
        x = np.concatenate([x, np.repeat(x[:, -1:], stand, axis=1)], axis=1)
        y = np.concatenate([y, np.repeat(y[:, -1:], stand, axis=1)], axis=1)
        return ~self._touching(movers, now, self._t, x, y).any(axis=1)

    def _touching(self, movers: MovingObstacles, now: float, t: np.ndarray, x: np.ndarray, y: np.ndarray
                  ) -> np.ndarray:
        """For the robot at points (S, T), each at ``now`` + ``t``: whether it comes within
        ``moving_obstacle_clearance`` of a prediction."""
        return movers.distance(now, t, x, y) - self.params.robot_radius < self.params.moving_obstacle_clearance

    def _standing_time(self, now: float, x: np.ndarray, y: np.ndarray, movers: MovingObstacles) -> np.ndarray:
        """For end points (S,) reached at the horizon: how long [s] after it the robot standing
        there keeps ``moving_obstacle_clearance`` from every prediction, checked for
        ``_STAND_HORIZONS`` horizons more (inf: clear all that time), without their spread (the
        clear check's near-term doubt): the longer, the further out of the obstacles' way. Only
        ``movers`` count: the guard's, those within reach over the first horizon."""
        later = self._t[-1] * np.linspace(1.0, 1.0 + _STAND_HORIZONS, 10 * _STAND_HORIZONS + 1)
        px, py = np.repeat(x[:, None], len(later), axis=1), np.repeat(y[:, None], len(later), axis=1)
        touching = self._touching(movers.without_spread(), now, later, px, py)
        first = np.where(touching.any(axis=1), np.argmax(touching, axis=1), len(later))
        return np.append(later, math.inf)[first] - later[0]

    def filter(self, now: float, robot: tuple[float, float, float], velocity: tuple[float, float],
               command: tuple[float, float], grid: CostGrid, movers: MovingObstacles) -> tuple[float, float]:
        """``command`` if it keeps clear of ``movers`` over the horizon, else the evasive command."""
        p = self.params
        movers = self._relevant(now, robot, movers)
        if movers is None:
            self.evading = False
            return command
        v = np.concatenate([[command[0]], self._targets[0]])
        w = np.concatenate([[command[1]], self._targets[1]])
        heading = np.concatenate([[np.nan], self._targets[2]])
        x, y, first_v, first_w = _rollouts(robot, velocity, v, w, heading, p, self._steps)
        # The command is held for the controller's horizon, then the robot stands where it ended
        # (the navigator decides again every period); an evasive target is held all the way.
        x[0, self._held:], y[0, self._held:] = x[0, self._held - 1], y[0, self._held - 1]
        start_cost = grid.cost_at(robot[0], robot[1])
        limit = INSCRIBED if INSCRIBED <= start_cost < UNKNOWN else INSCRIBED - 1
        x, y, admitted = self._stop_at_costmap(grid, x, y, v, robot, limit, p)
        admitted[0] = True                       # the command passed the navigator's own checks
        gap = movers.distance(now, self._t, x, y) - p.robot_radius                       # (S, T)
        touching = gap < p.moving_obstacle_clearance
        clear = ~touching.any(axis=1)
        self.evading = not clear[0]
        if clear[0]:
            return command
        safe = admitted & clear
        if not safe.any():
            # The velocities' doubt (the spread) leaves no way clear: judge by the predictions
            # themselves before merely putting off the contact (reversing at 0.2 m/s before a
            # person who follows, until both stop).
            bare_gap = movers.without_spread().distance(now, self._t, x, y) - p.robot_radius
            safe = admitted & ~(bare_gap < p.moving_obstacle_clearance).any(axis=1)
        if safe.any():
            # The escapes whose ends the robot can stand at longest get it out of the obstacles' way;
            # one that only keeps ahead of an obstacle (reversing at 0.2 m/s before a trolley at 0.25,
            # running along its path) is caught once it stops.
            standing = np.where(safe, self._standing_time(now, x[:, -1], y[:, -1], movers), -1.0)
            lasting = safe & (standing >= standing.max() - _STANDING_TIE)
            # an escape's turn to its heading counts as much as the difference in velocity
            nearness = np.hypot((v - command[0]) / p.max_vel_x, (w - command[1]) / p.max_vel_theta) \
                + np.abs(np.nan_to_num(heading)) / math.pi
            best = int(np.argmin(np.where(lasting, nearness, np.inf)))
        else:
            body = bare_gap < 0.0           # (set above: no way clear with the spread either)
            first_contact = np.where(body.any(axis=1), np.argmax(body, axis=1), self._steps)
            room = gap.min(axis=1)
            order = np.lexsort((-room, -first_contact))        # latest contact first, then the most room
            best = int(next(i for i in order if admitted[i]))
        return float(first_v[best]), float(first_w[best])
