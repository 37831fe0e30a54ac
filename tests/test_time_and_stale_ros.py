"""The costmap and move_base nodes on a real roscore, fed by the test in place of the simulator
(its own /clock, tf, odometry and scans of open space), so that the test can stop the scans and
set the clock back (docs/design.md, "Reliability"):

- goals are checked as move_base does, and an abort echoes the goal as it was sent;
- scans stop -> the costmap is not current -> move_base stops the robot and aborts with a reason;
  scans back -> a new goal drives again;
- ROS time moves backwards (a second ``rosbag play``) -> move_base aborts the goal with the reason,
  both nodes reset and go on; a new goal drives again;
- the control cycle runs on each /sinav/tracks message (~control_on_tracks), even with the clock
  held still, and on its timer again when the tracks stop.
"""

from __future__ import annotations

import math
import subprocess
import threading
import time
import xmlrpc.client

import pytest

from sinav_core.testing.diagnostics import latest_diagnostics

pytestmark = pytest.mark.ros


class FakeRobot:
    """A robot standing in open space: /clock advancing 1:1 with the wall clock from ``start`` s,
    map -> odom -> base_footprint -> base_laser_link, odometry at 50 Hz and 667-beam scans of no
    return at 10 Hz while ``scans`` is set."""

    def __init__(self, rospy, start: float = 100.0) -> None:
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from tf2_msgs.msg import TFMessage

        self.rospy, self.t, self.scans, self.running = rospy, start, True, True
        self.paused = False            # nothing published, the clock held still
        self.lock = threading.Lock()
        self.pubs = {"clock": rospy.Publisher("/clock", Clock, queue_size=10),
                     "tf": rospy.Publisher("/tf", TFMessage, queue_size=10),
                     "odom": rospy.Publisher("/mobile_base_controller/odom", Odometry, queue_size=10),
                     "scan": rospy.Publisher("/scan", LaserScan, queue_size=5)}
        self.static = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        self.static.publish(TFMessage(transforms=[self._transform(rospy.Time(0), "base_footprint", "base_laser_link")]))
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _transform(self, stamp, parent: str, child: str):
        from geometry_msgs.msg import TransformStamped

        msg = TransformStamped()
        msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, parent, child
        msg.transform.rotation.w = 1.0
        return msg

    def jump_to(self, t: float) -> None:
        with self.lock:
            self.t = t

    def _run(self) -> None:
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from tf2_msgs.msg import TFMessage

        from sinav_sim.robot import LaserParams

        laser, tick = LaserParams(), 0
        while self.running:
            if self.paused:
                time.sleep(0.02)
                continue
            with self.lock:
                self.t += 0.02
                stamp = self.rospy.Time.from_sec(self.t)
            self.pubs["clock"].publish(Clock(clock=stamp))
            self.pubs["tf"].publish(TFMessage(transforms=[self._transform(stamp, "map", "odom"),
                                                          self._transform(stamp, "odom", "base_footprint")]))
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, "odom", "base_footprint"
            odom.pose.pose.orientation.w = 1.0
            self.pubs["odom"].publish(odom)
            if self.scans and tick % 5 == 0:
                scan = LaserScan(angle_min=laser.angle_min, angle_increment=laser.angle_increment,
                                 angle_max=laser.angle_min + laser.angle_increment * (laser.beams - 1),
                                 range_min=laser.range_min, range_max=laser.range_max, ranges=[math.inf] * laser.beams)
                scan.header.stamp, scan.header.frame_id = stamp, laser.frame_id
                self.pubs["scan"].publish(scan)
            tick += 1
            time.sleep(0.02)


