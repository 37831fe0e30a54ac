"""Far trips through the ROS graph as a move_base user drives it: ``sim_navigation.launch`` on a
private roscore and an ordinary actionlib MoveBaseAction client in this process. Each trip
teleports the robot to a start anywhere in the free space (``/sinav_sim/teleport``) and sends a
goal 5-8 m away with an obstacle on the straight line (the far trips of ``sinav bench nav``, in
the map frame), then waits for the result; contacts are the simulator's COLLISION events.
``command_after_tracks_ms_*``: for each /sinav/tracks message during the trips, the simulated time
from its stamp to the arrival here of the next velocity command (median, p95): how long after a
scan move_base acts on it (docs/design.md, "The control cycle in ROS").

This process becomes a ROS node (once per process: rospy initialises only once).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sinav_core.benchmarks.nav import _ms
from sinav_sim.reachability import sample_far_trip
from sinav_sim.seeding import far_trip_seed
from sinav_sim.world import load_world

__all__ = ["bench_nav_ros"]


def bench_nav_ros(world: str = "static_1", trips: int = 20, rate: float = 1.0, seed: int = 0,
                  timeout: float = 120.0, progress: bool = True) -> dict:
    from sinav_core.testing import RosCore, RosLaunch

    loaded = load_world(world)
    with tempfile.TemporaryDirectory(prefix="sinav_bench_nav_ros_") as home, RosCore(Path(home)) as core:
        core.apply_to_environ()
        with RosLaunch(core, "sinav_core", "sim_navigation.launch", Path(home) / "roslaunch.log", world=world,
                       rate=rate, seed=seed) as launch:
            launch.wait_for_topics("/move_base/global_costmap/costmap", "/move_base/status", timeout_s=60)
            import actionlib
            import rospy
            from actionlib_msgs.msg import GoalStatus
            from geometry_msgs.msg import Pose2D, Twist
            from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
            from nav_msgs.msg import Odometry
            from sinav_msgs.msg import Event, TrackedObstacles
            from sinav_msgs.srv import Teleport

            from sinav_core.ros.clock import wait_for_valid_time

            rospy.init_node("sinav_bench_nav_ros", anonymous=True, disable_signals=True)
            wait_for_valid_time()
            contacts: list[Event] = []
            rospy.Subscriber("/sinav/event", Event, lambda m: contacts.append(m) if m.type == Event.COLLISION else None)
            tracks_stamps: list[float] = []              # during the trips [s]
            commands: list[float] = []                   # the commands' arrival times [s]
            during_trip = [False]

            def on_tracks(msg: TrackedObstacles) -> None:
                if during_trip[0]:
                    tracks_stamps.append(msg.header.stamp.to_sec())

            def on_command(_: Twist) -> None:
                if during_trip[0]:
                    commands.append(rospy.get_time())

            rospy.Subscriber("/sinav/tracks", TrackedObstacles, on_tracks)
            rospy.Subscriber("/mobile_base_controller/cmd_vel", Twist, on_command)
            teleport = rospy.ServiceProxy("/sinav_sim/teleport", Teleport)
            client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
            if not client.wait_for_server(rospy.Duration(30)):
                raise RuntimeError(f"no move_base action server:\n{launch.output()[-2000:]}")
            outcomes = []
            for trip in tqdm(range(trips), desc=f"bench nav-ros {world}", unit="trip", disable=not progress):
                rng = np.random.default_rng(far_trip_seed(seed, loaded.name, trip))
                while True:
                    start, goal = sample_far_trip(loaded, rng)
                    if teleport(Pose2D(x=start.x, y=start.y, theta=start.yaw)).success:
                        break
                time.sleep(1.5 / rate + 0.3)            # the costmaps start again from the new pose
                before = len(contacts)
                action = MoveBaseGoal()
                action.target_pose.header.frame_id = "map"
                action.target_pose.header.stamp = rospy.Time.now()
                action.target_pose.pose.position.x, action.target_pose.pose.position.y = goal.x, goal.y
                action.target_pose.pose.orientation.w = 1.0
                sent = rospy.Time.now()
                during_trip[0] = True
                client.send_goal(action)
                finished = client.wait_for_result(rospy.Duration(timeout))
                during_trip[0] = False
                truth = rospy.wait_for_message("/sinav/ground_truth", Odometry, timeout=10).pose.pose.position
                succeeded = client.get_state() == GoalStatus.SUCCEEDED and \
                    math.hypot(truth.x - goal.x, truth.y - goal.y) < 0.25
                outcomes.append({"succeeded": succeeded, "contacts": len(contacts) - before,
                                 "time_s": round((rospy.Time.now() - sent).to_sec(), 2),
                                 "text": client.get_goal_status_text() if finished else
                                 f"no result within {timeout:.0f} s (the goal still active, cancelled)"})
                if not finished:
                    client.cancel_goal()
        rospy.signal_shutdown("bench done")
    done = [o for o in outcomes if o["succeeded"]]
    # (the next command after each tracks stamp, not the newest tracks before each command: a
    # command can arrive here before the tracks it was made from)
    arrivals, stamps = np.sort(commands), np.asarray(tracks_stamps)
    following = np.searchsorted(arrivals, stamps)
    answered = following < len(arrivals)          # (tracks after a trip's last command have none)
    lags = list(arrivals[following[answered]] - stamps[answered])
    return {
        "world": world, "rate": rate, "trips": trips,
        "success_rate": round(len(done) / trips, 4),
        "trips_with_contact": sum(o["contacts"] > 0 for o in outcomes),
        "mean_time_s": round(float(np.mean([o["time_s"] for o in done])), 2) if done else None,
        "failures": [o["text"] for o in outcomes if not o["succeeded"]],
        "contact_trips": [i for i, o in enumerate(outcomes) if o["contacts"]],
        "command_after_tracks_ms_median": _ms(lags, 50),
        "command_after_tracks_ms_p95": _ms(lags, 95),
    }
