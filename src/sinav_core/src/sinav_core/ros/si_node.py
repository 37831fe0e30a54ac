"""Shared-intelligence node: fuses the policy grids into subgoals and sends them to ``move_base``.

Subscribes /move_base/local_costmap/costmap (nav_msgs/OccupancyGrid; its geometry is taken from each
message), /mobile_base_controller/odom and /sinav/user_command (sinav_msgs/UserCommand). Publishes
/sinav/policy_grids (sinav_msgs/PolicyGrids: obstacle, distance, direction, user, rl, fused) and
/sinav/decision (sinav_msgs/Decision, source "si"), and sends each new subgoal to the ``move_base``
action server (any move_base-compatible server). With ``~policy`` (a DDPG policy file or training
checkpoint) the node evaluates the actor itself on the pre-processing state built from the same
costmap, with the user's intent point as the goal. With ``~moving_horizon`` > 0, or a policy whose
state holds tracked movers (``movers``), it also subscribes /sinav/tracks (sinav_msgs/TrackedObstacles,
the tracker node): the obstacle policy avoids where the moving ones will be, the RL state holds the
nearest ones.

Parameters (private): every field of sinav_core.si.params.SIParams under its own name (defaults
and reasons: docs/shared_intelligence.md), ~policy ("" or "none": no RL), ~odom_frame ("odom"),
~costmap_timeout (1.0 s: older costmaps are stale; no decision is made on them).

Bad input never stops the node (docs/design.md, "Reliability"): costmaps and odometry are checked
(sinav_sim.validation), and an invalid message, an unknown command value, a costmap that does not
contain the robot are dropped, counted and reported on /diagnostics; a stale costmap is logged
(throttled) and no decision made. ROS time moving backwards forgets the costmap, the pose and the
user's intent. A policy file that cannot be used stops the node at start with the reason.
"""

from __future__ import annotations

import threading

import actionlib
import rospy
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Point
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import MapMetaData, OccupancyGrid, Odometry
from sinav_msgs.msg import Decision, FloatGrid, PolicyGrids, TrackedObstacles, UserCommand

from sinav_core.costgrid import CostGrid
from sinav_core.params import ParamsError
from sinav_core.ros.conversions import costgrid_from_msg, pose_xyyaw, quaternion_of, track_reports_from_msg
from sinav_core.ros.params import private_params
from sinav_core.si.params import SIParams
from sinav_core.si.system import POLICY_NAMES, RLProposal, SharedIntelligence, SIDecision, SubgoalHandover
from sinav_core.tracking import Tracks
from sinav_sim.ros.guard import Guard
from sinav_sim.validation import check_grid, check_odometry

__all__ = ["SharedIntelligenceNode", "load_rl", "main"]

_EXECUTING = (GoalStatus.PENDING, GoalStatus.ACTIVE)


def load_rl(path: str) -> RLProposal | None:
    """The RL proposal of a policy file; None for "" or "none". Raises ValueError naming the file."""
    if path in ("", "none"):
        return None
    from sinav_core.ddpg.policy import load_agent

    try:
        return RLProposal(load_agent(path))
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from exc


