"""The training environment (Gymnasium API): one action = one subgoal offset for the planner.

Fast mode: simulator + costmap + navigator + pre-processing in one process (docs/design.md "DDPG").
An episode starts the robot at a random free pose of the world's start region with a random goal
reachable inside the local window (0.5..2 m away) — or, for the config's ``unchecked_goals`` share
of episodes, a goal as the tests draw them, which may lie on or behind an obstacle. Each step sends
robot + (dx, dy) (world/odom aligned) to the navigator and simulates until the subgoal is reached,
the navigator gives up, a step time limit passes, or the robot collides.

- terminated: GOAL (goal within goal_tolerance, + goal_reward) or COLLISION (physical contact, or a
  subgoal inside inscribed/lethal cost; + collision_reward);
- truncated: max_actions reached (bootstrap from it).
Reward: APF shaping difference sh_t - sh_{t-1} (sinav_core.ddpg.reward), the config's step reward
and the terminal reward (sinav_core.ddpg.episode.outcome, shared with the ROS node).

With a ``recorder`` (an open :class:`sinav_core.bags.BagRecorder`, settable per episode as
``env.recorder``) the episode is also written as the ROS graph would publish it during a
``ddpg_sim.launch`` run: every tick's clock, odometry, tf, ground truth, scans and sonars and each
costmap update (``BagRecorder.stack_step``), /tf_static once per bag; at reset a RESET event
("reset", as the simulator node) and the goal on /sinav/goal (map frame); per step the
/sinav/decision (source rl, the episode, the step from 1, the state, the executed action, the
subgoal) and, after the step, the observation as /sinav/clusters (the state in its ``state``
field); the episode's end as GOAL_REACHED, COLLISION ("subgoal in cost N"; physical contacts are
the simulator's COLLISION events with their detail) or TIMEOUT (truncation). The recorder only
reads: states, rewards and outcomes are the same with and without it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

from sinav_core.costgrid import INSCRIBED, UNKNOWN
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.episode import outcome, state_shaping
from sinav_core.planner import SUBGOAL_NAV, NavStatus
from sinav_core.preprocessing import ClusterParams, find_clusters, rl_state
from sinav_core.preprocessing.state import L_MAX
from sinav_core.stack import NavStack
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.se2 import wrap_angle
from sinav_sim.simulator import Simulator

if TYPE_CHECKING:
    from sinav_core.bags.recorder import BagRecorder

__all__ = ["STEP_TIME_LIMIT", "SubgoalEnv"]

#: Simulated seconds a subgoal may take before the step ends (fast mode and live runs alike; longer
#: than SUBGOAL_NAV's 3 s no-progress abort, so a stuck robot ends its step through the planner).
STEP_TIME_LIMIT = 4.0


class SubgoalEnv(gym.Env):
    """The subgoal environment (module docstring); ``recorder``: record the episodes into this open
    bag recorder (``env.recorder`` may be replaced between episodes, e.g. one bag per episode)."""

    metadata = {"render_modes": []}

    def __init__(self, config: AgentConfig, world: str | None = None, seed: int = 0,
                 step_time_limit: float = STEP_TIME_LIMIT, clusters: ClusterParams | None = None,
                 recorder: BagRecorder | None = None) -> None:
        self.config = config
        self.sim = Simulator(world or config.world, seed=seed)
        nav_params = replace(SUBGOAL_NAV, moving_obstacles=config.give_way)
        self.stack = NavStack(self.sim, nav_params=nav_params, track=config.movers > 0 or config.give_way,
                              keep_costmap_tracks=config.movers > 0)
        self.clusters = clusters or ClusterParams()
        self.step_time_limit = step_time_limit
        # Offsets stay within the reachable window (goal) or l_max (clusters); 10 m bounds them all.
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (config.state_size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-config.action_upper, config.action_upper, (2,), dtype=np.float32)
        self.goal_map = (0.0, 0.0)
        self.recorder = recorder
        #: Episode number of the decisions recorded (``options["episode"]`` at reset, else counted from 0).
        self.episode = -1

    # --- helpers ---------------------------------------------------------------------------------------

    def _observe(self) -> tuple[np.ndarray, float]:
        """(state, shaping) from the costmap as the robot perceives it (odom frame)."""
        grid = self.stack.grid
        robot = self.sim.odom_pose[:2]
        clusters = find_clusters(grid, robot, self.clusters)   # the reward's repulsion needs them either way
        # Mover features as the pre-processing node makes them: the tracks it had at the costmap's stamp.
        state = rl_state(grid, robot, self.goal_odom, clusters, self.config.state_size, self.config.sectors,
                         self.config.movers, self.stack.costmap_tracks, self.stack.costmap_time)
        if self.recorder is not None:
            self.recorder.clusters(self.sim.time, robot, clusters, state, self.clusters)
        return state, state_shaping(self.config, self._goal_distance(), [c.distance for c in clusters])

    def _goal_distance(self) -> float:
        x, y, _ = self.sim.odom_pose
        return math.hypot(self.goal_odom[0] - x, self.goal_odom[1] - y)

    def _unchecked_goal(self, start) -> tuple[float, float, float]:
        """A goal 0.5 m..l_max away in the world's goal region, reachable or not (as test goals are drawn)."""
        for _ in range(2000):
            x, y, yaw = self.sim.world.goal.sample(self.sim.rng)
            if 0.5 <= math.hypot(x - start[0], y - start[1]) <= L_MAX:
                return x, y, yaw
        raise ValueError(f"no goal 0.5..{L_MAX} m from {tuple(start[:2])} in {self.sim.world.goal}")

    # --- Gymnasium API ---------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Options: ``sim_seed`` (the simulator's reset seed, default drawn from ``seed``), ``goal``
        ((x, y) in the map frame; default a random reachable goal in the local window),
        ``continue`` (keep the robot where it is — a new goal for the same run, e.g. a goal sequence)
        and ``episode`` (the number recorded in the decisions; default the previous one + 1)."""
        super().reset(seed=seed)
        options = options or {}
        self.episode = int(options["episode"]) if options.get("episode") is not None else self.episode + 1
        recorder = self.recorder
        if options.get("continue"):
            start = self.sim.pose
        else:
            start = self.sim.reset(seed=options.get("sim_seed", int(self.np_random.integers(2**31))))
            self.stack.reset_perception()
            if recorder is not None:
                self._record_reset(recorder)
        if options.get("goal") is not None:
            goal = (*options["goal"], 0.0)
        elif self.config.unchecked_goals > 0 and self.sim.rng.random() < self.config.unchecked_goals:
            goal = self._unchecked_goal(start)
        else:
            goal = sample_reachable_goal(self.sim.world, start, self.sim.rng, min_distance=0.5)
        self.goal_map = (float(goal[0]), float(goal[1]))
        gx, gy, _ = self.stack.goal_in_odom((*self.goal_map, 0.0))
        self.goal_odom = (gx, gy)
        self.steps = 0
        self.trajectory = [(self.sim.time, *self.sim.pose[:2])]   # ground truth t, x, y (for evaluation)
        if recorder is not None:
            recorder.goal(self.sim.time, *self.goal_map)
        state, self._shaping = self._observe()
        self._state = state
        return state, {"goal": self.goal_map, "start": tuple(start)}

    def _record_reset(self, recorder: BagRecorder) -> None:
        """After a simulator reset: /tf_static (once per bag), the RESET event, the clock, then the
        robot's first look from where it now is (odometry and tf, ground truth, scan, sonar) and the
        fresh costmap (BagRecorder.stack_step without a tick)."""
        sim = self.sim
        t = sim.time
        if not recorder.static_written:        # a new bag: what its replay needs, then the sensor frames
            recorder.run_config(t, {"agent": self.config.name, "dt": sim.config.dt,
                                    "costmap": asdict(self.stack.costmap.params), "clusters": asdict(self.clusters),
                                    "preprocessing": {"state_size": self.config.state_size,
                                                      "sectors": self.config.sectors, "movers": self.config.movers}})
            recorder.tf_static(t)
        recorder.event(t, "RESET", sim.pose, "reset")
        recorder.clock(t)
        recorder.stack_step(self.stack)

    def step(self, action):
        config = self.config
        action = np.clip(np.asarray(action, dtype=float), -config.action_upper, config.action_upper)
        self.steps += 1
        x, y, _ = self.sim.odom_pose
        subgoal = (x + action[0], y + action[1])
        navigator = self.stack.navigator
        recorder = self.recorder
        if recorder is not None:
            recorder.rl_decision(self.sim.time, self.episode, self.steps, self._state, action, subgoal)
        collided, reason, contact = False, "", None
        cost = self.stack.grid.cost_at(*subgoal)
        if INSCRIBED <= cost < UNKNOWN:
            collided, reason = True, f"subgoal in cost {cost}"
            if recorder is not None:
                recorder.event(self.sim.time, "COLLISION", self.sim.pose, reason)
        else:
            navigator.set_goal(*subgoal, math.atan2(action[1], action[0]), now=self.sim.time)
            start = self.sim.time
            while navigator.status is NavStatus.ACTIVE and self.sim.time - start < self.step_time_limit:
                tick = self.stack.step()
                if recorder is not None:
                    recorder.stack_step(self.stack, tick)
                self.trajectory.append((self.sim.time, *self.sim.pose[:2]))
                if tick.collisions:
                    collided, reason = True, f"hit '{tick.collisions[0].obstacle}'"
                    contact = self._contact(tick.collisions[0])
                    break
            navigator.cancel()
            self.sim.set_command(0.0, 0.0)
        state, value = self._observe()
        result = outcome(config, self._shaping, value, self._goal_distance(), collided, self.steps)
        self._shaping, self._state = value, state
        if recorder is not None:
            if result.goal_reached:
                recorder.event(self.sim.time, "GOAL_REACHED", self.sim.pose, f"episode {self.episode}")
            elif result.truncated:
                recorder.event(self.sim.time, "TIMEOUT", self.sim.pose, f"{self.steps} actions")
        info = {"collision": collided, "goal_reached": result.goal_reached, "reason": reason, "contact": contact,
                "steps": self.steps, "sim_time": self.sim.time, "subgoal": subgoal}
        return state, result.reward, result.terminated, result.truncated, info

    def _contact(self, event) -> dict:
        """A physical collision as the step's info reports it: what was hit, the robot's forward speed
        then [m/s] and the contact's bearing from the robot's heading [deg] (was it driven into, or
        did it come at a standing robot, and from where)."""
        x, y, yaw = event.pose
        bearing = math.degrees(wrap_angle(math.atan2(event.point[1] - y, event.point[0] - x) - yaw))
        return {"obstacle": event.obstacle, "speed": round(self.sim.velocity[0], 3), "bearing": round(bearing, 1)}
