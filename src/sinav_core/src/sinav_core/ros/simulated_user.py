"""Simulated-user node: watches the robot's ground truth and commands LEFT / RIGHT towards the
world's targets, in order (sinav_core.si.user.SimulatedUser, the same rule as the fast-mode
experiment).

Subscribes /sinav/ground_truth (nav_msgs/Odometry, map frame, from the simulator). Publishes
/sinav/user_command (sinav_msgs/UserCommand, like the keyboard node) and, when a target is
reached, /sinav/event (GOAL_REACHED, detail "target K of N").

Parameters (private): ~world (the world whose ``targets`` to visit, default si_experiment), ~seed
(0), and every field of sinav_core.si.params.UserParams under its own name.

Ground-truth messages are checked (sinav_sim.validation) and invalid ones dropped, counted and
reported on /diagnostics (docs/design.md, "Reliability"); ROS time moving backwards forgets the pose
and the user's reaction times, not the targets already reached.
"""

from __future__ import annotations

import threading

import rospy
from nav_msgs.msg import Odometry
from sinav_msgs.msg import Event, UserCommand

from sinav_core.params import ParamsError
from sinav_core.ros.conversions import pose_xyyaw
from sinav_core.ros.params import private_params
from sinav_core.si.params import UserParams
from sinav_core.si.system import Command
from sinav_core.si.user import SimulatedUser
from sinav_sim.ros.guard import Guard
from sinav_sim.validation import check_odometry
from sinav_sim.world import WorldError, load_world

__all__ = ["SimulatedUserNode", "main"]


class SimulatedUserNode:
    def __init__(self) -> None:
        params = private_params(UserParams)
        world = load_world(str(rospy.get_param("~world", "si_experiment")))
        if not world.targets:
            raise ValueError(f"world '{world.name}' has no targets")
        self.user = SimulatedUser(world.targets, params, seed=int(rospy.get_param("~seed", 0)))
        self.lock = threading.Lock()
        self.pose: tuple[float, float, float] | None = None
        self.command_pub = rospy.Publisher("/sinav/user_command", UserCommand, queue_size=10)
        self.event_pub = rospy.Publisher("/sinav/event", Event, queue_size=10)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/sinav/ground_truth", Odometry, self._on_truth, check_odometry)
        self.guard.on_time_jump(self._on_time_jump)
        self.guard.loop(params.rate, self._look, "look")
        rospy.loginfo("simulated user: %d targets in '%s', accuracy %.2f", len(world.targets), world.name,
                      params.accuracy)

    def _on_truth(self, msg: Odometry) -> None:
        with self.lock:
            self.pose = pose_xyyaw(msg.pose.pose)

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        with self.lock:
            self.pose = None
            self.user.restart_clock()

    def _look(self, now: rospy.Time) -> None:
        with self.lock:
            pose = self.pose
        if pose is None or self.user.done:
            return
        if self.user.reached(pose):
            event = Event(type=Event.GOAL_REACHED, detail=f"target {self.user.index + 1} of {len(self.user.targets)}")
            event.header.stamp, event.header.frame_id = now, "map"
            event.pose.position.x, event.pose.position.y = pose[:2]
            event.pose.orientation.w = 1.0
            self.event_pub.publish(event)
            rospy.loginfo("simulated user: %s reached", event.detail)
            self.user.next_target()
            return
        command = self.user.observe(pose, now.to_sec())
        if command is not Command.NONE:
            msg = UserCommand(command=int(command))
            msg.header.stamp = now
            self.command_pub.publish(msg)


def main() -> None:
    rospy.init_node("simulated_user")
    try:
        SimulatedUserNode()
    except (ParamsError, WorldError, ValueError) as exc:
        rospy.logfatal(f"simulated user: {exc}")
        raise SystemExit(1) from exc
    rospy.spin()
