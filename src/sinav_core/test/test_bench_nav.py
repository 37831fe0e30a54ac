"""``sinav bench nav``: a world's trials are the same whichever other worlds the run includes; each
rate comes with its interval; a contact's cause; two runs are compared trial by trial (``sinav
bench nav-compare``)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from sinav_core.benchmarks.nav import (CONTACT_CAUSES, CONTACT_LEAD, NavCompareError, TrackWitness, bench_nav,
                                       compare_nav, contact_cause)
from sinav_core.cli import main
from sinav_core.planner import NavParams
from sinav_core.stack import NavStack
from sinav_core.testing.worlds import pacing_hall
from sinav_core.tracking import Detection
from sinav_sim.robot import Pose2D
from sinav_sim.simulator import CollisionEvent, Simulator, Tick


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
    t = 5 s at (0, 0). A contact at 5 s is judged by the tracks of 4 s (the newest snapshot at
    least CONTACT_LEAD before it, neither an older nor a later one)."""
    world = Simulator(str(pacing_hall(tmp_path)), seed=0).world
    person = CollisionEvent(5.0, "person", (0.0, 0.0), Pose2D(0.0, 0.3, 0.0))
    misleading = np.array([[5.0, 5.0, 0.0, 0.0, 1.0]])

    def cause(*track: float) -> str:
        return contact_cause(world, person, [(3.0, misleading), (4.0, np.array([track]).reshape(-1, 5)),
                                             (4.5, misleading)])

    assert cause(0.0, -0.4, 0.0, 0.4, 1.0) == "predicted"
    assert cause(0.15, -0.4, 0.0, 0.4, 1.0) == "predicted"          # 0.15 m off at the contact
    assert cause(0.25, -0.4, 0.0, 0.4, 1.0) == "mispredicted"       # 0.25 m off: beyond 0.2 m
    assert cause(0.0, -0.4, 0.0, -0.4, 1.0) == "mispredicted"       # walking the other way: 0.8 m off
    assert cause(0.0, -0.4, 0.0, 0.4, 0.0) == "not_moving"
    assert cause(0.45, -0.4, 0.0, 0.4, 0.0) == "not_moving"         # its track: within 0.5 m
    assert cause(0.55, -0.4, 0.0, 0.4, 1.0) == "untracked"          # no track within 0.5 m
    assert cause() == "untracked"
    assert contact_cause(world, person, []) == "untracked"
    # a contact sooner than CONTACT_LEAD after the first snapshot: judged by the first one
    early = CollisionEvent(4.4, "person", (0.0, 0.0), Pose2D(0.0, 0.3, 0.0))
    ahead = np.array([[0.0, -0.4, 0.0, 0.4, 1.0]])
    assert contact_cause(world, early, [(4.0, ahead), (4.2, misleading)]) == "predicted"   # not untracked
    wall = CollisionEvent(5.0, "wall_north", (0.0, 2.5), Pose2D(0.0, 2.2, 0.0))
    assert contact_cause(world, wall, []) == "static"


def test_the_witness_keeps_the_tracks_in_the_map_frame(tmp_path):
    """With the odometry's origin at (1, 2) facing +y, a track at odom (x, 0) moving along odom +x
    is at map (1, 2 + x) moving along map +y; of the snapshots older than CONTACT_LEAD only the
    newest is kept."""
    sim = Simulator(str(pacing_hall(tmp_path)), seed=0)
    sim.reset(seed=0, pose=(1.0, 2.0, math.pi / 2))
    stack = NavStack(sim, track=True)
    witness = TrackWitness(stack)
    scan = sim.laser_scan()
    for i in range(30):            # (fed no scans, a track is moving once 1 m from where it was born)
        stack.tracker.update(0.1 * i, [Detection((0.4 * 0.1 * i, 0.0), 0.25, 12)])
        witness.observe(Tick(0.1 * i, scan=scan))
    times = [t for t, _ in witness.snapshots]
    assert times[0] == pytest.approx(2.9 - CONTACT_LEAD) and len(times) == 11
    (row,) = witness.snapshots[-1][1]
    assert row[:2] == pytest.approx((1.0, 2.0 + 0.4 * 2.9), abs=0.02)
    assert row[2:4] == pytest.approx((0.0, 0.4), abs=0.05) and row[4] == 1.0


def test_a_robot_that_does_not_give_way_hits_a_person_it_foresaw(tmp_path):
    """Driving across the pacing hall without giving way, the robot hits the person: foreseen when
    the tracker ran (a constant walk), untracked without it; watching changes nothing."""
    trajectories = []
    for track, cause in ((True, "predicted"), (False, "untracked")):
        sim = Simulator(str(pacing_hall(tmp_path)), seed=0)
        sim.reset(seed=0)
        stack = NavStack(sim, nav_params=NavParams(moving_obstacles=False), track=track)
        stack.reset_perception()
        witness = TrackWitness(stack)
        outcome = stack.navigate((2.5, 0.0, 0.0), timeout=20.0, observe=witness.observe)
        contact = outcome.collisions[0]
        assert contact.obstacle == "person"
        assert contact_cause(sim.world, contact, witness.snapshots) == cause
        # kept until the first contact, not to the end of the trip, and from a second before it
        assert bool(witness.snapshots) == track
        if track:
            assert witness.snapshots[0][0] <= contact.time - CONTACT_LEAD < witness.snapshots[1][0]
            assert witness.snapshots[-1][0] <= contact.time
        trajectories.append(outcome.trajectory)
    sim.reset(seed=0)
    stack = NavStack(sim, nav_params=NavParams(moving_obstacles=False), track=False)
    stack.reset_perception()
    assert np.array_equal(stack.navigate((2.5, 0.0, 0.0), timeout=20.0).trajectory, trajectories[1])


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
