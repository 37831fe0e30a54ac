"""A fast-mode bag (sinav_core.bags.BagRecorder) is a bag like ROS mode's for ROS's own tools:
``rosbag info`` lists the run's topics with their ROS1 types, ``rosbag check`` needs no migration
(the definitions are genpy's); the python ``rosbag`` API and rosbags decode the same messages.
(BZ2: test_bag_recorder.py; rosbags' BZ2 bags in native rosbag: test_bag_interop.py.)"""

from __future__ import annotations

import subprocess

import pytest
import rosbag
import yaml
from rosbags.rosbag1 import Reader

from sinav_core.bags import sinav_typestore
from sinav_core.testing import record_small_room


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return record_small_room(tmp_path_factory.mktemp("bag"))


def test_rosbag_info_and_check_accept_the_bag(recorded):
    _, run, path = recorded
    info = subprocess.run(["rosbag", "info", "--yaml", str(path)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    topics = {t["topic"]: (t["type"], t["messages"]) for t in yaml.safe_load(info.stdout)["topics"]}
    assert topics["/scan"][0] == "sensor_msgs/LaserScan"
    assert topics["/move_base/local_costmap/costmap"][0] == "nav_msgs/OccupancyGrid"
    assert topics["/sinav/decision"] == ("sinav_msgs/Decision", sum(leg.decisions for leg in run.legs))
    assert topics["/sinav/policy_grids"][0] == "sinav_msgs/PolicyGrids"
    assert topics["/tf"][0] == topics["/tf_static"][0] == "tf2_msgs/TFMessage"
    assert {"/clock", "/sonar_base", "/mobile_base_controller/odom", "/sinav/ground_truth", "/sinav/event",
            "/sinav/user_command"} <= set(topics)
    check = subprocess.run(["rosbag", "check", str(path)], capture_output=True, text=True, timeout=60)
    assert check.returncode == 0, check.stderr
    assert "does not need any migrations" in check.stdout, check.stdout


def test_rosbag_and_rosbags_read_the_same_messages(recorded):
    _, _, path = recorded
    topics = ["/move_base/local_costmap/costmap", "/sinav/decision", "/scan"]
    with rosbag.Bag(str(path)) as bag:
        native, latched = [], {}
        for topic, msg, t, header in bag.read_messages(topics=[*topics, "/tf_static"], return_connection_header=True):
            latched[topic] = header.get("latching") in ("1", b"1")     # rosbag keeps the header's bytes
            if topic != "/tf_static":
                native.append((topic, msg, t.to_nsec()))
    store = sinav_typestore()
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        decoded = [(c.topic, store.deserialize_ros1(raw, c.msgtype), t) for c, t, raw in reader.messages(connections)]
    assert [(topic, t) for topic, _, t in native] == [(topic, t) for topic, _, t in decoded]
    for (topic, ours, _), (_, theirs, _) in zip(native, decoded):
        assert ours.header.stamp.to_nsec() == theirs.header.stamp.sec * 10**9 + theirs.header.stamp.nanosec
        assert ours.header.frame_id == theirs.header.frame_id
        if topic == "/sinav/decision":
            assert (ours.subgoal.position.x, ours.subgoal.position.y) == (theirs.subgoal.position.x,
                                                                          theirs.subgoal.position.y)
            assert (ours.step, ours.source, list(ours.policies)) == (theirs.step, theirs.source, theirs.policies)
        elif topic == "/scan":
            assert list(ours.ranges) == theirs.ranges.tolist()
        else:
            assert list(ours.data) == theirs.data.tolist()
            assert (ours.info.width, ours.info.resolution) == (theirs.info.width, theirs.info.resolution)
    assert latched == {"/tf_static": True, "/move_base/local_costmap/costmap": True, "/sinav/decision": False,
                       "/scan": False}
