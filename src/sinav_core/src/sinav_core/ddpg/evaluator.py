"""The periodic noise-free evaluations of a training, on the side.

An evaluation is a pure function of the actor's weights (its episodes have fixed reset seeds), so
it can run in another process while training goes on: :class:`BackgroundEvaluator` sends each
snapshot to one worker process that evaluates them in
the order they were taken, in its own fast-mode environment; results come back in that order, and
equal those of :class:`InlineEvaluator`, which evaluates in the training process (the live ROS
environment, or ``eval_workers: 0``). Snapshots not yet evaluated go into the checkpoint, so a
resumed run evaluates them too.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import time
from collections import deque
from typing import NamedTuple, Protocol

import gymnasium as gym

from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.rollout import EpisodeStats, evaluation_env, run_episodes

__all__ = ["BackgroundEvaluator", "Evaluation", "Evaluator", "InlineEvaluator"]

Snapshot = tuple[int, dict]    # (episodes trained, actor state dict)


class Evaluation(NamedTuple):
    episode: int          # episodes trained before the snapshot
    actor: dict
    stats: EpisodeStats
    seconds: float        # wall time the evaluation took (where it ran)


class Evaluator(Protocol):
    def submit(self, episode: int, actor: dict) -> None:
        """Evaluate the actor ``actor`` (a state dict: copied) taken after ``episode`` episodes."""

    def results(self, wait: bool = False) -> list[Evaluation]:
        """The finished evaluations in submission order; with ``wait`` all of them."""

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
        self._done: list[Evaluation] = []

    def submit(self, episode: int, actor: dict) -> None:
        actor = _copy(actor)
        self.agent.actor.load_state_dict(actor)
        start = time.perf_counter()
        stats = run_episodes(self.agent, self.env, self.episodes)
        self._done.append(Evaluation(episode, actor, stats, time.perf_counter() - start))

    def results(self, wait: bool = False) -> list[Evaluation]:
        done, self._done = self._done, []
        return done

    def pending(self) -> list[Snapshot]:
        return [(e.episode, e.actor) for e in self._done]

    def close(self) -> None:
        pass


# --- the worker process ----------------------------------------------------------------------------

_worker: InlineEvaluator | None = None


def _start_worker(config: AgentConfig, episodes: int, seed: int) -> None:
    import torch

    global _worker
    torch.set_num_threads(1)   # one core for the evaluation; the training has the other
    _worker = InlineEvaluator(config, evaluation_env(config, seed=seed), episodes, seed)


def _evaluate(episode: int, actor: dict) -> tuple[EpisodeStats, float]:
    assert _worker is not None
    _worker.submit(episode, actor)
    evaluation = _worker.results()[0]
    return evaluation.stats, evaluation.seconds


class BackgroundEvaluator:
    """Evaluates in one worker process, in the fast-mode evaluation environment.

    The worker is forked at once, before the training starts its threads (learner, TensorBoard's
    writer): a fork copies only the thread that forks, so none of their locks can be held in the
    copy. (A spawned worker would instead re-run the main module of whatever script started the
    training, unless it is guarded by ``if __name__ == "__main__"``.)"""

    def __init__(self, config: AgentConfig, episodes: int, seed: int) -> None:
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("fork"), initializer=_start_worker,
            initargs=(config, episodes, seed))
        self._pool.submit(int).result()       # the fork happens here, now
        self._queue: deque[tuple[int, dict, concurrent.futures.Future]] = deque()

    def submit(self, episode: int, actor: dict) -> None:
        actor = _copy(actor)
        self._queue.append((episode, actor, self._pool.submit(_evaluate, episode, actor)))

    def results(self, wait: bool = False) -> list[Evaluation]:
        done = []
        while self._queue and (wait or self._queue[0][2].done()):
            episode, actor, future = self._queue.popleft()
            done.append(Evaluation(episode, actor, *future.result()))
        return done

    def pending(self) -> list[Snapshot]:
        return [(episode, actor) for episode, actor, _ in self._queue]

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
