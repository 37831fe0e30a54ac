"""``sinav bench nav``: a world's trials are the same whichever other worlds the run includes."""

from __future__ import annotations

from sinav_core.benchmarks.nav import bench_nav


def test_a_worlds_trials_do_not_depend_on_the_other_worlds_run():
    alone = bench_nav(worlds=("static_1",), trials=1, progress=False)
    after_another = bench_nav(worlds=("static_2", "static_1"), trials=1, progress=False)
    assert alone["worlds"]["static_1"] == after_another["worlds"]["static_1"]
    assert alone["worlds"]["static_1"]["mean_time_s"] != after_another["worlds"]["static_2"]["mean_time_s"]
