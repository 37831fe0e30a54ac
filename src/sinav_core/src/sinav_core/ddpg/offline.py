"""Offline training from bags (``sinav train --from-bags``): no simulator in the loop.

The transitions of every usable bag (:mod:`sinav_core.bags.transitions`; bad bags are reported in
``dataset.json`` and skipped) fill a replay buffer once; then ``updates`` gradient updates of the
chosen algorithm sample it:

- ``ddpg``: the config with TD3's parts off (one critic, no target smoothing, actor every update);
- ``td3``: twin critics, target smoothing (the config's, else 0.2 / 0.5 x the action bound, TD3's
  defaults), actor every 2nd update;
- ``td3bc``: TD3 plus behaviour cloning (``bc_alpha`` 2.5) and states standardised by the dataset's
  mean and std + 1e-3 (Fujimoto & Gu 2021), stored in the networks so that ``load_agent``, the
  evaluations and the ROS node apply them.

The run directory has the online layout (``config.yaml``, ``checkpoint.pt`` written atomically,
TensorBoard scalars, ``evaluations.csv``, ``best_actor.pt``, ``actors/episode_NNNNN.pt``), with
``updates.csv`` in place of episodes.csv (critic and actor losses, the critic's mean Q on the batch
and of the policy's own actions on fixed dataset states), and ``dataset.json`` (what was read, what
was skipped and why, the dataset's Monte-Carlo returns). Offline runs count updates where online
runs count episodes: the checkpoint's ``episode`` and the actors' NNNNN are update counts, so
``sinav export RUN [--best | --episode N]`` works the same. The checkpoint holds the buffer (the
dataset), so ``--resume`` continues with the same data and sampling stream without re-reading the
bags. With ``eval_every`` > 0 the policy runs noise-free fast-mode episodes (the selection episodes,
as online) every that many updates and the best actor is kept.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from sinav_core.bags.transitions import DatasetReport, Transitions, load_transitions
from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.buffer import ReplayBuffer
from sinav_core.ddpg.config import AgentConfig, save_config
from sinav_core.ddpg.policy import atomic_save, save_policy
from sinav_core.ddpg.rollout import EpisodeStats, evaluation_env, improves_on, run_episodes
from sinav_core.interrupts import signals_interrupt
from sinav_sim.seeding import evaluation_env_seed

__all__ = ["ALGORITHMS", "OfflineArgs", "OfflineDataError", "UPDATE_FIELDS", "buffer_of", "offline_config",
           "train_offline"]

log = logging.getLogger("sinav.train")

ALGORITHMS = ("ddpg", "td3", "td3bc")
UPDATE_FIELDS = ["update", "critic_loss", "actor_loss", "mean_q", "policy_q", "wall_time"]
EVAL_FIELDS = ["episode", *EpisodeStats._fields]
#: Dataset states on which the policy's Q is logged (policy_q), drawn once with the run's seed.
_PROBE_STATES = 2048


class OfflineDataError(ValueError):
    """No usable transitions in the bags given; names what went wrong with each."""


@dataclass(frozen=True)
class OfflineArgs:
    out: Path                         # run directory (the online layout; updates.csv, dataset.json)
    bags: tuple[str, ...] = ()        # bag files and directories of bags
    updates: int = 50_000             # gradient updates in total
    algorithm: str = "td3bc"          # ddpg | td3 | td3bc
    seed: int = 0
    resume: bool = False              # continue from out/checkpoint.pt (its dataset)
    checkpoint_every: int = 5000      # updates between checkpoints
    log_every: int = 500              # updates between rows of updates.csv
    eval_every: int = 0               # updates between fast-mode evaluations (0: none)
    eval_episodes: int = 20
    tensorboard: bool = True
    progress: bool = True


def offline_config(config: AgentConfig, algorithm: str) -> AgentConfig:
    """``config`` with the algorithm's switches (module docstring)."""
    if algorithm == "ddpg":
        return dataclasses.replace(config, twin_critics=False, policy_delay=1, target_noise=0.0,
                                   target_noise_clip=0.0, bc_alpha=0.0, normalize_states=False)
    if algorithm not in ("td3", "td3bc"):
        raise ValueError(f"--algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    noise = config.target_noise or 0.2 * config.action_upper
    clip = config.target_noise_clip or 0.5 * config.action_upper
    td3 = dataclasses.replace(config, twin_critics=True, policy_delay=max(2, config.policy_delay), target_noise=noise,
                              target_noise_clip=clip)
    if algorithm == "td3":
        return dataclasses.replace(td3, bc_alpha=0.0, normalize_states=False)
    return dataclasses.replace(td3, bc_alpha=config.bc_alpha or 2.5, normalize_states=True)


def buffer_of(transitions: Transitions, seed: int = 0) -> ReplayBuffer:
    """A replay buffer holding exactly the transitions (truncations stored as not terminated)."""
    n = len(transitions)
    buffer = ReplayBuffer(n, transitions.states.shape[1], 2, seed=seed)
    buffer.states[:], buffer.actions[:] = transitions.states, transitions.actions
    buffer.rewards[:] = transitions.rewards
    buffer.next_states[:], buffer.terminated[:] = transitions.next_states, transitions.terminated
    buffer.size, buffer.position = n, 0
    return buffer


def _dataset_summary(transitions: Transitions, report: DatasetReport, config: AgentConfig) -> dict:
    returns = transitions.discounted_returns(config.discount)
    starts = np.ones(len(transitions), bool)
    starts[1:] = np.any(transitions.episode_ids[1:] != transitions.episode_ids[:-1], axis=1)
    ends = np.r_[starts[1:], True]
    terminal = transitions.terminated[ends] > 0
    return {"totals": report.totals(), "failed": [b.error for b in report.failed],
            "episodes": int(starts.sum()), "transitions": len(transitions),
            "episode_end_terminated": int(terminal.sum()), "episode_end_truncated": int((~terminal).sum()),
            "mean_reward": float(transitions.rewards.mean()),
            "mc_return_mean": float(returns.mean()), "mc_return_start_mean": float(returns[starts].mean()),
            "state_mean": transitions.states.mean(0).round(5).tolist(),
            "state_std": transitions.states.std(0).round(5).tolist()}


def _write_csv_header(path: Path, fields: list[str], keep_below: int, key: str) -> None:
    rows = list(csv.DictReader(path.open())) if path.is_file() and keep_below > 0 else []
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(r for r in rows if int(r[key]) < keep_below)


def _append(path: Path, fields: list[str], row: dict) -> None:
    with path.open("a", newline="") as handle:
        csv.DictWriter(handle, fieldnames=fields).writerow(row)


def _save(path: Path, agent: DDPG, buffer: ReplayBuffer, updates: int, best: dict | None, algorithm: str) -> None:
    atomic_save({"agent": agent.state_dict(), "buffer": buffer.state_dict(), "episode": updates, "updates": updates,
                 "best": best, "algorithm": algorithm, "offline": True}, path)


@torch.no_grad()
def _policy_q(agent: DDPG, states: torch.Tensor) -> float:
    """Mean Q of the actor's own actions on fixed dataset states: how good the critic thinks the
    policy is (against the dataset's Monte-Carlo returns it shows extrapolation error)."""
    agent.actor.eval()
    agent.critic.eval()
    return float(agent.critic(states, agent.actor(states)).mean())


def train_offline(config: AgentConfig, args: OfflineArgs) -> Path:
    """Train from bags (module docstring); returns the checkpoint. Raises OfflineDataError without
    usable transitions, ValueError for a wrong algorithm."""
    if args.updates < 1:
        raise ValueError(f"--updates must be >= 1, got {args.updates}")
    config = offline_config(config, args.algorithm)
    out = Path(args.out)
    checkpoint = out / "checkpoint.pt"
    agent = DDPG(config, seed=args.seed)
    start, best = 0, None
    if args.resume and checkpoint.is_file():
        state = torch.load(checkpoint, weights_only=False)
        if not state.get("offline"):
            raise ValueError(f"{checkpoint}: an online training's checkpoint; resume it without --from-bags")
        if state.get("algorithm") != args.algorithm:
            raise ValueError(f"{checkpoint}: trained with --algorithm {state.get('algorithm')}, not {args.algorithm}")
        buffer = ReplayBuffer(state["buffer"]["size"], config.state_size, 2, seed=args.seed)
        buffer.load_state_dict(state["buffer"])
        agent.load_state_dict(state["agent"])
        start, best = int(state["updates"]), state.get("best")
        log.info("resumed %s at update %d (%d transitions from the checkpoint)", checkpoint, start, len(buffer))
    else:
        transitions, report = load_transitions(args.bags, config, progress=args.progress)
        log.info("%s", report.summary())
        if len(transitions) == 0:
            raise OfflineDataError(f"no usable transitions in {', '.join(map(str, args.bags))}: "
                                   + report.summary().replace("\n", "; "))
        out.mkdir(parents=True, exist_ok=True)
        summary = _dataset_summary(transitions, report, config)
        (out / "dataset.json").write_text(json.dumps({"bags": list(map(str, args.bags)), **summary}, indent=1))
        if config.normalize_states:
            agent.set_state_normalization(transitions.states.mean(0), transitions.states.std(0) + 1e-3)
        buffer = buffer_of(transitions, seed=args.seed)
    out.mkdir(parents=True, exist_ok=True)
    save_config(config, out / "config.yaml")
    probe = torch.from_numpy(buffer.states[np.random.default_rng(args.seed).integers(0, len(buffer), _PROBE_STATES)])
    csv_path, eval_path = out / "updates.csv", out / "evaluations.csv"
    _write_csv_header(csv_path, UPDATE_FIELDS, start + 1, "update")
    _write_csv_header(eval_path, EVAL_FIELDS, start + 1, "episode")
    eval_env = evaluation_env(config, seed=evaluation_env_seed(args.seed)) if args.eval_every > 0 else None
    writer_tb = None
    if args.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer_tb = SummaryWriter(str(out / "tensorboard"))
    update = start
    bar = tqdm(total=args.updates, initial=start, desc=f"{config.name} {args.algorithm}", unit="upd",
               disable=not args.progress)
    wall = time.perf_counter()
    losses = []
    with signals_interrupt():
        try:
            while update < args.updates:
                losses.append(agent.update(buffer.sample(config.batch_size)))
                update += 1
                bar.update()
                if update % args.log_every == 0 or update == args.updates:
                    row = {"update": update,
                           "critic_loss": round(float(np.mean([l.critic_loss for l in losses])), 6),
                           "actor_loss": round(float(np.mean([l.actor_loss for l in losses])), 6),
                           "mean_q": round(float(np.mean([l.mean_q for l in losses])), 4),
                           "policy_q": round(_policy_q(agent, probe), 4),
                           "wall_time": round(time.perf_counter() - wall, 2)}
                    losses = []
                    _append(csv_path, UPDATE_FIELDS, row)
                    if writer_tb is not None:
                        writer_tb.add_scalar("losses/critic", row["critic_loss"], update)
                        writer_tb.add_scalar("losses/actor", row["actor_loss"], update)
                        writer_tb.add_scalar("offline/mean_q", row["mean_q"], update)
                        writer_tb.add_scalar("offline/policy_q", row["policy_q"], update)
                    bar.set_postfix(critic=f"{row['critic_loss']:.3f}", q=f"{row['policy_q']:.2f}")
                if eval_env is not None and update % args.eval_every == 0:
                    stats = run_episodes(agent, eval_env, args.eval_episodes)
                    _append(eval_path, EVAL_FIELDS, {"episode": update, **stats.as_dict()})
                    if writer_tb is not None:
                        writer_tb.add_scalar("eval/goal_rate", stats.goal_rate, update)
                        writer_tb.add_scalar("eval/collision_free_rate", stats.collision_free_rate, update)
                    actor = agent.actor.state_dict()
                    save_policy(out / "actors" / f"episode_{update:05d}.pt", actor, config, update, stats.as_dict())
                    if improves_on(stats, best):
                        best = {"episode": update, "score": list(stats.score), "stats": stats.as_dict()}
                        save_policy(out / "best_actor.pt", actor, config, update, stats.as_dict())
                        log.info("update %d: new best policy %s", update, stats.as_dict())
                if update % args.checkpoint_every == 0:
                    _save(checkpoint, agent, buffer, update, best, args.algorithm)
            _save(checkpoint, agent, buffer, update, best, args.algorithm)
        except KeyboardInterrupt:
            _save(checkpoint, agent, buffer, update, best, args.algorithm)
            log.warning("interrupted: checkpoint at update %d saved to %s (resume with --resume)", update, checkpoint)
            raise
        finally:
            bar.close()
            if writer_tb is not None:
                writer_tb.close()
    return checkpoint