class SharedIntelligenceNode:
    def __init__(self) -> None:
        self.params = private_params(SIParams)
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.costmap_timeout = float(rospy.get_param("~costmap_timeout", 1.0))
        self.rl = load_rl(str(rospy.get_param("~policy", "")))
        self.si = SharedIntelligence(self.params, self.rl)
        self.handover = SubgoalHandover(self.params.subgoal_min_change)
        self.lock = threading.Lock()
        self.grid: CostGrid | None = None
        self.grid_info: MapMetaData | None = None
        self.grid_stamp = rospy.Time(0)
        self.robot: tuple[float, float, float] | None = None
        self.tracks: Tracks | None = None
        self.decisions = 0
        self.grids_pub = rospy.Publisher("/sinav/policy_grids", PolicyGrids, queue_size=2)
        self.decision_pub = rospy.Publisher("/sinav/decision", Decision, queue_size=10)
        self.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/move_base/local_costmap/costmap", OccupancyGrid, self._on_costmap, check_grid)
        self.guard.subscribe("/mobile_base_controller/odom", Odometry, self._on_odom, check_odometry)
        self.guard.subscribe("/sinav/user_command", UserCommand, self._on_command, queue_size=10)
        if self.si.uses_tracks():
            self.guard.subscribe("/sinav/tracks", TrackedObstacles, self._on_tracks)
        self.guard.on_time_jump(self._on_time_jump)
        self.guard.loop(self.params.decision_rate, self._decide, "decide")
        rospy.loginfo("shared intelligence: %s, deciding at %.1f Hz", "with RL policy" if self.rl else "without RL",
                      self.params.decision_rate)

    # --- inputs ----------------------------------------------------------------------------------------

    def _on_odom(self, msg: Odometry) -> None:
        with self.lock:
            self.robot = pose_xyyaw(msg.pose.pose)

    def _on_costmap(self, msg: OccupancyGrid) -> None:
        grid = costgrid_from_msg(msg)
        with self.lock:
            self.grid, self.grid_info, self.grid_stamp = grid, msg.info, msg.header.stamp

    def _on_tracks(self, msg: TrackedObstacles) -> None:
        tracks = track_reports_from_msg(msg, self.frame)
        with self.lock:
            self.tracks = tracks

    def _on_command(self, msg: UserCommand) -> None:
        with self.lock:
            robot = self.robot
        if robot is None:
            rospy.logwarn_throttle(5.0, "shared intelligence: user command before any odometry, dropped")
            return
        self.si.command(msg.command, rospy.Time.now().to_sec(), robot)

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        with self.lock:
            self.grid, self.grid_info, self.grid_stamp, self.robot, self.tracks = None, None, rospy.Time(0), None, None
            self.si.reset()
            self.handover.reset()

    # --- decisions -------------------------------------------------------------------------------------

    def _decide(self, now: rospy.Time) -> None:
        with self.lock:
            grid, info, stamp, robot, tracks = self.grid, self.grid_info, self.grid_stamp, self.robot, self.tracks
        if grid is None or robot is None:
            return
        age = (now - stamp).to_sec()
        if age > self.costmap_timeout:
            rospy.logwarn_throttle(5.0, f"shared intelligence: costmap is {age:.1f} s old (> ~costmap_timeout "
                                        f"{self.costmap_timeout:.1f} s); no decision")
            return
        try:
            grid.require_inside(robot[:2])
            decision = self.si.decide(grid, robot, now.to_sec(), tracks)
        except ValueError as exc:   # PreprocessingError among them
            rospy.logwarn_throttle(5.0, f"shared intelligence: no decision: {exc}")
            return
        self.decisions += 1
        self._publish(decision, info, now)
        if not self.client.wait_for_server(rospy.Duration(0.05)):
            rospy.logwarn_throttle(5.0, "shared intelligence: no move_base action server yet; subgoal not sent")
            return
        executing = self.client.get_state() in _EXECUTING if self.client.gh is not None else False
        if self.handover.offer(decision.subgoal, executing):
            goal = MoveBaseGoal()
            goal.target_pose.header.stamp, goal.target_pose.header.frame_id = now, self.frame
            goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = decision.subgoal[:2]
            goal.target_pose.pose.orientation = quaternion_of(decision.subgoal[2])
            self.client.send_goal(goal)

    def _publish(self, decision: SIDecision, info: MapMetaData, stamp: rospy.Time) -> None:
        grids = PolicyGrids(info=info, names=[*POLICY_NAMES, "fused"],
                            grids=[FloatGrid(data=decision.grids[n].ravel().tolist()) for n in (*POLICY_NAMES, "fused")])
        grids.header.stamp, grids.header.frame_id = stamp, self.frame
        self.grids_pub.publish(grids)
        msg = Decision(source=Decision.SOURCE_SI, step=self.decisions, state=list(decision.state),
                       action=list(decision.action), policies=list(decision.active), fused_max=decision.fused_max,
                       intent=Point(x=decision.intent[0], y=decision.intent[1]))
        msg.header.stamp, msg.header.frame_id = stamp, self.frame
        if decision.subgoal is not None:
            msg.subgoal.position.x, msg.subgoal.position.y = decision.subgoal[:2]
            msg.subgoal.orientation = quaternion_of(decision.subgoal[2])
        self.decision_pub.publish(msg)


def main() -> None:
    rospy.init_node("shared_intelligence")
    try:
        SharedIntelligenceNode()
    except (ParamsError, ValueError) as exc:
        rospy.logfatal(f"shared intelligence: {exc}")
        raise SystemExit(1) from exc
    rospy.spin()
