"""The periodic noise-free evaluations of a training, on the side.

An evaluation is a pure function of the actor's weights (its episodes have fixed reset seeds), so
it can run in another process while training goes on: :class:`BackgroundEvaluator` sends each
snapshot to one worker process (spawned: no forked torch or OpenMP state) that evaluates them in
the order they were taken, in its own fast-mode environment; results come back in that order, and
equal those of :class:`InlineEvaluator`, which evaluates in the training process (the live ROS
environment, or ``eval_workers: 0``). Snapshots not yet evaluated go into the checkpoint, so a
resumed run evaluates them too.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
from collections import deque
from typing import Protocol

import gymnasium as gym

from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.rollout import EpisodeStats, evaluation_env, run_episodes

__all__ = ["BackgroundEvaluator", "Evaluator", "InlineEvaluator"]

Snapshot = tuple[int, dict]    # (episodes trained, actor state dict)


class Evaluator(Protocol):
    def submit(self, episode: int, actor: dict) -> None:
        """Evaluate the actor ``actor`` (a state dict: copied) taken after ``episode`` episodes."""

    def results(self, wait: bool = False) -> list[tuple[int, dict, EpisodeStats]]:
        """The finished evaluations in submission order: (episode, actor, stats); with ``wait``
        all of them."""

    def pending(self) -> list[Snapshot]:
        """Snapshots submitted and not yet returned by :meth:`results`."""

    def close(self) -> None: ...


def _copy(actor: dict) -> dict:
    return {k: v.detach().clone() for k, v in actor.items()}


class InlineEvaluator:
    """Evaluates at once, in this process, in ``env``."""

    def __init__(self, config: AgentConfig, env: gym.Env, episodes: int, seed: int) -> None:
        import torch

        with torch.random.fork_rng():     # the training's torch RNG stays where it was
            self.agent = DDPG(config, seed=seed)
        self.env, self.episodes = env, episodes
        self._done: list[tuple[int, dict, EpisodeStats]] = []

    def submit(self, episode: int, actor: dict) -> None:
        actor = _copy(actor)
        self.agent.actor.load_state_dict(actor)
        self._done.append((episode, actor, run_episodes(self.agent, self.env, self.episodes)))

    def results(self, wait: bool = False) -> list[tuple[int, dict, EpisodeStats]]:
        done, self._done = self._done, []
        return done

    def pending(self) -> list[Snapshot]:
        return [(episode, actor) for episode, actor, _ in self._done]

    def close(self) -> None:
        pass


# --- the worker process ----------------------------------------------------------------------------

_worker: InlineEvaluator | None = None


def _start_worker(config: AgentConfig, episodes: int, seed: int) -> None:
    import torch

    global _worker
    torch.set_num_threads(1)   # one core for the evaluation; the training has the other
    _worker = InlineEvaluator(config, evaluation_env(config, seed=seed), episodes, seed)


def _evaluate(episode: int, actor: dict) -> EpisodeStats:
    assert _worker is not None
    _worker.submit(episode, actor)
    return _worker.results()[0][2]


class BackgroundEvaluator:
    """Evaluates in one spawned worker process, in the fast-mode evaluation environment."""

    def __init__(self, config: AgentConfig, episodes: int, seed: int) -> None:
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_start_worker,
            initargs=(config, episodes, seed))
        self._queue: deque[tuple[int, dict, concurrent.futures.Future]] = deque()

    def submit(self, episode: int, actor: dict) -> None:
        actor = _copy(actor)
        self._queue.append((episode, actor, self._pool.submit(_evaluate, episode, actor)))

    def results(self, wait: bool = False) -> list[tuple[int, dict, EpisodeStats]]:
        done = []
        while self._queue and (wait or self._queue[0][2].done()):
            episode, actor, future = self._queue.popleft()
            done.append((episode, actor, future.result()))
        return done

    def pending(self) -> list[Snapshot]:
        return [(episode, actor) for episode, actor, _ in self._queue]

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
