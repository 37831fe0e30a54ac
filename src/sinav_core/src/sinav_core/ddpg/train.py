"""Training entry point (CleanRL style: read it top to bottom).

Per episode: reset the environment with a seed derived from (seed, episode) — so a resumed run sees
the same episodes — act with exploration noise, store transitions, update once per step after the
warm-up. Logs one CSV row and TensorBoard scalars per episode; checkpoints (networks, optimizers,
noise, replay buffer, counters, RNG) are written atomically every ``checkpoint_every`` episodes, at
the end, and on Ctrl-C; ``resume`` continues from the checkpoint in ``out``.

Every ``eval_every`` episodes the policy runs ``eval_episodes`` noise-free episodes (always the same
ones, in a separate environment so training is unaffected); the best actor so far is kept in
``best_actor.pt`` — DDPG's returns oscillate, and the last actor is rarely the best one — and
every evaluated actor in ``actors/episode_NNNNN.pt`` (policy files, like best_actor.pt), so a larger
held-out evaluation can pick among them afterwards (`sinav eval-policy`).

With ``bag_dir`` every training episode is also recorded as ``bag_dir/episode_NNNNN.bag``
(sinav_core.bags.episodes; the recorder only reads, so the run is the same with or without it).
"""

from __future__ import annotations

import csv
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import yaml
from tqdm import tqdm

from sinav_core.bags.episodes import EpisodeBags, check_bag_dir, episode_bag_name, maybe_recording
from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.buffer import ReplayBuffer
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.env import SubgoalEnv
from sinav_core.ddpg.policy import atomic_save, save_policy
from sinav_core.ddpg.rollout import EpisodeStats, evaluation_env, run_episodes
from sinav_core.interrupts import signals_interrupt
from sinav_sim.seeding import episode_seed

__all__ = ["TrainArgs", "CSV_FIELDS", "EVAL_FIELDS", "train", "save_checkpoint", "load_checkpoint"]

log = logging.getLogger("sinav.train")

CSV_FIELDS = ["episode", "reward", "mean_q", "collision", "goal", "critic_loss", "actor_loss", "steps",
              "sim_time", "wall_time"]
EVAL_FIELDS = ["episode", *EpisodeStats._fields]


@dataclass(frozen=True)
class TrainArgs:
    out: Path                      # run directory: episodes.csv, checkpoint.pt, tensorboard/, config.yaml
    seed: int = 0                  # seeds the agent, the noise, the buffer sampling and every episode
    episodes: int | None = None    # overrides config.episodes
    resume: bool = False           # continue from out/checkpoint.pt
    checkpoint_every: int = 25     # episodes between checkpoints
    eval_every: int = 50           # episodes between noise-free evaluations (0: none)
    eval_episodes: int = 20        # episodes per evaluation
    tensorboard: bool = True
    progress: bool = True
    bag_dir: Path | None = None    # record every episode as DIR/episode_NNNNN.bag (never overwritten)
    bag_bz2: bool = False          # BZ2-compress those bags


def save_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer, episode: int,
                    best: dict | None = None) -> None:
    atomic_save({"agent": agent.state_dict(), "buffer": buffer.state_dict(), "episode": episode, "best": best},
                 path)


def load_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer) -> tuple[int, dict | None]:
    """(episode, best evaluation so far) and the agent and buffer restored."""
    state = torch.load(path, weights_only=False)
    agent.load_state_dict(state["agent"])
    buffer.load_state_dict(state["buffer"])
    return int(state["episode"]), state.get("best")


def _truncate_csv(path: Path, fields: list[str], start: int) -> None:
    """Start ``path`` afresh, keeping (on resume) the rows of episodes before ``start``."""
    rows = list(csv.DictReader(path.open())) if path.is_file() and start > 0 else []
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(r for r in rows if int(r["episode"]) < start)


def _append_csv(path: Path, fields: list[str], row: dict) -> None:
    with path.open("a", newline="") as handle:
        csv.DictWriter(handle, fieldnames=fields).writerow(row)


