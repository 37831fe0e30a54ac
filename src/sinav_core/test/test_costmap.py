"""The rolling costmap: marking, inflation values, unknown space, clearing, rolling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costmap import (FREE, INSCRIBED, LETHAL, UNKNOWN, Costmap, CostmapParams, Observation,
                                occupancy_from_costs, sonar_reading)


def wall_scan(distance: float, beams: int = 361, fov: float = math.pi) -> Observation:
    """A laser at the origin facing +x, seeing a wall x = distance (within 3 m of the sensor)."""
    angles = -fov / 2 + fov / (beams - 1) * np.arange(beams)
    with np.errstate(divide="ignore"):
        ranges = np.where(np.cos(angles) > 1e-6, distance / np.cos(angles), np.inf)
    ranges[ranges > 3.0] = np.inf
    return Observation((0.0, 0.0), -fov / 2, fov / (beams - 1), ranges, 0.05, 10.0)


def test_geometry_robot_at_centre_cell():
    costmap = Costmap()
    costmap.roll_to(1.013, -2.49)
    assert costmap.size == 160
    col, row = costmap.world_to_cell(1.013, -2.49)
    assert (int(col), int(row)) == (80, 80)
    assert np.all(costmap.costs == UNKNOWN)


def test_lethal_inscribed_and_decay():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    assert costmap.cost_at(1.01, 0.0) == LETHAL
    assert costmap.cost_at(1.0 - 0.2, 0.0) == INSCRIBED                    # within the robot radius
    beyond_inscribed = costmap.cost_at(1.0 - 0.35, 0.0)
    # Distance between cell centres: the query's and the nearest lethal cell's.
    wall_x = costmap.cell_to_world(*costmap.world_to_cell(1.01, 0.0))[0]
    query_x = costmap.cell_to_world(*costmap.world_to_cell(0.65, 0.0))[0]
    expected = math.floor(252 * math.exp(-5.0 * (wall_x - query_x - CostmapParams.inscribed_radius)))
    assert beyond_inscribed == pytest.approx(expected, abs=3)
    assert costmap.cost_at(1.0 - 0.4, 0.0) < beyond_inscribed              # exponential decay
    assert costmap.cost_at(1.0 - 0.7, 0.0) == FREE                         # beyond the inflation radius
    assert costmap.cost_at(1.5, 0.0) == UNKNOWN                            # behind the wall: never seen
    assert costmap.cost_at(-1.0, 0.0) == UNKNOWN                           # outside the sensor's field


def test_published_values_follow_costmap_2d():
    costs = np.array([0, 1, 128, 252, INSCRIBED, LETHAL, UNKNOWN], dtype=np.uint8)
    assert occupancy_from_costs(costs).tolist() == [0, 1, 50, 98, 99, 100, -1]


def test_clearing_after_obstacle_moves_away():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    assert costmap.cost_at(1.01, 0.0) == LETHAL
    costmap.update((0.0, 0.0), [wall_scan(1.81)])
    assert costmap.cost_at(1.01, 0.0) == FREE
    assert costmap.cost_at(1.82, 0.0) == LETHAL


def test_no_return_clears_to_raytrace_range():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    empty = Observation((0.0, 0.0), -math.pi / 2, math.pi / 360, np.full(361, np.inf), 0.05, 10.0)
    costmap.update((0.0, 0.0), [empty])
    assert costmap.cost_at(1.01, 0.0) == FREE


def test_marks_only_within_obstacle_range():
    costmap = Costmap()
    far = Observation((0.0, 0.0), 0.0, 0.01, np.array([3.5]), 0.05, 10.0)
    costmap.update((1.5, 0.0), [far])
    assert costmap.cost_at(3.51, 0.0) != LETHAL


def test_window_rolls_with_the_robot():
    costmap = Costmap()
    costmap.update((0.0, 0.0), [wall_scan(1.0)])
    costmap.update((0.5, 0.3), [])
    assert costmap.cost_at(1.01, 0.0) == LETHAL        # remembered, now at another cell index
    col, row = costmap.world_to_cell(0.5, 0.3)
    assert (int(col), int(row)) == (80, 80)
    costmap.update((5.0, 0.0), [])                     # far away: the old wall left the window
    assert np.all(costmap.costs == UNKNOWN)


def test_sonar_marks_only_its_axis_and_close_echoes():
    costmap = Costmap()
    costmap.update((0.0, 0.0), sonar_reading((0.0, 0.0), math.pi, 0.4, 0.5, 0.03, 1.0))
    assert costmap.cost_at(-0.39, 0.0) == LETHAL
    assert costmap.cost_at(-0.4 * math.cos(0.24), 0.4 * math.sin(0.24)) != LETHAL
    assert costmap.cost_at(-0.2, 0.05) == INSCRIBED    # cleared cone, but within the robot radius of the echo
    far = Costmap()
    far.update((0.0, 0.0), sonar_reading((0.0, 0.0), math.pi, 0.8, 0.5, 0.03, 1.0))
    assert not np.any(far.obstacles == LETHAL)
    assert far.cost_at(-0.5, 0.0) == FREE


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
