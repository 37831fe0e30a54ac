"""The simulator node on a real roscore: cmd_vel moves odom, /clock advances, sensors are well-formed,
reset and teleport services work."""

from __future__ import annotations

import threading
import time

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


class Latest:
    """Keeps every message of a topic (thread-safe enough for reading after waits)."""

    def __init__(self, rospy, topic, cls):
        self.messages = []
        self.event = threading.Event()
        self.sub = rospy.Subscriber(topic, cls, self._on)

    def _on(self, msg):
        self.messages.append(msg)
        self.event.set()

    def wait(self, count=1, timeout_s=20.0):
        deadline = time.monotonic() + timeout_s
        while len(self.messages) < count:
            assert time.monotonic() < deadline, f"only {len(self.messages)} messages on {self.sub.name}"
            time.sleep(0.02)
        return self.messages[-1]


@pytest.fixture(scope="module")
def sim_launch(roscore, tmp_path_factory):
    log = tmp_path_factory.mktemp("sim_launch") / "roslaunch.log"
    with RosLaunch(roscore, "sinav_sim", "sim.launch", log, world="static_1", rate=5, seed=1) as launch:
        launch.wait_for_topics("/clock", "/scan", "/mobile_base_controller/odom", "/tf")
        yield launch


def test_sim_node_drives_senses_and_resets(rospy_node, sim_launch):
    rospy = rospy_node
    from geometry_msgs.msg import Pose2D, Twist
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan, Range
    from sinav_msgs.msg import Event
    from sinav_msgs.srv import Reset, Teleport
    from tf2_msgs.msg import TFMessage

    rospy.wait_for_service("/sinav_sim/teleport", timeout=20)
    teleport = rospy.ServiceProxy("/sinav_sim/teleport", Teleport)
    refused = teleport(Pose2D(x=1.3, y=1.2, theta=0.0))
    assert not refused.success and "box_ne" in refused.message
    assert teleport(Pose2D(x=0.0, y=0.0, theta=0.0)).success

    clock = Latest(rospy, "/clock", Clock)
    scans = Latest(rospy, "/scan", LaserScan)
    odom = Latest(rospy, "/mobile_base_controller/odom", Odometry)
    sonar = Latest(rospy, "/sonar_base", Range)
    tf = Latest(rospy, "/tf", TFMessage)
    events = Latest(rospy, "/sinav/event", Event)
    cmd = rospy.Publisher("/mobile_base_controller/cmd_vel", Twist, queue_size=1)

    start_clock = clock.wait().clock.to_sec()
    start_x = odom.wait().pose.pose.position.x
    deadline = time.monotonic() + 30
    while odom.messages[-1].pose.pose.position.x < start_x + 0.5:
        assert time.monotonic() < deadline, "odometry did not move under cmd_vel"
        cmd.publish(Twist(linear=type(Twist().linear)(x=0.4)))
        time.sleep(0.05)
    assert abs(odom.messages[-1].pose.pose.position.y) < 0.05
    assert odom.messages[-1].header.frame_id == "odom" and odom.messages[-1].child_frame_id == "base_footprint"

    stamps = [m.clock.to_sec() for m in clock.messages]
    assert stamps[-1] > start_clock + 1.0
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), "/clock ran backwards"

    scan = scans.wait()
    assert scan.header.frame_id == "base_laser_link"
    assert len(scan.ranges) == 667
    assert scan.angle_min == pytest.approx(-1.9199, abs=1e-3) and scan.angle_max == pytest.approx(1.9199, abs=1e-3)
    assert scan.range_min == pytest.approx(0.05) and scan.range_max == pytest.approx(10.0)
    assert sum(scan.range_min <= r <= scan.range_max for r in scan.ranges) > 600
    assert sonar.wait().header.frame_id.startswith("base_sonar_")
    frames = {(t.header.frame_id, t.child_frame_id) for m in tf.messages for t in m.transforms}
    assert {("map", "odom"), ("odom", "base_footprint")} <= frames
    static = rospy.wait_for_message("/tf_static", TFMessage, timeout=10)
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} == {
        ("base_footprint", "base_link"), ("base_link", "base_laser_link"),
        *(("base_link", f"base_sonar_0{i}_link") for i in (1, 2, 3))}

    reset = rospy.ServiceProxy("/sinav_sim/reset", Reset)
    before = clock.messages[-1].clock.to_sec()
    assert reset(seed=4).success
    event = events.wait()
    assert event.type == Event.RESET
    time.sleep(0.5)
    assert clock.messages[-1].clock.to_sec() >= before, "/clock must keep counting across a reset"
    # Time is whole physics ticks in integer nanoseconds, also across the reset (no 78.299999999 s).
    assert all(m.clock.to_nsec() % 20_000_000 == 0 for m in clock.messages)
    assert all(m.header.stamp.to_nsec() % 20_000_000 == 0 for m in scans.messages + odom.messages)
    assert abs(odom.messages[-1].pose.pose.position.x) < 0.05, "odometry restarts at the origin"
    for latest in (clock, scans, odom, sonar, tf, events):
        latest.sub.unregister()
    cmd.unregister()


def test_bad_world_fails_with_a_clear_message(roscore, tmp_path):
    log = tmp_path / "bad.log"
    with RosLaunch(roscore, "sinav_sim", "sim.launch", log, world="no_such_world") as launch:
        launch.process.wait(timeout=60)
    assert "world 'no_such_world' not found" in launch.output()
