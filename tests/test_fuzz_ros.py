"""A fuzz corpus against the real graph (si_experiment.launch without RL: simulator, costmap,
pre-processing, move_base, the shared-intelligence node and the simulated user on a real roscore):
malformed messages on every topic a node subscribes to, while the shared intelligence drives the
robot through move_base. Afterwards every node is alive, its outputs flow at their rates from
before the fuzz, and /diagnostics counts what each node dropped (docs/design.md, "Reliability")."""

from __future__ import annotations

import math
import time
from collections import Counter

import pytest

from sinav_core.testing import RosLaunch
from sinav_core.testing.diagnostics import answering_nodes, latest_diagnostics

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODES = ["/sinav_sim", "/local_costmap", "/move_base", "/preprocessing", "/shared_intelligence", "/simulated_user"]
#: Outputs that flow steadily (whatever the robot does) and the node each one shows alive.
OUTPUTS = {"/clock": "/sinav_sim", "/scan": "/sinav_sim", "/mobile_base_controller/odom": "/sinav_sim",
           "/move_base/local_costmap/costmap": "/local_costmap", "/sinav/clusters": "/preprocessing",
           "/sinav/policy_grids": "/shared_intelligence", "/move_base/status": "/move_base"}
WINDOW_S = 6.0


@pytest.fixture(scope="module")
def graph(roscore, tmp_path_factory):
    log = tmp_path_factory.mktemp("fuzz_launch") / "roslaunch.log"
    with RosLaunch(roscore, "sinav_core", "si_experiment.launch", log, rl="none", user="simulated", rate=2,
                   seed=0) as launch:
        launch.wait_for_topics(*OUTPUTS, timeout_s=120)
        yield launch


def measure_rates(rospy, seconds: float) -> dict[str, float]:
    """Messages per wall-clock second on each output topic over ``seconds``."""
    import rostopic

    counts: Counter[str] = Counter()
    subs = []
    for topic in OUTPUTS:
        msg_class, _, _ = rostopic.get_topic_class(topic)
        subs.append(rospy.Subscriber(topic, msg_class, lambda _m, t=topic: counts.update([t]), queue_size=50))
    time.sleep(1.0)                     # connections up
    counts.clear()
    time.sleep(seconds)
    for sub in subs:
        sub.unregister()
    return {topic: counts[topic] / seconds for topic in OUTPUTS}


def corpus() -> list[tuple[str, object]]:
    """(topic, message) pairs: empty, wrong length, NaN/inf, huge, wrong frame, old/future stamps."""
    import genpy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import OccupancyGrid, Odometry
    from sensor_msgs.msg import LaserScan, Range
    from sinav_msgs.msg import Event, UserCommand

    from sinav_sim.robot import LaserParams

    laser = LaserParams()
    nan, inf = math.nan, math.inf

    def scan(beams: int = laser.beams, frame: str = laser.frame_id, stamp: genpy.Time | None = None,
             value: float = 1.0, **fields) -> LaserScan:
        msg = LaserScan(angle_min=laser.angle_min, angle_increment=laser.angle_increment,
                        angle_max=laser.angle_min + laser.angle_increment * (laser.beams - 1),
                        range_min=laser.range_min, range_max=laser.range_max, ranges=[value] * beams)
        msg.header.frame_id = frame
        if stamp is not None:
            msg.header.stamp = stamp
        for name, v in fields.items():
            setattr(msg, name, v)
        return msg

    def sonar(**fields) -> Range:
        msg = Range(radiation_type=Range.ULTRASOUND, field_of_view=0.5, min_range=0.03, max_range=1.0, range=0.4)
        msg.header.frame_id = "sonar_base_1_link"
        for name, v in fields.items():
            setattr(msg, name, v)
        return msg

    def odometry(x: float = 0.0, q: tuple[float, ...] = (0, 0, 0, 1), twist: float = 0.0,
                 stamp: genpy.Time | None = None) -> Odometry:
        msg = Odometry()
        msg.header.frame_id = "odom"
        if stamp is not None:
            msg.header.stamp = stamp
        msg.pose.pose.position.x = x
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        msg.twist.twist.angular.z = twist
        return msg

    def grid(width: int, height: int, length: int | None = None, resolution: float = 0.025,
             origin: float = 0.0, value: int = 0, stamp: genpy.Time | None = None) -> OccupancyGrid:
        msg = OccupancyGrid()
        msg.header.frame_id = "odom"
        if stamp is not None:
            msg.header.stamp = stamp
        msg.info.width, msg.info.height, msg.info.resolution = width, height, resolution
        msg.info.origin.position.x = msg.info.origin.position.y = origin
        msg.info.origin.orientation.w = 1.0
        msg.data = [value] * (width * height if length is None else length)
        return msg

    def pose(frame: str = "map", x: float = 1.0, q: tuple[float, ...] = (0, 0, 0, 1)) -> PoseStamped:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.pose.position.x = x
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = q
        return msg

    def twist(v: float, w: float = 0.0) -> Twist:
        msg = Twist()
        msg.linear.x, msg.angular.z = v, w
        return msg

    odom_corpus = [odometry(x=nan), odometry(q=(0, 0, 0, 0)), odometry(q=(0, 0, 1, 1)), odometry(twist=inf),
                   odometry(x=1e9), odometry(q=(nan, 0, 0, 1)), odometry(stamp=genpy.Time(2_000_000_000)),
                   odometry(stamp=genpy.Time(0, 1))]
    grids = [grid(0, 0), grid(10, 10), grid(10, 10, length=50), grid(11, 11), grid(10, 20), grid(160, 160, length=0),
             grid(160, 160, resolution=nan), grid(160, 160, resolution=0.0), grid(160, 160, origin=inf),
             grid(160, 160, origin=1e9), grid(160, 160, value=127), grid(160, 160, value=-100),
             grid(160, 160, stamp=genpy.Time(2_000_000_000)), grid(160, 160, stamp=genpy.Time(0, 1))]
    goals = [pose(x=nan), pose(q=(0, 0, 0, 0)), pose(q=(0, 0, 2, 0)), pose(frame=""), pose(frame="nowhere"),
             pose(x=1e9)]
    return [
        *[("/scan", m) for m in (scan(0), scan(100), scan(5000), scan(angle_increment=nan), scan(angle_min=inf),
                                 scan(angle_increment=-0.01), scan(range_max=nan), scan(value=nan), scan(value=-5.0),
                                 scan(value=1e30), scan(frame="nowhere"), scan(frame=""), scan(stamp=genpy.Time(1)),
                                 scan(stamp=genpy.Time(2_000_000_000)))],
        *[("/sonar_base", m) for m in (sonar(field_of_view=nan), sonar(field_of_view=0.0), sonar(max_range=inf),
                                       sonar(range=nan), sonar(range=-inf), sonar(min_range=5.0))],
        *[("/mobile_base_controller/odom", m) for m in odom_corpus],
        *[("/sinav/ground_truth", m) for m in odom_corpus],
        *[("/move_base/local_costmap/costmap", m) for m in grids],
        *[("/move_base_simple/goal", m) for m in goals],
        *[("/sinav/goal", m) for m in goals],
        *[("/sinav/user_command", UserCommand(command=c)) for c in (3, 99, 255)],
        *[("/sinav/event", Event(type=t)) for t in (0, 99)],
        *[("/mobile_base_controller/cmd_vel", m) for m in (twist(nan), twist(0, inf), twist(1e9, -1e9))],
    ]


