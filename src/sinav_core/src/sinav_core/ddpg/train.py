"""Training entry point (CleanRL style: read it top to bottom).

Per episode: reset the environment with a seed derived from (seed, episode) — so a resumed run sees
the same episodes — act with exploration noise, store transitions, and after the warm-up make
``updates_per_step`` gradient updates per step. The updates of a step run in a learner process
while the environment executes the step's action (:class:`_Learner`; networks and replay buffer in
shared memory): they sample the transitions stored before that step, so the result does not depend
on which of the two finishes first (it is the same for the same seed), and a step costs the longer
of the two instead of their sum (the learner has one core, the environment the other).
``synchronous_updates`` makes them after the step instead, on its transition too, while the
environment waits: the algorithm the shipped policy was trained with (docs/training.md), slower,
and reproducing it. Logs one CSV row and TensorBoard scalars per episode; checkpoints (networks, optimizers,
noise, replay buffer, counters, RNG) are written atomically every ``checkpoint_every`` episodes, at
the end, and on Ctrl-C; ``resume`` continues from the checkpoint in ``out``.

Every ``eval_every`` episodes the policy runs ``eval_episodes`` noise-free episodes (always the same
ones, in a separate environment so training is unaffected; by default in a worker process while
training goes on, sinav_core.ddpg.evaluator); the best actor so far is kept in
``best_actor.pt`` — DDPG's returns oscillate, and the last actor is rarely the best one — and
every evaluated actor in ``actors/episode_NNNNN.pt`` (policy files, like best_actor.pt), so a larger
held-out evaluation can pick among them afterwards (`sinav eval-policy`).

At the end, ``timing.json`` says where the wall time went (environment steps, updates, time the
environment waited for the learner, evaluations and the wait for the last ones) and gives the
process's resident memory after the first tenth of the episodes, at the end and at its peak (and the
learner process's peak).

With ``bag_dir`` every training episode is also recorded as ``bag_dir/episode_NNNNN.bag``
(sinav_core.bags.episodes; the recorder only reads, so the run is the same with or without it).
"""

from __future__ import annotations

import csv
import ctypes
import json
import logging
import multiprocessing
import os
import signal
import time
import traceback
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from sinav_core.bags.episodes import EpisodeBags, check_bag_dir, episode_bag_name, maybe_recording
from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.buffer import ReplayBuffer
from sinav_core.ddpg.config import AgentConfig, save_config
from sinav_core.ddpg.env import SubgoalEnv
from sinav_core.ddpg.evaluator import BackgroundEvaluator, Evaluator, InlineEvaluator
from sinav_core.ddpg.policy import atomic_save, save_policy
from sinav_core.ddpg.rollout import EpisodeStats, evaluation_env, improves_on
from sinav_core.interrupts import signals_interrupt
from sinav_core.resources import peak_rss_mb, rss_mb
from sinav_sim.seeding import episode_seed, evaluation_env_seed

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
    background_eval: bool = True   # evaluations in a worker process (fast mode) while training goes on
    synchronous_updates: bool = False  # a step's updates after it, on its transition too (no overlap)
    learner_process: bool = True   # updates in a learner process beside the environment (False: in this
    #                                process before each step; the same run on one core)


def save_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer, episode: int,
                    best: dict | None = None, pending: list[tuple[int, dict]] | None = None) -> None:
    """``pending``: (episode, actor) snapshots whose evaluation has not come back yet."""
    atomic_save({"agent": agent.state_dict(), "buffer": buffer.state_dict(), "episode": episode, "best": best,
                 "pending_evaluations": pending or []}, path)


def load_checkpoint(path: Path, agent: DDPG, buffer: ReplayBuffer) -> tuple[int, dict | None, list[tuple[int, dict]]]:
    """(episode, best evaluation so far, snapshots still to evaluate) and the agent and buffer restored."""
    state = torch.load(path, weights_only=False)
    agent.load_state_dict(state["agent"])
    buffer.load_state_dict(state["buffer"])
    return int(state["episode"]), state.get("best"), state.get("pending_evaluations", [])


