"""The navigator's state machine on a hand-made costmap (no simulator): goals, replanning, the
choice of controller, and every way a goal finishes with its reason."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costgrid import FREE, LETHAL, CostGrid
from sinav_core.planner import NavParams, NavStatus, Navigator

ROBOT = (0.5, 1.0, 0.0)
GOAL = (1.5, 1.0, 0.0)


def window(lethal: tuple[slice, slice] | None = None, free: tuple[slice, slice] | None = None) -> CostGrid:
    """A free 2 m window over [0, 2]^2 (5 cm cells), the (rows, cols) of ``lethal`` blocked, then
    those of ``free`` free again."""
    costs = np.full((40, 40), FREE, dtype=np.uint8)
    for cells, cost in ((lethal, LETHAL), (free, FREE)):
        if cells is not None:
            costs[cells] = cost
    return CostGrid(costs, 0.05, (0.0, 0.0))


GRID = window()
#: The failures themselves, without the recovery behaviours (tested in test_recovery.py).
NO_RECOVERY = NavParams(recovery_behavior_enabled=False)


def test_a_goal_is_planned_and_driven_towards():
    nav = Navigator()
    nav.set_goal(*GOAL, now=0.0)
    assert nav.status is NavStatus.ACTIVE
    nav.replan(0.0, ROBOT, GRID)
    assert nav.plan is not None
    np.testing.assert_allclose(nav.path_xy[-1], GOAL[:2])
    assert nav.plan.cost_to_go(*ROBOT[:2]) == pytest.approx(1.0, abs=0.1)
    v, w = nav.control(0.1, ROBOT, (0.3, 0.0), GRID)
    assert v > 0.3 and abs(w) < 0.1


def test_reaching_the_goal_succeeds_and_stops():
    nav = Navigator()
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    assert nav.control(5.0, (1.45, 1.0, 0.1), (0.1, 0.0), GRID) == (0.0, 0.0)
    assert (nav.status, nav.reason) == (NavStatus.SUCCEEDED, "goal reached")
    assert nav.plan is None
    assert nav.control(5.1, (1.45, 1.0, 0.1), (0.0, 0.0), GRID) == (0.0, 0.0)


def test_at_the_goal_position_it_turns_to_the_goal_yaw():
    nav = Navigator()
    nav.set_goal(1.5, 1.0, math.pi / 2, now=0.0)
    _, w = nav.control(0.0, (1.5, 1.0, 0.0), (0.0, 0.0), GRID)
    assert w > 0.0 and nav.status is NavStatus.ACTIVE


def test_goal_in_an_obstacle_aborts_after_the_patience():
    grid = window(lethal=(slice(18, 22), slice(28, 32)))          # around (1.5, 1.0)
    nav = Navigator(NO_RECOVERY)
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(2.9, ROBOT, grid)
    assert nav.status is NavStatus.ACTIVE and nav.plan is None
    nav.replan(3.0, ROBOT, grid)
    assert nav.status is NavStatus.ABORTED
    assert nav.reason.startswith("goal in an obstacle (cost 254)") and "not reachable" in nav.reason


def test_waiting_on_a_blocked_goal_it_faces_the_goal():
    """The cost on the goal may be a mark left behind the robot, where the laser does not look:
    while it waits, the robot turns to see the goal (here on its left, 90 degrees)."""
    grid = window(lethal=(slice(18, 22), slice(28, 32)))          # around (1.5, 1.0)
    nav = Navigator(NO_RECOVERY)
    nav.set_goal(*GOAL, now=0.0)
    facing_down = (ROBOT[0], ROBOT[1], -math.pi / 2)
    nav.replan(0.0, facing_down, grid)
    assert nav.plan is None and nav.control(0.1, facing_down, (0.0, 0.0), grid)[1] > 0.1
    assert nav.goal_blocked
    nav.replan(0.2, facing_down, GRID)                             # the mark is gone: plan again
    assert not nav.goal_blocked and nav.plan is not None


def test_an_enclosed_goal_aborts_for_want_of_a_path():
    grid = window(lethal=(slice(16, 24), slice(26, 34)), free=(slice(18, 22), slice(28, 32)))  # a ring round (1.5, 1.0)
    nav = Navigator(NO_RECOVERY)
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(1.0, ROBOT, grid)
    assert nav.status is NavStatus.ACTIVE and nav.plan is None
    nav.replan(2.5, ROBOT, grid)
    assert (nav.status, nav.reason) == (NavStatus.ABORTED, "no path to the goal for 2.0 s")


def test_standing_still_aborts_for_want_of_progress():
    nav = Navigator(NO_RECOVERY)
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    nav.control(0.0, ROBOT, (0.0, 0.0), GRID)
    nav.control(8.0, ROBOT, (0.0, 0.0), GRID)
    assert nav.status is NavStatus.ACTIVE
    assert nav.control(8.1, ROBOT, (0.0, 0.0), GRID) == (0.0, 0.0)
    assert (nav.status, nav.reason) == (NavStatus.ABORTED, "no progress for 8.0 s (blocked)")


def test_goal_timeout_aborts():
    nav = Navigator(NavParams(goal_timeout=5.0))
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    nav.control(5.1, ROBOT, (0.0, 0.0), GRID)
    assert (nav.status, nav.reason) == (NavStatus.ABORTED, "timeout: goal not reached in 5.0 s")


def test_a_close_goal_with_a_free_line_needs_no_plan():
    nav = Navigator(NavParams(direct_range=0.45))
    nav.set_goal(0.8, 1.0, 0.0, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    assert nav.plan is None
    v, _ = nav.control(0.1, ROBOT, (0.2, 0.0), GRID)
    assert v > 0.2                                                # go-to-point, not the turn-in-place fallback


def test_facing_away_from_the_plan_turns_in_place_first():
    nav = Navigator()
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, (0.5, 1.0, math.pi), GRID)
    v, w = nav.control(0.1, (0.5, 1.0, math.pi), (0.0, 0.0), GRID)
    assert v == 0.0 and abs(w) > 0.0


def test_cancel_and_a_new_goal():
    nav = Navigator()
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    nav.set_goal(1.5, 1.5, 0.0, now=1.0)                          # replaces the goal, plan pending
    assert nav.goal == (1.5, 1.5, 0.0) and nav.plan is None and nav.status is NavStatus.ACTIVE
    nav.cancel()
    assert (nav.status, nav.goal, nav.plan, len(nav.path_xy)) == (NavStatus.IDLE, None, None, 0)
    assert nav.control(2.0, ROBOT, (0.3, 0.0), GRID) == (0.0, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        nav.set_goal(math.nan, 0.0, 0.0, now=3.0)


def test_the_geometry_comes_from_each_grid():
    nav = Navigator()
    nav.set_goal(*GOAL, now=0.0)
    nav.replan(0.0, ROBOT, GRID)
    assert (nav.planner.graph.size, nav.planner.graph.resolution) == (20, 0.1)
    wide = CostGrid(np.zeros((60, 60), dtype=np.uint8), 0.1, (-2.0, -2.0))     # 6 m at 0.1 m, elsewhere
    nav.replan(0.1, ROBOT, wide)
    assert (nav.planner.graph.size, nav.planner.graph.resolution) == (30, 0.2)
    np.testing.assert_allclose(nav.plan.origin, (-2.0, -2.0))
    np.testing.assert_allclose(nav.path_xy[-1], GOAL[:2])
    for bad in (np.zeros((40, 20)), np.zeros((41, 41))):
        with pytest.raises(ValueError, match="square window whose size planner_downsample 2 divides"):
            nav.planner.prepare(CostGrid(bad.astype(np.uint8), 0.05, (0.0, 0.0)))


def test_reconfigure_keeps_the_goal_and_goes_on_after_the_recovery_behaviours_tried():
    import dataclasses

    from sinav_core.planner import NavParams, Navigator
    from sinav_core.planner.recovery import AGGRESSIVE_RESET, CONSERVATIVE_RESET, ROTATE_RECOVERY

    navigator = Navigator(NavParams())
    navigator.set_goal(1.0, 0.0, 0.0, now=0.0)
    navigator.recovery_log = [(1.0, CONSERVATIVE_RESET, "no path"), (2.0, ROTATE_RECOVERY, "no path")]
    navigator._recovery_index = 2
    navigator.controller.stuck_since = 1.5
    navigator.reconfigure(dataclasses.replace(navigator.params, clearing_rotation_allowed=False, max_vel_x=0.3))
    assert navigator.goal == (1.0, 0.0, 0.0) and navigator.controller.params.max_vel_x == 0.3
    assert navigator.controller.stuck_since == 1.5
    assert navigator.recoveries[navigator._recovery_index].name == AGGRESSIVE_RESET   # not the reset again
    with pytest.raises(ValueError, match="'global_planning' cannot be changed"):
        navigator.reconfigure(dataclasses.replace(navigator.params, global_planning=False))
