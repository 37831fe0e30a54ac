"""Behaviour policies that collect offline-training data (``sinav bag collect --behaviour``).

- ``random``: uniform random subgoal offsets within the action bounds (:class:`RandomPolicy`);
- ``planner``: the offset toward the goal that the global planner's path gives — the farthest path
  point inside the action box (|dx|, |dy| <= action_upper) — with Gaussian noise of std ``noise``
  [m] per axis: a non-expert "noisy planner" (:class:`PlannerBehaviour`);
- a policy file: its deterministic action plus the same Gaussian noise (:class:`NoisyPolicy`).

All return the executed action: clipped to the upper bound and pushed to the lower bound, as the
agent's actions are (``executed_action``), so a bag's actions are what a DDPG agent could output.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from sinav_core.ddpg.networks import executed_action
from sinav_core.ddpg.rollout import Policy, RandomPolicy
from sinav_core.planner import NavParams, Navigator

if TYPE_CHECKING:
    from sinav_core.ddpg.config import AgentConfig
    from sinav_core.ddpg.env import SubgoalEnv

__all__ = ["BEHAVIOURS", "NoisyPolicy", "PlannerBehaviour", "RandomPolicy", "make_behaviour"]

#: Built-in behaviours (anything else is a policy file).
BEHAVIOURS = ("random", "planner")


def _executed(action: np.ndarray, config: AgentConfig) -> np.ndarray:
    upper = config.action_upper
    clipped = torch.as_tensor(np.clip(action, -upper, upper), dtype=torch.float32)
    return executed_action(clipped, config.action_lower).numpy()


class PlannerBehaviour:
    """The global planner's direction as a subgoal offset, plus N(0, ``noise``) per axis.

    Reads the environment's costmap, odometry and goal (what the robot perceives, never ground
    truth) and plans with its own navigator (the environment's one drives the subgoals). Without a
    path (blocked, or the goal next to the robot) the clipped straight offset to the goal."""

    def __init__(self, env: SubgoalEnv, noise: float = 0.0, seed: int = 0) -> None:
        self.env, self.noise = env, float(noise)
        self.rng = np.random.default_rng(seed)
        self.navigator = Navigator(NavParams(direct_range=0.0))

    def clean_action(self) -> np.ndarray:
        """The noise-free offset along the planned path."""
        env = self.env
        upper = env.config.action_upper
        x, y, _ = env.sim.odom_pose
        gx, gy = env.goal_odom
        navigator = self.navigator
        navigator.set_goal(gx, gy, 0.0, now=env.sim.time)
        navigator.replan(env.sim.time, env.sim.odom_pose, env.stack.grid)
        path = navigator.path_xy
        navigator.cancel()
        target = np.array([gx, gy])
        if len(path) >= 2:
            offsets = path - (x, y)
            inside = np.all(np.abs(offsets) <= upper, axis=1)
            # The first path point outside the box ends the part the robot can take in one action.
            leaving = np.flatnonzero(~inside)
            last = (leaving[0] - 1) if len(leaving) else len(path) - 1
            if last >= 1:
                target = path[last]
            elif len(leaving):
                # The next path point is already outside the box: head for it, scaled into the box.
                step = offsets[leaving[0]]
                return step * (upper / np.abs(step).max())
        return np.clip(target - (x, y), -upper, upper)

    def act(self, state: np.ndarray, explore: bool = False) -> np.ndarray:
        action = self.clean_action()
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, 2)
        return _executed(action, self.env.config)


class NoisyPolicy:
    """A trained policy's deterministic action plus N(0, ``noise``) per axis."""

    def __init__(self, agent: Policy, config: AgentConfig, noise: float = 0.0, seed: int = 0) -> None:
        self.agent, self.config, self.noise = agent, config, float(noise)
        self.rng = np.random.default_rng(seed)

    def act(self, state: np.ndarray, explore: bool = False) -> np.ndarray:
        action = np.asarray(self.agent.act(state, explore=False), dtype=float)
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, 2)
        return _executed(action, self.config)


def make_behaviour(name: str, env: SubgoalEnv, noise: float = 0.0, seed: int = 0, agent=None) -> Policy:
    """``random``, ``planner`` or (with ``agent``, loaded from a policy file) that policy with noise."""
    if name == "random":
        if noise:
            raise ValueError("--noise has no meaning for the random behaviour")
        return RandomPolicy(env.config, seed)
    if name == "planner":
        return PlannerBehaviour(env, noise, seed)
    if agent is None:
        raise ValueError(f"unknown behaviour {name!r}: expected random, planner or a policy file")
    return NoisyPolicy(agent, env.config, noise, seed)
