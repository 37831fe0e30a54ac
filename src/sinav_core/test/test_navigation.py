"""Planner + controller driving the real simulator in fast mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.planner import NavParams, NavStatus
from sinav_core.stack import NavStack
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.simulator import Simulator


@pytest.fixture
def static_1():
    sim = Simulator("static_1", seed=0)
    sim.reset(pose=(0.0, 0.0, 0.0))
    return NavStack(sim)


def test_reaches_a_goal_behind_an_obstacle(static_1):
    # box_ne stands between the robot and this goal; the straight line would cross it.
    outcome = static_1.navigate((2.2, 2.0, 0.0), timeout=60)
    assert outcome.succeeded, outcome.reason
    assert not outcome.collisions
    x, y, _ = static_1.sim.pose
    assert math.hypot(x - 2.2, y - 2.0) <= static_1.navigator.params.xy_goal_tolerance + 0.02
    assert outcome.path_length > math.hypot(2.2, 2.0)      # went around
    assert outcome.duration < 30


@pytest.mark.parametrize("world, trials", [("static_1", 4), ("static_3", 3)])
def test_random_reachable_goals(world, trials):
    sim = Simulator(world, seed=1)
    stack = NavStack(sim)
    successes = 0
    for trial in range(trials):
        start = sim.reset(seed=100 + trial)
        stack.reset_perception()
        goal = sample_reachable_goal(sim.world, start, sim.rng, min_distance=1.0)
        outcome = stack.navigate(goal, timeout=60)
        assert not outcome.collisions
        successes += outcome.succeeded
    assert successes >= trials - 1


RECOVERIES = "; also after the recovery behaviours (conservative_reset, rotate_recovery, aggressive_reset, rotate_recovery)"


def test_goal_inside_obstacle_is_aborted_quickly_with_reason():
    # The centre of drum_se: unknown at first (only its near surface is seen), then inside the
    # inflation of what the laser sees as the robot approaches.
    sim = Simulator("static_1", seed=0)
    sim.reset(pose=(0.0, 0.0, 0.0))
    stack = NavStack(sim, nav_params=NavParams(recovery_behavior_enabled=False))
    outcome = stack.navigate((1.5, -1.3, 0.0), timeout=60)
    assert outcome.status is NavStatus.ABORTED
    assert outcome.reason.startswith("goal in") and outcome.reason.endswith("not reachable")
    assert outcome.duration <= stack.navigator.params.goal_blocked_patience + 3.0
    assert not outcome.collisions


def test_goal_inside_obstacle_is_aborted_after_the_recovery_behaviours(static_1):
    outcome = static_1.navigate((1.5, -1.3, 0.0), timeout=60)
    assert outcome.status is NavStatus.ABORTED
    assert outcome.reason.startswith("goal in") and outcome.reason.endswith("not reachable" + RECOVERIES)
    # five times the patience and two turns in place
    assert outcome.duration <= 5 * static_1.navigator.params.goal_blocked_patience + 2 * 6.0
    assert not outcome.collisions


def test_unreachable_goal_outside_walls_is_aborted(static_1):
    outcome = static_1.navigate((0.0, 4.6, 0.0), timeout=60)         # beyond the north wall
    assert outcome.status is NavStatus.ABORTED
    assert outcome.reason == f"no path to the goal for {static_1.navigator.params.planner_patience:.1f} s{RECOVERIES}"
    assert not outcome.collisions


def test_a_goal_far_outside_the_map_is_aborted_saying_so(static_1):
    outcome = static_1.navigate((20.0, 0.0, 0.0), timeout=60)        # 16 m beyond the east wall
    assert outcome.status is NavStatus.ABORTED
    assert outcome.reason.startswith("no path to the goal for 2.0 s; the goal is ")
    assert outcome.reason.endswith(" m away, outside the 10 x 10 m costmap planned on")   # no recovery behaviours
    assert outcome.duration < 20.0 and not outcome.collisions


def test_a_far_goal_behind_obstacles_is_reached():
    """7.6 m across the room with obstacles on the straight line: beyond the local window, so only
    the global costmap's plan leads there."""
    sim = Simulator("static_1", seed=0)
    sim.reset(pose=(3.08, -2.47, 1.76))
    stack = NavStack(sim)
    outcome = stack.navigate((-2.17, 3.08, 0.0), timeout=60)
    assert outcome.succeeded, outcome.reason
    assert not outcome.collisions and stack.navigator.recovery_log == []


def test_new_goal_preempts_without_stopping(static_1):
    nav, sim = static_1.navigator, static_1.sim
    nav.set_goal(*static_1.goal_in_odom((-1.8, 0.0, math.pi)), now=sim.time)
    speeds = []
    while sim.time < 3.0:
        static_1.step()
    assert sim.velocity[0] > 0.3
    nav.set_goal(*static_1.goal_in_odom((-1.8, -1.6, math.pi)), now=sim.time)   # new goal mid-way
    for _ in range(50):                                                          # the next second
        static_1.step()
        speeds.append(sim.velocity[0])
    assert min(speeds) > 0.15, "preempting a goal must not make the robot pause"
    while nav.status is NavStatus.ACTIVE and sim.time < 40:
        static_1.step()
    assert nav.status is NavStatus.SUCCEEDED


def test_same_seed_same_navigation():
    def run():
        sim = Simulator("static_2", seed=4)
        outcome = NavStack(sim).navigate((-1.8, 0.3, 0.0), timeout=40)
        return outcome.status, outcome.trajectory
    (a_status, a), (b_status, b) = run(), run()
    assert a_status == b_status and np.array_equal(a, b)
