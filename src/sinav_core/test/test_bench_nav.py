"""``sinav bench nav``: a world's trials are the same whichever other worlds the run includes; each
rate comes with its interval; two runs are compared trial by trial (``sinav bench nav-compare``)."""

from __future__ import annotations

import copy
import json

import pytest

from sinav_core.benchmarks.nav import NavCompareError, bench_nav, compare_nav
from sinav_core.cli import main


@pytest.fixture(scope="module")
def static_1():
    return bench_nav(worlds=("static_1",), trials=2, progress=False)


def test_a_worlds_trials_do_not_depend_on_the_other_worlds_run(static_1):
    alone = bench_nav(worlds=("static_1",), trials=1, progress=False)
    after_another = bench_nav(worlds=("static_2", "static_1"), trials=1, progress=False)
    assert alone["worlds"]["static_1"] == after_another["worlds"]["static_1"]
    assert alone["worlds"]["static_1"]["mean_time_s"] != after_another["worlds"]["static_2"]["mean_time_s"]
    world = static_1["worlds"]["static_1"]
    low, high = world["success_rate_ci95"]
    assert low < world["success_rate"] <= high and world["collision_rate_ci95"][0] == 0.0
    assert len(world["outcomes"]) == 2 and all(o["succeeded"] for o in world["outcomes"])


def test_two_runs_are_compared_trial_by_trial(static_1, tmp_path, capsys):
    assert compare_nav(static_1, static_1)["static_1"]["success_feasible"] == {
        "trials": 2, "base": 2, "new": 2, "better": [], "worse": [], "p_value": 1.0}
    changed = copy.deepcopy(static_1)
    changed["worlds"]["static_1"]["outcomes"][1].update(succeeded=False, contact=True)
    measures = compare_nav(static_1, changed)["static_1"]
    assert measures["success_feasible"]["worse"] == [1] and measures["contact_free"]["worse"] == [1]
    before, after = tmp_path / "before.json", tmp_path / "after.json"
    before.write_text(json.dumps(static_1))
    after.write_text(json.dumps(changed))
    assert main(["bench", "nav-compare", str(before), str(after)]) == 0
    table = capsys.readouterr().out
    assert "| static_1 | success feasible | 2/2 | 1/2 | 0 | 1 (1) | 1.00 |" in table


def test_runs_of_other_trials_or_other_files_are_refused(static_1, tmp_path, capsys):
    other_seed = dict(static_1, seed=1)
    with pytest.raises(NavCompareError, match="seed 0 against 1"):
        compare_nav(static_1, other_seed)
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(static_1))
    bad.write_text("{not json")
    assert main(["bench", "nav-compare", str(good), str(bad)]) == 2
    error = capsys.readouterr().err
    assert "bad.json: not JSON" in error and len(error.strip().splitlines()) == 1
    for broken, message in (({"worlds": {"static_1": {"outcomes": None}}}, "no per-trial outcomes"),
                            ({"seed": None}, "ran different trials: seed 0 against None")):
        bad.write_text(json.dumps(static_1 | broken))
        assert main(["bench", "nav-compare", str(good), str(bad)]) == 2
        error = capsys.readouterr().err
        assert message in error and "Traceback" not in error
    old = {k: v for k, v in static_1.items() if k != "seed"}       # from before the runs said their seed
    with pytest.raises(NavCompareError, match="no 'seed'"):
        compare_nav(old, static_1)
    assert main(["bench", "nav-compare", str(good), str(tmp_path)]) == 2        # a directory
    assert f"{tmp_path}: cannot be read" in capsys.readouterr().err


def test_worlds_only_one_run_has_are_left_out_with_a_warning(static_1, caplog):
    more = copy.deepcopy(static_1)
    more["worlds"]["static_2"] = more["worlds"]["static_1"]
    assert list(compare_nav(static_1, more)) == ["static_1"]
    assert "static_2" in caplog.text
