"""Offline training from bags: DDPG episodes recorded in fast mode (SubgoalEnv with a BagRecorder)
read by the python ``rosbag`` API and by rosbags alike; transitions from a hand-made bag equal
hand-computed ones, and from recorded episodes the environment's own; bad bags (truncated, corrupt,
a topic missing, an unknown type) give errors naming file, topic and offset while the good ones are
used; recording changes nothing; TD3+BC on a small collected dataset beats random subgoals; offline
training resumes exactly; CLI user errors are one line and exit 2. Real bags, real torch."""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest
import rosbag
import torch
from rosbags.rosbag1 import Reader, Writer

from sinav_core.bags import RECORDED_TYPES, BagRecorder, sinav_typestore
from sinav_core.bags.episodes import EpisodeBags
from sinav_core.bags.transitions import BagReadError, load_transitions, read_transitions
from sinav_core.cli import main
from sinav_core.ddpg import AgentConfig, load_config
from sinav_core.ddpg.behaviour import make_behaviour
from sinav_core.ddpg.collect import collect
from sinav_core.ddpg.env import SubgoalEnv
from sinav_core.ddpg.offline import OfflineArgs, train_offline
from sinav_core.ddpg.policy import SHIPPED_POLICY, export_policy, load_agent
from sinav_core.ddpg.rollout import RandomPolicy, evaluation_env, run_episodes
from sinav_core.preprocessing import Cluster, ClusterParams

#: The shipped agent's state (16 sectors) and rewards, few actions per episode (fast tests).
SHORT = dataclasses.replace(load_config("sinav_agent4"), max_actions=4)


