"""Every seed sinav derives from a user's ``--seed``, one named function per stream.

A run's seed fans out into reset seeds: training episodes, the noise-free evaluation episodes that
select the best actor, held-out evaluation episodes, the trials of the evaluation grid and the
benchmarks' trials. Each stream is one function here, so no two places derive the same stream
differently and the streams that must not overlap are checked together (test_seeding.py).

The formulas are plain integer arithmetic and are kept exactly as they are: the shipped policy,
the training logs and the evaluation tables in docs/ were produced with these seeds, and a re-run
reproduces them only if the seeds stay the same. A new stream should derive its seed with
:class:`numpy.random.SeedSequence` (e.g. ``SeedSequence([seed, stream, index])``) instead of
inventing another formula.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BENCHMARK_WORLDS", "SELECTION_SEED_BASE", "benchmark_world_index", "episode_seed", "evaluation_env_seed", "far_trip_seed", "held_out_seed",
           "nav_benchmark_seed", "noise_seed", "physics_seed", "pilot_map_seed", "run_seed", "selection_seed", "soak_seed", "trial_seed"]

#: SeedSequence stream numbers of the streams derived that way (one per stream).
_SOAK_STREAM = 1
_FAR_TRIP_STREAM = 2
_PHYSICS_STREAM = 3

#: The test worlds in the order of a full ``sinav bench nav`` run, whose trials' seeds they number.
BENCHMARK_WORLDS = ("static_1", "static_2", "static_3", "dynamic_1", "dynamic_2")

#: First reset seed of the selection episodes: training episode seeds stay below it for any
#: ``--seed`` under ~1000, so training never sees an evaluation episode.
SELECTION_SEED_BASE = 2**30


def episode_seed(seed: int, episode: int) -> int:
    """Reset seed of training episode ``episode`` of a run with ``seed`` (a function of both, so a
    resumed run replays exactly the episodes an uninterrupted one would have)."""
    return seed * 1_000_003 + episode


def noise_seed(seed: int) -> int:
    """Seed of the exploration noise of an agent seeded ``seed`` (its networks take ``seed`` itself)."""
    return seed + 1


def evaluation_env_seed(seed: int) -> int:
    """Simulator seed of a training run's evaluation environment (its episodes' resets come from
    :func:`selection_seed`): another instance than the training's, so training is unaffected."""
    return seed + 1


def run_seed(seed: int, run: int) -> int:
    """Seed of run ``run`` (from 0) of every system in the shared-intelligence experiment, the
    ``--goal-driven`` demo's restart after goal ``run`` and the ``sinav bench ddpg`` episodes: the
    same start, sensor noise and user draws for every system compared."""
    return seed + run


def selection_seed(episode: int) -> int:
    """Reset seed of evaluation episode ``episode`` of the best-actor selection during training:
    the same for every run and every evaluation, so their scores compare."""
    return SELECTION_SEED_BASE + episode


def held_out_seed(seed: int, episode: int) -> int:
    """Reset seed of held-out evaluation episode ``episode`` (``sinav eval-policy --seed``): apart
    from the selection episodes (fewer than 100 003 of them) and from other held-out seeds."""
    return SELECTION_SEED_BASE + (seed + 1) * 100_003 + episode


def trial_seed(seed: int, world: str, trial: int) -> int:
    """Seed of trial ``trial`` in ``world`` of the evaluation grid (``sinav evaluate --seed``): the
    start pose, goal and sensor noise of the trial, the same for every agent."""
    return (seed * 1_000_003 + sum(map(ord, world)) * 7919 + trial) % 2**31


def benchmark_world_index(world: str) -> int:
    """The number of ``world`` in the benchmarks' seeds: a function of its name alone, so a world's
    trials are the same whichever other worlds a run includes (``--worlds dynamic_2`` runs the
    trials of a full run's dynamic_2). A test world keeps its place in :data:`BENCHMARK_WORLDS`;
    any other world gets a number from 5 to 94 from its name."""
    if world in BENCHMARK_WORLDS:
        return BENCHMARK_WORLDS.index(world)
    return len(BENCHMARK_WORLDS) + sum(map(ord, world)) % 90


def nav_benchmark_seed(seed: int, world: str, trial: int) -> int:
    """Reset seed of trial ``trial`` in ``world`` of ``sinav bench nav``."""
    return seed * 100_000 + benchmark_world_index(world) * 1000 + trial


def pilot_map_seed(seed: int, world_index: int, index: int) -> int:
    """Reset seed of the ``index``-th costmap in the ``world_index``-th world of the clustering
    pilot dataset (``sinav bench clusters --make-dataset``)."""
    return seed * 1000 + world_index * 10 + index


def soak_seed(seed: int, episode: int) -> int:
    """Reset seed of episode ``episode`` of ``sinav soak --seed``."""
    return int(np.random.SeedSequence([seed, _SOAK_STREAM, episode]).generate_state(1)[0])


def far_trip_seed(seed: int, world: str, trial: int) -> int:
    """Seed of far trip ``trial`` (start, goal, sensor noise) in ``world`` of ``sinav bench nav
    --far-trials`` and ``sinav bench nav-ros``: the same trips in fast mode and through ROS."""
    stream = [seed, _FAR_TRIP_STREAM, benchmark_world_index(world), trial]
    return int(np.random.SeedSequence(stream).generate_state(1)[0]) % 2**31


def physics_seed(seed: int) -> int:
    """Start of the simulator's own stream for ODE's constraint shuffling after ``reset(seed)`` (a
    32-bit state of ODE's dRand)."""
    return int(np.random.SeedSequence([seed, _PHYSICS_STREAM]).generate_state(1)[0])
