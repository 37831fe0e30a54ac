"""``sinav bench nav``: a world's trials are the same whichever other worlds the run includes; each
rate comes with its interval; a contact's cause; two runs are compared trial by trial (``sinav
bench nav-compare``)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from sinav_core.benchmarks.nav import (CONTACT_CAUSES, NavCompareError, TrackWitness, bench_nav, compare_nav,
                                       contact_cause)
from sinav_core.cli import main
from sinav_core.planner import NavParams
from sinav_core.stack import NavStack
from sinav_core.testing.worlds import pacing_hall
from sinav_sim.robot import Pose2D
from sinav_sim.simulator import CollisionEvent, Simulator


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
    assert world["contact_causes"] == dict.fromkeys(CONTACT_CAUSES, 0)
    assert [o["cause"] for o in world["outcomes"]] == [None, None]


def test_a_contacts_cause_is_what_the_tracks_said_a_second_before(tmp_path):
    """In the pacing hall the person walks up x = 0 at 0.4 m/s: at t = 4 s it is at (0, -0.4), at
    t = 5 s at (0, 0). A contact at 5 s is judged by the tracks of 4 s (the last snapshot at least
    CONTACT_LEAD before it, not the later one)."""
    world = Simulator(str(pacing_hall(tmp_path)), seed=0).world
    person = CollisionEvent(5.0, "person", (0.0, 0.0), Pose2D(0.0, 0.3, 0.0))

    def cause(*track: float) -> str:
        misleading = (4.5, np.array([[5.0, 5.0, 0.0, 0.0, 1.0]]))
        return contact_cause(world, person, [(4.0, np.array([track]).reshape(-1, 5)), misleading])

    assert cause(0.0, -0.4, 0.0, 0.4, 1.0) == "predicted"
    assert cause(0.05, -0.45, 0.0, 0.4, 1.0) == "predicted"        # within the prediction's 0.2 m
    assert cause(0.0, -0.4, 0.0, -0.4, 1.0) == "mispredicted"       # 0.8 m off at the contact
    assert cause(0.0, -0.4, 0.0, 0.4, 0.0) == "not_moving"
    assert cause(1.0, -0.4, 0.0, 0.4, 1.0) == "untracked"           # no track within 0.5 m
    assert cause() == "untracked"
    assert contact_cause(world, person, []) == "untracked"
    wall = CollisionEvent(5.0, "wall_north", (0.0, 2.5), Pose2D(0.0, 2.2, 0.0))
    assert contact_cause(world, wall, []) == "static"


@pytest.mark.parametrize("track, cause", [(True, "predicted"), (False, "untracked")])
def test_a_robot_that_does_not_give_way_hits_a_person_it_foresaw(tmp_path, track, cause):
    """Driving across the pacing hall without giving way, the robot hits the person: foreseen when
    the tracker ran (a constant walk), untracked without it."""
    sim = Simulator(str(pacing_hall(tmp_path)), seed=0)
    sim.reset(seed=0)
    stack = NavStack(sim, nav_params=NavParams(moving_obstacles=False), track=track)
    stack.reset_perception()
    witness = TrackWitness(stack)
    outcome = stack.navigate((2.5, 0.0, 0.0), timeout=20.0, observe=witness.observe)
    assert outcome.collisions and outcome.collisions[0].obstacle == "person"
    assert contact_cause(sim.world, outcome.collisions[0], witness.snapshots) == cause
    # kept until the first contact, not to the end of the trip
    assert bool(witness.snapshots) == track
    assert all(time <= outcome.collisions[0].time for time, _ in witness.snapshots)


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
