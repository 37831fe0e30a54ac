"""Live DDPG node with its episode manager: runs episodes against the ROS graph (simulator, costmap,
pre-processing and move_base nodes), inferring or training with the same agent, buffer and episode
rules as fast mode (sinav_core.ddpg).

Parameters (private): ~config ("table5_2_agent4" or a YAML path), ~checkpoint ("": fresh networks;
a `sinav train` checkpoint.pt or an exported policy .pt, whose config then applies), ~mode ("infer" | "train"), ~episodes (10), ~seed (0), ~world
(the simulator's world, for goal sampling), ~max_actions (config's), ~step_timeout (6.0 s),
~out ("": no files; else episodes.csv and, when training, checkpoint.pt there).

Per episode: /sinav_sim/reset, a goal reachable in the local window (ground truth, map frame) on
/sinav/goal; per action: the state from /sinav/clusters, a subgoal robot + (dx, dy) in odom sent
to move_base, a /sinav/decision message, then the next state, the reward and the termination as in
fast mode (a subgoal in inscribed/lethal cost or a COLLISION event ends the episode).
"""

from __future__ import annotations

import csv
import math
import threading
import time
from pathlib import Path

import actionlib
import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import OccupancyGrid, Odometry
from sinav_msgs.msg import Decision, Event, ObstacleClusters
from sinav_msgs.srv import Reset

from sinav_core.costmap import INSCRIBED, UNKNOWN, Costmap
from sinav_core.ddpg import DDPG, ReplayBuffer, load_config
from sinav_core.ddpg.episode import outcome, state_shaping
from sinav_core.ddpg.policy import load_agent
from sinav_core.ddpg.train import CSV_FIELDS, save_checkpoint
from sinav_core.ros.conversions import costmap_from_msg, pose_xyyaw, quaternion_of
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.seeding import episode_seed
from sinav_sim.world import load_world

__all__ = ["DDPGNode", "main"]


