"""Episode rules shared by the fast-mode environment and the live ROS node (docs/design.md "DDPG")."""

from __future__ import annotations

from typing import NamedTuple

from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.reward import shaping
from sinav_core.preprocessing.state import N_CLUSTERS

__all__ = ["Outcome", "outcome", "state_shaping"]


class Outcome(NamedTuple):
    reward: float
    terminated: bool
    truncated: bool
    goal_reached: bool


def state_shaping(config: AgentConfig, goal_distance: float, cluster_distances) -> float:
    """sh_t of the state (eqs. 4.14-4.18) with the config's gains."""
    return shaping(goal_distance, list(cluster_distances)[:N_CLUSTERS], config.attraction, config.repulsion,
                   config.repulsion_k)


def outcome(config: AgentConfig, previous_shaping: float, shaping_now: float, goal_distance: float,
            collided: bool, steps: int) -> Outcome:
    """Reward sh_t - sh_{t-1} (+ the config's step reward) plus the terminal reward; goal and
    collision terminate, the action limit truncates.

    The shaping telescopes, so without a step cost a detour or hovering costs only discounting
    (1 % per action at gamma 0.99); a critic that cannot resolve that learns to hover near goals."""
    reached = goal_distance <= config.goal_tolerance and not collided
    reward = shaping_now - previous_shaping + config.step_reward
    if collided:
        reward += config.collision_reward
    elif reached:
        reward += config.goal_reward
    terminated = collided or reached
    return Outcome(float(reward), terminated, not terminated and steps >= config.max_actions, reached)