_PR_SET_PDEATHSIG = 1


class _Learner:
    """A step's gradient updates in a forked process, on the transitions stored before the step.

    The networks and the replay buffer are in shared memory, so the process updates the weights
    the training acts with and reads each transition once it is stored; only the command (update
    on the first n transitions), the losses and, for checkpoints, the optimizer and RNG states
    cross the pipe. A process, not a thread: the environment's Python holds the GIL most of the
    time, and a learner thread beside it ran at half its rate alone (33.8 against 67.8 updates/s
    for sinav_agent4 on one core, measured). The process starts from a copy of this one's agent,
    so it makes exactly the updates the training would make in place. ``in_process``: no process;
    :meth:`start` makes the updates at once (the same run on one core, e.g. a sweep trial with one
    CPU)."""

    def __init__(self, agent: DDPG, buffer: ReplayBuffer, config: AgentConfig, in_process: bool = False) -> None:
        self.agent, self.buffer, self.config = agent, buffer, config
        self.losses: list = []
        self.seconds = 0.0        # wall time spent in updates
        self.peak_rss_mb: float | None = None   # the learner process's, as of the last sync
        self._busy = False
        self._pipe = None
        if in_process:
            return
        for network in agent.networks():
            network.share_memory()
        buffer.share_memory()
        context = multiprocessing.get_context("fork")
        self._pipe, child = context.Pipe()
        self._process = context.Process(target=_learn, args=(agent, buffer, config, child, self._pipe, os.getpid()),
                                        name="sinav-learner", daemon=True)
        self._process.start()
        child.close()

    def start(self) -> None:
        config = self.config
        if len(self.buffer) < max(config.warmup_steps, config.batch_size):
            return
        if self._pipe is None:
            losses, seconds = _updates(self.agent, self.buffer, config)
            self.losses.extend(losses)
            self.seconds += seconds
        else:
            self._send("update", len(self.buffer))
            self._busy = True

    def join(self) -> None:
        """Wait for the updates; an error in them is raised here."""
        if self._busy:
            self._busy = False
            kind, *payload = self._receive()
            if kind == "error":
                raise RuntimeError(f"the learner process failed:\n{payload[0]}")
            losses, seconds = payload
            self.losses.extend(losses)
            self.seconds += seconds

    def sync(self) -> None:
        """Bring the learner's optimizer, counter and RNG states into ``agent`` and ``buffer`` (its
        weights are shared already), e.g. for a checkpoint."""
        self.join()
        if self._pipe is None:
            return
        self._send("state")
        _, state = self._receive()
        self.agent.load_learner_state(state["agent"])
        self.buffer.rng.bit_generator.state = state["buffer_rng"]
        self.peak_rss_mb = state["rss_mb_peak"]

    def close(self) -> None:
        if self._pipe is None:
            return
        if self._process.is_alive():
            self._pipe.send(("stop",))
            self._process.join(timeout=10)
        self._busy = False
        self._pipe.close()

    def _send(self, *message) -> None:
        try:
            self._pipe.send(message)
        except (BrokenPipeError, ConnectionResetError):
            raise self._exited() from None

    def _receive(self) -> tuple:
        try:
            return self._pipe.recv()
        except (EOFError, ConnectionResetError):
            raise self._exited() from None

    def _exited(self) -> RuntimeError:
        self._process.join(timeout=1)
        return RuntimeError(f"the learner process exited (exit code {self._process.exitcode})")


