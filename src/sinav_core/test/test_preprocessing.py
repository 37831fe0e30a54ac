"""Pre-processing on hand-made grids: clusters, closest points, state layout, padding, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sinav_core.costgrid import CostGrid
from sinav_core.preprocessing import L_MAX, ClusterParams, PreprocessingError, build_state, find_clusters

RES = 0.025


def grid_with(*rects, size=160, value=100) -> CostGrid:
    """A 4 x 4 m grid centred on the origin with rectangles (x0, y0, x1, y1) [m] set to ``value``."""
    data = np.zeros((size, size), dtype=int)
    origin = (-size * RES / 2, -size * RES / 2)
    for x0, y0, x1, y1 in rects:
        c0, c1 = int((x0 - origin[0]) / RES), int((x1 - origin[0]) / RES)
        r0, r1 = int((y0 - origin[1]) / RES), int((y1 - origin[1]) / RES)
        data[r0:r1, c0:c1] = value
    return CostGrid.from_occupancy(data.ravel(), size, size, RES, origin)


TWO_BOXES = [(1.0, -0.2, 1.4, 0.2), (-1.6, 1.0, -1.0, 1.4)]


@pytest.mark.parametrize("algorithm", ["birch", "dbscan", "meanshift"])
def test_two_boxes_two_clusters_nearest_first(algorithm):
    clusters = find_clusters(grid_with(*TWO_BOXES), (0.0, 0.0), ClusterParams(algorithm=algorithm))
    assert len(clusters) == 2
    near, far = clusters
    assert near.closest_point[0] == pytest.approx(1.0 + RES / 2, abs=1e-9)
    assert abs(near.closest_point[1]) <= RES
    assert near.distance == pytest.approx(1.0125, abs=0.02)
    assert near.centroid == pytest.approx((1.2, 0.0), abs=0.02)
    assert near.size == 16 * 16
    assert far.distance == pytest.approx(math.hypot(1.0, 1.0), abs=0.03)


def test_alpha_shape_closest_point_lies_on_the_outline():
    grid = grid_with(*TWO_BOXES)
    cell = find_clusters(grid, (0.0, 0.0), ClusterParams(boundary="closest_point"))[0]
    outline = find_clusters(grid, (0.0, 0.0), ClusterParams(boundary="alpha_shape"))[0]
    # The outline runs through the boundary cells' centres: its nearest point is at most as far.
    assert outline.distance <= cell.distance + 1e-9
    assert outline.closest_point[0] == pytest.approx(1.0 + RES / 2, abs=1e-6)
    assert abs(outline.closest_point[1]) <= RES


def test_threshold_selects_cells():
    faint = grid_with((1.0, -0.2, 1.4, 0.2), value=50)
    assert len(find_clusters(faint, (0, 0), ClusterParams(threshold=0.3))) == 1
    assert find_clusters(faint, (0, 0), ClusterParams(threshold=0.95)) == []


def test_empty_grid_and_padding():
    empty = grid_with()
    assert find_clusters(empty, (0, 0)) == []
    state8 = build_state((0.0, 0.0), (0.5, -0.25), [], size=8)
    assert state8.tolist() == [0.5, -0.25] + [L_MAX] * 6
    state14 = build_state((0.0, 0.0), (0.5, -0.25), [], size=14)
    assert state14.tolist() == [0.5, -0.25] + [L_MAX] * 6 + [0.0] * 6


def test_state_layout_8_and_14():
    clusters = find_clusters(grid_with(*TWO_BOXES), (0.0, 0.0))
    s8 = build_state((0.0, 0.0), (1.0, 2.0), clusters, size=8)
    s14 = build_state((0.0, 0.0), (1.0, 2.0), clusters, size=14)
    assert s8.shape == (8,) and s14.shape == (14,)
    assert s8[:2].tolist() == [1.0, 2.0]
    assert s8[2] == pytest.approx(clusters[0].distance) and s8[3] == pytest.approx(clusters[1].distance)
    assert s14[2] == pytest.approx(clusters[0].closest_point[0]) and s14[8] == pytest.approx(clusters[0].closest_point[1])
    assert np.all(s8[4:] == L_MAX)


def test_far_clusters_are_clipped_to_l_max():
    clusters = find_clusters(grid_with((1.9, 1.9, 2.0, 2.0)), (0.0, 0.0))
    state = build_state((0.0, 0.0), (0.0, 0.0), clusters, size=14)
    assert math.hypot(state[2], state[8]) == pytest.approx(L_MAX, abs=1e-5)


@pytest.mark.parametrize("call, message", [
    (lambda: build_state((0, 0), (math.nan, 0), [], 14), "must be finite"),
    (lambda: build_state((0, 0), (0, 0), [], 9), "state size must be 8 or 14"),
    (lambda: ClusterParams(algorithm="kmeans"), "algorithm must be one of"),
    (lambda: ClusterParams(boundary="hull"), "boundary must be one of"),
    (lambda: find_clusters(grid_with(), (0, 0), ClusterParams(threshold=0.0)), "threshold must be in"),
    (lambda: ClusterParams(unknown_probability=1.5), "unknown_probability must be in \\[0, 1\\], got 1.5"),
])
def test_bad_input_errors_name_the_problem(call, message):
    with pytest.raises(PreprocessingError, match=message):
        call()


def test_unknown_cells_count_as_unknown_probability():
    unknown = grid_with((1.0, -0.2, 1.4, 0.2), value=-1)
    assert find_clusters(unknown, (0.0, 0.0)) == []
    clusters = find_clusters(unknown, (0.0, 0.0), ClusterParams(unknown_probability=0.5))
    assert len(clusters) == 1 and clusters[0].size == 16 * 16
    assert find_clusters(unknown, (0.0, 0.0), ClusterParams(unknown_probability=0.5, threshold=0.6)) == []


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.9, 1.5), st.floats(-1.9, 1.5), st.floats(0.05, 0.4)), max_size=8),
       st.tuples(st.floats(-2, 2), st.floats(-2, 2)))
def test_state_invariants(boxes, goal):
    grid = grid_with(*[(x, y, x + w, y + w) for x, y, w in boxes])
    clusters = find_clusters(grid, (0.0, 0.0))
    distances = [c.distance for c in clusters]
    assert distances == sorted(distances)
    state = build_state((0.0, 0.0), goal, clusters, size=8)
    assert np.all(np.isfinite(state))
    assert np.all((state[2:] >= 0) & (state[2:] <= L_MAX + 1e-6))


def test_sector_state_hand_made_grid():
    from sinav_core.preprocessing import build_sector_state, rl_state, sector_ranges

    values = np.zeros((80, 80), dtype=int)     # 4 x 4 m at 0.05 m, origin (-2, -2): the robot at the centre
    values[40, 60] = 100              # lethal cell centred at (1.025, 0.025)
    values[10:12, 40] = 99            # inscribed cells below the robot, centres at y = -1.475, -1.425
    values[40, 10] = 98               # inflated but not inscribed: not blocked
    values[45, 45] = -1               # unknown (0.39 m away in sector 2): not blocked
    grid = CostGrid.from_occupancy(values.ravel(), 80, 80, 0.05, (-2.0, -2.0))
    ranges = sector_ranges(grid, (0.0, 0.0), 4)     # sectors [-pi, -pi/2), [-pi/2, 0), [0, pi/2), [pi/2, pi)
    assert ranges[2] == pytest.approx(np.hypot(1.025, 0.025) - 0.025)
    assert ranges[1] == pytest.approx(np.hypot(0.025, 1.425) - 0.025)
    assert ranges[0] == ranges[3] == 2.0
    state = build_sector_state((0.0, 0.0), (1.0, -0.5), ranges)
    assert state.tolist()[:2] == [1.0, -0.5] and len(state) == 6
    assert np.array_equal(rl_state(grid, (0.0, 0.0), (1.0, -0.5), [], 6, sectors=4), state)
    with pytest.raises(PreprocessingError, match="2 \\+ sectors"):
        rl_state(grid, (0.0, 0.0), (1.0, -0.5), [], 14, sectors=4)


def _report(track_id, x, y, vx, vy, moving=True):
    from sinav_core.tracking import TrackReport

    return TrackReport(track_id, x, y, vx, vy, (0.01, 0.0, 0.0, 0.01), (0.01, 0.0, 0.0, 0.01), 0.25, moving, 20,
                       0.0, 0.0, 0.0, 0.0)


def test_mover_features_nearest_moving_first_predicted_clipped_and_padded():
    from sinav_core.preprocessing.state import mover_features

    reports = [_report(1, 3.0, 0.0, -0.5, 0.0),          # far: clipped to l_max along its direction
               _report(2, 0.0, 1.0, 0.0, 0.4),           # 0.5 s later at (0, 1.2): the nearest
               _report(3, 0.5, 0.0, 0.0, 0.0, moving=False)]   # static tracks are the sectors' business
    features = mover_features((0.0, 0.0), 10.5, (10.0, reports), 3).reshape(3, 4)
    assert features[0] == pytest.approx([0.0, 1.2, 0.0, 0.4])
    assert features[1] == pytest.approx([L_MAX, 0.0, -0.5, 0.0])     # at 2.75 m, seen 2 m away
    assert features[2] == pytest.approx([L_MAX, 0.0, 0.0, 0.0])      # padding
    assert mover_features((0.0, 0.0), 0.0, None, 2) == pytest.approx([L_MAX, 0, 0, 0, L_MAX, 0, 0, 0])


def test_rl_state_appends_mover_features_and_checks_the_size():
    from sinav_core.params import FieldError
    from sinav_core.preprocessing import StateParams, rl_state

    grid = grid_with(*TWO_BOXES)
    tracks = (0.0, [_report(1, 0.0, -1.0, 0.3, 0.0)])
    state = rl_state(grid, (0.0, 0.0), (1.0, 0.0), [], 18 + 8, sectors=16, movers=2, tracks=tracks, now=0.0)
    assert state.dtype == np.float32 and state.shape == (26,)
    assert state[:18] == pytest.approx(rl_state(grid, (0.0, 0.0), (1.0, 0.0), [], 18, sectors=16))
    assert state[18:] == pytest.approx([0.0, -1.0, 0.3, 0.0, L_MAX, 0.0, 0.0, 0.0])
    clusters = find_clusters(grid, (0.0, 0.0))
    assert rl_state(grid, (0.0, 0.0), (1.0, 0.0), clusters, 14 + 4, movers=1, tracks=tracks).shape == (18,)
    with pytest.raises(PreprocessingError, match="2 \\+ sectors \\+ 4 x movers = 26"):
        rl_state(grid, (0.0, 0.0), (1.0, 0.0), [], 18, sectors=16, movers=2)
    with pytest.raises(FieldError, match="must be 26 \\(2 \\+ sectors \\+ 4 x movers\\), got 18"):
        StateParams(state_size=18, sectors=16, movers=2)


# --- BIRCH: our implementation against scikit-learn's ---------------------------------------------------------


def _same_centres(a: np.ndarray, b: np.ndarray) -> bool:
    order = lambda c: c[np.lexsort((c[:, 1], c[:, 0]))]
    return a.shape == b.shape and np.allclose(order(a), order(b), rtol=0, atol=1e-9)


def test_birch_subclusters_are_sklearns_on_the_pilot_costmaps():
    from sinav_core.benchmarks.clusters import load_dataset, sklearn_subclusters
    from sinav_core.preprocessing.birch import birch_subclusters
    from sinav_core.preprocessing.clusters import label_cells

    for entry in load_dataset():
        for params in (ClusterParams(), ClusterParams(pool=1, threshold=0.95)):   # pool 1: thousands of points
            seen = []
            capture = lambda points, threshold, into=seen: into.append(points) or birch_subclusters(points, threshold)
            label_cells(entry["grid"], params, subclusters=capture)
            points = seen[0]
            assert _same_centres(birch_subclusters(points, 0.25), sklearn_subclusters(points, 0.25)), entry["world"]


def test_birch_tree_splits_as_sklearns():
    from sklearn.cluster import Birch

    from sinav_core.preprocessing.birch import birch_subclusters

    rng = np.random.default_rng(0)
    for n in (1, 2, 60, 400, 2000):   # 2000 points in radius-0.1 subclusters: a tree of several levels
        points = rng.uniform(-3, 3, size=(n, 2))
        for threshold, branching in ((0.1, 50), (0.4, 5)):
            ours = birch_subclusters(points, threshold, branching)
            theirs = Birch(threshold=threshold, branching_factor=branching, n_clusters=None).fit(points)
            assert _same_centres(ours, theirs.subcluster_centers_), (n, threshold, branching)


def test_birch_rejects_bad_input():
    from sinav_core.preprocessing.birch import birch_subclusters

    with pytest.raises(ValueError, match="shape"):
        birch_subclusters(np.zeros((3, 3)), 0.25)
    with pytest.raises(ValueError, match="threshold"):
        birch_subclusters(np.zeros((3, 2)), 0.0)
