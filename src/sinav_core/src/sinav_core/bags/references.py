"""The reference bags in ``bags/``: how each is made, and the command that makes it again
(``sinav bag references``) when behaviour changes on purpose.

- ``si_fast.bag``: fast mode, the shared-intelligence experiment's first two targets (SI + the
  shipped RL policy, simulated user, seed 100), policy grids of every 25th decision, BZ2.
- ``nav_ros.bag``: ROS mode, ``sim_navigation.launch`` (simulator, costmap, pre-processing and
  move_base nodes; static_1, seed 0, 2x real time) recorded by native ``rosbag record --bz2``
  while a client sends two goals through move_base (and /sinav/goal for the pre-processing state).

The replay tests (tests/test_bag_replay.py) replay both; a failure there means the library now
computes something else from the same inputs — a bug, or a change to regenerate them for.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from sinav_core.paths import WORKSPACE_ROOT

__all__ = ["NAV_GOALS", "REFERENCE_BAGS", "REFERENCE_DIR", "make_nav_ros", "make_si_fast"]

REFERENCE_DIR = WORKSPACE_ROOT / "bags"
#: File name -> how it was made (the README line of bags/).
REFERENCE_BAGS = {
    "si_fast.bag": "fast mode: shared intelligence + the shipped RL policy (sinav_agent4), simulated user, "
                   "si_experiment's first 2 targets, seed 100; policy grids of every 25th decision; BZ2",
    "nav_ros.bag": "ROS mode: sim_navigation.launch (static_1, seed 0, rate 2) recorded with rosbag record --bz2 "
                   "while two goals go through move_base",
}
#: The ROS-mode run's goals (map frame), in order.
NAV_GOALS = ((1.8, 0.3), (-1.8, -0.4))


def make_si_fast(path: Path) -> Path:
    from sinav_core.bags.recorder import BagRecorder
    from sinav_core.ddpg.policy import SHIPPED_POLICY, load_agent
    from sinav_core.si.experiment import ExperimentParams, run_si
    from sinav_core.si.system import RLProposal

    rl = RLProposal(load_agent(SHIPPED_POLICY), name="si+rl", source=str(SHIPPED_POLICY))
    with BagRecorder(path, bz2=True, grids_every=25) as recorder:
        run_si("si+rl", 100, rl=rl, params=ExperimentParams(targets=2), recorder=recorder)
    return path


def _wait_for_recorder(core, timeout: float = 30.0) -> None:
    """Until ``rosbag record`` subscribes to every run topic that is published (it subscribes to
    each as it first appears, polling the master), so that the bag has /tf from the start."""
    import xmlrpc.client

    from sinav_core.bags.topics import RUN_TOPICS

    master = xmlrpc.client.ServerProxy(core.uri)
    deadline = time.monotonic() + timeout
    while True:
        _, _, (publishers, subscribers, _) = master.getSystemState("/sinav_reference")
        published = {topic for topic, _ in publishers} & set(RUN_TOPICS)
        recorded = {topic for topic, nodes in subscribers if any(n.startswith("/record") for n in nodes)}
        if published and published <= recorded:
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"rosbag record did not subscribe to {sorted(published - recorded)}")
        time.sleep(0.2)


def make_nav_ros(path: Path, goal_timeout: float = 60.0) -> Path:
    """Runs the graph on a private roscore; this process becomes a ROS client (once per process:
    `sinav bag references` calls it in a process of its own)."""
    from sinav_core.testing import RosCore, RosLaunch

    with tempfile.TemporaryDirectory(prefix="sinav_reference_") as home, RosCore(Path(home)) as core:
        core.apply_to_environ()
        launch = RosLaunch(core, "sinav_core", "sim_navigation.launch", Path(home) / "roslaunch.log",
                           world="static_1", rate=2, seed=0, record="true", bag=path.resolve(),
                           record_options="--bz2")
        with launch:
            launch.wait_for_topics("/move_base/local_costmap/costmap", "/move_base/status", "/sinav/clusters",
                                   timeout_s=60)
            import actionlib
            import rospy
            from actionlib_msgs.msg import GoalStatus
            from geometry_msgs.msg import PoseStamped
            from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal

            from sinav_core.ros.clock import wait_for_valid_time

            rospy.init_node("sinav_reference", anonymous=True, disable_signals=True)
            wait_for_valid_time()
            client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
            if not client.wait_for_server(rospy.Duration(30)):
                raise RuntimeError(f"no move_base action server:\n{launch.output()[-2000:]}")
            goal_pub = rospy.Publisher("/sinav/goal", PoseStamped, queue_size=1, latch=True)
            _wait_for_recorder(core)
            for x, y in NAV_GOALS:
                goal = MoveBaseGoal()
                goal.target_pose.header.frame_id = "map"
                goal.target_pose.header.stamp = rospy.Time.now()
                goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = x, y
                goal.target_pose.pose.orientation.w = 1.0
                goal_pub.publish(goal.target_pose)
                client.send_goal(goal)
                if not client.wait_for_result(rospy.Duration(goal_timeout)) or \
                        client.get_state() != GoalStatus.SUCCEEDED:
                    raise RuntimeError(f"goal ({x}, {y}) not reached: {client.get_goal_status_text()}")
            rospy.sleep(1.0)
        rospy.signal_shutdown("reference recorded")
    if not path.is_file():
        raise RuntimeError(f"rosbag record did not write {path}")
    return path