class DDPGNode:
    def __init__(self) -> None:
        overrides = {"max_actions": rospy.get_param("~max_actions", None)}
        self.config = load_config(rospy.get_param("~config", "table5_2_agent4"), **overrides)
        self.mode = rospy.get_param("~mode", "infer")
        if self.mode not in ("infer", "train"):
            raise ValueError(f"~mode must be 'infer' or 'train', got {self.mode!r}")
        self.episodes = int(rospy.get_param("~episodes", 10))
        self.seed = int(rospy.get_param("~seed", 0))
        self.step_timeout = float(rospy.get_param("~step_timeout", 6.0))
        self.world = load_world(rospy.get_param("~world", self.config.world))
        self.out = Path(rospy.get_param("~out", "")) if rospy.get_param("~out", "") else None
        checkpoint = rospy.get_param("~checkpoint", "")
        self.agent = load_agent(checkpoint, **overrides) if checkpoint else DDPG(self.config, seed=self.seed)
        if checkpoint:
            self.config = self.agent.config
        self.buffer = ReplayBuffer(self.config.buffer_size, self.config.state_size, 2, seed=self.seed)
        self.rng = np.random.default_rng(self.seed)
        self.lock = threading.Lock()
        self.costmap = Costmap()
        self.clusters: ObstacleClusters | None = None
        self.odom: tuple[float, float, float] | None = None
        self.truth: tuple[float, float, float] | None = None
        self.collided = False
        self.goal_pub = rospy.Publisher("/sinav/goal", PoseStamped, queue_size=1, latch=True)
        self.decision_pub = rospy.Publisher("/sinav/decision", Decision, queue_size=10)
        rospy.Subscriber("/sinav/clusters", ObstacleClusters, self._on_clusters, queue_size=1)
        rospy.Subscriber("/mobile_base_controller/odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("/sinav/ground_truth", Odometry, self._on_truth, queue_size=1)
        rospy.Subscriber("/sinav/event", Event, self._on_event, queue_size=20)
        rospy.Subscriber("/move_base/local_costmap/costmap", OccupancyGrid, self._on_costmap, queue_size=1)
        self.move_base = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.reset_service = rospy.ServiceProxy("/sinav_sim/reset", Reset)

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
        if msg.type == Event.COLLISION:
            with self.lock:
                self.collided = True

    def _on_costmap(self, msg: OccupancyGrid) -> None:
        with self.lock:
            try:
                costmap_from_msg(msg, self.costmap)
            except ValueError as exc:
                rospy.logwarn_throttle(5.0, f"ddpg: dropped costmap: {exc}")

    def _fresh_state(self, after: rospy.Time, timeout: float = 10.0) -> ObstacleClusters:
        """The first /sinav/clusters with a state stamped after ``after``."""
        deadline = time.monotonic() + timeout
        while not rospy.is_shutdown():
            with self.lock:
                msg = self.clusters
            if msg is not None and len(msg.state) == self.config.state_size and msg.header.stamp > after:
                return msg
            if time.monotonic() > deadline:
                got = "no message" if msg is None else f"a {len(msg.state)}-element state"
                raise TimeoutError(f"no fresh /sinav/clusters with a {self.config.state_size}-element state (got {got}; "
                                   f"is the pre-processing node running with ~state_size {self.config.state_size} "
                                   f"and ~sectors {self.config.sectors}?)")
            rospy.sleep(0.05)
        raise rospy.ROSInterruptException("shutdown")

    # --- episodes --------------------------------------------------------------------------------------

    def _start_episode(self, episode: int) -> ObstacleClusters:
        self.move_base.cancel_all_goals()
        self.reset_service(seed=episode_seed(self.seed, episode))
        rospy.sleep(0.5)
        with self.lock:
            self.collided = False
            start = self.truth
        goal = sample_reachable_goal(self.world, start, self.rng, min_distance=0.5)
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "map"
        msg.pose.position.x, msg.pose.position.y = goal.x, goal.y
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)
        return self._fresh_state(msg.header.stamp)

    def _decision(self, episode: int, step: int, state, action, subgoal) -> None:
        msg = Decision(source=Decision.SOURCE_RL, episode=episode, step=step, state=list(state), action=list(action))
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "odom"
        msg.subgoal.position.x, msg.subgoal.position.y = subgoal[0], subgoal[1]
        msg.subgoal.orientation = quaternion_of(math.atan2(action[1], action[0]))
        self.decision_pub.publish(msg)

    def run_episode(self, episode: int) -> dict:
        config = self.config
        msg = self._start_episode(episode)
        state = np.asarray(msg.state, dtype=np.float32)
        value = state_shaping(config, math.hypot(state[0], state[1]), [c.distance for c in msg.clusters])
        total, qs, steps, result = 0.0, [], 0, None
        while result is None or not (result.terminated or result.truncated):
            action = self.agent.act(state, explore=self.mode == "train")
            qs.append(self.agent.q_value(state, action))
            with self.lock:
                x, y, _ = self.odom
                cost = self.costmap.cost_at(x + action[0], y + action[1])
            subgoal = (x + float(action[0]), y + float(action[1]))
            steps += 1
            self._decision(episode, steps, state, action, subgoal)
            collided = INSCRIBED <= cost < UNKNOWN
            if not collided:
                goal = MoveBaseGoal()
                goal.target_pose.header.stamp, goal.target_pose.header.frame_id = rospy.Time.now(), "odom"
                goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = subgoal
                goal.target_pose.pose.orientation = quaternion_of(math.atan2(action[1], action[0]))
                self.move_base.send_goal(goal)
                self.move_base.wait_for_result(rospy.Duration(self.step_timeout))
                self.move_base.cancel_all_goals()
                with self.lock:
                    collided = self.collided
            msg = self._fresh_state(rospy.Time.now())
            next_state = np.asarray(msg.state, dtype=np.float32)
            value_now = state_shaping(config, math.hypot(next_state[0], next_state[1]), [c.distance for c in msg.clusters])
            result = outcome(config, value, value_now, math.hypot(next_state[0], next_state[1]), collided, steps)
            value = value_now
            if self.mode == "train":
                self.buffer.add(state, action, result.reward, next_state, result.terminated)
                if len(self.buffer) >= max(config.warmup_steps, config.batch_size):
                    self.agent.update(self.buffer.sample(config.batch_size))
            total += result.reward
            state = next_state
        return {"episode": episode, "reward": round(total, 4), "mean_q": round(float(np.mean(qs)), 4),
                "collision": int(collided), "goal": int(result.goal_reached), "critic_loss": "", "actor_loss": "",
                "steps": steps, "sim_time": round(rospy.Time.now().to_sec(), 2), "wall_time": ""}

    def spin(self) -> None:
        if not self.move_base.wait_for_server(rospy.Duration(30)):
            raise TimeoutError("move_base action server not available")
        self.reset_service.wait_for_service(timeout=30)
        rows = []
        for episode in range(self.episodes):
            if rospy.is_shutdown():
                break
            row = self.run_episode(episode)
            rows.append(row)
            rospy.loginfo("ddpg %s: episode %d: reward %.2f, %d actions, goal %d, collision %d", self.mode,
                          episode, row["reward"], row["steps"], row["goal"], row["collision"])
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            with (self.out / "episodes.csv").open("w", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
                writer.writeheader()
                writer.writerows(rows)
            if self.mode == "train":
                save_checkpoint(self.out / "checkpoint.pt", self.agent, self.buffer, len(rows))
        rospy.loginfo("ddpg %s: %d episodes, %d goals, %d collisions", self.mode, len(rows),
                      sum(r["goal"] for r in rows), sum(r["collision"] for r in rows))


def main() -> None:
    rospy.init_node("sinav_ddpg")
    DDPGNode().spin()
