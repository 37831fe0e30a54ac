"""Noise-free episodes of a policy in the training environment: the periodic evaluation during
training (best-policy selection) and the acceptance measure (office, 100 episodes with random
reachable goals, no exploration noise)."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.env import SubgoalEnv
from sinav_sim.seeding import held_out_seed, selection_seed

if TYPE_CHECKING:
    from sinav_core.bags.episodes import EpisodeBags

__all__ = ["EpisodeStats", "Policy", "RandomPolicy", "evaluation_env", "held_out_episodes", "improves_on", "run_episode",
           "run_episodes"]


def evaluation_env(config: AgentConfig, world: str | None = None, seed: int = 0) -> SubgoalEnv:
    """The environment evaluations run in: the acceptance measure's reachable goals, whatever share
    of unchecked goals the training drew (config.unchecked_goals)."""
    return SubgoalEnv(dataclasses.replace(config, unchecked_goals=0.0), world=world, seed=seed)


class Policy(Protocol):
    def act(self, state: np.ndarray, explore: bool) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random subgoal offsets within the action bounds: the random baseline."""

    def __init__(self, config: AgentConfig, seed: int = 0) -> None:
        self.upper = config.action_upper
        self.rng = np.random.default_rng(seed)

    def act(self, state: np.ndarray, explore: bool = False) -> np.ndarray:
        return self.rng.uniform(-self.upper, self.upper, 2).astype(np.float32)


class EpisodeStats(NamedTuple):
    episodes: int
    goal_rate: float             # episodes that reached the goal
    collision_free_rate: float   # episodes without a collision
    mean_steps: float            # subgoal actions per episode
    mean_reward: float

    @property
    def score(self) -> tuple[float, float]:
        """Order for best-policy selection: goals first, then fewer collisions."""
        return self.goal_rate, self.collision_free_rate

    def as_dict(self) -> dict:
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in self._asdict().items()}


def improves_on(stats: EpisodeStats, best: dict | None) -> bool:
    """Whether an evaluated actor becomes the best so far (``best``: the current best's record with
    its ``score``): a higher score, or the same one later in training. A short evaluation saturates
    at 100 % / 100 % early; among actors it cannot tell apart the one trained longest is kept (on
    100 held-out office episodes the first 20-episode-perfect actor of a sinav_agent4 run reached
    87 % / 90 %, the later ones with the same score 96-97 % / 98-99 %; docs/training.md)."""
    return best is None or stats.score >= tuple(best["score"])


def run_episode(agent: Policy, env: SubgoalEnv, seed: int, **options) -> tuple[float, dict]:
    """One episode with the deterministic policy from ``env.reset(seed=seed, options=options)``:
    (total reward, the last step's info)."""
    state, _ = env.reset(seed=seed, options=options)
    total, done = 0.0, False
    while not done:
        state, reward, terminated, truncated, info = env.step(agent.act(state, explore=False))
        total += reward
        done = terminated or truncated
    return total, info


def run_episodes(agent: Policy, env: SubgoalEnv, episodes: int, seed_of: Callable[[int], int] = selection_seed,
                 progress=None, on_episode: Callable[[int, float, dict], None] | None = None,
                 bags: EpisodeBags | None = None) -> EpisodeStats:
    """``episodes`` episodes with the deterministic policy, reset seeds ``seed_of(i)`` (default:
    the selection episodes); ``on_episode(i, reward, last_info)`` after each; with ``bags`` each
    recorded as episode_NNNNN.bag (i = NNNNN)."""
    from sinav_core.bags.episodes import maybe_recording

    goals, collisions, steps, rewards = [], [], [], []
    for i in range(episodes):
        with maybe_recording(bags, env, i):
            total, info = run_episode(agent, env, seed_of(i), episode=i)
        goals.append(info["goal_reached"])
        collisions.append(info["collision"])
        steps.append(info["steps"])
        rewards.append(total)
        if on_episode is not None:
            on_episode(i, total, info)
        if progress is not None:
            progress.update(1)
    return EpisodeStats(episodes, float(np.mean(goals)), 1.0 - float(np.mean(collisions)), float(np.mean(steps)),
                        float(np.mean(rewards)))


def held_out_episodes(agent: Policy, config: AgentConfig, episodes: int, world: str | None = None, seed: int = 0,
                      progress=None, bags: EpisodeBags | None = None,
                      on_episode: Callable[[int, float, dict], None] | None = None) -> EpisodeStats:
    """``sinav eval-policy``: ``episodes`` noise-free episodes with reachable random goals in ``world``
    (default: the config's training world), chosen by ``seed`` alone (held_out_seed), so policies
    compare on the same goals and never on their own selection episodes (``on_episode``: as
    :func:`run_episodes`)."""
    env = evaluation_env(config, world=world, seed=seed)
    return run_episodes(agent, env, episodes, seed_of=functools.partial(held_out_seed, seed), progress=progress,
                        bags=bags, on_episode=on_episode)
