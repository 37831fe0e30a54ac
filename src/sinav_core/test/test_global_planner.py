"""The global planner on small hand-made grids: the navigation function (cost-to-go) and its
lookup, blocked cells, and the path."""

from __future__ import annotations

import numpy as np
import pytest

from sinav_core.costgrid import INSCRIBED, LETHAL
from sinav_core.planner import GridGraph, Plan

RESOLUTION = 0.1


def grid(n: int = 10) -> np.ndarray:
    return np.zeros((n, n), dtype=np.int32)


def test_cost_to_go_is_zero_at_the_goal_and_grows_away_from_it():
    plan = GridGraph(10, RESOLUTION).plan(grid(), start=(8, 5), goal=(2, 5))
    assert plan.potential[5, 2] == 0.0
    row = plan.potential[5, 2:]
    assert np.all(np.diff(row) > 0)
    np.testing.assert_allclose(row, RESOLUTION * np.arange(8))     # free grid: the straight distance
    np.testing.assert_allclose(plan.potential[5, 1::-1], RESOLUTION * np.arange(1, 3))
    assert plan.potential[0, 2] > plan.potential[4, 2]
    np.testing.assert_array_equal(plan.cells[0], (8, 5))
    np.testing.assert_array_equal(plan.cells[-1], (2, 5))


def test_cost_lengthens_edges():
    costs = grid()
    costs[5, 5] = 126
    plan = GridGraph(10, RESOLUTION, cost_factor=3.0).plan(costs, start=(8, 5), goal=(2, 5))
    free = GridGraph(10, RESOLUTION, cost_factor=3.0).plan(grid(), start=(8, 5), goal=(2, 5))
    assert plan.potential[5, 8] > free.potential[5, 8]
    assert not any((col, row) == (5, 5) for col, row in plan.cells)   # a detour round the costly cell is cheaper


def test_a_lethal_wall_leaves_the_far_side_unreachable():
    costs = grid()
    costs[:, 5] = LETHAL
    assert GridGraph(10, RESOLUTION).plan(costs, start=(8, 5), goal=(2, 5)) is None


def test_the_path_goes_through_the_gap_and_blocked_cells_get_a_steep_potential():
    costs = grid()
    costs[:, 5] = LETHAL
    costs[0, 5] = 0                                                 # a gap at the bottom
    plan = GridGraph(10, RESOLUTION).plan(costs, start=(8, 5), goal=(2, 5))
    assert plan is not None
    assert all(costs[row, col] < INSCRIBED for col, row in plan.cells)
    assert any(col == 5 and row == 0 for col, row in plan.cells)
    # Wall cells were not reached: they get the nearest reached potential plus a slope, finite.
    wall = plan.potential[1:, 5]
    assert np.all(np.isfinite(wall))
    assert np.all(wall > np.minimum(plan.potential[1:, 4], plan.potential[1:, 6]))


def test_inscribed_cells_next_to_the_start_can_be_left():
    costs = grid()
    costs[3:8, 6:10] = INSCRIBED                                    # the robot stands inside the inflation
    assert GridGraph(10, RESOLUTION).plan(costs, start=(8, 5), goal=(2, 5), escape_radius_cells=4) is not None
    assert GridGraph(10, RESOLUTION).plan(costs, start=(8, 5), goal=(2, 5), escape_radius_cells=0) is None


def linear_plan() -> Plan:
    """A 4 x 4 plan at (1, 2) whose potential is col + 10 row, i.e. linear in world x and y."""
    rows, cols = np.mgrid[0:4, 0:4]
    cells = np.array([[0, 0], [1, 1]])
    return Plan(cells, (cols + 10.0 * rows).astype(float), (1, 1), (1.0, 2.0), 0.5)


def test_potential_lookup_interpolates_between_cell_centres():
    plan = linear_plan()
    # Cell (col, row) has its centre at (1 + 0.5 (col + 0.5), 2 + 0.5 (row + 0.5)).
    x, y = np.array([1.25, 1.75, 1.5, 2.0]), np.array([2.25, 2.25, 2.5, 3.0])
    np.testing.assert_allclose(plan.potential_at(x, y), [0.0, 1.0, 5.5, 16.5])
    assert plan.cost_to_go(1.75, 2.75) == pytest.approx(11.0)


def test_potential_lookup_clamps_at_the_edge_and_is_inf_outside():
    plan = linear_plan()
    values = plan.potential_at(np.array([1.05, 0.9, 3.5]), np.array([2.25, 2.25, 2.25]))
    assert values[0] == pytest.approx(0.0)            # inside, beyond the first centre: the border value
    assert values[1] == np.inf and values[2] == np.inf


def test_waypoints_are_cell_centres_in_the_world():
    np.testing.assert_allclose(linear_plan().waypoints(), [[1.25, 2.25], [1.75, 2.75]])