def test_malformed_messages_on_every_input_leave_every_node_alive_and_its_outputs_flowing(rospy_node, roscore, graph):
    rospy = rospy_node
    before = measure_rates(rospy, WINDOW_S)
    assert all(rate > 0 for rate in before.values()), before

    messages = corpus()
    publishers = {}
    for topic, msg in messages:
        if topic not in publishers:
            publishers[topic] = rospy.Publisher(topic, type(msg), queue_size=100)
    time.sleep(2.0)                     # let every subscriber connect
    started = time.monotonic()
    for _ in range(3):                  # a few times over: queue_size=1 subscribers may skip one
        for topic, msg in messages:
            publishers[topic].publish(msg)
            time.sleep(0.02)
    fuzz_s = time.monotonic() - started
    for publisher in publishers.values():
        publisher.unregister()
    time.sleep(2.0)

    after = measure_rates(rospy, WINDOW_S)
    print(f"fuzz: {len(messages)} messages x 3 in {fuzz_s:.1f} s; rates before {before}; after {after}")
    assert answering_nodes(roscore, NODES) == NODES, graph.output()[-3000:]
    slowed = {t: (before[t], after[t]) for t in OUTPUTS if after[t] < 0.5 * before[t]}
    assert not slowed, f"outputs slowed down after the fuzz (before, after msgs/s): {slowed}"

    status = latest_diagnostics(rospy, NODES)
    dropped = {name: {v.key for v in s.values if v.key.startswith("dropped")} for name, s in status.items()}
    assert "dropped /scan len(ranges)" in dropped["/local_costmap"], dropped
    assert "dropped /sonar_base field_of_view" in dropped["/local_costmap"], dropped
    assert "dropped /scan content" in dropped["/local_costmap"], dropped      # no transform: wrong frame, old stamp
    assert "dropped /move_base/local_costmap/costmap len(data)" in dropped["/move_base"], dropped
    assert "dropped /mobile_base_controller/odom pose.pose.position.x" in dropped["/move_base"], dropped
    assert "dropped /mobile_base_controller/odom header.stamp" in dropped["/move_base"], dropped   # old, future
    assert "dropped /move_base/local_costmap/costmap header.stamp" in dropped["/preprocessing"], dropped
    assert "dropped /sinav/goal header.frame_id" in dropped["/preprocessing"], dropped
    assert "dropped /sinav/user_command content" in dropped["/shared_intelligence"], dropped
    assert "dropped /sinav/ground_truth pose.pose.orientation" in dropped["/simulated_user"], dropped
    assert "dropped /mobile_base_controller/cmd_vel linear.x" in dropped["/sinav_sim"], dropped
    errors = {name: [v.key for v in s.values if v.key.startswith("error")] for name, s in status.items()}
    assert not any(errors.values()), f"exceptions caught by the guard (bugs behind it): {errors}"
