"""The thesis' metrics, defined once (docs/evaluation.md):

- GA  (goal achievement)  = trials whose goal was reached / trials            [%]
  (also over feasible goals only: test goals may lie on obstacles on purpose)
- SA  (safety)            = trials without collision / trials                 [%]
- APL (average path length) = mean length of the robot's path per trial       [m]
- MD  (mean distance)     = mean over trials of the mean distance between the robot's footprint and
                            the nearest obstacle along its path (simulator ground truth) [m]
- AT  (average time)      = mean time of the trials that reached their goal   [s]
Summary (Table 5.8): the mean over worlds weighted 1 for static and 1.5 for dynamic worlds.
A rate over a few dozen trials is uncertain by several points: :func:`wilson_interval` gives its
95 % interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sinav_sim.se2 import path_length

__all__ = ["STATIC_WEIGHT", "DYNAMIC_WEIGHT", "TrialRecord", "WorldMetrics", "paired", "sign_test",
           "weighted_summary", "wilson_interval", "won_and_lost", "world_metrics"]

STATIC_WEIGHT = 1.0
DYNAMIC_WEIGHT = 1.5


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (Wilson 1927), by default at 95 %: unlike the
    normal approximation it stays within [0, 1] and is not empty at 0 or ``trials`` successes
    (59 of 60 goals: 0.911-0.997)."""
    if trials <= 0 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials > 0, got {successes} of {trials}")
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z / (1 + z * z / trials) * math.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def sign_test(better: int, worse: int) -> float:
    """The exact two-sided sign test (McNemar's test, exact) of ``better`` against ``worse``: the
    trials where two agents or two versions of the code, run on the same trials, differ. It is the
    chance of a split at least this uneven if neither were better (5 against 0: 0.06)."""
    n = better + worse
    tail = sum(math.comb(n, k) for k in range(min(better, worse) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


@dataclass(frozen=True)
class TrialRecord:
    world: str
    trial: int
    goal: tuple[float, float]
    feasible: bool                 # reachable by ground truth (footprint clear of static obstacles)
    reached: bool
    collided: bool
    duration: float                # [s] simulated
    trajectory: np.ndarray         # (N, 2) ground-truth x, y
    clearance: np.ndarray          # (N,) footprint-to-obstacle distance at each trajectory point [m]

    @property
    def path_length(self) -> float:
        return path_length(np.asarray(self.trajectory, dtype=float).reshape(-1, 2))


@dataclass(frozen=True)
class WorldMetrics:
    world: str
    trials: int
    ga: float                      # [%]
    ga_feasible: float | None      # [%] over feasible goals (None if there were none)
    sa: float                      # [%]
    apl: float                     # [m]
    md: float                      # [m]
    at: float | None               # [s] (None if no goal was reached)
    infeasible_goals: int
    # 95 % Wilson intervals of GA and SA [%] (25 trials at 84 %: 65-94)
    ga_ci95_low: float
    ga_ci95_high: float
    sa_ci95_low: float
    sa_ci95_high: float


def world_metrics(records: Sequence[TrialRecord]) -> WorldMetrics:
    if not records:
        raise ValueError("world_metrics needs at least one trial")
    worlds = {r.world for r in records}
    if len(worlds) != 1:
        raise ValueError(f"records of one world expected, got {sorted(worlds)}")
    feasible = [r for r in records if r.feasible]
    reached = [r for r in records if r.reached]
    safe = sum(not r.collided for r in records)
    ga_low, ga_high = wilson_interval(len(reached), len(records))
    sa_low, sa_high = wilson_interval(safe, len(records))
    return WorldMetrics(
        world=records[0].world, trials=len(records),
        ga=100.0 * len(reached) / len(records),
        ga_feasible=100.0 * sum(r.reached for r in feasible) / len(feasible) if feasible else None,
        sa=100.0 * safe / len(records),
        apl=float(np.mean([r.path_length for r in records])),
        md=float(np.mean([np.mean(r.clearance) for r in records if len(r.clearance)] or [0.0])),
        at=float(np.mean([r.duration for r in reached])) if reached else None,
        infeasible_goals=len(records) - len(feasible),
        ga_ci95_low=100.0 * ga_low, ga_ci95_high=100.0 * ga_high,
        sa_ci95_low=100.0 * sa_low, sa_ci95_high=100.0 * sa_high)


def weighted_summary(per_world: Sequence[WorldMetrics], dynamic: Sequence[str]) -> dict[str, float | None]:
    """Table 5.8: each metric's mean over worlds, weight 1.5 for the worlds in ``dynamic``, else 1.
    AT averages only the worlds where some goal was reached."""
    weights = np.array([DYNAMIC_WEIGHT if m.world in dynamic else STATIC_WEIGHT for m in per_world])
    summary: dict[str, float | None] = {}
    for key in ("ga", "sa", "apl", "md", "at", "ga_feasible"):
        values = np.array([np.nan if getattr(m, key) is None else getattr(m, key) for m in per_world], dtype=float)
        known = ~np.isnan(values)
        summary[key] = float(np.average(values[known], weights=weights[known])) if known.any() else None
    return summary


def won_and_lost(first: Sequence[bool], second: Sequence[bool], ids: Sequence[int]) -> dict:
    """Of trials ``ids`` where ``first`` and ``second`` say whether each run did well: those where
    the second did better and worse, and the sign test's p-value of that split."""
    better = [i for i, a, b in zip(ids, first, second) if b and not a]
    worse = [i for i, a, b in zip(ids, first, second) if a and not b]
    return {"better": better, "worse": worse, "p_value": sign_test(len(better), len(worse))}


def paired(first: Sequence[TrialRecord], second: Sequence[TrialRecord]) -> dict[str, dict]:
    """Two agents' records of the same trials (one world, in the same order), trial by trial: for
    GA (goal reached) and SA (no collision), the trials (their ``trial`` numbers) where ``second``
    did better and worse than ``first``, and the sign test's p-value of that split."""
    if [(r.world, r.trial) for r in first] != [(r.world, r.trial) for r in second]:
        raise ValueError("paired records must be of the same trials, in the same order")
    ids = [r.trial for r in first]
    return {metric: won_and_lost([good(r) for r in first], [good(r) for r in second], ids)
            for metric, good in (("ga", lambda r: r.reached), ("sa", lambda r: not r.collided))}
