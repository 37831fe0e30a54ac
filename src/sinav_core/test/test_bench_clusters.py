"""The pilot dataset is repeatable, and the benchmarks report well-formed figures."""

from __future__ import annotations

import numpy as np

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
    entry = load_dataset()[3]                      # static_1
    perfect = quality(entry, ClusterParams(algorithm="dbscan", threshold=0.95))
    assert perfect["objects"] >= 2
    assert perfect["closest_error_m"] >= 0.0
    assert perfect["merged"] <= perfect["objects"]


def test_bench_preprocess_figures():
    result = bench_preprocess(repeats=1)
    assert result["maps"] == 18
    assert 0 < result["median_ms"] <= result["p95_ms"]
    assert result["naive_birch_median_ms"] > result["median_ms"]
    assert set(result["quality"]) == {"default", "naive_birch"}