def _learn(agent: DDPG, buffer: ReplayBuffer, config: AgentConfig, pipe, training_end, parent: int) -> None:
    """The learner process: updates on command until told to stop or the training process is gone
    (Ctrl-C is the training's to handle)."""
    training_end.close()     # the fork's copy: without it, the pipe would not close when the training dies
    # And die with it even if another process (a later fork) keeps that end open (Linux's PDEATHSIG).
    ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)
    while True:
        try:
            kind, *payload = pipe.recv()
        except EOFError:
            return
        if kind == "stop":
            return
        if kind == "state":
            pipe.send(("state", {"agent": agent.learner_state(), "buffer_rng": buffer.rng.bit_generator.state,
                                 "rss_mb_peak": max(peak_rss_mb(), rss_mb())}))
            continue
        buffer.size = payload[0]
        try:
            losses, seconds = _updates(agent, buffer, config)
        except Exception:   # noqa: BLE001 - reported to the training process, which raises it
            pipe.send(("error", traceback.format_exc()))
            continue
        pipe.send(("done", losses, seconds))


def _updates(agent: DDPG, buffer: ReplayBuffer, config: AgentConfig) -> tuple[list, float]:
    """One step's ``updates_per_step`` updates: their losses and wall seconds."""
    started = time.perf_counter()
    losses = [agent.update(buffer.sample(config.batch_size)) for _ in range(config.updates_per_step)]
    return losses, time.perf_counter() - started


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


def _write_timing(path: Path, timing: Counter, learner: _Learner, wall_s: float, episodes: int,
                  rss_early: float | None) -> None:
    """Where the run's wall time went, and its memory: timing.json (written whole, then renamed)."""
    figures = {"episodes": episodes, "wall_s": round(wall_s, 1), "environment_s": round(timing["environment_s"], 1),
               "updates_s": round(learner.seconds, 1), "learner_wait_s": round(timing["learner_wait_s"], 1),
               "evaluation_s": round(timing["evaluation_s"], 1),
               "evaluation_wait_s": round(timing["evaluation_wait_s"], 1),
               "rss_mb_after_first_tenth": round(rss_early, 1) if rss_early else None,
               "rss_mb_end": round(rss_mb(), 1), "rss_mb_peak": round(max(peak_rss_mb(), rss_mb()), 1),
               "learner_rss_mb_peak": None if learner.peak_rss_mb is None else round(learner.peak_rss_mb, 1)}
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(figures, indent=2) + "\n")
    partial.replace(path)
    log.info("timing: %s", figures)


