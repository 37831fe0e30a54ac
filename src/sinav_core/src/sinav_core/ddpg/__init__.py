"""The DDPG subgoal agent (thesis §4.2.3): networks, replay buffer, noise, algorithm, APF reward."""

from sinav_core.ddpg.agent import DDPG, UpdateInfo, polyak_update
from sinav_core.ddpg.buffer import Batch, ReplayBuffer
from sinav_core.ddpg.config import AgentConfig, ConfigError, load_config
from sinav_core.ddpg.networks import Actor, Critic, executed_action
from sinav_core.ddpg.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from sinav_core.ddpg.reward import shaping

__all__ = ["Actor", "AgentConfig", "Batch", "ConfigError", "Critic", "DDPG", "GaussianNoise",
           "OrnsteinUhlenbeckNoise", "ReplayBuffer", "UpdateInfo", "executed_action", "load_config",
           "polyak_update", "shaping"]
