"""The rolling costmap: marking, inflation values, unknown space, clearing, rolling; the grid it hands
over (immutable snapshots, published values and their reading back, probabilities, geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costgrid import FREE, INSCRIBED, LETHAL, UNKNOWN, CostGrid, GridError, changed_region
from sinav_core.costmap import (Costmap, CostmapParams, Observation, footprint_polygon, global_costmap_params,
                                sonar_reading)


def wall_scan(distance: float, beams: int = 361, fov: float = math.pi) -> Observation:
    """A laser at the origin facing +x, seeing a wall x = distance (within 3 m of the sensor)."""
    angles = -fov / 2 + fov / (beams - 1) * np.arange(beams)
    with np.errstate(divide="ignore"):
        ranges = np.where(np.cos(angles) > 1e-6, distance / np.cos(angles), np.inf)
    ranges[ranges > 3.0] = np.inf
    return Observation((0.0, 0.0), -fov / 2, fov / (beams - 1), ranges, 0.05, 10.0)


def test_geometry_robot_at_centre_cell():
    costmap = Costmap()
    grid = costmap.update((1.013, -2.49), [])
    assert grid.shape == (160, 160) and grid.resolution == 0.025
    col, row = grid.world_to_cell(1.013, -2.49)
    assert (int(col), int(row)) == (80, 80)
    assert grid.origin == pytest.approx((1.0 - 2.0, -2.5 - 2.0))            # whole cells from the robot's
    assert np.all(grid.costs == UNKNOWN)


def test_lethal_inscribed_and_decay():
    grid = Costmap().update((0.0, 0.0), [wall_scan(1.0)])
    assert grid.cost_at(1.01, 0.0) == LETHAL
    assert grid.cost_at(1.0 - 0.2, 0.0) == INSCRIBED                       # within the robot radius
    beyond_inscribed = grid.cost_at(1.0 - 0.35, 0.0)
    # Distance between cell centres: the query's and the nearest lethal cell's.
    wall_x = grid.cell_to_world(*grid.world_to_cell(1.01, 0.0))[0]
    query_x = grid.cell_to_world(*grid.world_to_cell(0.65, 0.0))[0]
    expected = math.floor(252 * math.exp(-5.0 * (wall_x - query_x - CostmapParams.inscribed_radius)))
    assert beyond_inscribed == pytest.approx(expected, abs=3)
    assert grid.cost_at(1.0 - 0.4, 0.0) < beyond_inscribed                 # exponential decay
    assert grid.cost_at(1.0 - 0.7, 0.0) == FREE                            # beyond the inflation radius
    assert grid.cost_at(1.5, 0.0) == UNKNOWN                               # behind the wall: never seen
    assert grid.cost_at(-1.0, 0.0) == UNKNOWN                              # outside the sensor's field
    assert grid.cost_at(9.0, 0.0) == UNKNOWN                               # off the grid


def test_each_update_hands_over_a_snapshot_that_later_updates_do_not_change():
    costmap = Costmap()
    first = costmap.update((0.0, 0.0), [wall_scan(1.0)])
    before = first.costs.copy()
    second = costmap.update((0.0, 0.0), [wall_scan(1.81)])
    costmap.reset()
    np.testing.assert_array_equal(first.costs, before)
    assert second.cost_at(1.01, 0.0) == FREE and first.cost_at(1.01, 0.0) == LETHAL
    assert np.all(costmap.grid.costs == UNKNOWN)
    with pytest.raises(ValueError, match="read-only"):
        first.costs[0, 0] = FREE


def test_published_values_follow_costmap_2d_and_read_back_to_themselves():
    costs = np.array([[0, 1, 3, 4, 128, 252, INSCRIBED, LETHAL, UNKNOWN]], dtype=np.uint8)
    grid = CostGrid(costs, 0.05, (0.0, 0.0))
    assert grid.occupancy().tolist() == [[0, 1, 1, 2, 50, 98, 99, 100, -1]]
    # A value is read as the lowest cost publishing as it: 2 -> 4 (3 still publishes as 1).
    values = np.arange(-1, 101)
    back = CostGrid.from_occupancy(values, len(values), 1, 0.05, (0.0, 0.0))
    assert back.occupancy().ravel().tolist() == values.tolist()
    assert back.costs[0, [0, 1, 2, 3, 99, 100, 101]].tolist() == [UNKNOWN, FREE, 1, 4, 252, INSCRIBED, LETHAL]
    lower = CostGrid(back.costs[:, 2:].astype(int) - 1, 0.05, (0.0, 0.0)).occupancy().ravel()
    assert lower.tolist() == (values[2:] - 1).tolist()                      # one cost less: the value below


def test_probabilities_are_the_published_value_over_100():
    grid = CostGrid.from_occupancy([0, 30, 98, 99, 100, -1], 6, 1, 0.05, (0.0, 0.0))
    assert grid.probabilities().ravel().tolist() == [0.0, 0.3, 0.98, 0.99, 1.0, 0.0]
    assert grid.probabilities(unknown=0.5)[0, 5] == 0.5
    assert grid.blocked().ravel().tolist() == [False, False, False, True, True, False]


@pytest.mark.parametrize("call, message", [
    (lambda: CostGrid.from_occupancy([0] * 10, 4, 4, 0.05, (0, 0)), "data length 10 != width x height"),
    (lambda: CostGrid.from_occupancy([0] * 4, 0, 4, 0.05, (0, 0)), "width/height must be > 0, got 0 x 4"),
    (lambda: CostGrid.from_occupancy([0] * 16, 4, 4, 0.0, (0, 0)), "resolution must be > 0, got 0.0"),
    (lambda: CostGrid.from_occupancy([0] * 16, 4, 4, 0.05, (math.nan, 0)), "origin must be finite"),
    (lambda: CostGrid.from_occupancy([101] * 16, 4, 4, 0.05, (0, 0)), "values must be -1 \\(unknown\\) or 0..100"),
    (lambda: CostGrid.from_occupancy([0.5] * 16, 4, 4, 0.05, (0, 0)), "non-integers"),
    (lambda: CostGrid(np.full((2, 2), 300), 0.05, (0, 0)), "integers 0..255"),
    (lambda: CostGrid(np.zeros(4, dtype=np.uint8), 0.05, (0, 0)), "non-empty 2-D array"),
])
def test_bad_grids_name_the_problem(call, message):
    with pytest.raises(GridError, match=message):
        call()


def test_require_inside_refuses_a_grid_that_misses_the_robot():
    grid = CostGrid.unknown(10, 0.05, (0.0, 0.0))
    grid.require_inside((0.49, 0.0))
    with pytest.raises(GridError, match="does not contain the robot at \\(0.51, 0.00\\)"):
        grid.require_inside((0.51, 0.0))


def test_restore_continues_from_a_published_grid():
    source = Costmap().update((0.0, 0.0), [wall_scan(1.0)])
    published = CostGrid.from_occupancy(source.occupancy().ravel(), 160, 160, 0.025, source.origin)
    restored = Costmap().restore(published)
    np.testing.assert_array_equal(restored.costs, source.costs)             # same lethal cells, same inflation
    assert restored.origin == source.origin
    with pytest.raises(ValueError, match="does not match"):
        Costmap().restore(CostGrid.unknown(80, 0.05, source.origin))


def test_clearing_after_obstacle_moves_away():
    costmap = Costmap()
    assert costmap.update((0.0, 0.0), [wall_scan(1.0)]).cost_at(1.01, 0.0) == LETHAL
    grid = costmap.update((0.0, 0.0), [wall_scan(1.81)])
    assert grid.cost_at(1.01, 0.0) == FREE
    assert grid.cost_at(1.82, 0.0) == LETHAL


def test_no_return_clears_to_raytrace_range():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    empty = Observation((0.0, 0.0), -math.pi / 2, math.pi / 360, np.full(361, np.inf), 0.05, 10.0)
    assert costmap.update((0.0, 0.0), [empty]).cost_at(1.01, 0.0) == FREE


def test_too_close_to_measure_clears_nothing():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    too_close = Observation((0.0, 0.0), -math.pi / 2, math.pi / 360, np.full(361, -np.inf), 0.05, 10.0)
    assert costmap.update((0.0, 0.0), [too_close]).cost_at(1.01, 0.0) == LETHAL     # REP 117's -inf


def test_marks_only_within_obstacle_range():
    far = Observation((0.0, 0.0), 0.0, 0.01, np.array([3.5]), 0.05, 10.0)
    assert Costmap().update((1.5, 0.0), [far]).cost_at(3.51, 0.0) != LETHAL


def test_window_rolls_with_the_robot():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    grid = costmap.update((0.5, 0.3), [])
    assert grid.cost_at(1.01, 0.0) == LETHAL           # remembered, now at another cell index
    col, row = grid.world_to_cell(0.5, 0.3)
    assert (int(col), int(row)) == (80, 80)
    grid = costmap.update((5.0, 0.0), [])              # far away: the old wall left the window
    assert np.all(grid.costs == UNKNOWN)


def test_sonar_marks_only_its_axis_and_close_echoes():
    grid = Costmap().update((0.0, 0.0), sonar_reading((0.0, 0.0), math.pi, 0.4, 0.5, 0.03, 1.0))
    assert grid.cost_at(-0.39, 0.0) == LETHAL
    assert grid.cost_at(-0.4 * math.cos(0.24), 0.4 * math.sin(0.24)) != LETHAL
    assert grid.cost_at(-0.2, 0.05) == INSCRIBED       # cleared cone, but within the robot radius of the echo
    far = Costmap()
    grid = far.update((0.0, 0.0), sonar_reading((0.0, 0.0), math.pi, 0.8, 0.5, 0.03, 1.0))
    assert not np.any(far.obstacles == LETHAL)
    assert grid.cost_at(-0.5, 0.0) == FREE


@pytest.mark.parametrize("kwargs, message", [
    ({"origin": (math.nan, 0.0)}, "observation pose not finite"),
    ({"angle_increment": 0.0}, "angle_increment must be > 0"),
])
def test_bad_observations_are_rejected(kwargs, message):
    base = {"origin": (0.0, 0.0), "angle_min": 0.0, "angle_increment": 0.1, "ranges": np.ones(3),
            "range_min": 0.05, "range_max": 10.0}
    with pytest.raises(ValueError, match=message):
        Observation(**{**base, **kwargs})
    with pytest.raises(ValueError, match="robot position not finite"):
        Costmap().roll_to(math.inf, 0.0)


def test_the_changed_region_bounds_the_cells_whose_published_value_changed():
    before = CostGrid(np.zeros((10, 10), dtype=np.uint8), 0.05, (0.0, 0.0))
    costs = np.zeros((10, 10), dtype=np.uint8)
    costs[2, 3], costs[6, 1] = LETHAL, 1          # cost 1 publishes as 1, not as 0
    after = CostGrid(costs, 0.05, (0.0, 0.0))
    assert changed_region(before, after) == (1, 2, 3, 5)          # x, y, width, height
    assert changed_region(after, after) is None
    with pytest.raises(ValueError, match="different cells"):
        changed_region(before, CostGrid(costs, 0.05, (0.05, 0.0)))


def test_clear_outside_keeps_the_obstacles_near_the_robot_only():
    costmap = Costmap(CostmapParams(width_m=4.0, resolution=0.05))
    costs = np.zeros((80, 80), dtype=np.uint8)
    costs[40, 44] = costs[40, 70] = LETHAL                         # 0.2 m and 1.5 m east of (2, 2)
    costmap.restore(CostGrid(costs, 0.05, (0.0, 0.0)))
    grid = costmap.clear_outside(2.0, 2.0, 1.0)
    assert grid.costs[40, 44] == LETHAL and grid.costs[40, 70] == UNKNOWN
    assert grid.costs[40, 60] == FREE and grid.costs[0, 0] == UNKNOWN       # inside / outside the 1 m square
    assert costmap.grid is grid


def test_the_footprint_is_the_robot_circle():
    points = footprint_polygon(1.0, -2.0, 0.275)
    assert points.shape == (16, 2)
    np.testing.assert_allclose(np.hypot(points[:, 0] - 1.0, points[:, 1] + 2.0), 0.275)


def test_the_global_costmap_sees_farther_and_updates_at_half_the_rate():
    local = CostmapParams(inscribed_radius=0.3)
    params = global_costmap_params(local)
    assert (params.width_m, params.obstacle_range, params.raytrace_range) == (10.0, 4.5, 5.0)
    assert (params.resolution, params.inscribed_radius, params.update_rate) == (0.025, 0.3, 2.5)
