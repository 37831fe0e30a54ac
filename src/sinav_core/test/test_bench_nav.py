"""``sinav bench nav``: a world's trials are the same whichever other worlds the run includes; each
rate comes with its interval."""

from __future__ import annotations

from sinav_core.benchmarks.nav import bench_nav


def test_a_worlds_trials_do_not_depend_on_the_other_worlds_run():
    alone = bench_nav(worlds=("static_1",), trials=1, progress=False)
    after_another = bench_nav(worlds=("static_2", "static_1"), trials=1, progress=False)
    assert alone["worlds"]["static_1"] == after_another["worlds"]["static_1"]
    assert alone["worlds"]["static_1"]["mean_time_s"] != after_another["worlds"]["static_2"]["mean_time_s"]
    world = alone["worlds"]["static_1"]
    low, high = world["success_rate_ci95"]
    assert low < world["success_rate"] <= high and world["collision_rate_ci95"][0] == 0.0
