"""Recovery behaviours on hand-made situations: a robot boxed in by (phantom) obstacles at different
distances, each freed by the first behaviour that clears them, in move_base's order; a robot that
makes no progress; the in-place rotation; the parameters that switch them off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costgrid import LETHAL, CostGrid
from sinav_core.costmap import Costmap, CostmapParams
from sinav_core.planner import NavParams, NavStatus, Navigator
from sinav_core.planner.recovery import InPlaceRotation, recovery_behaviours

ROBOT = (4.0, 4.0, 0.0)
GOAL = (8.3, 4.0, 0.0)
ALL = ["conservative_reset", "rotate_recovery", "aggressive_reset", "rotate_recovery"]


class BoxedIn:
    """A robot at ROBOT whose global costmap (10 m at 0.1 m over [-1, 9]^2) has a lethal square
    ring of ``half_width`` round it (None: no ring), with a free local window (2 m round the
    robot); the navigator's resets clear both costmaps round the robot and are recorded."""

    def __init__(self, half_width: float | None, params: NavParams | None = None) -> None:
        self.global_costmap = Costmap(CostmapParams(width_m=10.0, resolution=0.1))
        costs = np.zeros((100, 100), dtype=np.uint8)
        if half_width is not None:
            lo, hi = round((5.0 - half_width) / 0.1), round((5.0 + half_width) / 0.1)
            costs[lo:hi + 1, [lo, hi]] = LETHAL
            costs[[lo, hi], lo:hi + 1] = LETHAL
        self.global_grid = self.global_costmap.restore(CostGrid(costs, 0.1, (-1.0, -1.0)))
        self.local_costmap = Costmap(CostmapParams(width_m=2.0, resolution=0.05))
        self.local_grid = self.local_costmap.restore(CostGrid(np.zeros((40, 40), dtype=np.uint8), 0.05, (3.0, 3.0)))
        self.resets: list[float] = []
        self.nav = Navigator(params or NavParams(), self.clear)

    def clear(self, distance: float) -> None:
        self.resets.append(distance)
        self.global_grid = self.global_costmap.clear_outside(ROBOT[0], ROBOT[1], distance)
        self.local_grid = self.local_costmap.clear_outside(ROBOT[0], ROBOT[1], distance)

    def run(self, robot: tuple[float, float, float], start: float, seconds: float,
            until=lambda nav: False) -> tuple[float, tuple[float, float, float]]:
        """Replan and control every 0.1 s for ``seconds`` (or until ``until(nav)`` or the goal
        ends), turning the robot as commanded but never moving it (it is boxed in); returns
        (time, pose)."""
        nav, t, velocity = self.nav, start, (0.0, 0.0)
        while t < start + seconds and nav.status is NavStatus.ACTIVE and not until(nav):
            nav.replan(t, robot, self.global_grid)
            velocity = nav.control(t, robot, velocity, self.local_grid)
            robot = (robot[0], robot[1], robot[2] + velocity[1] * 0.1)
            t = round(t + 0.1, 6)
        return t, robot


def names(nav: Navigator) -> list[str]:
    return [name for _, name, _ in nav.recovery_log]


def test_move_bases_order_and_the_parameters_that_shorten_it():
    assert [r.name for r in recovery_behaviours(NavParams())] == ALL
    assert [r.reset_distance for r in recovery_behaviours(NavParams())] == [3.0, 0.0, 1.1, 0.0]
    no_rotation = recovery_behaviours(NavParams(clearing_rotation_allowed=False, conservative_reset_dist=2.5))
    assert [(r.name, r.reset_distance) for r in no_rotation] == [("conservative_reset", 2.5), ("aggressive_reset", 1.1)]
    assert recovery_behaviours(NavParams(recovery_behavior_enabled=False)) == ()


def test_a_phantom_wall_far_away_is_cleared_by_the_conservative_reset():
    box = BoxedIn(3.5)
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    t, robot = box.run(ROBOT, 0.0, 10.0, until=lambda nav: nav.plan is not None)
    assert nav.status is NavStatus.ACTIVE and nav.plan is not None
    assert names(nav) == ["conservative_reset"] and resets == [3.0]
    assert nav.recovery_log[0][2] == "no path to the goal for 2.0 s"
    assert 2.0 < t < 2.5                                           # after the planner's patience


