"""The live DDPG node trains against the ROS graph (sim, costmap, pre-processing, move_base) on a
real roscore, publishing /sinav/decision, and writes its episodes and checkpoint."""

from __future__ import annotations

import csv

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


def test_ddpg_node_trains_live(rospy_node, roscore, tmp_path):
    from sinav_msgs.msg import Decision

    config = tmp_path / "tiny.yaml"
    config.write_text("name: tiny\nactor_hidden: [16]\ncritic_hidden: [16]\nwarmup_steps: 2\nbatch_size: 2\n")
    decisions = []
    sub = rospy_node.Subscriber("/sinav/decision", Decision, decisions.append)
    out = tmp_path / "run"
    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "launch.log", world="static_1", rate=4,
                   config=config, mode="train", episodes=2, max_actions=3, out=out) as launch:
        launch.process.wait(timeout=240)
    sub.unregister()
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 2, launch.output()[-3000:]
    assert all(1 <= int(r["steps"]) <= 3 for r in rows)
    assert (out / "checkpoint.pt").is_file()
    assert decisions and decisions[0].source == "rl" and len(decisions[0].state) == 14
    assert all(0.02 - 1e-6 <= abs(a) <= 0.25 + 1e-6 for d in decisions for a in d.action)


def test_shipped_policy_infers_live_with_the_sector_state(rospy_node, roscore, tmp_path):
    """The shipped policy drives through the ROS graph: the pre-processing node publishes the
    18-element sector state the policy file asks for (no state arguments), the DDPG node decides
    and move_base executes."""
    from sinav_msgs.msg import Decision

    from sinav_core.ddpg.policy import SHIPPED_POLICY

    decisions = []
    sub = rospy_node.Subscriber("/sinav/decision", Decision, decisions.append)
    out = tmp_path / "run"
    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "launch.log", world="office", rate=4,
                   checkpoint=SHIPPED_POLICY, mode="infer", episodes=1, max_actions=4, out=out) as launch:
        launch.process.wait(timeout=240)
    sub.unregister()
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 1, launch.output()[-3000:]
    assert decisions and all(len(d.state) == 18 for d in decisions)
    assert not (out / "checkpoint.pt").exists(), "inference must not write a checkpoint"


def test_an_agent_with_movers_and_give_way_runs_on_a_graph_that_gives_way(rospy_node, roscore, tmp_path):
    """An agent whose state holds tracked movers and whose subgoals move_base executes giving way:
    launched without give_way:=true the DDPG node stops at once naming the argument; with it, the
    pre-processing node publishes the 26-element state (sectors + movers from /sinav/tracks)."""
    from sinav_msgs.msg import Decision

    config = tmp_path / "movers.yaml"
    config.write_text("name: movers\nactor_hidden: [16]\ncritic_hidden: [16]\nwarmup_steps: 2\nbatch_size: 2\n"
                      "sectors: 16\nmovers: 2\nstate_size: 26\ngive_way: true\n")
    arguments = dict(world="office_dynamic", rate=4, config=config, mode="train", episodes=1, max_actions=3)
    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "refused.log", out=tmp_path / "refused",
                   **arguments) as launch:
        launch.process.wait(timeout=120)
    assert "launch ddpg_sim.launch with give_way:=true" in launch.output()
    decisions = []
    sub = rospy_node.Subscriber("/sinav/decision", Decision, decisions.append)
    out = tmp_path / "run"
    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "launch.log", out=out, give_way="true",
                   **arguments) as launch:
        launch.process.wait(timeout=240)
    sub.unregister()
    assert len(list(csv.DictReader((out / "episodes.csv").open()))) == 1, launch.output()[-3000:]
    assert decisions and all(len(d.state) == 26 for d in decisions)


@pytest.mark.slow
def test_live_training_evaluates_resumes_and_saves_on_sigint(roscore, tmp_path):
    """The same run directory as `sinav train`: evaluations and best_actor.pt, a resumed run goes on
    from its checkpoint, and SIGINT (roslaunch's Ctrl-C) saves the checkpoint without a traceback."""
    import signal
    import time

    import torch

    config = tmp_path / "tiny.yaml"
    config.write_text("name: tiny\nactor_hidden: [16]\ncritic_hidden: [16]\nwarmup_steps: 2\nbatch_size: 2\n")
    out = tmp_path / "run"
    common = dict(world="static_1", rate=4, config=config, mode="train", max_actions=2, out=out)
    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "first.log", episodes=2, eval_every=1,
                   **common) as launch:
        launch.process.wait(timeout=240)
    evaluations = list(csv.DictReader((out / "evaluations.csv").open()))
    assert [int(r["episode"]) for r in evaluations] == [1, 2], launch.output()[-3000:]
    assert (out / "best_actor.pt").is_file() and (out / "actors" / "episode_00002.pt").is_file()
    assert torch.load(out / "checkpoint.pt", weights_only=False)["episode"] == 2

    with RosLaunch(roscore, "sinav_core", "ddpg_sim.launch", tmp_path / "resumed.log", episodes=200, resume="true",
                   **common) as launch:
        deadline = time.monotonic() + 240
        while len(list(csv.DictReader((out / "episodes.csv").open()))) < 4:
            assert time.monotonic() < deadline and launch.process.poll() is None, launch.output()[-3000:]
            time.sleep(0.5)
        launch.process.send_signal(signal.SIGINT)
        launch.process.wait(timeout=60)
        log = launch.output()
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows[:4]] == [0, 1, 2, 3]
    saved = torch.load(out / "checkpoint.pt", weights_only=False)["episode"]
    assert len(rows) >= saved >= 4, "the checkpoint holds every finished episode"
    assert "Traceback" not in log, log[-3000:]