def run_env(config: AgentConfig, episodes: int, bags: EpisodeBags | None = None, noise: float = 0.2):
    """Noisy-planner episodes (reset seeds 0..episodes-1): every (state, action, reward, next state,
    terminated, truncated) the environment returned."""
    env = SubgoalEnv(config, seed=0)
    behaviour = make_behaviour("planner", env, noise, seed=0)
    steps = []
    for episode in range(episodes):
        context = bags.recording(env, episode) if bags else None
        if context:
            context.__enter__()
        state, _ = env.reset(seed=episode, options={"episode": episode})
        done = False
        while not done:
            action = behaviour.act(state)
            next_state, reward, terminated, truncated, _ = env.step(action)
            steps.append((state, action, reward, next_state, terminated, truncated))
            state, done = next_state, terminated or truncated
        if context:
            context.__exit__(None, None, None)
    return steps


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Three recorded episodes and what the environment returned."""
    folder = tmp_path_factory.mktemp("episodes")
    steps = run_env(SHORT, 3, EpisodeBags(folder))
    return folder, steps


def test_recording_does_not_change_the_environment(recorded, tmp_path):
    _, with_recorder = recorded
    without = run_env(SHORT, 3)
    assert len(without) == len(with_recorder)
    for a, b in zip(without, with_recorder):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and np.array_equal(a[3], b[3])
        assert a[2] == b[2] and a[4:] == b[4:]


def test_env_bags_have_the_ros_graphs_topics_and_rosbag_reads_them_as_rosbags_does(recorded):
    folder, steps = recorded
    path = folder / "episode_00000.bag"
    store = sinav_typestore()
    with Reader(path) as reader:
        assert all(RECORDED_TYPES[c.topic] == c.msgtype for c in reader.connections)
        ours = [(c.topic, t, raw) for c, t, raw in reader.messages()]
        topics = {c.topic for c in reader.connections}
    assert {"/sinav/goal", "/sinav/clusters", "/sinav/decision", "/sinav/event", "/mobile_base_controller/odom",
            "/tf", "/tf_static", "/scan", "/sonar_base", "/clock", "/move_base/local_costmap/costmap",
            "/sinav/ground_truth", "/sinav/run_config"} == topics
    with rosbag.Bag(str(path)) as bag:
        native = [(topic, t.to_nsec(), raw[1]) for topic, raw, t in bag.read_messages(raw=True)]
        decoded = {topic: [msg for _, msg, _ in bag.read_messages(topics=[topic])]
                   for topic in ("/sinav/decision", "/sinav/clusters", "/sinav/goal", "/sinav/event")}
    assert sorted(native) == sorted(ours)              # the same messages, byte for byte
    decisions = decoded["/sinav/decision"]
    episode_steps = steps[:len(decisions)]
    assert [(d.source, d.episode, d.step) for d in decisions] == [("rl", 0, i + 1) for i in range(len(decisions))]
    assert all(d.header.frame_id == "odom" for d in decisions)
    for d, (state, action, *_) in zip(decisions, episode_steps):
        assert np.allclose(d.state, state) and np.allclose(d.action, action, atol=1e-7)
        assert math.isclose(math.atan2(d.action[1], d.action[0]),
                            2 * math.atan2(d.subgoal.orientation.z, d.subgoal.orientation.w), abs_tol=1e-6)
    clusters = decoded["/sinav/clusters"]
    assert len(clusters) == len(decisions) + 1 and all(c.header.frame_id == "odom" for c in clusters)
    assert np.allclose(clusters[0].state, decisions[0].state) and clusters[0].algorithm == "birch"
    assert all(c.distance <= 2.0 for msg in clusters for c in msg.clusters)
    goal = decoded["/sinav/goal"]
    assert len(goal) == 1 and goal[0].header.frame_id == "map"
    events = decoded["/sinav/event"]
    assert (events[0].type, events[0].detail) == (6, "reset")
    assert events[-1].type in (2, 3, 4) and all(e.header.frame_id == "map" for e in events)
    # rosbags decodes the same values
    with Reader(path) as reader:
        connection = next(c for c in reader.connections if c.topic == "/sinav/decision")
        theirs = [store.deserialize_ros1(raw, connection.msgtype) for _, _, raw in reader.messages([connection])]
    assert [list(np.asarray(t.state)) for t in theirs] == [list(d.state) for d in decisions]


def test_transitions_of_recorded_episodes_are_the_environments(recorded):
    folder, steps = recorded
    transitions, report = load_transitions([folder], SHORT)
    assert len(report.used) == 3 and not report.failed
    assert len(transitions) == len(steps) == report.totals()["transitions"]
    assert np.array_equal(transitions.states, np.stack([s[0] for s in steps]))
    assert np.array_equal(transitions.actions, np.stack([s[1] for s in steps]).astype(np.float32))
    assert np.array_equal(transitions.next_states, np.stack([s[3] for s in steps]))
    assert np.allclose(transitions.rewards, [s[2] for s in steps], atol=1e-5)
    assert transitions.terminated.tolist() == [float(s[4]) for s in steps]
    assert transitions.truncated.tolist() == [float(s[5]) for s in steps]
    assert report.totals()["skipped"] == {}


# --- a hand-made bag -------------------------------------------------------------------------------------

HAND = AgentConfig(state_size=4, sectors=2, attraction=7.0, repulsion=1.8, repulsion_k=0.8, step_reward=-0.2,
                   goal_reward=10.0, collision_reward=-20.0, goal_tolerance=0.2, max_actions=2)
PARAMS = ClusterParams()


def _cluster(distance: float) -> Cluster:
    return Cluster((distance, 0.0), (distance, 0.1), 4, distance)


def write_hand_bag(path: Path, goal: bool = True, terminal_events: bool = True) -> None:
    """Three episodes: 0 reaches the goal in one step, 1 is truncated after two, 2 collides (its
    first state only in the decision). Map -> odom is (1, 2); goals are in the map frame."""
    origin = (1.0, 2.0, 0.0)
    with BagRecorder(path) as rec:
        def at(t, robot, distances, state, with_state=True):
            rec.odom(t, (*robot, 0.0), (0.0, 0.0), origin)
            rec.clusters(t, robot, [_cluster(d) for d in distances], state if with_state else [], PARAMS)

        rec.event(0.0, "RESET", origin, "reset")
        if goal:
            rec.goal(0.0, 3.0, 2.0)                       # odom (2, 0)
        at(0.0, (0.0, 0.0), [1.0], [2.0, 0.0, 1.0, 1.0])
        rec.rl_decision(0.0, 0, 1, [2.0, 0.0, 1.0, 1.0], (0.25, 0.0), (0.25, 0.0))
        at(1.0, (1.9, 0.0), [0.5], [0.1, 0.0, 0.5, 0.5])
        if terminal_events:
            rec.event(1.0, "GOAL_REACHED", origin, "episode 0")

        rec.event(2.0, "RESET", origin, "reset")
        if goal:
            rec.goal(2.0, 1.0, 4.0)                       # odom (0, 2)
        at(2.0, (0.0, 0.0), [2.0], [0.0, 2.0, 2.0, 2.0])
        rec.rl_decision(2.0, 1, 1, [0.0, 2.0, 2.0, 2.0], (0.0, 0.2), (0.0, 0.2))
        at(3.0, (0.0, 0.2), [2.0], [0.0, 1.8, 2.0, 2.0])
        rec.rl_decision(3.0, 1, 2, [0.0, 1.8, 2.0, 2.0], (0.0, 0.2), (0.0, 0.4))
        at(4.0, (0.0, 0.4), [2.0], [0.0, 1.6, 2.0, 2.0])
        if terminal_events:
            rec.event(4.0, "TIMEOUT", origin, "2 actions")

        rec.event(5.0, "RESET", origin, "reset")
        if goal:
            rec.goal(5.0, 2.0, 2.0)                       # odom (1, 0)
        at(5.0, (0.0, 0.0), [0.3], [1.0, 0.0, 0.3, 2.0], with_state=False)
        rec.rl_decision(5.0, 2, 1, [1.0, 0.0, 0.3, 2.0], (0.0, -0.25), (0.0, -0.25))
        if terminal_events:
            rec.event(5.0, "COLLISION", origin, "subgoal in cost 254")
        at(5.0, (0.0, 0.0), [0.3], [1.0, 0.0, 0.3, 2.0])


def shaping_by_hand(d: float, clusters: list[float]) -> float:
    """-alpha d - beta sum(1/(k + l) - 1/(k + l_max)), beta = delta beyond 0.75 l_max, else faded."""
    beta = 1.8 if d > 1.5 else 1.8 / math.exp(4 * (1.5 - d))
    return -7.0 * d - beta * sum(1 / (0.8 + l) - 1 / 2.8 for l in clusters)


def test_transitions_of_a_hand_made_bag_equal_hand_computed_ones(tmp_path):
    path = tmp_path / "hand.bag"
    write_hand_bag(path)
    transitions, report = read_transitions(path, HAND)
    assert len(transitions) == 4 and report.episodes == 3 and report.decisions == 4
    assert np.allclose(transitions.states, [[2, 0, 1, 1], [0, 2, 2, 2], [0, 1.8, 2, 2], [1, 0, 0.3, 2]])
    assert np.allclose(transitions.next_states, [[0.1, 0, 0.5, 0.5], [0, 1.8, 2, 2], [0, 1.6, 2, 2], [1, 0, 0.3, 2]])
    assert np.allclose(transitions.actions, [[0.25, 0], [0, 0.2], [0, 0.2], [0, -0.25]])
    expected = [shaping_by_hand(0.1, [0.5]) - shaping_by_hand(2.0, [1.0]) - 0.2 + 10.0,
                -7.0 * 1.8 + 7.0 * 2.0 - 0.2,
                -7.0 * 1.6 + 7.0 * 1.8 - 0.2,
                -0.2 - 20.0]
    assert np.allclose(transitions.rewards, expected, atol=1e-5)
    assert transitions.terminated.tolist() == [1, 0, 0, 1]
    assert transitions.truncated.tolist() == [0, 0, 1, 0]
    assert transitions.episode_ids[:, 1].tolist() == [0, 1, 1, 2]
    assert report.notes == {"state taken from the decision (its clusters message has none of the right size)": 1}
    assert report.messages["/sinav/decision"] == 4 and report.messages["/sinav/event"] == 6


def test_episodes_without_terminal_events_follow_the_training_rule(tmp_path):
    """As a live bag: the ROS graph publishes no GOAL_REACHED / TIMEOUT (nor a subgoal-cost COLLISION)."""
    path = tmp_path / "live_like.bag"
    write_hand_bag(path, terminal_events=False)
    transitions, report = read_transitions(path, HAND)
    assert transitions.terminated.tolist() == [1, 0, 0, 0]     # the goal by its distance
    assert transitions.truncated.tolist() == [0, 0, 1, 1]      # the rest bootstraps
    assert transitions.rewards[0] == pytest.approx(shaping_by_hand(0.1, [0.5]) - shaping_by_hand(2.0, [1.0]) + 9.8,
                                                   abs=1e-5)
    assert transitions.rewards[3] == pytest.approx(-0.2, abs=1e-6)    # no event, no collision
    assert report.notes["episode ended without a terminal event: goal by the goal distance, else truncated"] == 3


# --- bad bags ----------------------------------------------------------------------------------------


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_bad_bags_are_named_and_skipped_and_the_good_ones_used(tmp_path):
    good = tmp_path / "a_good.bag"
    write_hand_bag(good)
    data = good.read_bytes()
    truncated = tmp_path / "b_truncated.bag"
    truncated.write_bytes(data[: len(data) // 2])
    no_goal = tmp_path / "c_no_goal.bag"
    write_hand_bag(no_goal, goal=False)
    corrupt = tmp_path / "d_corrupt.bag"
    with Reader(good) as reader:
        connection = next(c for c in reader.connections if c.topic == "/sinav/decision")
        _, chunk_pos, offset = reader.indexes[connection.id][0]
        datapos = reader.chunks[chunk_pos].datapos
    raw = bytearray(data)
    record = datapos + offset
    header_len = int.from_bytes(raw[record:record + 4], "little")
    message = record + 4 + header_len + 4
    raw[message + 12:message + 16] = b"\xff\xff\xff\xff"      # the header's frame_id length
    corrupt.write_bytes(bytes(raw))
    unknown = tmp_path / "e_unknown_type.bag"
    with Writer(unknown) as writer:
        connection = writer.add_connection("/sinav/decision", "foo_msgs/msg/Bar", msgdef="string data",
                                           md5sum="0" * 32)
        writer.write(connection, 1, b"\x00\x00\x00\x00")
    digests = {p: _digest(p) for p in tmp_path.iterdir()}

    with pytest.raises(BagReadError) as error:
        read_transitions(truncated, HAND)
    assert str(truncated) in str(error.value) and "cannot open bag" in str(error.value)
    with pytest.raises(BagReadError) as error:
        read_transitions(no_goal, HAND)
    assert error.value.topic == "/sinav/goal" and str(no_goal) in str(error.value)
    assert "topic /sinav/goal" in str(error.value) and "missing" in str(error.value)
    with pytest.raises(BagReadError) as error:
        read_transitions(corrupt, HAND)
    assert error.value.topic == "/sinav/decision" and error.value.offset == chunk_pos
    assert f"{corrupt}, topic /sinav/decision, at byte offset {chunk_pos}: " in str(error.value)
    with pytest.raises(BagReadError) as error:
        read_transitions(unknown, HAND)
    assert error.value.topic == "/sinav/decision" and "unknown message type 'foo_msgs/msg/Bar'" in str(error.value)

    transitions, report = load_transitions([tmp_path], HAND)
    assert [Path(b.path).name for b in report.used] == ["a_good.bag"] and len(transitions) == 4
    assert sorted(Path(b.path).name for b in report.failed) == ["b_truncated.bag", "c_no_goal.bag", "d_corrupt.bag",
                                                                 "e_unknown_type.bag"]
    assert all(str(b.path) in b.error for b in report.failed)
    assert "1 of 5 bags used" in report.summary()
    assert {p: _digest(p) for p in tmp_path.iterdir()} == digests      # nothing written or changed


# --- offline training ----------------------------------------------------------------------------------

TINY_OFFLINE = dataclasses.replace(load_config("sinav_offline"), actor_hidden=(64, 64), critic_hidden=(64, 64),
                                   max_actions=15)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A small noisy-planner dataset of the office (25 episodes)."""
    folder = tmp_path_factory.mktemp("dataset")
    collect(TINY_OFFLINE, folder, 25, "planner", noise=0.25, seed=3, progress=False)
    return folder


