"""The local controller's parts on small hand-made costmaps: trajectory generation, admissibility,
each critic, the selection, go-to-point and the DWA controller as a whole."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costgrid import FREE, INSCRIBED, LETHAL, UNKNOWN, CostGrid
from sinav_core.planner import GridGraph, NavParams, Plan
from sinav_core.planner.local_controller import (
    DwaController, admissible, arc_ends, dynamic_window, generate_arcs, go_to_point, goal_distance_cost,
    lookahead_cost, obstacle_cost, plan_heading_error, potential_cost, rotate_in_place, segment_free,
    select_best)

PARAMS = NavParams()
RESOLUTION = 0.05


def costmap(*boxes: tuple[float, float, float, float, int], width_m: float = 2.0) -> CostGrid:
    """A window over [0, width_m]^2, free but for the cells whose centres lie in a box
    (x0, x1, y0, y1, cost) [m] (world), which get its cost (later boxes over earlier ones)."""
    n = int(round(width_m / RESOLUTION))
    costs = np.full((n, n), FREE, dtype=np.uint8)
    centres = (np.arange(n) + 0.5) * RESOLUTION
    for x0, x1, y0, y1, cost in boxes:
        costs[np.ix_((centres >= y0) & (centres < y1), (centres >= x0) & (centres < x1))] = cost
    return CostGrid(costs, RESOLUTION, (0.0, 0.0))


def free_plan(grid: CostGrid, goal: tuple[float, float], start: tuple[float, float] = (0.3, 1.0)) -> Plan:
    graph = GridGraph(grid.shape[0], RESOLUTION)
    start_cell = tuple(int(v) for v in grid.world_to_cell(*start))
    goal_cell = tuple(int(v) for v in grid.world_to_cell(*goal))
    plan = graph.plan(grid.costs.astype(np.int32), start_cell, goal_cell, grid.origin)
    assert plan is not None
    return plan


def arcs_and_costs(grid: CostGrid, robot, v, w, limit: int = INSCRIBED - 1):
    arcs = generate_arcs(robot, np.asarray(v, dtype=float), np.asarray(w, dtype=float), PARAMS.sim_time,
                         PARAMS.sim_step)
    costs = grid.costs_at(arcs.x, arcs.y)
    costs[costs == UNKNOWN] = 0
    safe_steps, valid = admissible(costs, arcs.v, limit, PARAMS)
    return arcs, costs, safe_steps, valid


# --- trajectory generation -------------------------------------------------------------------------


def test_dynamic_window_stays_within_the_acceleration_limits_and_keeps_straight():
    dt = 1.0 / PARAMS.controller_frequency
    v, w = dynamic_window(PARAMS, (0.3, 0.1), v_cap=PARAMS.max_vel_x)
    assert v.shape == w.shape
    assert v.min() == pytest.approx(0.3 - PARAMS.acc_lim_x * dt) and v.max() == pytest.approx(0.3 + PARAMS.acc_lim_x * dt)
    assert w.min() == pytest.approx(0.1 - PARAMS.acc_lim_theta * dt)
    assert w.max() == pytest.approx(0.1 + PARAMS.acc_lim_theta * dt)
    assert np.any(w == 0.0)                              # driving straight is a candidate
    _, w = dynamic_window(PARAMS, (0.3, 1.0), v_cap=PARAMS.max_vel_x)
    assert w.min() == pytest.approx(1.0 - PARAMS.acc_lim_theta * dt)   # out of reach: the nearest turn rate
    v, _ = dynamic_window(PARAMS, (0.3, 0.0), v_cap=0.1)
    np.testing.assert_array_equal(v, 0.1)                # the cap wins over the deceleration limit


def test_generate_arcs_straight_and_circular():
    arcs = generate_arcs((1.0, 2.0, math.pi / 2), np.array([0.5, 0.4]), np.array([0.0, 0.8]), 1.0, 0.1)
    assert arcs.x.shape == (2, 10)
    np.testing.assert_allclose(arcs.x[0], 1.0, atol=1e-12)
    np.testing.assert_allclose(arcs.y[0], 2.0 + 0.5 * 0.1 * np.arange(1, 11))
    # The turning arc stays on its circle of radius v / w, centred to the left of the start heading.
    radius = 0.4 / 0.8
    np.testing.assert_allclose(np.hypot(arcs.x[1] - (1.0 - radius), arcs.y[1] - 2.0), radius)
    np.testing.assert_allclose(arcs.yaw[1], math.pi / 2 + 0.8 * 0.1 * np.arange(1, 11))


# --- admissibility ---------------------------------------------------------------------------------


def test_costs_at_outside_the_window_are_unknown():
    grid = costmap((1.0, 1.05, 1.0, 1.05, 77))
    np.testing.assert_array_equal(grid.costs_at(np.array([1.02, -0.1, 5.0]), np.array([1.02, 1.0, 1.0])),
                                  [77, UNKNOWN, UNKNOWN])


def test_admissible_counts_up_to_the_first_cost_above_the_limit():
    costs = np.zeros((3, 15), dtype=np.int32)
    costs[0, 12] = LETHAL                                # far: room to brake from 0.5 m/s
    costs[1, 4] = LETHAL                                 # near: no room
    costs[2, 4] = INSCRIBED                              # inscribed: only when escaping
    v = np.full(3, 0.5)
    safe_steps, valid = admissible(costs, v, INSCRIBED - 1, PARAMS)
    np.testing.assert_array_equal(safe_steps, [12, 4, 4])
    np.testing.assert_array_equal(valid, [True, False, False])
    safe_steps, valid = admissible(costs, np.full(3, 0.0), INSCRIBED, PARAMS)
    np.testing.assert_array_equal(safe_steps, [12, 4, 15])
    assert valid.all()                                   # standing still needs only the margin


def test_arc_ends_is_the_last_counted_step():
    arcs = generate_arcs((0.0, 0.0, 0.0), np.array([1.0, 1.0]), np.array([0.0, 0.0]), 1.0, 0.1)
    x, _, _ = arc_ends(arcs, np.array([10, 0]))
    assert x == pytest.approx([1.0, 0.1])                # a blocked first step: the first pose


# --- critics ---------------------------------------------------------------------------------------


def test_obstacle_critic_rejects_an_arc_into_lethal_cost():
    grid = costmap((0.6, 0.7, 0.0, 2.0, LETHAL))         # a wall across x = 0.6 .. 0.7
    robot = (0.25, 1.0, 0.0)
    arcs, costs, safe_steps, valid = arcs_and_costs(grid, robot, [0.5, 0.5], [0.0, 1.5])
    cost = obstacle_cost(costs, safe_steps, valid, PARAMS.occdist_scale)
    assert cost[0] == np.inf                             # straight into the wall, too fast to stop
    assert np.isfinite(cost[1])                          # turning away from it


def test_obstacle_critic_scores_an_arc_nearer_an_obstacle_higher():
    grid = costmap((0.0, 2.0, 1.8, 2.0, LETHAL),          # a wall along the top, its inflation below it
                   (0.0, 2.0, 1.5, 1.8, 200), (0.0, 2.0, 1.1, 1.5, 20))
    costs_by_lane = []
    for y in (1.6, 1.2):                                 # two parallel lanes, 0.2 and 0.6 m from the wall
        _, costs, safe_steps, valid = arcs_and_costs(grid, (0.2, y, 0.0), [0.3], [0.0])
        costs_by_lane.append(obstacle_cost(costs, safe_steps, valid, PARAMS.occdist_scale)[0])
    near, far = costs_by_lane
    assert near > far
    assert near == pytest.approx(PARAMS.occdist_scale * 200 / 252)
    assert far == pytest.approx(PARAMS.occdist_scale * 20 / 252)


def test_obstacle_critic_ignores_cost_beyond_the_counted_steps():
    costs = np.array([[10, 30, LETHAL, 250]], dtype=np.int32)
    cost = obstacle_cost(costs, np.array([2]), np.array([True]), 1.0)
    assert cost[0] == pytest.approx(30 / 252)


def test_potential_critic_prefers_the_arc_ending_nearer_the_goal():
    grid = costmap()
    plan = free_plan(grid, goal=(1.7, 1.0))
    robot = (0.3, 1.0, 0.0)
    arcs, _, safe_steps, _ = arcs_and_costs(grid, robot, [0.4, 0.4, 0.1], [0.0, 1.0, 0.0])
    end_x, end_y, _ = arc_ends(arcs, safe_steps)
    cost = potential_cost(plan, end_x, end_y)
    assert cost[0] < cost[1] and cost[0] < cost[2]       # straight and fast gets closest
    assert cost[0] == pytest.approx(1.7 - (0.3 + 0.4 * 1.5), abs=0.06)


def test_goal_distance_critic_is_half_the_distance_to_the_goal():
    cost = goal_distance_cost(np.array([1.0, 1.0]), np.array([1.0, 2.0]), (1.0, 1.0))
    assert cost == pytest.approx([0.0, 0.5])


def test_lookahead_critic_prefers_facing_down_the_gradient():
    plan = free_plan(costmap(), goal=(1.7, 1.0))
    end = np.array([1.0, 1.0])
    cost = lookahead_cost(plan, end, np.array([1.0, 1.0]), np.array([0.0, math.pi]), 0.3)
    assert cost[0] < cost[1]
    assert cost[1] - cost[0] == pytest.approx(0.5 * 0.6, abs=0.03)   # the two points 0.6 m apart, weighted 1/2


def test_select_best_takes_the_cheapest_finite_score():
    assert select_best(np.array([3.0, 1.0, np.inf, 2.0])) == 1
    assert select_best(np.array([np.nan, 1.0])) == 1
    assert select_best(np.array([np.inf, np.nan])) is None


# --- simple motions --------------------------------------------------------------------------------


def test_rotate_in_place_brakes_and_turns_towards_the_error():
    v, w = rotate_in_place(PARAMS, 1.0, (0.3, 0.0))
    assert v == pytest.approx(0.2)
    assert w == pytest.approx(PARAMS.acc_lim_theta / PARAMS.controller_frequency)


def test_go_to_point_turns_first_then_drives():
    params = NavParams(direct_range=0.45, approach_gain=1.2)      # 1.2 x 0.3 m: within one step's acceleration
    v, w = go_to_point(params, (0.0, 0.0, 0.0), (0.0, 0.3), (0.0, 0.0), 0.3)      # goal to the left
    assert v == 0.0 and w > 0.0
    v, w = go_to_point(params, (0.0, 0.0, 0.0), (0.3, 0.01), (0.3, 0.0), 0.3)     # goal ahead
    assert v == pytest.approx(min(params.max_vel_x, params.approach_gain * 0.3))
    assert w > 0.0


def test_segment_free_sees_lethal_but_not_unknown_cost():
    grid = costmap((0.9, 1.1, 0.0, 2.0, LETHAL), (0.0, 2.0, 1.6, 2.0, UNKNOWN))
    assert not segment_free(grid, (0.3, 1.0), (1.7, 1.0))
    assert segment_free(grid, (0.3, 1.7), (0.8, 1.9))


def test_plan_heading_error_looks_ahead_along_the_path():
    path = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.1], [0.3, 0.3], [0.3, 0.5]])
    assert plan_heading_error(path, (0.0, 0.0, 0.0), 0.4) == pytest.approx(math.atan2(0.3, 0.3))
    assert plan_heading_error(path, (0.0, 0.0, math.pi / 2), 9.0) == pytest.approx(math.atan2(0.5, 0.3) - math.pi / 2)
    assert plan_heading_error(path[:1], (0.0, 0.0, 1.0), 0.3) == 0.0


# --- the controller --------------------------------------------------------------------------------


def test_dwa_controller_drives_along_the_plan():
    grid = costmap()
    plan = free_plan(grid, goal=(1.7, 1.0))
    controller = DwaController(PARAMS)
    v, w = controller.command(grid, 0.0, (0.3, 1.0, 0.0), (0.3, 0.0), plan, (1.7, 1.0), 1.4)
    assert v == pytest.approx(0.3 + PARAMS.acc_lim_x / PARAMS.controller_frequency)
    assert abs(w) < 0.1
    assert controller.stuck_since is None


def test_dwa_controller_boxed_in_brakes_and_notes_when():
    grid = costmap((0.0, 2.0, 0.0, 2.0, LETHAL), (0.95, 1.05, 0.95, 1.05, FREE))   # only the robot's cell is free
    plan = free_plan(costmap(), goal=(1.7, 1.0), start=(1.0, 1.0))
    controller = DwaController(PARAMS)
    v, w = controller.command(grid, 5.0, (1.0, 1.0, 0.0), (0.3, 0.2), plan, (1.7, 1.0), 0.7)
    assert (v, w) == pytest.approx(rotate_in_place(PARAMS, 0.0, (0.3, 0.2)))
    assert controller.stuck_since == 5.0
    controller.command(grid, 6.0, (1.0, 1.0, 0.0), (0.3, 0.2), plan, (1.7, 1.0), 0.7)
    assert controller.stuck_since == 5.0                 # still since then
    controller.reset()
    assert controller.stuck_since is None
