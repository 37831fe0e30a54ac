"""Send one navigation goal to move_base and wait for the result, the way people write it for
move_base: ``rosrun sinav_core send_goal X Y [YAW] [--frame map] [--timeout 60]``.

Exits 0 on SUCCEEDED, 1 otherwise (printing the state and the result text). A goal move_base would
abort (non-finite numbers, an empty frame) is refused before anything is sent (exit 2). Under sim
time it waits for the first /clock before it looks for the server (sinav_core.ros.clock)."""

from __future__ import annotations

import argparse
import math

__all__ = ["main"]


def main() -> None:
    import actionlib
    import rospy
    from actionlib_msgs.msg import GoalStatus
    from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal

    from sinav_core.ros.clock import wait_for_valid_time
    from sinav_core.ros.conversions import quaternion_of

    parser = argparse.ArgumentParser(prog="send_goal", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("x", type=float)
    parser.add_argument("y", type=float)
    parser.add_argument("yaw", type=float, nargs="?", default=0.0)
    parser.add_argument("--frame", default="map")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds (ROS time) to wait for the result")
    args = parser.parse_args(rospy.myargv()[1:])
    if not all(math.isfinite(v) for v in (args.x, args.y, args.yaw)):
        parser.error(f"X, Y and YAW must be finite numbers, got {args.x}, {args.y}, {args.yaw}")
    if not args.frame:
        parser.error("--frame must name the goal's frame (e.g. map)")

    rospy.init_node("send_goal", anonymous=True)
    try:
        wait_for_valid_time()
    except TimeoutError as exc:
        raise SystemExit(str(exc)) from exc
    client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    if not client.wait_for_server(rospy.Duration(30)):
        raise SystemExit("move_base action server not available")
    goal = MoveBaseGoal()
    goal.target_pose.header.frame_id = args.frame
    goal.target_pose.header.stamp = rospy.Time.now()
    goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = args.x, args.y
    goal.target_pose.pose.orientation = quaternion_of(args.yaw)
    client.send_goal(goal)
    finished = client.wait_for_result(rospy.Duration(args.timeout))
    state = client.get_state() if finished else GoalStatus.ACTIVE
    print(f"state: {GoalStatus.to_string(state) if hasattr(GoalStatus, 'to_string') else state} "
          f"text: {client.get_goal_status_text()!r}")
    raise SystemExit(0 if state == GoalStatus.SUCCEEDED else 1)
