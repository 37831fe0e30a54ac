"""The shared-intelligence policy grids and their fusion against thesis §4.1 (eqs. 4.1-4.6), on
hand-made grids. Every expected value is worked out from the equation in the test, never by calling
the policy again: obstacle avoidance 1 - exp(-lambda d_o) beyond s_r (and the reachability rule),
distance exp(-c (d_r - d_min)) on [d_min, d_max], direction exp(-(phi - theta)^2 / (2 sigma^2)) with the
wrapped angle, the Gaussian attractors, and fusion (product, normalisation, argmax, furthest-cell tie
rule, no subgoal when nothing is allowed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sinav_core.costgrid import CostGrid
from sinav_core.si.policies import (Window, attractor_policy, direction_policy, distance_policy, fuse,
                                    obstacle_policy, uniform_policy)

RES = 0.05
N = 40                        # 40 x 40 cells at 0.05 m: x, y in [-1, 1]
ORIGIN = (-1.0, -1.0)
# the robot sits at the centre of cell (row 20, col 20)
ROBOT = (0.025, 0.025)


def grid(*lethal: tuple[int, int], values: np.ndarray | None = None, res: float = RES, n: int = N,
         origin: tuple[float, float] = ORIGIN) -> CostGrid:
    """An n x n grid of free cells (or of the published ``values``) with the (row, col) cells in
    ``lethal`` lethal (published value 100)."""
    cells = np.zeros((n, n), dtype=int) if values is None else values.copy()
    for row, col in lethal:
        cells[row, col] = 100
    return CostGrid.from_occupancy(cells.ravel(), n, n, res, origin)


def window(g: CostGrid, robot=ROBOT) -> Window:
    return Window.around(g, robot)


# --- obstacle avoidance (eq. 4.1) -------------------------------------------------------------

def test_obstacle_policy_is_one_minus_exp_of_distance_to_the_lethal_cell():
    lam, s_r = 3.0, 0.2
    policy = obstacle_policy(window(grid((20, 10))), lam, s_r, reachable_only=False)
    # 10 cells along the row: d_o = 0.5 m; a (3, 4) offset: d_o = 5 cells = 0.25 m
    assert policy[20, 20] == pytest.approx(1.0 - math.exp(-lam * 0.5), rel=1e-5)
    assert policy[23, 14] == pytest.approx(1.0 - math.exp(-lam * 0.25), rel=1e-5)
    assert policy[20, 39] == pytest.approx(1.0 - math.exp(-lam * 29 * RES), rel=1e-5)


def test_obstacle_policy_is_zero_within_the_safety_radius():
    policy = obstacle_policy(window(grid((20, 10))), 3.0, 0.2, reachable_only=False)
    assert policy[20, 10] == 0.0                              # the obstacle itself
    assert policy[20, 13] == 0.0                              # 0.15 m
    assert policy[20, 14] == 0.0                              # exactly s_r = 0.2 m: d_o > s_r is required
    assert policy[20, 15] == pytest.approx(1.0 - math.exp(-3.0 * 0.25), rel=1e-5)


def test_obstacle_policy_counts_only_lethal_cells_as_obstacles():
    values = np.zeros((N, N), dtype=int)
    values[20, 10] = 99                                      # inscribed, not an obstacle itself
    assert np.all(obstacle_policy(window(grid(values=values)), 3.0, 0.2) == 1.0)


def test_obstacle_policy_without_obstacles_is_uniform_one():
    assert np.all(obstacle_policy(window(grid()), 3.0, 0.2) == 1.0)


def test_obstacle_policy_takes_the_closest_of_several_obstacles():
    policy = obstacle_policy(window(grid((20, 10), (20, 34))), 2.0, 0.1, reachable_only=False)
    assert policy[20, 28] == pytest.approx(1.0 - math.exp(-2.0 * 6 * RES), rel=1e-5)     # 6 cells to col 34


def _wall(col: int, gap: range = range(0)) -> list[tuple[int, int]]:
    return [(row, col) for row in range(N) if row not in gap]


BEHIND = (20, 37)             # x = 0.875, 7 cells (0.35 m) behind a wall in column 30


def test_cell_behind_a_closed_wall_scores_zero():
    w = window(grid(*_wall(30)))
    assert obstacle_policy(w, 3.0, 0.2, reachable_only=False)[BEHIND] > 0.0     # clear of the wall itself
    assert obstacle_policy(w, 3.0, 0.2, reachable_only=True)[BEHIND] == 0.0


def test_cell_behind_a_gap_wider_than_twice_the_safety_radius_scores_above_zero():
    # rows 14..25 open: a 12-cell (0.6 m) gap > 2 s_r = 0.4 m; BEHIND's nearest wall cell is now (26, 30)
    policy = obstacle_policy(window(grid(*_wall(30, range(14, 26)))), 3.0, 0.2, reachable_only=True)
    assert policy[BEHIND] == pytest.approx(1.0 - math.exp(-3.0 * math.hypot(6, 7) * RES), rel=1e-5)


def test_cell_behind_a_gap_narrower_than_twice_the_safety_radius_scores_zero():
    # rows 17..22 open: a 6-cell (0.3 m) gap < 2 s_r = 0.4 m
    policy = obstacle_policy(window(grid(*_wall(30, range(17, 23)))), 3.0, 0.2, reachable_only=True)
    assert policy[BEHIND] == 0.0
    assert policy[20, 20] > 0.0                               # the robot's own side stays allowed


def test_robot_within_the_safety_radius_still_reaches_its_side_of_a_wall():
    # the robot 0.15 m from a closed wall: its side is reachable from the nearest clear cell
    policy = obstacle_policy(window(grid(*_wall(23)), robot=(0.025, 0.025)), 3.0, 0.2, reachable_only=True)
    assert policy[20, 10] > 0.0
    assert policy[20, 35] == 0.0


# --- distance (eq. 4.2) -----------------------------------------------------------------------
# 0.25 m cells and a robot on a cell centre: distances along a row are exact multiples of 0.25 m.

COARSE = dict(res=0.25, n=16, origin=(-2.0, -2.0))            # centres -1.875 + 0.25 k; robot cell 8
COARSE_ROBOT = (0.125, 0.125)


def test_distance_policy_follows_the_exponential_between_d_min_and_d_max():
    d_min, d_max = 0.5, 1.5
    c = (math.log(4.0) + 1.5 * math.log(3.0)) / (d_max - d_min)
    policy = distance_policy(window(grid(**COARSE), COARSE_ROBOT), d_min, d_max)
    assert policy[8, 10] == pytest.approx(1.0, rel=1e-6)                          # d_r = d_min
    assert policy[8, 12] == pytest.approx(math.exp(-c * 0.5), rel=1e-5)            # d_r = 1.0
    assert policy[8, 14] == pytest.approx(math.exp(-c * 1.0), rel=1e-5)            # d_r = d_max
    assert policy[8, 14] == pytest.approx(1.0 / (4.0 * 3.0 ** 1.5), rel=1e-5)      # the Tukey fence: ~0.048
    assert policy[11, 12] == pytest.approx(math.exp(-c * (math.hypot(0.75, 1.0) - d_min)), rel=1e-5)


def test_distance_policy_is_zero_outside_d_min_to_d_max():
    policy = distance_policy(window(grid(**COARSE), COARSE_ROBOT), 0.5, 1.5)
    assert policy[8, 8] == 0.0                                # the robot's cell
    assert policy[8, 9] == 0.0                                # 0.25 m < d_min
    assert policy[8, 15] == 0.0                               # 1.75 m > d_max
    assert policy[8, 1] == 0.0                                # 1.75 m behind


def test_distance_policy_ignores_the_direction():
    policy = distance_policy(window(grid(**COARSE), COARSE_ROBOT), 0.5, 1.5)
    assert policy[8, 2] == pytest.approx(policy[8, 14], rel=1e-6)    # 1.5 m behind = 1.5 m ahead
    assert policy[12, 8] == pytest.approx(policy[8, 12], rel=1e-6)   # 1.0 m to the left = 1.0 m ahead



# --- direction (eq. 4.3) ----------------------------------------------------------------------

def test_direction_policy_is_one_along_the_heading_and_gaussian_in_the_bearing():
    sigma = 0.6
    policy = direction_policy(window(grid()), 0.0, sigma)
    assert policy[20, 35] == pytest.approx(1.0)                                       # straight ahead
    assert policy[35, 20] == pytest.approx(math.exp(-(math.pi / 2) ** 2 / (2 * sigma ** 2)), rel=1e-5)
    assert policy[30, 30] == pytest.approx(math.exp(-(math.pi / 4) ** 2 / (2 * sigma ** 2)), rel=1e-5)
    assert policy[10, 30] == pytest.approx(policy[30, 30], rel=1e-6)                   # symmetric


def test_direction_policy_wraps_the_angle_difference_to_pi():
    sigma, heading = 0.6, math.pi - 0.1
    policy = direction_policy(window(grid()), heading, sigma)
    # the cell 10 cells back and 1 cell down: bearing atan2(-1, -10) ~ -3.04, just past -pi from the heading
    phi = math.atan2(-1.0, -10.0)
    error = phi - heading + 2 * math.pi                        # ~0.2 rad, not ~-6.08
    assert abs(error) < 0.25
    assert policy[19, 10] == pytest.approx(math.exp(-error ** 2 / (2 * sigma ** 2)), rel=1e-4)
    assert policy[19, 10] > 0.9


# --- attractors (eq. 4.4 and the RL grid) -----------------------------------------------------

def test_attractor_is_a_gaussian_around_the_point():
    sigma, point = 0.4, (0.525, 0.025)                                # the centre of cell (20, 30)
    policy = attractor_policy(window(grid()), point, sigma)
    assert policy[20, 30] == pytest.approx(1.0)
    assert policy[20, 20] == pytest.approx(math.exp(-0.5 ** 2 / (2 * sigma ** 2)), rel=1e-5)
    assert policy[24, 33] == pytest.approx(math.exp(-0.25 ** 2 / (2 * sigma ** 2)), rel=1e-5)   # a (4, 3) offset


def test_attractor_without_a_point_is_uniform():
    assert np.all(attractor_policy(window(grid()), None, 0.4) == 1.0)
    assert np.all(uniform_policy(window(grid())) == 1.0)


# --- fusion (eqs. 4.5-4.6) --------------------------------------------------------------------

def test_fusion_is_the_normalised_product_and_its_argmax():
    w = window(grid())
    a = np.full((N, N), 0.5, np.float32)
    b = np.full((N, N), 0.5, np.float32)
    a[5, 7], b[5, 7] = 1.0, 0.9                 # product 0.9: the best
    a[30, 30], b[30, 30] = 1.0, 0.0             # a's best, vetoed by b
    fused = fuse(w, [a, b])
    total = (N * N - 2) * 0.25 + 0.9
    assert fused.cell == (5, 7)
    assert float(fused.grid.sum()) == pytest.approx(1.0, abs=1e-5)
    assert fused.grid[5, 7] == pytest.approx(0.9 / total, rel=1e-5)
    assert fused.grid[30, 30] == 0.0
    assert fused.maximum == pytest.approx(0.9 / total, rel=1e-5)


@pytest.mark.parametrize("near, far", [((21, 21), (38, 38)), ((19, 20), (2, 3)),
                                       ((20, 22), (20, 39)), ((22, 19), (39, 0))])
def test_fusion_tie_goes_to_the_cell_furthest_from_the_robot(near, far):
    w = window(grid())
    policy = np.full((N, N), 0.25, np.float32)
    policy[near] = policy[far] = 1.0
    assert w.distance[near] < w.distance[far]
    assert fuse(w, [policy, uniform_policy(w)]).cell == far


def test_fusion_tie_rule_does_not_depend_on_raster_order():
    w = window(grid())
    policy = np.full((N, N), 0.25, np.float32)
    policy[2, 2] = policy[21, 21] = 1.0          # far cell first in raster order
    assert fuse(w, [policy]).cell == (2, 2)
    policy = np.full((N, N), 0.25, np.float32)
    policy[38, 38] = policy[19, 19] = 1.0        # far cell last in raster order
    assert fuse(w, [policy]).cell == (38, 38)


def test_fusion_without_any_allowed_cell_gives_no_subgoal():
    w = window(grid())
    a = np.zeros((N, N), np.float32)
    a[:, :20] = 1.0
    b = np.zeros((N, N), np.float32)
    b[:, 20:] = 1.0                              # disjoint supports: the product is all 0
    fused = fuse(w, [a, b])
    assert fused.cell is None
    assert fused.maximum == 0.0
    assert np.all(fused.grid == 0.0)


# --- predicted occupancy of moving obstacles (beyond the thesis) --------------------------------

def test_the_cells_a_mover_will_sweep_count_as_obstacles():
    from sinav_core.planner.moving import MovingObstacles, occupied_by_movers

    # a 0.1 m person at (0.5, -0.8) walking +y at 0.5 m/s: over 2 s it sweeps x = 0.5, y in [-0.8, 0.2]
    person = MovingObstacles.of(10.0, [(0.5, -0.8, 0.0, 0.5, 0.0, 0.0, 0.0, 0.1, 0.0)])
    g = grid()
    swept = occupied_by_movers(g, person, 10.0, 0.0, tuple(np.arange(0.0, 2.01, 0.25)))
    here = occupied_by_movers(g, person, 10.0, 0.0)
    col = 30                                   # x = 0.525
    assert swept[3, col] and swept[23, col] and not swept[26, col]      # y = -0.825 ... 0.175; not 0.325
    assert here[3, col] and not here[10, col]                           # now: only around y = -0.8
    policy = obstacle_policy(window(g), 3.0, 0.2, reachable_only=False, predicted=swept)
    assert policy[20, col] == 0.0 and policy[20, col - 5] == 0.0        # on the path and 0.125 m off it
    assert policy[20, 20] == pytest.approx(1.0 - math.exp(-3.0 * (col - 20 - 2) * RES), rel=0.05)
    assert policy[20, 36] > 0.0                                         # beyond it (reachable_only is off)
    behind = obstacle_policy(window(g), 3.0, 0.2, reachable_only=True, predicted=swept)
    assert behind[20, 36] > 0.0                                         # the path ends at y = 0.3: go round


def test_the_decision_avoids_a_crossing_persons_path_but_not_a_stale_prediction():
    from sinav_core.planner.moving import STALE_MOVERS
    from sinav_core.si.params import SIParams
    from sinav_core.si.system import SharedIntelligence
    from sinav_core.tracking import TrackReport

    big = grid(n=120, origin=(-3.0, -3.0))
    robot = (0.0, 0.0, 0.0)
    params = SIParams(moving_horizon=2.0)
    # a person 1.2 m ahead, 1 m to the right, walking left at 0.6 m/s: across the subgoals straight ahead
    certain = (0.0, 0.0, 0.0, 0.0)
    person = (5.0, [TrackReport(1, 1.2, -1.0, 0.0, 0.6, certain, certain, 0.25, True, 20, 0.0, 0.0, 0.0, 0.0)])
    plain = SharedIntelligence(SIParams()).decide(big, robot, 5.0, person)          # horizon 0: the thesis
    avoiding = SharedIntelligence(params).decide(big, robot, 5.0, person)
    stale = SharedIntelligence(params).decide(big, robot, 5.0 + STALE_MOVERS + 0.1, person)
    assert plain.subgoal[0] > 0.8 and abs(plain.subgoal[1]) < 0.1                   # straight ahead
    assert stale.subgoal == pytest.approx(plain.subgoal)
    x, y = avoiding.subgoal[:2]
    times = np.arange(0.0, 2.01, 0.05)
    room = np.hypot(x - 1.2, y - (-1.0 + 0.6 * times)).min() - 0.25
    assert room > params.safety_radius - 0.05                                       # clear of the swept strip
    assert x < 1.2                                                                  # and not beyond it
    assert avoiding.grids["obstacle"][60 + int(0.5 / 0.05), 60 + int(1.2 / 0.05)] == 0.0
