"""The fast-mode bag recorder: a shared-intelligence run in the small room recorded into a bag
(sinav_core.testing.record_small_room), read back with rosbags: the topics and types ROS mode
records, stamps at the simulator's ticks in whole nanoseconds, one /sinav/decision per decision,
the same results as without a recorder; collisions and restarts as events; an exception inside the
``with`` leaves no bag under the final name; the CLI flag is checked before anything runs. (Native rosbag reads the same bag:
tests/test_bag_recorder_rosbag.py.)"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Reader

from sinav_core.bags import PARTIAL_SUFFIX, RECORDED_TYPES, RUN_TOPICS, BagError, BagRecorder, sinav_typestore
from sinav_core.cli import main
from sinav_core.si.campaign import SystemSpec, bag_path, check_bag_dir
from sinav_core.si.experiment import run_si
from sinav_core.testing import record_small_room
from sinav_sim.simulator import Simulator


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return record_small_room(tmp_path_factory.mktemp("bag"))


def read_all(path: Path, topic: str | None = None):
    """Every (bag time, message) by topic, or of one topic; rosbags' types are the recorder's."""
    store = sinav_typestore()
    messages: dict[str, list[tuple[int, object]]] = {}
    with Reader(path) as reader:
        assert all(RECORDED_TYPES[c.topic] == c.msgtype for c in reader.connections)
        for connection, timestamp, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(
                (timestamp, store.deserialize_ros1(raw, connection.msgtype)))
    return messages if topic is None else messages[topic]


def stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_recorded_topics_are_run_topics_with_the_ros_nodes_types():
    assert set(RECORDED_TYPES) <= set(RUN_TOPICS)
    types = RECORDED_TYPES
    assert types["/scan"] == "sensor_msgs/msg/LaserScan" and types["/sonar_base"] == "sensor_msgs/msg/Range"
    assert types["/sinav/ground_truth"] == types["/mobile_base_controller/odom"] == "nav_msgs/msg/Odometry"


def test_topics_types_and_counts(recorded):
    _, run, path = recorded
    messages = read_all(path)
    # every topic but the DDPG episodes' goal and clusters and the tracks (the thesis' shared
    # intelligence runs no tracker; tests/test_bag_replay.py records them); both targets reached
    assert set(messages) == set(RECORDED_TYPES) - {"/sinav/goal", "/sinav/clusters", "/sinav/tracks"}
    assert [leg.reason for leg in run.legs] == ["reached", "reached"]
    assert len(messages["/sinav/decision"]) == sum(leg.decisions for leg in run.legs)
    assert len(messages["/sinav/policy_grids"]) == len(messages["/sinav/decision"])
    assert [msg.step for _, msg in messages["/sinav/decision"]] == list(range(1, len(messages["/sinav/decision"]) + 1))
    assert [msg.command for _, msg in messages["/sinav/user_command"]] == [c for _, c in run.commands]
    events = [msg for _, msg in messages["/sinav/event"]]
    assert [(e.type, e.detail) for e in events] == [(2, "target 1 of 2"), (2, "target 2 of 2")]
    assert all(e.header.frame_id == "map" for e in events)
    ticks = round(run.duration / 0.02)
    assert len(messages["/clock"]) == ticks
    # odometry and ground truth also of the first look at t = 0, before the first tick
    assert len(messages["/tf"]) == len(messages["/sinav/ground_truth"]) == ticks + 1
    assert len(messages["/sinav/run_config"]) == 1
    assert len(messages["/tf_static"]) == 1
    frames = [(t.header.frame_id, t.child_frame_id) for t in messages["/tf_static"][0][1].transforms]
    assert frames == [("base_footprint", "base_link"), ("base_link", "base_laser_link"),
                      ("base_link", "base_sonar_01_link"), ("base_link", "base_sonar_02_link"),
                      ("base_link", "base_sonar_03_link")]


def test_stamps_are_the_simulator_ticks_in_whole_nanoseconds(recorded):
    _, run, path = recorded
    messages = read_all(path)
    for topic, items in messages.items():
        if topic not in ("/clock", "/tf", "/tf_static", "/sinav/run_config"):
            # bag time 0 is invalid for rosbag play: the first instant's messages are stored at 1 ns
            assert all(timestamp == max(stamp(msg), 1) for timestamp, msg in items), topic
    scans = [stamp(msg) for _, msg in messages["/scan"]]
    assert scans[0] == 0                                             # the first look, before the first tick
    assert set(np.diff(scans)) == {100_000_000}                      # 10 Hz, exactly
    assert all(t % 20_000_000 == 0 for t in scans)                    # on the 50 Hz physics ticks
    decisions = [timestamp for timestamp, _ in messages["/sinav/decision"]]
    assert set(np.diff(decisions)) == {200_000_000}                  # 5 Hz within the run (no restart)
    clock = [msg.clock.sec * 10**9 + msg.clock.nanosec for _, msg in messages["/clock"]]
    assert clock == [timestamp for timestamp, _ in messages["/clock"]]
    assert clock[0] == 20_000_000 and clock[-1] == round(run.duration * 1e9)
    assert {m.header.frame_id for _, m in messages["/sonar_base"]} == {f"base_sonar_0{i}_link" for i in (1, 2, 3)}
    assert {m.header.frame_id for _, m in messages["/scan"]} == {"base_laser_link"}
    odom = messages["/mobile_base_controller/odom"][-1][1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_footprint")
    tf = messages["/tf"][-1][1]
    assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [("map", "odom"),
                                                                               ("odom", "base_footprint")]


def test_the_recorder_does_not_change_the_results(recorded):
    params, run, _ = recorded
    plain = run_si("si", seed=0, params=params)
    assert plain.legs == run.legs and plain.commands == run.commands
    np.testing.assert_array_equal(plain.trajectory, run.trajectory)


def test_bz2_bags_of_a_few_ticks_open_in_native_rosbag(tmp_path):
    import rosbag

    sim = Simulator("office", seed=1)
    path = tmp_path / "ticks.bag"
    with BagRecorder(path, sim.config, bz2=True) as recorder:
        recorder.tf_static(0.0)
        for _ in range(10):
            recorder.simulator_tick(sim, sim.step())
    with rosbag.Bag(str(path)) as bag:
        assert bag.get_compression_info().compression == "bz2"
        scans = [(msg, t.to_nsec()) for _, msg, t in bag.read_messages(topics=["/scan"])]
    assert [t for _, t in scans] == [100_000_000, 200_000_000]
    assert scans[0][0].header.frame_id == "base_laser_link" and len(scans[0][0].ranges) == sim.config.laser.beams


def test_a_collision_is_an_event_in_the_map_frame(tmp_path):
    from sinav_core.testing import small_room
    from sinav_sim.robot import Pose2D

    sim = Simulator(str(small_room(tmp_path)), seed=0)
    sim.teleport(Pose2D(2.5, -1.0, 0.0))                               # 0.5 m before wall_east, facing it
    path = tmp_path / "crash.bag"
    with BagRecorder(path, sim.config) as recorder:
        for _ in range(200):
            sim.set_command(0.5, 0.0)
            tick = sim.step()
            recorder.simulator_tick(sim, tick)
            if tick.collisions:
                break
    assert tick.collisions
    events = read_all(path, "/sinav/event")
    assert len(events) == 1
    t, event = events[0]
    assert t == stamp(event) == round(tick.time * 1e9) and event.header.frame_id == "map"
    assert event.type == 3 and event.detail == tick.collisions[0].detail
    assert event.detail.startswith("hit 'wall_east' at (")
    assert event.pose.position.x == tick.collisions[0].pose.x


def test_a_failed_leg_records_the_restart(tmp_path):
    from sinav_core.si.experiment import ExperimentParams
    from sinav_core.testing import small_room

    path = tmp_path / "restarts.bag"
    with BagRecorder(path) as recorder:
        run = run_si("si", seed=0, params=ExperimentParams(world=str(small_room(tmp_path)), max_decisions=3),
                     recorder=recorder)
    assert [leg.reason for leg in run.legs] == ["too many decisions"] * 2
    messages = read_all(path)
    events = [(msg.type, msg.detail) for _, msg in messages["/sinav/event"]]
    assert events == [(6, "teleport")] * 2                          # RESET, as the simulator node's teleport
    assert [leg.decisions for leg in run.legs] == [3, 3]
    assert len(messages["/sinav/decision"]) == 6
    resets = [t for t, _ in messages["/sinav/event"]]
    costmaps = [t for t, _ in messages["/move_base/local_costmap/costmap"]]
    assert all(t in costmaps for t in resets)                        # the costmap rebuilt after each restart


def test_an_exception_inside_the_with_leaves_only_a_partial_bag(tmp_path):
    path = tmp_path / "broken.bag"
    with pytest.raises(RuntimeError, match="stop"), BagRecorder(path) as recorder:
        recorder.clock(0.02)
        raise RuntimeError("stop")
    assert not path.exists()
    partial = tmp_path / f"broken.bag{PARTIAL_SUFFIX}"
    with Reader(partial) as reader:                                   # closed: a readable bag of what was written
        assert [c.topic for c in reader.connections] == ["/clock"] and reader.message_count == 1


def test_bad_names_and_uses_raise_bag_error_naming_the_file(tmp_path):
    with pytest.raises(BagError, match="run.txt"):
        BagRecorder(tmp_path / "run.txt")
    (tmp_path / "done.bag").write_bytes(b"")
    with pytest.raises(BagError, match="done.bag: already exists"), BagRecorder(tmp_path / "done.bag"):
        pass
    with pytest.raises(BagError, match="not open"):
        BagRecorder(tmp_path / "closed.bag").clock(0.0)
    with pytest.raises(BagError, match="no sinav_msgs/Event type 'BUMP'"), BagRecorder(tmp_path / "e.bag") as rec:
        rec.event(0.0, "BUMP", (0.0, 0.0, 0.0), "")


def test_cli_checks_bag_dir_before_running(tmp_path, capsys):
    folder = tmp_path / "bags"
    folder.mkdir()
    (folder / "si_seed0.bag").write_bytes(b"")
    out = tmp_path / "out"
    assert main(["experiment", "si", "--runs", "1", "--systems", "si", "--bag-dir", str(folder),
                 "--out", str(out)]) == 2
    assert "si_seed0.bag already exists" in capsys.readouterr().err and not out.exists()
    assert main(["experiment", "si", "--runs", "1", "--systems", "si", "--bag-bz2", "--out", str(out)]) == 2
    assert "--bag-bz2 and --bag-grids need --bag-dir" in capsys.readouterr().err and not out.exists()
    (tmp_path / "file").write_text("")
    assert main(["experiment", "si", "--bag-dir", str(tmp_path / "file"), "--out", str(out)]) == 2
    assert "not a directory" in capsys.readouterr().err and not out.exists()


def test_bag_names_with_one_and_several_accuracies(tmp_path):
    assert bag_path(tmp_path, "si+rl", 3, None) == tmp_path / "si+rl_seed3.bag"
    assert bag_path(tmp_path, "si+rl", 3, 0.9) == tmp_path / "si+rl_acc0.90_seed3.bag"
    (tmp_path / "si_acc0.80_seed1.bag").write_bytes(b"")
    systems = [SystemSpec("si", None)]
    check_bag_dir(tmp_path, systems, 2, 0, [0.8])                        # one accuracy: no _acc part
    with pytest.raises(ValueError, match="si_acc0.80_seed1.bag already exists"):
        check_bag_dir(tmp_path, systems, 2, 0, [1.0, 0.8])