def train(config: AgentConfig, args: TrainArgs, env: gym.Env | None = None,
          eval_env: gym.Env | None = None) -> Path:
    """Train ``config`` into ``args.out``. ``env`` (default: the fast-mode SubgoalEnv) is any
    environment with its API and info keys, e.g. the live one through the ROS graph
    (sinav_core.ros.subgoal_env); ``eval_env`` runs the periodic evaluations (default: a separate
    fast-mode one, so that training is unaffected)."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    episodes = args.episodes or config.episodes
    (out / "config.yaml").write_text(yaml.safe_dump({k: list(v) if isinstance(v, tuple) else v
                                                     for k, v in asdict(config).items()}))
    env = env or SubgoalEnv(config, seed=args.seed)
    agent = DDPG(config, seed=args.seed)
    buffer = ReplayBuffer(config.buffer_size, config.state_size, 2, seed=args.seed)
    if args.eval_every > 0 and eval_env is None:
        eval_env = evaluation_env(config, seed=args.seed + 1)
    elif args.eval_every <= 0:
        eval_env = None
    checkpoint = out / "checkpoint.pt"
    csv_path, eval_path = out / "episodes.csv", out / "evaluations.csv"
    start, best = 0, None
    if args.resume and checkpoint.is_file():
        start, best = load_checkpoint(checkpoint, agent, buffer)
        log.info("resumed %s at episode %d", checkpoint, start)
    bags = None
    if args.bag_dir is not None:
        # Before any episode runs: none of this run's bags may exist yet.
        check_bag_dir(args.bag_dir, [episode_bag_name(e) for e in range(start, episodes)])
        bags = EpisodeBags(Path(args.bag_dir), args.bag_bz2)
    # Rows logged after the checkpoint are dropped: the resumed run logs them again.
    _truncate_csv(csv_path, CSV_FIELDS, start)
    _truncate_csv(eval_path, EVAL_FIELDS, start + 1)
    writer_tb = None
    if args.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer_tb = SummaryWriter(str(out / "tensorboard"))

    episode = start
    bar = tqdm(range(start, episodes), desc=config.name, unit="ep", disable=not args.progress, initial=start,
               total=episodes)
    goals, collisions = [], []
    with signals_interrupt():
        try:
            for episode in bar:
                wall = time.perf_counter()
                with maybe_recording(bags, env, episode):
                    state, _ = env.reset(seed=episode_seed(args.seed, episode), options={"episode": episode})
                    agent.noise.reset()
                    total, qs, losses, done = 0.0, [], [], False
                    while not done:
                        action = agent.act(state, explore=True)
                        qs.append(agent.q_value(state, action))
                        next_state, reward, terminated, truncated, info = env.step(action)
                        buffer.add(state, action, reward, next_state, terminated)
                        if len(buffer) >= max(config.warmup_steps, config.batch_size):
                            for _ in range(config.updates_per_step):
                                losses.append(agent.update(buffer.sample(config.batch_size)))
                        state, total, done = next_state, total + reward, terminated or truncated
                    agent.noise.end_episode()
                row = {"episode": episode, "reward": round(total, 4), "mean_q": round(float(np.mean(qs)), 4),
                       "collision": int(info["collision"]), "goal": int(info["goal_reached"]),
                       "critic_loss": round(float(np.mean([l.critic_loss for l in losses])), 6) if losses else "",
                       "actor_loss": round(float(np.mean([l.actor_loss for l in losses])), 6) if losses else "",
                       "steps": info["steps"], "sim_time": round(info["sim_time"], 2),
                       "wall_time": round(time.perf_counter() - wall, 3)}
                _append_csv(csv_path, CSV_FIELDS, row)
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
                if eval_env is not None and (episode + 1) % args.eval_every == 0:
                    stats = run_episodes(agent, eval_env, args.eval_episodes)
                    _append_csv(eval_path, EVAL_FIELDS, {"episode": episode + 1, **stats.as_dict()})
                    if writer_tb is not None:
                        writer_tb.add_scalar("eval/goal_rate", stats.goal_rate, episode + 1)
                        writer_tb.add_scalar("eval/collision_free_rate", stats.collision_free_rate, episode + 1)
                    actor = agent.actor.state_dict()
                    save_policy(out / "actors" / f"episode_{episode + 1:05d}.pt", actor, config, episode + 1,
                                stats.as_dict())
                    if best is None or stats.score > tuple(best["score"]):
                        best = {"episode": episode + 1, "score": list(stats.score), "stats": stats.as_dict()}
                        save_policy(out / "best_actor.pt", actor, config, episode + 1, stats.as_dict())
                        log.info("episode %d: new best policy %s", episode + 1, stats.as_dict())
                if (episode + 1) % args.checkpoint_every == 0:
                    save_checkpoint(checkpoint, agent, buffer, episode + 1, best)
            save_checkpoint(checkpoint, agent, buffer, episodes, best)
        except KeyboardInterrupt:
            # The episode in progress is dropped; everything before it is kept.
            save_checkpoint(checkpoint, agent, buffer, episode, best)
            log.warning("interrupted: checkpoint at episode %d saved to %s (resume with --resume)", episode, checkpoint)
            raise
        finally:
            if writer_tb is not None:
                writer_tb.close()
    return checkpoint
