"""Giving way to a moving obstacle through ROS: sim + costmaps + tracker node + move_base on a real
roscore, a person pacing across the robot's way in a hand-made hall (PACING_HALL). Sent as the
world starts over, an ordinary actionlib goal across the hall succeeds with no contact, the tracker
reports the person as moving on /sinav/tracks, and the robot met the person on its way."""

from __future__ import annotations

import math

import pytest

from sinav_core.testing import RosLaunch
from sinav_core.testing.worlds import pacing_hall

pytestmark = pytest.mark.ros


def test_move_base_gives_way_to_a_tracked_person(rospy_node, roscore, tmp_path):
    rospy = rospy_node
    import actionlib
    from actionlib_msgs.msg import GoalStatus
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
    from nav_msgs.msg import Odometry
    from sinav_msgs.msg import Event, TrackedObstacles
    from sinav_msgs.srv import Reset

    world = pacing_hall(tmp_path)
    tracks, events, odometry = [], [], []
    subs = [rospy.Subscriber("/sinav/tracks", TrackedObstacles, tracks.append),
            rospy.Subscriber("/sinav/event", Event, events.append),
            rospy.Subscriber("/mobile_base_controller/odom", Odometry, odometry.append)]
    with RosLaunch(roscore, "sinav_core", "sim_navigation.launch", tmp_path / "launch.log", world=str(world),
                   rate=2, seed=0) as launch:
        launch.wait_for_topics("/move_base/local_costmap/costmap", "/sinav/tracks", timeout_s=60)
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert client.wait_for_server(rospy.Duration(20))
        goal = MoveBaseGoal()
        goal.target_pose.header.frame_id = "odom"
        goal.target_pose.pose.position.x = 5.0                        # (2.5, 0) in the hall: across the person's way
        goal.target_pose.pose.orientation.w = 1.0
        # From the world's start the person walks up x = 0 as the robot drives there: without giving
        # way (~moving_obstacles false) the two collide (PACING_HALL).
        assert rospy.ServiceProxy("/sinav_sim/reset", Reset)(seed=0).success
        start = len(tracks)
        client.send_goal(goal)
        assert client.wait_for_result(rospy.Duration(60)), launch.output()[-3000:]
        state, text = client.get_state(), client.get_goal_status_text()
        log = launch.output()[-3000:]
    for sub in subs:
        sub.unregister()
    assert state == GoalStatus.SUCCEEDED, text + log
    assert not [e for e in events if e.type == Event.COLLISION], [e.detail for e in events]
    # the person, tracked as moving, came within 1.5 m of the robot during the trip
    trip = tracks[start:]
    robot = {round(o.header.stamp.to_sec(), 2): (o.pose.pose.position.x, o.pose.pose.position.y) for o in odometry}
    met = False
    for msg in trip:
        at = robot.get(round(msg.header.stamp.to_sec(), 2))
        if at is not None:
            met |= any(o.moving and math.hypot(o.position.x - at[0], o.position.y - at[1]) < 1.5 for o in msg.obstacles)
    assert met, "the person never came near the robot: the scene tests nothing"
