"""move_base takes the costmap's geometry from its messages: with a 6 x 6 m costmap (a costmap
node started with ~width:=6) it plans and drives towards a goal instead of dropping every map."""

from __future__ import annotations

import subprocess
import time

import pytest

pytestmark = pytest.mark.ros


def test_move_base_adopts_a_larger_costmap_and_plans(rospy_node, roscore, tmp_path):
    rospy = rospy_node
    import actionlib
    from geometry_msgs.msg import Twist
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
    from nav_msgs.msg import OccupancyGrid, Odometry, Path

    from sinav_core.testing.roscore import stop_process_group

    log = open(tmp_path / "move_base.log", "wb")
    node = subprocess.Popen(["rosrun", "sinav_core", "move_base_node", "__name:=move_base_geometry"],
                            env=roscore.client_env(), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        plans, commands = [], []
        subs = [rospy.Subscriber("/move_base/plan", Path, plans.append),
                rospy.Subscriber("/mobile_base_controller/cmd_vel", Twist, commands.append)]
        costmap_pub = rospy.Publisher("/move_base/local_costmap/costmap", OccupancyGrid, queue_size=1)
        odom_pub = rospy.Publisher("/mobile_base_controller/odom", Odometry, queue_size=1)
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert client.wait_for_server(rospy.Duration(30)), (tmp_path / "move_base.log").read_text()
        grid = OccupancyGrid()
        grid.header.frame_id = "odom"
        grid.info.width = grid.info.height = 240                 # 6 m at 0.025 m, not the default 160
        grid.info.resolution = 0.025
        grid.info.origin.position.x = grid.info.origin.position.y = -3.0
        grid.info.origin.orientation.w = 1.0
        grid.data = [0] * (240 * 240)
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.pose.pose.orientation.w = 1.0
        goal = MoveBaseGoal()
        goal.target_pose.header.frame_id = "odom"
        goal.target_pose.pose.position.x = 2.5                  # beyond the default 4 m window's reach
        goal.target_pose.pose.orientation.w = 1.0
        deadline = time.monotonic() + 30
        sent = False
        while not (plans and plans[-1].poses and any(c.linear.x > 0 for c in commands)):
            assert time.monotonic() < deadline, (tmp_path / "move_base.log").read_text()
            grid.header.stamp = odom.header.stamp = rospy.Time.now()
            costmap_pub.publish(grid)
            odom_pub.publish(odom)
            if not sent and costmap_pub.get_num_connections():
                client.send_goal(goal)
                sent = True
            time.sleep(0.1)
        for sub in subs:
            sub.unregister()
        end = plans[-1].poses[-1].pose.position
        assert end.x == pytest.approx(2.5, abs=0.05)             # planned to the goal itself, inside the 6 m map
        assert "costmap geometry 240x240" in (tmp_path / "move_base.log").read_text()
    finally:
        stop_process_group(node, timeout_s=10)
        log.close()
