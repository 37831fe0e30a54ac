"""sim + costmap + move_base nodes on a real roscore: an ordinary actionlib client gets SUCCEEDED,
/move_base_simple/goal moves the robot, a goal inside an obstacle is aborted with its reason."""

from __future__ import annotations

import math
import subprocess
import time

import pytest

from sinav_core.testing import RosLaunch

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def navigation(roscore, tmp_path_factory):
    log = tmp_path_factory.mktemp("nav_launch") / "roslaunch.log"
    # Real-time factor 2: at 4 on a busy 2-core machine the graph lagged (scans dropped for want of
    # a transform) and the far-goal trip failed 3 times in 4 for "no progress", before and after 2026-12-22.
    with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", log, world="static_1", rate=2, seed=0) as launch:
        launch.wait_for_topics("/move_base/local_costmap/costmap", "/move_base/status", timeout_s=60)
        yield launch


def test_send_goal_script_gets_succeeded(roscore, navigation):
    result = subprocess.run(["rosrun", "sinav_core", "send_goal", "1.8", "0.3", "0.0", "--timeout", "60"],
                            env=roscore.client_env(), capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr + navigation.output()[-2000:]
    assert "SUCCEEDED" in result.stdout and "goal reached" in result.stdout


def test_simple_goal_moves_the_robot_and_plan_is_published(rospy_node, navigation):
    rospy = rospy_node
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry, Path

    truth, plans = [], []
    subs = [rospy.Subscriber("/sinav/ground_truth", Odometry, truth.append),
            rospy.Subscriber("/move_base/plan", Path, plans.append)]
    goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = -1.8, -0.4
    goal.pose.orientation.w = 1.0
    time.sleep(0.5)
    goal_pub.publish(goal)
    deadline = time.monotonic() + 60
    while not truth or math.hypot(truth[-1].pose.pose.position.x + 1.8, truth[-1].pose.pose.position.y + 0.4) > 0.2:
        assert time.monotonic() < deadline, "the robot did not reach the simple goal"
        time.sleep(0.1)
    assert plans and plans[-1].header.frame_id == "odom" and len(plans[-1].poses) > 0
    for sub in subs:
        sub.unregister()
    goal_pub.unregister()


def test_goal_in_obstacle_is_aborted_with_reason(rospy_node, navigation):
    import actionlib
    from actionlib_msgs.msg import GoalStatus
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal

    client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    assert client.wait_for_server(rospy_node.Duration(20))
    goal = MoveBaseGoal()
    goal.target_pose.header.frame_id = "map"
    goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = -1.4, -1.1   # centre of box_sw
    goal.target_pose.pose.orientation.w = 1.0
    client.send_goal(goal)
    assert client.wait_for_result(rospy_node.Duration(60))
    assert client.get_state() == GoalStatus.ABORTED
    assert "goal in" in client.get_goal_status_text()


def test_preprocessing_node_publishes_clusters_and_state(rospy_node, navigation):
    rospy = rospy_node
    from geometry_msgs.msg import PoseStamped
    from sinav_msgs.msg import ObstacleClusters

    received = []
    sub = rospy.Subscriber("/sinav/clusters", ObstacleClusters, received.append)
    goal_pub = rospy.Publisher("/sinav/goal", PoseStamped, queue_size=1, latch=True)
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = 1.0, 1.0
    goal.pose.orientation.w = 1.0
    goal_pub.publish(goal)
    deadline = time.monotonic() + 30
    while not any(len(m.state) == 14 for m in received):
        assert time.monotonic() < deadline, "no /sinav/clusters with a state"
        time.sleep(0.1)
    message = next(m for m in received if len(m.state) == 14)
    assert message.algorithm == "birch" and message.header.frame_id == "odom"
    assert message.clusters, "static_1 has obstacles around the robot"
    distances = [c.distance for c in message.clusters]
    assert distances == sorted(distances) and all(0 <= d <= 2.0 for d in distances)
    sub.unregister()
    goal_pub.unregister()


def test_clear_costmaps_service_wipes_the_map_and_it_is_rebuilt(rospy_node, navigation):
    """move_base's /move_base/clear_costmaps (std_srvs/Empty): the map starts again from the
    sensors (no more known cells than before), and the costmap keeps being published."""
    rospy = rospy_node
    from nav_msgs.msg import OccupancyGrid
    from std_srvs.srv import Empty

    grids = []
    sub = rospy.Subscriber("/move_base/local_costmap/costmap", OccupancyGrid, grids.append)
    rospy.wait_for_service("/move_base/clear_costmaps", timeout=20)
    deadline = time.monotonic() + 20
    while len(grids) < 3:
        assert time.monotonic() < deadline, "no costmap"
        time.sleep(0.05)
    known_before = sum(v != -1 for v in grids[-1].data)
    rospy.ServiceProxy("/move_base/clear_costmaps", Empty)()
    count = len(grids)
    while len(grids) < count + 2:
        assert time.monotonic() < deadline + 20, "the costmap stopped after clear_costmaps"
        time.sleep(0.05)
    sub.unregister()
    assert 0 < sum(v != -1 for v in grids[count].data) <= known_before


def _wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def test_global_costmap_its_updates_and_the_footprint_are_published(rospy_node, navigation):
    """The global costmap (10 x 10 m at 0.025 m round the robot), its costmap_updates (the changed
    cells of a window that did not move) and both costmaps' footprints (16 points at the robot)."""
    rospy = rospy_node
    from geometry_msgs.msg import PolygonStamped
    from map_msgs.msg import OccupancyGridUpdate
    from nav_msgs.msg import OccupancyGrid, Odometry

    grids, updates, footprints = [], [], {"local_costmap": [], "global_costmap": []}
    subs = [rospy.Subscriber("/move_base/global_costmap/costmap", OccupancyGrid, grids.append),
            rospy.Subscriber("/move_base/global_costmap/costmap_updates", OccupancyGridUpdate, updates.append),
            *(rospy.Subscriber(f"/move_base/{name}/footprint", PolygonStamped, received.append)
              for name, received in footprints.items())]
    _wait_for(lambda: len(grids) >= 2 and updates and all(footprints.values()), 30, "no global costmap topics")
    for sub in subs:
        sub.unregister()
    grid = grids[-1]
    assert (grid.info.width, grid.info.height, grid.header.frame_id) == (400, 400, "odom")
    assert grid.info.resolution == pytest.approx(0.025)
    assert sum(v == 100 for v in grid.data) > 100                      # the room's walls and the objects
    update = updates[-1]
    assert update.header.frame_id == "odom" and len(update.data) == update.width * update.height > 0
    assert update.x + update.width <= 400 and update.y + update.height <= 400
    odom = rospy.wait_for_message("/mobile_base_controller/odom", Odometry, timeout=10).pose.pose.position
    for received in footprints.values():
        points = received[-1].polygon.points
        assert len(points) == 16 and received[-1].header.frame_id == "odom"
        assert all(math.hypot(p.x - odom.x, p.y - odom.y) == pytest.approx(0.275, abs=0.05) for p in points)


def test_make_plan_returns_a_plan_around_the_obstacles(rospy_node, navigation):
    """nav_msgs/GetPlan on /move_base/make_plan: from the robot (empty start frame) and from a given
    start, in the goal's frame, around box_ne; an enclosed goal gives an empty plan."""
    rospy = rospy_node
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.srv import GetPlan

    rospy.wait_for_service("/move_base/make_plan", timeout=20)
    make_plan = rospy.ServiceProxy("/move_base/make_plan", GetPlan)
    goal, start = PoseStamped(), PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = 2.2, 2.0           # behind box_ne seen from the centre
    goal.pose.orientation.w = 1.0
    start.header.frame_id = "map"
    start.pose.orientation.w = 1.0
    # Until move_base has its first global costmap it plans on the local window (to the window's edge).
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        poses = make_plan(start=PoseStamped(), goal=goal, tolerance=0.0).plan.poses
        if poses and poses[-1].pose.position.x > 2.0:
            break
        time.sleep(0.2)
    for request_start in (PoseStamped(), start):
        plan = make_plan(start=request_start, goal=goal, tolerance=0.0).plan
        assert plan.header.frame_id == "map" and len(plan.poses) > 10
        end = plan.poses[-1].pose.position
        assert (end.x, end.y) == pytest.approx((2.2, 2.0), abs=1e-6)
        points = [(p.pose.position.x, p.pose.position.y) for p in plan.poses]
        length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
        assert length > math.hypot(2.2, 2.0)                         # round the box, not through it
    goal.pose.position.x, goal.pose.position.y = -1.4, -1.1          # the centre of box_sw
    assert make_plan(start=PoseStamped(), goal=goal, tolerance=0.0).plan.poses == []
    near = make_plan(start=PoseStamped(), goal=goal, tolerance=0.8).plan.poses    # the nearest free cell
    assert near and math.hypot(near[-1].pose.position.x + 1.4, near[-1].pose.position.y + 1.1) <= 0.8


def test_a_far_goal_behind_obstacles_is_reached_through_ros(rospy_node, navigation):
    """7.6 m across static_1 from the south-east corner, with objects on the straight line: beyond
    the local window, reached through the global costmap; an ordinary actionlib client."""
    rospy = rospy_node
    import actionlib
    from actionlib_msgs.msg import GoalStatus
    from geometry_msgs.msg import Pose2D
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
    from nav_msgs.msg import Odometry
    from sinav_msgs.srv import Teleport

    rospy.wait_for_service("/sinav_sim/teleport", timeout=20)
    assert rospy.ServiceProxy("/sinav_sim/teleport", Teleport)(Pose2D(x=3.08, y=-2.47, theta=1.76)).success
    time.sleep(1.0)                                                  # the costmaps start again from there
    client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    assert client.wait_for_server(rospy.Duration(20))
    goal = MoveBaseGoal()
    goal.target_pose.header.frame_id = "map"
    goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = -2.17, 3.08
    goal.target_pose.pose.orientation.w = 1.0
    client.send_goal(goal)
    assert client.wait_for_result(rospy.Duration(90))
    assert client.get_state() == GoalStatus.SUCCEEDED, client.get_goal_status_text() + navigation.output()[-3000:]
    truth = rospy.wait_for_message("/sinav/ground_truth", Odometry, timeout=10).pose.pose.position
    assert math.hypot(truth.x + 2.17, truth.y - 3.08) < 0.2


def test_dynamic_reconfigure_slows_the_robot_down(rospy_node, navigation):
    """An ordinary dynamic_reconfigure client sets max_vel_x 0.25 m/s; the next goal is driven no
    faster (the odometry's speed), and the parameter server shows the value."""
    rospy = rospy_node
    import actionlib
    from actionlib_msgs.msg import GoalStatus
    from dynamic_reconfigure.client import Client
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
    from nav_msgs.msg import Odometry

    reconfigure = Client("move_base", timeout=20)
    assert reconfigure.get_configuration(timeout=5)["max_vel_x"] == pytest.approx(0.6)
    speeds = []
    sub = rospy.Subscriber("/mobile_base_controller/odom", Odometry, lambda m: speeds.append(m.twist.twist.linear.x))
    try:
        assert reconfigure.update_configuration({"max_vel_x": 0.25})["max_vel_x"] == pytest.approx(0.25)
        assert rospy.get_param("/move_base/max_vel_x") == pytest.approx(0.25)
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert client.wait_for_server(rospy.Duration(20))
        goal = MoveBaseGoal()
        goal.target_pose.header.frame_id = "map"
        goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = 1.8, 0.3
        goal.target_pose.pose.orientation.w = 1.0
        client.send_goal(goal)
        assert client.wait_for_result(rospy.Duration(90))
        assert client.get_state() == GoalStatus.SUCCEEDED, client.get_goal_status_text()
        assert 0.2 < max(speeds) <= 0.25 + 0.02
    finally:
        sub.unregister()
        reconfigure.update_configuration({"max_vel_x": 0.6})
