"""Training-episode bags for offline training (``sinav bag collect``).

Runs ``episodes`` fast-mode episodes of a behaviour policy (:mod:`sinav_core.ddpg.behaviour`) in
the training environment and records each as ``OUT/episode_NNNNN.bag``
(:class:`~sinav_core.bags.episodes.EpisodeBags`), with the reset seeds of training episodes
(``episode_seed(seed, i)``: the start, goal and sensor noise depend only on the seed and the
episode, never on the behaviour). ``OUT/collect.jsonl`` gets one line per finished episode (its
outcome and the behaviour), so an interrupted collection shows what it did; the bags themselves
are the data.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm import tqdm

from sinav_core.bags.episodes import EpisodeBags, check_bag_dir, episode_bag_name
from sinav_core.ddpg.behaviour import make_behaviour
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.env import SubgoalEnv
from sinav_sim.seeding import episode_seed

__all__ = ["CollectStats", "collect"]


@dataclass(frozen=True)
class CollectStats:
    """What a collection wrote."""

    episodes: int
    goal_rate: float
    collision_rate: float
    decisions: int          # subgoal actions = transitions in the bags
    bytes: int              # total size of the bags
    wall_time: float        # [s]

    def as_dict(self) -> dict:
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(self).items()}


def collect(config: AgentConfig, out: str | Path, episodes: int, behaviour: str = "planner", noise: float = 0.0,
            seed: int = 0, bz2: bool = False, world: str | None = None, agent=None,
            progress: bool = True) -> CollectStats:
    """Record ``episodes`` episodes of ``behaviour`` (``random``, ``planner``, or ``agent`` — a loaded
    policy — with ``noise``) into ``out``. Checks first that none of the bags exists (ValueError)."""
    out = Path(out)
    check_bag_dir(out, [episode_bag_name(i) for i in range(episodes)], "--out")
    env = SubgoalEnv(config, world=world, seed=seed)
    policy = make_behaviour(behaviour, env, noise, seed, agent)
    bags = EpisodeBags(out, bz2)
    out.mkdir(parents=True, exist_ok=True)
    goals = collisions = decisions = size = 0
    start = time.perf_counter()
    bar = tqdm(range(episodes), desc=f"collect {behaviour}", unit="ep", disable=not progress)
    with (out / "collect.jsonl").open("a") as log:
        for episode in bar:
            with bags.recording(env, episode) as recorder:
                state, _ = env.reset(seed=episode_seed(seed, episode), options={"episode": episode})
                done = False
                while not done:
                    state, _, terminated, truncated, info = env.step(policy.act(state, explore=False))
                    done = terminated or truncated
            goals += info["goal_reached"]
            collisions += info["collision"]
            decisions += info["steps"]
            size += recorder.path.stat().st_size
            log.write(json.dumps({"episode": episode, "bag": recorder.path.name, "behaviour": behaviour,
                                  "noise": noise, "seed": seed, "goal": int(info["goal_reached"]),
                                  "collision": int(info["collision"]), "steps": info["steps"]}) + "\n")
            log.flush()
            bar.set_postfix(goal=f"{goals / (episode + 1):.2f}", collision=f"{collisions / (episode + 1):.2f}")
    n = max(episodes, 1)
    return CollectStats(episodes, goals / n, collisions / n, decisions, size, time.perf_counter() - start)
