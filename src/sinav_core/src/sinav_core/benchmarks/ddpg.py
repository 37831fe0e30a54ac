"""DDPG speed: gradient updates per second for an agent's network sizes at its batch size, beside
a plain PyTorch implementation of the same update (:mod:`sinav_core.benchmarks.naive_ddpg`), and
environment steps (subgoal actions) per second of the fast-mode training environment.

The two updates are timed in alternating rounds in one process, so a load that comes and goes on
the machine falls on both alike; each figure is the median over the rounds."""

from __future__ import annotations

import time

import numpy as np
import torch

from sinav_core.benchmarks.naive_ddpg import NaiveDDPG
from sinav_core.ddpg import DDPG, ReplayBuffer, load_config
from sinav_core.ddpg.env import SubgoalEnv
from sinav_sim.seeding import run_seed

__all__ = ["bench_ddpg", "updates_per_second"]


def updates_per_second(agents: dict[str, DDPG | NaiveDDPG], buffer: ReplayBuffer, batch_size: int, updates: int,
                       rounds: int = 5) -> dict[str, float]:
    """Each agent's gradient updates per second: 10 untimed (warm-up), then ``rounds`` alternating
    rounds of ``updates / rounds`` timed ones; the median round."""
    for agent in agents.values():
        for _ in range(10):
            agent.update(buffer.sample(batch_size))
    per_round = max(1, updates // rounds)
    rates: dict[str, list[float]] = {name: [] for name in agents}
    for _ in range(rounds):
        for name, agent in agents.items():
            start = time.perf_counter()
            for _ in range(per_round):
                agent.update(buffer.sample(batch_size))
            rates[name].append(per_round / (time.perf_counter() - start))
    return {name: float(np.median(values)) for name, values in rates.items()}


def bench_ddpg(config_name: str = "table5_2_agent4", updates: int = 300, env_steps: int = 60, seed: int = 0) -> dict:
    config = load_config(config_name)
    agent = DDPG(config, seed=seed)
    buffer = ReplayBuffer(config.buffer_size, config.state_size, 2, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5000):
        buffer.add(rng.normal(size=config.state_size), rng.uniform(-0.25, 0.25, 2), rng.normal(),
                   rng.normal(size=config.state_size), rng.random() < 0.05)
    rates = updates_per_second({"sinav": agent, "naive": NaiveDDPG(config, seed=seed)}, buffer, config.batch_size,
                               updates)

    env = SubgoalEnv(config, seed=seed)
    state, _ = env.reset(seed=seed)
    sim_start, start, episodes = env.sim.time, time.perf_counter(), 1
    sim_seconds = 0.0
    for _ in range(env_steps):
        state, _, terminated, truncated, info = env.step(agent.act(state, explore=True))
        if terminated or truncated:
            sim_seconds += env.sim.time - sim_start
            state, _ = env.reset(seed=run_seed(seed, episodes))
            sim_start, episodes = env.sim.time, episodes + 1
    wall = time.perf_counter() - start
    sim_seconds += env.sim.time - sim_start
    return {"config": config.name, "updates_per_s": round(rates["sinav"], 1),
            "naive_updates_per_s": round(rates["naive"], 1), "speedup_vs_naive": round(rates["sinav"] / rates["naive"], 2),
            "batch_size": config.batch_size,
            "actor_hidden": list(config.actor_hidden), "critic_hidden": list(config.critic_hidden),
            "batch_norm": config.batch_norm, "torch_threads": torch.get_num_threads(),
            "episode_steps_per_s": round(env_steps / wall, 2),
            "sim_seconds_per_step": round(sim_seconds / env_steps, 3), "env_rtf": round(sim_seconds / wall, 1)}