@pytest.fixture(scope="module")
def nodes(rospy_node, roscore, tmp_path_factory):
    """costmap_node and move_base_node on simulated time from a FakeRobot."""
    from actionlib_msgs.msg import GoalStatusArray
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import OccupancyGrid

    from sinav_core.testing.roscore import stop_process_group

    rospy = rospy_node
    folder = tmp_path_factory.mktemp("time_nodes")
    master = xmlrpc.client.ServerProxy(roscore.uri)
    master.setParam("/sinav_test", "/use_sim_time", True)
    robot = FakeRobot(rospy)
    logs, processes = [], []
    for node in ("costmap_node", "move_base_node"):
        logs.append(open(folder / f"{node}.log", "wb"))
        name = "local_costmap" if node == "costmap_node" else "move_base"
        processes.append(subprocess.Popen(["rosrun", "sinav_core", node, f"__name:={name}"], env=roscore.client_env(),
                                          stdout=logs[-1], stderr=subprocess.STDOUT, start_new_session=True))
    robot.costmaps, robot.commands, robot.statuses = [], [], []
    subs = [rospy.Subscriber("/move_base/local_costmap/costmap", OccupancyGrid, robot.costmaps.append),
            rospy.Subscriber("/mobile_base_controller/cmd_vel", Twist, robot.commands.append),
            rospy.Subscriber("/move_base/status", GoalStatusArray, robot.statuses.append)]
    robot.log = lambda: "\n".join((folder / f"{n}.log").read_text(errors="replace")[-2000:]
                                  for n in ("costmap_node", "move_base_node"))
    robot.processes = processes
    try:
        wait_until(lambda: robot.costmaps, 60, robot.log)
        yield robot
    finally:
        robot.running = False
        for sub in subs:
            sub.unregister()
        for process, log in zip(processes, logs):
            stop_process_group(process, timeout_s=10)
            log.close()
        master.deleteParam("/sinav_test", "/use_sim_time")


def wait_until(condition, timeout_s: float, log=lambda: "") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, log()
        time.sleep(0.05)


def goal(frame: str = "odom", x: float = 1.5, q: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)):
    from move_base_msgs.msg import MoveBaseGoal

    msg = MoveBaseGoal()
    msg.target_pose.header.frame_id = frame
    msg.target_pose.pose.position.x = x
    o = msg.target_pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    return msg


@pytest.fixture(scope="module")
def client(rospy_node, nodes):
    import actionlib
    from move_base_msgs.msg import MoveBaseAction

    client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    assert client.wait_for_server(rospy_node.Duration(30)), nodes.log()
    return client


def drive(client, robot, msg=None) -> None:
    """Send a goal and wait until move_base drives towards it (ACTIVE with a forward command)."""
    from actionlib_msgs.msg import GoalStatus

    robot.commands.clear()
    client.send_goal(msg or goal())
    wait_until(lambda: client.get_state() == GoalStatus.ACTIVE and any(c.linear.x > 0 for c in robot.commands), 30,
               lambda: f"state {client.get_state()} {client.get_goal_status_text()!r}\n{robot.log()}")


def aborted_text(client, robot, timeout_s: float = 30.0) -> str:
    """The text move_base aborted the client's goal with: from the client's result, or from the
    goal's status on /move_base/status. (In one CI run on a loaded machine the client never took
    the result of a goal that move_base's log shows it aborted at once, the first goal after the
    client connected; the status topic carries the same state and text.)"""
    from actionlib_msgs.msg import GoalStatus

    goal_id = client.gh.comm_state_machine.action_goal.goal_id.id

    def server_status():
        return next((status for array in reversed(robot.statuses) for status in array.status_list
                     if status.goal_id.id == goal_id and status.status not in (GoalStatus.PENDING, GoalStatus.ACTIVE)),
                    None)

    done = (GoalStatus.ABORTED, GoalStatus.SUCCEEDED, GoalStatus.PREEMPTED, GoalStatus.RECALLED, GoalStatus.REJECTED,
            GoalStatus.LOST)
    wait_until(lambda: client.get_state() in done or server_status() is not None, timeout_s, robot.log)
    status = server_status()
    if client.get_state() not in done and status is not None:
        assert status.status == GoalStatus.ABORTED, (status.status, status.text)
        return status.text
    assert client.get_state() == GoalStatus.ABORTED, (client.get_state(), client.get_goal_status_text())
    return client.get_goal_status_text()


@pytest.mark.parametrize("sent, expected", [
    (goal(q=(0, 0, 0, 0)), "pose.orientation = (0.0, 0.0, 0.0, 0.0): quaternion norm 0 is not 1"),
    (goal(q=(0, 0, 1, 1)), "quaternion norm 1.414 is not 1"),
    (goal(x=math.nan), "pose.position.x = nan: must be finite"),
    (goal(frame=""), "header.frame_id = '': empty"),
    (goal(frame="nowhere"), "goal frame 'nowhere' not connected to 'odom'"),
])
def test_invalid_goals_are_aborted_with_what_was_sent(rospy_node, nodes, client, sent, expected):
    client.send_goal(sent)
    text = aborted_text(client, nodes)
    assert expected in text
    if "not connected" not in expected:
        p, q = sent.target_pose.pose.position, sent.target_pose.pose.orientation
        assert (f"goal as received: frame '{sent.target_pose.header.frame_id}', position ({p.x:g}, 0, 0), "
                f"orientation ({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g})") in text


