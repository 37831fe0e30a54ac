"""Property-based tests of the library entry points the nodes call with message contents: on any
input they either work or raise their typed errors (ValueError and its subclasses such as
PreprocessingError), which the nodes' guard counts as dropped input — never anything else
(IndexError, ZeroDivisionError, ...), which would be a bug behind the guard."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sinav_core.costgrid import CostGrid, GridError
from sinav_core.costmap import Costmap, CostmapParams, Observation, sonar_reading
from sinav_core.planner import Navigator, NavParams
from sinav_core.preprocessing import ClusterParams, PreprocessingError, find_clusters, rl_state

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: Any float a message field may carry, NaN and infinities included; magnitudes up to 1e9 m.
anything = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                     st.floats(min_value=-1e9, max_value=1e9), st.sampled_from([0.0, -0.0, 1e-300]))
near = st.floats(min_value=-3.0, max_value=3.0)
#: Either somewhere near the robot or anything at all.
coordinate = st.one_of(near, anything)
small_costmap = CostmapParams(width_m=1.0, resolution=0.05)


@st.composite
def observations(draw) -> Observation:
    ranges = draw(st.lists(st.one_of(st.floats(min_value=0.0, max_value=5.0), anything), max_size=40))
    return Observation((draw(coordinate), draw(coordinate)), draw(coordinate), draw(st.one_of(st.just(0.05), anything)),
                       np.asarray(ranges, dtype=float), draw(anything), draw(st.one_of(st.just(4.0), anything)),
                       mark=draw(st.booleans()), clear=draw(st.booleans()))


def typed_errors_only(function, *args, errors=(ValueError,)):
    """Call ``function``; the typed errors are an answer, anything else fails the test."""
    try:
        return function(*args)
    except errors:
        return None


@SETTINGS
@given(robot=st.tuples(coordinate, coordinate), data=st.data())
def test_costmap_update_raises_only_value_errors(robot, data):
    costmap = Costmap(small_costmap)
    batch = [typed_errors_only(data.draw, observations()) for _ in range(data.draw(st.integers(0, 3)))]
    typed_errors_only(costmap.update, robot, [o for o in batch if o is not None])
    assert costmap.grid.shape == (costmap.size, costmap.size)


@SETTINGS
@given(origin=st.tuples(coordinate, coordinate), heading=coordinate, value=anything, fov=anything,
       limits=st.tuples(anything, anything))
def test_sonar_reading_raises_only_value_errors(origin, heading, value, fov, limits):
    typed_errors_only(sonar_reading, origin, heading, value, fov, *limits)


grid_values = st.one_of(st.integers(-1, 100), st.integers(-300, 300), st.floats(allow_nan=True, allow_infinity=True))


@SETTINGS
@given(data=st.lists(grid_values, max_size=150), width=st.integers(-3, 14), height=st.integers(-3, 14),
       resolution=st.one_of(st.just(0.05), anything), origin=st.tuples(coordinate, coordinate))
def test_cost_grid_from_published_values_raises_only_grid_errors(data, width, height, resolution, origin):
    grid = typed_errors_only(CostGrid.from_occupancy, data, width, height, resolution, origin, errors=(GridError,))
    if grid is not None:
        assert grid.shape == (height, width)
        assert grid.occupancy().ravel().tolist() == [int(v) for v in data]


@st.composite
def grids(draw) -> CostGrid:
    n = draw(st.integers(1, 24))
    values = draw(st.lists(st.sampled_from([-1, 0, 0, 0, 50, 99, 100]), min_size=n * n, max_size=n * n))
    return CostGrid.from_occupancy(values, n, n, draw(st.sampled_from([0.025, 0.05, 0.1])), (draw(near), draw(near)))


@SETTINGS
@given(grid=grids(), robot=st.tuples(coordinate, coordinate), goal=st.tuples(coordinate, coordinate),
       algorithm=st.sampled_from(["birch", "dbscan", "meanshift"]), boundary=st.sampled_from(["closest_point", "alpha_shape"]),
       threshold=st.one_of(st.floats(0.01, 1.0), anything), state=st.sampled_from([(14, 0), (8, 0), (18, 16), (5, 2), (3, 0)]))
def test_clusters_and_rl_state_raise_only_preprocessing_errors(grid, robot, goal, algorithm, boundary, threshold, state):
    params = ClusterParams(algorithm=algorithm, threshold=threshold, boundary=boundary)
    clusters = typed_errors_only(find_clusters, grid, robot, params, errors=(PreprocessingError,))
    if clusters is not None:
        typed_errors_only(rl_state, grid, robot, goal, clusters, *state, errors=(PreprocessingError,))


@SETTINGS
@given(costs=st.lists(st.sampled_from([0, 0, 0, 50, 200, 253, 254, 255]), min_size=400, max_size=400),
       goal=st.tuples(coordinate, coordinate, coordinate), steps=st.lists(
           st.tuples(st.floats(0.0, 30.0), st.tuples(coordinate, coordinate, coordinate), st.tuples(anything, anything)),
           min_size=1, max_size=6))
def test_navigator_step_raises_only_value_errors(costs, goal, steps):
    grid = CostGrid(np.asarray(costs, dtype=np.uint8).reshape(20, 20), 0.05, (0.0, 0.0))
    navigator = Navigator(NavParams(planner_downsample=2))
    if typed_errors_only(navigator.set_goal, *goal, 0.0) is None and navigator.goal is None:
        return
    for now, robot, velocity in steps:
        typed_errors_only(navigator.replan, now, robot, grid)
        command = typed_errors_only(navigator.control, now, robot, velocity, grid)
        if command is not None:
            assert all(np.isfinite(command)), (robot, velocity, command)


def test_an_empty_scan_is_a_value_error_not_a_crash_of_the_update():
    """The costmap node's timer died of np.pad on an empty scan (the reliability issue)."""
    with pytest.raises(ValueError, match="non-empty"):
        Observation((0.0, 0.0), 0.0, 0.01, np.zeros(0), 0.05, 10.0)