def test_a_closer_wall_needs_the_aggressive_reset_after_a_full_turn():
    box = BoxedIn(1.5)
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    t, robot = box.run(ROBOT, 0.0, 30.0, until=lambda nav: nav.plan is not None)
    assert nav.plan is not None
    assert names(nav) == ["conservative_reset", "rotate_recovery", "aggressive_reset"] and resets == [3.0, 1.1]
    assert robot[2] == pytest.approx(2 * math.pi, abs=0.15)        # one full turn in place, then the reset


def test_a_wall_close_by_survives_every_recovery_and_the_goal_is_aborted_with_the_reason():
    box = BoxedIn(0.8)
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    t, _ = box.run(ROBOT, 0.0, 60.0)
    assert nav.status is NavStatus.ABORTED
    assert nav.reason == ("no path to the goal for 2.0 s; also after the recovery behaviours "
                          "(conservative_reset, rotate_recovery, aggressive_reset, rotate_recovery)")
    assert names(nav) == ALL and resets == [3.0, 1.1]
    assert t < 25.0                                                # 5 x 2 s patience + two turns of ~5 s


def test_without_rotations_the_resets_follow_each_other():
    box = BoxedIn(0.8, NavParams(clearing_rotation_allowed=False))
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    box.run(ROBOT, 0.0, 60.0)
    assert names(nav) == ["conservative_reset", "aggressive_reset"] and resets == [3.0, 1.1]
    assert nav.reason.endswith("(conservative_reset, aggressive_reset)")


def test_disabled_recoveries_abort_at_the_first_failure():
    box = BoxedIn(3.5, NavParams(recovery_behavior_enabled=False))
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    box.run(ROBOT, 0.0, 10.0)
    assert (nav.status, nav.reason, resets) == (NavStatus.ABORTED, "no path to the goal for 2.0 s", [])


def test_no_progress_recovers_and_the_sequence_runs_once_per_goal():
    box = BoxedIn(None)
    nav, resets = box.nav, box.resets
    nav.set_goal(*GOAL, now=0.0)
    t, robot = box.run(ROBOT, 0.0, 8.3)                             # a plan, but the robot stays put
    assert nav.status is NavStatus.ACTIVE and names(nav) == ["conservative_reset"] and resets == [3.0]
    assert nav.recovery_log[0][2] == "no progress for 8.0 s (blocked)"
    moved = (ROBOT[0] + 0.2, ROBOT[1], 0.0)                        # the robot moves on towards the goal
    t, _ = box.run(moved, t, 1.0)
    box.run(moved, t, 8.5)                                         # stuck again: the next behaviour
    assert names(nav) == ["conservative_reset", "rotate_recovery"]
    nav.set_goal(*GOAL, now=t)                                     # a new goal starts the sequence over
    assert nav.recovery_log == [] and nav._recovery_index == 0


def test_the_rotation_turns_once_within_the_limits_and_stops():
    params = NavParams()
    rotation = InPlaceRotation(params, yaw=3.0, now=0.0)
    robot, velocity, t, steps = (0.0, 0.0, 3.0), (0.0, 0.0), 0.0, 0
    while (command := rotation.command(t, robot, velocity)) is not None:
        assert command[0] == 0.0 and 0.0 <= command[1] <= params.max_vel_theta
        assert abs(command[1] - velocity[1]) <= params.acc_lim_theta / params.controller_frequency + 1e-9
        velocity = command
        robot = (0.0, 0.0, math.remainder(robot[2] + command[1] * 0.1, 2 * math.pi))
        t += 0.1
        steps += 1
    assert rotation.turned == pytest.approx(2 * math.pi, abs=0.1)
    assert 2 * math.pi / params.max_vel_theta < t < 2 * 2 * math.pi / params.max_vel_theta