def test_a_nearly_normalised_quaternion_is_taken(rospy_node, nodes, client):
    drive(client, nodes, goal(q=(0.0, 0.0, 0.7071, 0.7071)))
    client.cancel_goal()


def test_stale_scans_stop_the_robot_and_abort_the_goal_until_they_come_back(rospy_node, nodes, client):
    rospy = rospy_node
    drive(client, nodes)
    nodes.scans = False
    started = time.monotonic()
    text = aborted_text(client, nodes)
    aborted_after = time.monotonic() - started
    assert "costmap stale" in text and "~costmap_timeout 1.0 s" in text and "stopped for safety" in text, text
    time.sleep(0.3)
    assert nodes.commands[-1].linear.x == 0 and nodes.commands[-1].angular.z == 0
    status = latest_diagnostics(rospy, ["/local_costmap"])["/local_costmap"]
    assert status.message.startswith("not current: no /scan for") and "~scan_timeout 1.0 s" in status.message
    print(f"stale scans: goal aborted {aborted_after:.1f} s after the last scan: {text!r}")

    nodes.scans = True
    drive(client, nodes)
    client.cancel_goal()


def test_time_moving_backwards_aborts_the_goal_and_the_nodes_go_on(rospy_node, nodes, client):
    rospy = rospy_node
    drive(client, nodes)
    before = nodes.costmaps[-1].header.stamp.to_sec()
    nodes.jump_to(1.0)                         # a second `rosbag play` of a recording that began at 1 s
    text = aborted_text(client, nodes)
    assert "ROS time moved backwards" in text and "goal given up, inputs reset" in text, text
    wait_until(lambda: nodes.costmaps[-1].header.stamp.to_sec() < before, 30, nodes.log)
    costmaps, statuses = len(nodes.costmaps), len(nodes.statuses)
    time.sleep(2.0)
    rates = (len(nodes.costmaps) - costmaps) / 2.0, (len(nodes.statuses) - statuses) / 2.0
    print(f"after the time jump: costmap {rates[0]:.1f} Hz, move_base status {rates[1]:.1f} Hz")
    assert rates[0] >= 2.5 and rates[1] >= 2.5, f"costmap / status rates after the jump: {rates} (5 Hz each)"
    assert all(process.poll() is None for process in nodes.processes), nodes.log()
    drive(client, nodes)                        # a new goal after the jump drives as usual
    client.cancel_goal()


def test_the_control_cycle_runs_on_each_tracks_message(rospy_node, nodes, client):
    """With the clock held still move_base's timer never fires: each new tracks message (a stamp a
    period newer) runs one control cycle, a repeated or too close stamp none; the clock going on,
    the timer takes over."""
    rospy = rospy_node
    from sinav_msgs.msg import TrackedObstacles

    tracks = rospy.Publisher("/sinav/tracks", TrackedObstacles, queue_size=10)
    wait_until(lambda: tracks.get_num_connections() > 0, 10)
    drive(client, nodes)
    try:
        nodes.paused = True
        time.sleep(0.5)                        # a timer cycle under way when the clock stopped is done
        nodes.commands.clear()
        held = nodes.t
        for ago, commands in ((0.3, 1), (0.2, 2), (0.2, 2), (0.15, 2), (0.1, 3), (0.0, 4)):
            msg = TrackedObstacles()
            msg.header.stamp, msg.header.frame_id = rospy.Time.from_sec(held - ago), "odom"
            tracks.publish(msg)
            time.sleep(0.5)
            assert len(nodes.commands) == commands, (-ago, len(nodes.commands), nodes.log())
        nodes.paused = False
        resumed = nodes.t
        wait_until(lambda: nodes.t >= resumed + 1.5, 30)                # 1.5 s of ROS time
        assert len(nodes.commands) >= 4 + 10, (len(nodes.commands), nodes.log())   # the timer: 10 Hz
    finally:
        nodes.paused = False
        tracks.unregister()
        client.cancel_goal()
