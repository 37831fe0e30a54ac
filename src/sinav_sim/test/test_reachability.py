"""Ground-truth reachability on a hand-made world: a wall splits free space into components."""

from __future__ import annotations

import numpy as np
import pytest

from sinav_sim.reachability import ReachabilityMap
from sinav_sim.world import Box, Circle, Region, World


def split_room() -> World:
    """A wall along x = 0.5 through the whole map, a drum at (-1, 1)."""
    wall = Box(name="wall", center=(0.5, 0.0), size=(0.1, 6.0))
    region = Region((0.0, 0.0), (3.0, 3.0))
    return World("split", (wall,), (Circle(name="drum", center=(-1.0, 1.0), radius=0.3),), (), region, region)


@pytest.fixture(scope="module")
def reachability() -> ReachabilityMap:
    return ReachabilityMap(split_room(), (0.0, 0.0))


def test_open_cells_on_the_same_side_are_reachable(reachability):
    assert reachability.reachable((-1.0, -1.0), (-0.5, 1.5))
    assert reachability.reachable((1.5, -1.0), (1.5, 1.5))


def test_a_cell_behind_the_wall_is_unreachable(reachability):
    assert not reachability.reachable((-1.0, -1.0), (1.5, 0.0))


def test_cells_too_close_to_an_obstacle_are_not_goals(reachability):
    assert not reachability.reachable((-1.0, -1.0), (-1.0, 1.0))    # inside the drum
    assert not reachability.reachable((-1.0, -1.0), (0.3, 0.0))     # within the footprint of the wall


def test_a_start_inside_the_margin_uses_its_free_neighbourhood(reachability):
    # 0.33 m from the wall's face: clear of the footprint (0.27 m), not of the margin (0.37 m).
    assert reachability.reachable((0.12, 0.0), (-1.0, -1.0))


def test_sampled_goals_are_reachable_and_far_enough(reachability):
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, y, _ = reachability.sample_goal((-1.0, -1.0), Region((0.0, 0.0), (3.0, 3.0)), rng, min_distance=1.0)
        assert x < 0.5 and np.hypot(x + 1.0, y + 1.0) >= 1.0
        assert reachability.reachable((-1.0, -1.0), (x, y))
