"""Replay regression in fast mode: the reference bags of bags/ replay to their recorded outputs, a
fresh fast-mode bag replays exactly across restarts, a deliberately changed parameter fails
`sinav bag replay --check` naming the topic, and bad input gets one clear line."""

from __future__ import annotations

import json

import pytest

from sinav_core.bags.references import REFERENCE_DIR
from sinav_core.bags.replay import CLUSTERS, COSTMAP, DECISION, GRIDS, ReplayError, compare_bags, replay_bag
from sinav_core.cli import main

REGENERATE = ("the library now computes other outputs from the reference bag's inputs: a bug, or a deliberate "
              "change — then run `./sinav bag references` and commit bags/ (docs/bags.md)")


def _topics(report):
    return {t.topic: t for t in report.topics}


def test_fast_mode_reference_replays_to_its_recorded_outputs():
    report = replay_bag(REFERENCE_DIR / "si_fast.bag")
    topics = _topics(report)
    assert report.passed, REGENERATE + "\n" + report.to_markdown()
    # The costmap is bit-identical; the decisions and grids agree to float32 rounding (the odometry's
    # yaw goes through a quaternion, and the RL actor's float32 output rounds a last bit differently).
    assert topics[COSTMAP].compared == topics[COSTMAP].recorded > 50
    assert topics[COSTMAP].max_difference == 0.0, REGENERATE
    assert topics[DECISION].compared == topics[DECISION].recorded > 50
    assert topics[DECISION].max_difference <= 1e-6, REGENERATE
    assert topics[GRIDS].compared >= 3 and topics[GRIDS].max_difference <= 1e-6, REGENERATE


def test_ros_mode_reference_replays_within_the_ros_tolerance():
    report = replay_bag(REFERENCE_DIR / "nav_ros.bag")
    topics = _topics(report)
    assert report.passed, REGENERATE + "\n" + report.to_markdown()
    clusters = topics[CLUSTERS]
    assert clusters.compared >= 0.9 * clusters.recorded > 50
    assert clusters.max_difference == 0.0, "the pre-processing of a recorded costmap is deterministic"
    costmap = topics[COSTMAP]
    assert costmap.compared == costmap.recorded - 1 > 50            # the first seeds the replay
    assert costmap.percentile(50) <= 0.005 and costmap.max_difference <= 0.05


def _short_run_bag(path, max_decisions=15):
    """Two targets of the SI experiment with a decision budget so small that both legs fail and
    the robot restarts (RESET) at each target."""
    from sinav_core.bags.recorder import BagRecorder
    from sinav_core.si.experiment import ExperimentParams, run_si

    with BagRecorder(path, grids_every=4) as recorder:
        run = run_si("si", 7, params=ExperimentParams(targets=2, max_decisions=max_decisions), recorder=recorder)
    assert [leg.reason for leg in run.legs] == ["too many decisions"] * 2
    return path


def test_fresh_fast_mode_bag_replays_exactly_across_restarts(tmp_path):
    report = replay_bag(_short_run_bag(tmp_path / "short.bag"))
    topics = _topics(report)
    for topic in (COSTMAP, GRIDS, DECISION):
        assert topics[topic].compared == topics[topic].recorded > 0, topic
        assert topics[topic].max_difference == 0.0, (topic, report.to_markdown())
    assert topics[CLUSTERS].recorded == 0     # fast mode calls the pre-processing, it has no clusters topic
    assert not report.notes          # a fast-mode bag is not seeded from its first costmap


def test_decisions_that_avoid_tracked_movers_replay_exactly_from_the_recorded_tracks(tmp_path):
    """With moving_horizon the decisions depend on /sinav/tracks: the run records them, the replay
    feeds them to the shared intelligence and gets every decision to the bit; replayed without
    the prediction the decisions differ, so the tracks are what made them."""
    from sinav_core.bags.recorder import BagRecorder
    from sinav_core.bags.replay import read_run
    from sinav_core.si.experiment import ExperimentParams, run_si
    from sinav_core.si.params import SIParams
    from sinav_core.testing.worlds import pacing_hall

    world = pacing_hall(tmp_path)
    bag = tmp_path / "pacing.bag"
    with BagRecorder(bag, grids_every=4) as recorder:
        run = run_si("si", 7, si_params=SIParams(moving_horizon=2.0),
                     params=ExperimentParams(world=str(world), give_way=True), recorder=recorder)
    assert [leg.reason for leg in run.legs] == ["reached"]
    tracks = [m.msg for m in read_run(bag) if m.topic == "/sinav/tracks"]
    assert sum(any(o.moving for o in msg.obstacles) for msg in tracks) > 20
    topics = _topics(replay_bag(bag))
    for topic in (COSTMAP, GRIDS, DECISION):
        assert topics[topic].compared == topics[topic].recorded > 0, topic
        assert topics[topic].max_difference == 0.0, topic
    without = tmp_path / "without.yaml"
    without.write_text("si:\n  moving_horizon: 0.0\n")
    assert not _topics(replay_bag(bag, overrides=without))[DECISION].passed