def test_offline_td3bc_of_a_tiny_agent_beats_random_subgoals(dataset, tmp_path):
    torch.set_num_threads(1)
    run = tmp_path / "run"
    train_offline(TINY_OFFLINE, OfflineArgs(out=run, bags=(str(dataset),), updates=1500, algorithm="td3bc",
                                            tensorboard=False, progress=False))
    policy = export_policy(run, tmp_path / "policy.pt")
    agent = load_agent(policy)
    features = agent.actor.features
    assert features.normalize and not torch.equal(features.state_std, torch.ones_like(features.state_std))
    env = evaluation_env(agent.config, seed=5)
    trained = run_episodes(agent, env, 10)
    random = run_episodes(RandomPolicy(agent.config, seed=5), evaluation_env(agent.config, seed=5), 10)
    print(f"TD3+BC {trained.as_dict()} random {random.as_dict()}")
    assert trained.goal_rate >= random.goal_rate + 0.2 and trained.mean_reward > random.mean_reward + 5, \
        (trained, random)
    assert (run / "updates.csv").is_file() and (run / "dataset.json").is_file()


def test_offline_training_resumes_exactly(dataset, tmp_path):
    torch.set_num_threads(1)
    config = dataclasses.replace(TINY_OFFLINE, actor_hidden=(16,), critic_hidden=(16,), batch_size=32)
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train_offline(config, OfflineArgs(out=straight, bags=(str(dataset),), updates=40, log_every=10,
                                      checkpoint_every=20, tensorboard=False, progress=False))
    train_offline(config, OfflineArgs(out=resumed, bags=(str(dataset),), updates=20, log_every=10,
                                      checkpoint_every=20, tensorboard=False, progress=False))
    train_offline(config, OfflineArgs(out=resumed, bags=("/nonexistent",), updates=40, log_every=10,
                                      checkpoint_every=20, resume=True, tensorboard=False, progress=False))
    a = torch.load(straight / "checkpoint.pt", weights_only=False)["agent"]["actor"]
    b = torch.load(resumed / "checkpoint.pt", weights_only=False)["agent"]["actor"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    rows = lambda p: [r.split(",")[:5] for r in (p / "updates.csv").read_text().splitlines()]  # noqa: E731
    assert rows(straight) == rows(resumed)


# --- command line --------------------------------------------------------------------------------------


@pytest.mark.parametrize("argv, expected", [
    (["bag", "collect", "--episodes", "1", "--behaviour", "nosuch.pt", "--out", "{tmp}/b"], "--behaviour nosuch.pt"),
    (["bag", "collect", "--episodes", "0", "--behaviour", "planner", "--out", "{tmp}/b"], "--episodes: must be >= 1"),
    (["bag", "collect", "--episodes", "1", "--behaviour", "random", "--noise", "0.1", "--out", "{tmp}/b"],
     "--noise has no meaning"),
    (["train", "--config", "sinav_offline", "--from-bags", "{tmp}/nothing", "--updates", "5", "--out", "{tmp}/r"],
     "no such bag or directory"),
    (["train", "--config", "sinav_offline", "--from-bags", "{tmp}", "--updates", "5", "--out", "{tmp}/r"],
     "no .bag files there"),
    (["train", "--config", "sinav_offline", "--from-bags", "{tmp}", "--algorithm", "sac", "--updates", "5",
      "--out", "{tmp}/r"], "--algorithm must be one of ddpg, td3, td3bc"),
    (["train", "--config", "sinav_offline", "--from-bags", "{tmp}", "--out", "{tmp}/r"], "needs --updates"),
    (["train", "--config", "sinav_agent4", "--bag-bz2", "--out", "{tmp}/r"], "--bag-bz2 needs --bag-dir"),
    (["eval-policy", "nosuch.pt", "--episodes", "1"], "nosuch.pt"),
])
def test_cli_user_errors_are_one_line_and_exit_2(argv, expected, tmp_path, capsys):
    try:
        code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    except SystemExit as exc:          # argparse refused the value itself
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2 and expected in err and "\n" not in err and "Traceback" not in err


def test_cli_never_overwrites_bags(tmp_path, capsys):
    (tmp_path / "bags").mkdir()
    (tmp_path / "bags" / "episode_00000.bag").write_bytes(b"mine")
    code = main(["bag", "collect", "--episodes", "2", "--behaviour", "planner", "--out", str(tmp_path / "bags")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "episode_00000.bag already exists" in err and "\n" not in err
    code = main(["eval-policy", str(SHIPPED_POLICY), "--episodes", "1", "--bag-dir", str(tmp_path / "bags")])
    assert code == 2 and "already exists" in capsys.readouterr().err
    assert (tmp_path / "bags" / "episode_00000.bag").read_bytes() == b"mine"
