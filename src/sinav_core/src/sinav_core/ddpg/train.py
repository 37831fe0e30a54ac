"""Training entry point (CleanRL style: read it top to bottom).

Per episode: reset the environment with a seed derived from (seed, episode) — so a resumed run sees
the same episodes — act with exploration noise, store transitions, update once per step after the
warm-up. Logs one CSV row and TensorBoard scalars per episode; checkpoints (networks, optimizers,
noise, replay buffer, counters, RNG) are written atomically every ``checkpoint_every`` episodes, at
the end, and on Ctrl-C; ``resume`` continues from the checkpoint in ``out``.
"""

from __future__ import annotations

import csv
import logging
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import yaml
from tqdm import tqdm

from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.buffer import ReplayBuffer
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.env import SubgoalEnv

__all__ = ["TrainArgs", "CSV_FIELDS", "train", "save_checkpoint", "load_checkpoint"]

log = logging.getLogger("sinav.train")

CSV_FIELDS = ["episode", "reward", "mean_q", "collision", "goal", "critic_loss", "actor_loss", "steps",
              "sim_time", "wall_time"]


@dataclass(frozen=True)
class TrainArgs:
    out: Path                      # run directory: episodes.csv, checkpoint.pt, tensorboard/, config.yaml
    seed: int = 0                  # seeds the agent, the noise, the buffer sampling and every episode
    episodes: int | None = None    # overrides config.episodes
    resume: bool = False           # continue from out/checkpoint.pt
    checkpoint_every: int = 25     # episodes between checkpoints
    tensorboard: bool = True
    progress: bool = True


def save_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer, episode: int) -> None:
    """Atomic: written to a temporary file, then renamed over the old checkpoint."""
    tmp = path.with_suffix(".tmp")
    torch.save({"agent": agent.state_dict(), "buffer": buffer.state_dict(), "episode": episode}, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer) -> int:
    state = torch.load(path, weights_only=False)
    agent.load_state_dict(state["agent"])
    buffer.load_state_dict(state["buffer"])
    return int(state["episode"])


def train(config: AgentConfig, args: TrainArgs) -> Path:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    episodes = args.episodes or config.episodes
    (out / "config.yaml").write_text(yaml.safe_dump({k: list(v) if isinstance(v, tuple) else v
                                                     for k, v in asdict(config).items()}))
    env = SubgoalEnv(config, seed=args.seed)
    agent = DDPG(config, seed=args.seed)
    buffer = ReplayBuffer(config.buffer_size, config.state_size, 2, seed=args.seed)
    checkpoint = out / "checkpoint.pt"
    csv_path = out / "episodes.csv"
    start = 0
    if args.resume and checkpoint.is_file():
        start = load_checkpoint(checkpoint, agent, buffer)
        log.info("resumed %s at episode %d", checkpoint, start)
        rows = list(csv.DictReader(csv_path.open())) if csv_path.is_file() else []
        with csv_path.open("w", newline="") as handle:   # drop rows logged after the checkpoint
            writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
            writer.writeheader()
            writer.writerows(r for r in rows if int(r["episode"]) < start)
    else:
        with csv_path.open("w", newline="") as handle:
            csv.DictWriter(handle, fieldnames=CSV_FIELDS).writeheader()
    writer_tb = None
    if args.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer_tb = SummaryWriter(str(out / "tensorboard"))

    episode = start
    bar = tqdm(range(start, episodes), desc=config.name, unit="ep", disable=not args.progress, initial=start,
               total=episodes)
    goals, collisions = [], []
    try:
        for episode in bar:
            wall = time.perf_counter()
            state, _ = env.reset(seed=args.seed * 1_000_003 + episode)
            agent.noise.reset()
            total, qs, losses, done = 0.0, [], [], False
            while not done:
                action = agent.act(state, explore=True)
                qs.append(agent.q_value(state, action))
                next_state, reward, terminated, truncated, info = env.step(action)
                buffer.add(state, action, reward, next_state, terminated)
                if len(buffer) >= max(config.warmup_steps, config.batch_size):
                    losses.append(agent.update(buffer.sample(config.batch_size)))
                state, total, done = next_state, total + reward, terminated or truncated
            agent.noise.end_episode()
            row = {"episode": episode, "reward": round(total, 4), "mean_q": round(float(np.mean(qs)), 4),
                   "collision": int(info["collision"]), "goal": int(info["goal_reached"]),
                   "critic_loss": round(float(np.mean([l.critic_loss for l in losses])), 6) if losses else "",
                   "actor_loss": round(float(np.mean([l.actor_loss for l in losses])), 6) if losses else "",
                   "steps": info["steps"], "sim_time": round(info["sim_time"], 2),
                   "wall_time": round(time.perf_counter() - wall, 3)}
            with csv_path.open("a", newline="") as handle:
                csv.DictWriter(handle, fieldnames=CSV_FIELDS).writerow(row)
            if writer_tb is not None:
                for key in ("reward", "mean_q", "collision", "goal", "steps"):
                    writer_tb.add_scalar(f"episode/{key}", row[key], episode)
                if losses:
                    writer_tb.add_scalar("losses/critic", row["critic_loss"], episode)
                    writer_tb.add_scalar("losses/actor", row["actor_loss"], episode)
            goals.append(row["goal"])
            collisions.append(row["collision"])
            bar.set_postfix(reward=f"{total:.1f}", goal=f"{np.mean(goals[-40:]):.2f}",
                            collision=f"{np.mean(collisions[-40:]):.2f}")
            if (episode + 1) % args.checkpoint_every == 0:
                save_checkpoint(checkpoint, agent, buffer, episode + 1)
        save_checkpoint(checkpoint, agent, buffer, episodes)
    except KeyboardInterrupt:
        # The episode in progress is dropped; everything before it is kept.
        save_checkpoint(checkpoint, agent, buffer, episode)
        log.warning("interrupted: checkpoint at episode %d saved to %s (resume with --resume)", episode, checkpoint)
        raise
    finally:
        if writer_tb is not None:
            writer_tb.close()
    return checkpoint
