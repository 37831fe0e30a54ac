"""The pilot dataset is repeatable, and the benchmarks report well-formed figures."""

from __future__ import annotations

import numpy as np
import pytest

from sinav_core.benchmarks.clusters import DATASET, bench_preprocess, load_dataset, make_dataset, quality
from sinav_core.preprocessing import ClusterParams


def test_dataset_is_repeatable(tmp_path):
    fresh = make_dataset(tmp_path / "pilot.npz")
    shipped, remade = np.load(DATASET), np.load(fresh)
    assert len(shipped["world"]) == 18
    assert np.array_equal(shipped["occupancy"], remade["occupancy"]), \
        "the simulator/costmap changed: regenerate bags/pilot_costmaps.npz with `sinav bench clusters --make-dataset`"
    assert np.array_equal(shipped["robot"], remade["robot"])


def test_quality_against_ground_truth():
    entry = load_dataset()[3]                      # static_1: three obstacles in view
    good = quality(entry, ClusterParams(algorithm="dbscan", threshold=0.95))
    assert (good["objects"], good["merged"], good["split"]) == (3, 0, 0)
    assert good["closest_error_m"] == pytest.approx(0.0, abs=0.01)
    # Broken clusterings must score badly: one cluster for everything (5 m BIRCH subclusters)
    # merges every object and reports the far ones at the nearest one's distance; a tiny DBSCAN
    # neighbourhood splits the objects into fragments.
    lumped = quality(entry, ClusterParams(algorithm="birch", birch_threshold=5.0))
    assert lumped["merged"] == 3 and lumped["closest_error_m"] > 0.3
    fragmented = quality(entry, ClusterParams(algorithm="dbscan", threshold=0.95, dbscan_eps=0.03,
                                              dbscan_min_samples=1))
    assert fragmented["split"] > 10


def test_bench_preprocess_figures():
    result = bench_preprocess(repeats=1)
    assert result["maps"] == 18
    assert 0 < result["median_ms"] <= result["p95_ms"]
    assert result["naive_birch_median_ms"] > result["median_ms"]
    assert set(result["quality"]) == {"default", "sklearn_birch", "naive_birch"}
    # Our BIRCH gives sklearn's clusters on the pilot maps, so the same quality.
    assert result["quality"]["default"] == result["quality"]["sklearn_birch"]