def test_mover_features_of_a_recorded_episode_replay_exactly_from_the_recorded_tracks(tmp_path):
    """An episode of an agent with mover features (people walking in office_dynamic) records its
    states with the tracks they came from; the replay recomputes every state to the bit from the
    recorded costmap and /sinav/tracks (to the float32 rounding of the sector distances, which the
    replay takes from the costmap message's float32 resolution), and without the mover features
    the states differ."""
    import dataclasses

    import numpy as np

    from sinav_core.bags.episodes import EpisodeBags
    from sinav_core.ddpg import load_config
    from sinav_core.ddpg.env import SubgoalEnv

    config = dataclasses.replace(load_config("sinav_agent4_movers"), max_actions=25)
    env = SubgoalEnv(config, seed=0)
    with EpisodeBags(tmp_path).recording(env, 0):
        state, _ = env.reset(seed=3, options={"episode": 0})
        states = [state]
        for _ in range(config.max_actions):
            state, _, terminated, truncated, _ = env.step(np.array([0.05, 0.0], dtype=np.float32))
            states.append(state)
            if terminated or truncated:
                break
    assert any(np.any(s[18:22] != [2.0, 0.0, 0.0, 0.0]) for s in states), "no person in view"
    clusters = _topics(replay_bag(tmp_path / "episode_00000.bag"))[CLUSTERS]     # the layout: its run_config
    assert clusters.compared == clusters.recorded == len(states)
    assert clusters.passed and clusters.max_difference <= 2e-7
    settings = tmp_path / "no_movers.yaml"
    settings.write_text("preprocessing:\n  state_size: 18\n  movers: 0\n")
    assert not _topics(replay_bag(tmp_path / "episode_00000.bag", overrides=settings))[CLUSTERS].passed


def test_bag_against_itself_has_no_difference():
    report = compare_bags(REFERENCE_DIR / "si_fast.bag", REFERENCE_DIR / "si_fast.bag")
    compared = [t for t in report.topics if t.compared]
    assert {t.topic for t in compared} == {COSTMAP, GRIDS, DECISION}
    assert all(t.max_difference == 0.0 for t in compared)


@pytest.mark.parametrize(("section", "change", "topic"), [
    ("costmap", "inflation_radius: 0.6", COSTMAP),
    ("si", "sigma_direction: 0.9", DECISION),
])
def test_a_changed_parameter_fails_the_check_and_names_the_topic(tmp_path, capsys, section, change, topic):
    params = tmp_path / "changed.yaml"
    params.write_text(f"{section}:\n  {change}\n")
    code = main(["bag", "replay", str(REFERENCE_DIR / "si_fast.bag"), "--check", "--params", str(params),
                 "--report", str(tmp_path / "report")])
    out, err = capsys.readouterr()
    assert code == 1
    assert topic in err.splitlines()[-1]
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    by_topic = {t["topic"]: t for t in report["topics"]}
    assert not by_topic[topic]["passed"] and by_topic[topic]["first_divergence_s"] is not None
    if topic == COSTMAP:       # stage by stage: the decisions, made from the recorded costmap, still agree
        assert by_topic[DECISION]["passed"]
    assert (tmp_path / "report" / f"worst_{topic.strip('/').replace('/', '_')}.png").stat().st_size > 1000


def test_truncated_bag_is_a_clear_error(tmp_path, capsys):
    data = (REFERENCE_DIR / "si_fast.bag").read_bytes()
    truncated = tmp_path / "truncated.bag"
    truncated.write_bytes(data[: len(data) // 3])
    with pytest.raises(ReplayError, match="truncated.bag"):
        replay_bag(truncated)
    assert main(["bag", "replay", str(truncated)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truncated.bag" in err[0] and "Traceback" not in err[0]


def test_user_errors_are_one_line_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("costmap:\n  inflation_radius: wide\n")
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("planner:\n  x: 1\n")
    report = tmp_path / "report"
    report.mkdir()
    (report / "old.md").write_text("keep me")
    bag = str(REFERENCE_DIR / "si_fast.bag")
    for argv, expected in (([bag, "--params", str(bad)], "inflation_radius"),
                           ([bag, "--params", str(unknown)], "planner"),
                           ([bag, "--topics", "/sinav/nothing"], "/sinav/nothing"),
                           ([bag, "--report", str(report)], "not empty")):
        assert main(["bag", "replay", *argv]) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expected in err[0], (argv, err)
    assert (report / "old.md").read_text() == "keep me"


def test_every_reference_bag_is_described_in_the_readme():
    from sinav_core.bags.references import REFERENCE_BAGS

    readme = (REFERENCE_DIR / "README.md").read_text()
    for name, how in REFERENCE_BAGS.items():
        assert f"| `{name}` | {how} |" in readme
        assert (REFERENCE_DIR / name).is_file()