def train(config: AgentConfig, args: TrainArgs, env: gym.Env | None = None,
          eval_env: gym.Env | None = None) -> Path:
    """Train ``config`` into ``args.out``. ``env`` (default: the fast-mode SubgoalEnv) is any
    environment with its API and info keys, e.g. the live one through the ROS graph
    (sinav_core.ros.subgoal_env); ``eval_env`` runs the periodic evaluations (default: a separate
    fast-mode one, so that training is unaffected)."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    episodes = args.episodes or config.episodes
    save_config(config, out / "config.yaml")
    env = env or SubgoalEnv(config, seed=args.seed)
    torch.set_num_threads(1)     # the learner's core; the environment and the evaluations have the other
    agent = DDPG(config, seed=args.seed)
    buffer = ReplayBuffer(config.buffer_size, config.state_size, 2, seed=args.seed)
    checkpoint = out / "checkpoint.pt"
    csv_path, eval_path = out / "episodes.csv", out / "evaluations.csv"
    start, best, pending = 0, None, []
    if args.resume and checkpoint.is_file():
        start, best, pending = load_checkpoint(checkpoint, agent, buffer)
        log.info("resumed %s at episode %d", checkpoint, start)
    # Forked first, before the evaluator's pool starts a thread (a fork copies only the forking thread).
    learner = _Learner(agent, buffer, config, in_process=not args.learner_process)
    evaluator: Evaluator | None = None
    if args.eval_every > 0:
        if eval_env is None and args.background_eval:
            evaluator = BackgroundEvaluator(config, args.eval_episodes, seed=evaluation_env_seed(args.seed))
        else:
            seed = evaluation_env_seed(args.seed)
            evaluator = InlineEvaluator(config, eval_env or evaluation_env(config, seed=seed), args.eval_episodes, seed)
        for snapshot in pending:
            evaluator.submit(*snapshot)
    bags = None
    if args.bag_dir is not None:
        # Before any episode runs: none of this run's bags may exist yet.
        check_bag_dir(args.bag_dir, [episode_bag_name(e) for e in range(start, episodes)])
        bags = EpisodeBags(Path(args.bag_dir), args.bag_bz2)
    # Rows logged after the checkpoint are dropped: the resumed run logs them again.
    _truncate_csv(csv_path, CSV_FIELDS, start)
    _truncate_csv(eval_path, EVAL_FIELDS, min([start + 1, *(episode for episode, _ in pending)]))
    writer_tb = None
    if args.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer_tb = SummaryWriter(str(out / "tensorboard"))

    def record_evaluations(wait: bool = False) -> None:
        """Log the evaluations that came back, keep each actor and the best one."""
        nonlocal best
        for evaluated, actor, stats, seconds in evaluator.results(wait) if evaluator is not None else []:
            timing["evaluation_s"] += seconds
            _append_csv(eval_path, EVAL_FIELDS, {"episode": evaluated, **stats.as_dict()})
            if writer_tb is not None:
                writer_tb.add_scalar("eval/goal_rate", stats.goal_rate, evaluated)
                writer_tb.add_scalar("eval/collision_free_rate", stats.collision_free_rate, evaluated)
            save_policy(out / "actors" / f"episode_{evaluated:05d}.pt", actor, config, evaluated, stats.as_dict())
            if improves_on(stats, best):
                best = {"episode": evaluated, "score": list(stats.score), "stats": stats.as_dict()}
                save_policy(out / "best_actor.pt", actor, config, evaluated, stats.as_dict())
                log.info("episode %d: new best policy %s", evaluated, stats.as_dict())

    def checkpoint_at(episode: int) -> None:
        learner.sync()
        save_checkpoint(checkpoint, agent, buffer, episode, best, evaluator.pending() if evaluator else None)

    timing: Counter[str] = Counter()
    started, rss_early = time.perf_counter(), None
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
                    total, qs, done = 0.0, [], False
                    learner.losses = losses = []
                    while not done:
                        action = agent.act(state, explore=True)
                        qs.append(agent.q_value(state, action))
                        if not args.synchronous_updates:
                            learner.start()       # on the transitions before this step, while it runs
                        stepped = time.perf_counter()
                        next_state, reward, terminated, truncated, info = env.step(action)
                        joined = time.perf_counter()
                        learner.join()
                        timing["environment_s"] += joined - stepped
                        timing["learner_wait_s"] += time.perf_counter() - joined
                        buffer.add(state, action, reward, next_state, terminated)
                        if args.synchronous_updates:
                            learner.start()       # on the transitions up to this one, after the step
                            learner.join()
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
                if evaluator is not None and (episode + 1) % args.eval_every == 0:
                    evaluator.submit(episode + 1, agent.actor.state_dict())
                record_evaluations()
                if (episode + 1) % args.checkpoint_every == 0:
                    checkpoint_at(episode + 1)
                if episode + 1 - start == max(1, (episodes - start) // 10):
                    rss_early = rss_mb()
            waiting = time.perf_counter()
            record_evaluations(wait=True)
            timing["evaluation_wait_s"] = time.perf_counter() - waiting
            checkpoint_at(episodes)
            _write_timing(out / "timing.json", timing, learner, time.perf_counter() - started,
                          episodes - start, rss_early)
        except KeyboardInterrupt:
            # The episode in progress is dropped; everything before it is kept.
            learner.join()
            record_evaluations()
            checkpoint_at(episode)
            log.warning("interrupted: checkpoint at episode %d saved to %s (resume with --resume)", episode, checkpoint)
            raise
        finally:
            learner.close()
            if evaluator is not None:
                evaluator.close()
            if writer_tb is not None:
                writer_tb.close()
    return checkpoint
