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
    with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", log, world="static_1", rate=4, seed=0) as launch:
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
