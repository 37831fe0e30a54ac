"""The training environment through the ROS graph (Gymnasium API, the same as
:class:`sinav_core.ddpg.env.SubgoalEnv`), so that ``sinav_core.ddpg.train.train`` and
``rollout.run_episodes`` drive a live run unchanged.

reset: the simulator's ``/sinav_sim/reset`` service with a seed drawn from the episode's seed, a
goal reachable in the local window sampled from the ground truth (map frame) and published on
``/sinav/goal``, then the first fresh state from ``/sinav/clusters``.

step: the subgoal robot + (dx, dy) (odom frame) goes to ``move_base`` (run it with
``~profile subgoal``: the settings fast mode executes subgoals with) and runs until move_base ends
it, ``step_time_limit`` passes (the same limit as fast mode; move_base's 3 s no-progress abort
comes first when the robot is stuck) or a COLLISION event arrives; then the next fresh state, and
the reward and termination of the shared episode rules (``sinav_core.ddpg.episode``). A subgoal in
inscribed or lethal cost of the latest costmap is a collision without moving, as in fast mode. The
episode's events go to /sinav/event as fast-mode bags have them (COLLISION "subgoal in cost N",
GOAL_REACHED, TIMEOUT), so that a live run's bag trains offline like a fast-mode one.
Every wait is bounded, so every episode ends within ``max_actions`` steps.
"""

from __future__ import annotations

import math
import threading
import time

import actionlib
import gymnasium as gym
import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import OccupancyGrid, Odometry
from sinav_msgs.msg import Decision, Event, ObstacleClusters
from sinav_msgs.srv import Reset

from sinav_core.costgrid import INSCRIBED, UNKNOWN, CostGrid
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.env import STEP_TIME_LIMIT
from sinav_core.ddpg.episode import outcome, state_shaping
from sinav_core.ros.clock import wait_for_valid_time
from sinav_core.ros.conversions import costgrid_from_msg, pose_xyyaw, quaternion_of
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.world import load_world

__all__ = ["RosSubgoalEnv"]

#: The detail of the COLLISION this environment reports for a subgoal in inscribed or lethal cost.
_SUBGOAL_COST = "subgoal in cost"


class RosSubgoalEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, config: AgentConfig, world: str | None = None, step_time_limit: float = STEP_TIME_LIMIT,
                 state_timeout: float = 10.0) -> None:
        self.config = config
        self.world = load_world(world or config.world)
        self.step_time_limit, self.state_timeout = step_time_limit, state_timeout
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (config.state_size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-config.action_upper, config.action_upper, (2,), dtype=np.float32)
        self.episode = 0
        self.lock = threading.Lock()
        self.grid: CostGrid | None = None
        self.clusters: ObstacleClusters | None = None
        self.odom: tuple[float, float, float] | None = None
        self.truth: tuple[float, float, float] | None = None
        self.collision = ""
        self.goal_pub = rospy.Publisher("/sinav/goal", PoseStamped, queue_size=1, latch=True)
        self.decision_pub = rospy.Publisher("/sinav/decision", Decision, queue_size=10)
        self.event_pub = rospy.Publisher("/sinav/event", Event, queue_size=10)
        rospy.Subscriber("/sinav/clusters", ObstacleClusters, self._on_clusters, queue_size=1)
        rospy.Subscriber("/mobile_base_controller/odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("/sinav/ground_truth", Odometry, self._on_truth, queue_size=1)
        rospy.Subscriber("/sinav/event", Event, self._on_event, queue_size=20)
        rospy.Subscriber("/move_base/local_costmap/costmap", OccupancyGrid, self._on_costmap, queue_size=1)
        self.move_base = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.reset_service = rospy.ServiceProxy("/sinav_sim/reset", Reset)

    def wait_for_graph(self, timeout: float = 30.0) -> None:
        """Until sim time runs and move_base and the simulator's reset service answer."""
        deadline = time.monotonic() + timeout
        wait_for_valid_time(timeout)
        if not self.move_base.wait_for_server(rospy.Duration(max(1.0, deadline - time.monotonic()))):
            raise TimeoutError("move_base action server not available")
        self.reset_service.wait_for_service(timeout=max(1.0, deadline - time.monotonic()))

    # --- inputs ----------------------------------------------------------------------------------------

    def _on_clusters(self, msg: ObstacleClusters) -> None:
        with self.lock:
            self.clusters = msg

    def _on_odom(self, msg: Odometry) -> None:
        with self.lock:
            self.odom = pose_xyyaw(msg.pose.pose)

    def _on_truth(self, msg: Odometry) -> None:
        with self.lock:
            self.truth = pose_xyyaw(msg.pose.pose)

    def _on_event(self, msg: Event) -> None:
        if msg.type == Event.COLLISION and not msg.detail.startswith(_SUBGOAL_COST):   # not our own
            with self.lock:
                self.collision = self.collision or f"hit '{msg.detail}'"

    def _on_costmap(self, msg: OccupancyGrid) -> None:
        try:
            grid = costgrid_from_msg(msg)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f"ddpg: dropped costmap: {exc}")
            return
        with self.lock:
            self.grid = grid

    def _fresh_state(self, after: rospy.Time) -> tuple[np.ndarray, float]:
        """(state, shaping) of the first /sinav/clusters with a state stamped after ``after``."""
        deadline = time.monotonic() + self.state_timeout
        while not rospy.is_shutdown():
            with self.lock:
                msg = self.clusters
            if msg is not None and len(msg.state) == self.config.state_size and msg.header.stamp > after:
                state = np.asarray(msg.state, dtype=np.float32)
                return state, state_shaping(self.config, math.hypot(state[0], state[1]),
                                            [c.distance for c in msg.clusters])
            if time.monotonic() > deadline:
                got = "no message" if msg is None else f"a {len(msg.state)}-element state"
                raise TimeoutError(f"no fresh /sinav/clusters with a {self.config.state_size}-element state within "
                                   f"{self.state_timeout:.0f} s (got {got}; is the pre-processing node running with "
                                   f"~state_size {self.config.state_size} and ~sectors {self.config.sectors}?)")
            time.sleep(0.02)
        raise rospy.ROSInterruptException("shutdown")

    # --- Gymnasium API ---------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.move_base.cancel_all_goals()
        self.reset_service(seed=int(self.np_random.integers(2**31)))
        rospy.sleep(0.5)                       # the reset's first scans reach the costmap
        with self.lock:
            self.collision = ""
            start = self.truth
        if start is None:
            raise TimeoutError("no /sinav/ground_truth from the simulator")
        goal = sample_reachable_goal(self.world, start, self.np_random, min_distance=0.5)
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "map"
        msg.pose.position.x, msg.pose.position.y = goal.x, goal.y
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)
        self.episode += 1
        self.steps = 0
        self._episode_start = msg.header.stamp
        self._state, self._shaping = self._fresh_state(msg.header.stamp)
        return self._state, {"goal": (goal.x, goal.y), "start": tuple(start)}

    def _publish_decision(self, state: np.ndarray, action: np.ndarray, subgoal: tuple[float, float]) -> None:
        msg = Decision(source=Decision.SOURCE_RL, episode=self.episode, step=self.steps, state=list(state),
                       action=list(action))
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "odom"
        msg.subgoal.position.x, msg.subgoal.position.y = subgoal
        msg.subgoal.orientation = quaternion_of(math.atan2(action[1], action[0]))
        self.decision_pub.publish(msg)

    def _publish_event(self, kind: int, detail: str) -> None:
        """The episode's events as fast mode records them (the simulator publishes the contacts):
        a subgoal in cost, the goal reached, the action limit; at the ground-truth pose (map)."""
        msg = Event(type=kind, detail=detail)
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "map"
        with self.lock:
            truth = self.truth
        if truth is not None:
            msg.pose.position.x, msg.pose.position.y = truth[:2]
            msg.pose.orientation = quaternion_of(truth[2])
        self.event_pub.publish(msg)

    def step(self, action):
        config = self.config
        action = np.clip(np.asarray(action, dtype=np.float32), -config.action_upper, config.action_upper)
        self.steps += 1
        with self.lock:
            x, y, _ = self.odom
            cost = self.grid.cost_at(x + action[0], y + action[1]) if self.grid is not None else UNKNOWN
        subgoal = (x + float(action[0]), y + float(action[1]))
        self._publish_decision(self._state, action, subgoal)
        reason = f"{_SUBGOAL_COST} {cost}" if INSCRIBED <= cost < UNKNOWN else ""
        if reason:
            self._publish_event(Event.COLLISION, reason)
        else:
            goal = MoveBaseGoal()
            goal.target_pose.header.stamp, goal.target_pose.header.frame_id = rospy.Time.now(), "odom"
            goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = subgoal
            goal.target_pose.pose.orientation = quaternion_of(math.atan2(action[1], action[0]))
            self.move_base.send_goal(goal)
            if not self._wait_for_subgoal():
                # Wait for the preemption to come back, so that this goal's late status does not
                # arrive after the next goal was sent (SimpleActionClient logs an error then).
                self.move_base.cancel_goal()
                self.move_base.wait_for_result(rospy.Duration(1.0))
            with self.lock:
                reason = self.collision
        state, value = self._fresh_state(rospy.Time.now())
        self._state, collided = state, bool(reason)
        result = outcome(config, self._shaping, value, math.hypot(state[0], state[1]), collided, self.steps)
        self._shaping = value
        if result.goal_reached:
            self._publish_event(Event.GOAL_REACHED, f"episode {self.episode}")
        elif result.truncated:
            self._publish_event(Event.TIMEOUT, f"{self.steps} actions")
        info = {"collision": collided, "goal_reached": result.goal_reached, "reason": reason, "steps": self.steps,
                "sim_time": (rospy.Time.now() - self._episode_start).to_sec(), "subgoal": subgoal}
        return state, result.reward, result.terminated, result.truncated, info

    def _wait_for_subgoal(self) -> bool:
        """Until move_base ends the subgoal (True), a collision, or step_time_limit of sim time (and
        at most that plus 10 s of wall time, should sim time stall)."""
        start, wall_deadline = rospy.Time.now(), time.monotonic() + self.step_time_limit + 10.0
        limit = rospy.Duration(self.step_time_limit)
        while not rospy.is_shutdown() and rospy.Time.now() - start < limit and time.monotonic() < wall_deadline:
            if self.move_base.wait_for_result(rospy.Duration(0.05)):
                return True
            with self.lock:
                if self.collision:
                    return False
        return False
