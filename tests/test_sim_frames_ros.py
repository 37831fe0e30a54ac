"""The simulator node's frames on a real roscore: the source of map -> odom (~localization)."""

from __future__ import annotations

import math
import time

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


def _map_to_base(rospy, buffer):
    """map -> base_footprint through tf (x, y, yaw)."""
    from sinav_core.ros.conversions import transform_xyyaw

    return transform_xyyaw(buffer.lookup_transform("map", "base_footprint", rospy.Time(0), rospy.Duration(5)).transform)


def test_fake_localization_follows_the_ground_truth_despite_odometry_drift(rospy_node, roscore, tmp_path):
    """The default source of map -> odom is the ground truth (fake_localization): with odometry
    drifting 0.5 rad/s, map -> base_footprint is still the true pose; ~localization odometry
    keeps map -> odom where odometry started, so the drift shows."""
    rospy = rospy_node
    import tf2_ros
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry

    cmd = rospy.Publisher("/mobile_base_controller/cmd_vel", Twist, queue_size=1)
    errors = {}
    for source in ("fake_localization", "odometry"):
        with RosLaunch(roscore, "sinav_sim", "sim.launch", tmp_path / f"{source}.log", world="static_1", rate=2,
                       odom_yaw_drift=0.5, localization=source) as launch:
            launch.wait_for_topics("/clock", "/tf", "/sinav/ground_truth")
            buffer = tf2_ros.Buffer(rospy.Duration(10))
            listener = tf2_ros.TransformListener(buffer)
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline:        # 3 s of wall time at rate 2: 1.5 rad of drift
                cmd.publish(Twist(linear=type(Twist().linear)(x=0.2)))
                time.sleep(0.05)
            truth = rospy.wait_for_message("/sinav/ground_truth", Odometry, timeout=5).pose.pose
            located = _map_to_base(rospy, buffer)
            errors[source] = math.hypot(located[0] - truth.position.x, located[1] - truth.position.y)
            listener.unregister()
    cmd.unregister()
    assert errors["fake_localization"] < 0.05, errors
    assert errors["odometry"] > 0.1, errors


def test_without_localization_there_is_no_map_frame(rospy_node, roscore, tmp_path):
    rospy = rospy_node
    from tf2_msgs.msg import TFMessage

    with RosLaunch(roscore, "sinav_sim", "sim.launch", tmp_path / "none.log", world="static_1",
                   localization="none") as launch:
        launch.wait_for_topics("/clock", "/tf")
        frames = {(t.header.frame_id, t.child_frame_id)
                  for _ in range(20) for t in rospy.wait_for_message("/tf", TFMessage, timeout=5).transforms}
    assert frames == {("odom", "base_footprint")}


def test_bad_localization_fails_with_a_clear_message(roscore, tmp_path):
    log = tmp_path / "bad_localization.log"
    with RosLaunch(roscore, "sinav_sim", "sim.launch", log, world="static_1", localization="amcl") as launch:
        launch.process.wait(timeout=60)
    assert "~localization 'amcl': valid: fake_localization, odometry, none" in launch.output()
