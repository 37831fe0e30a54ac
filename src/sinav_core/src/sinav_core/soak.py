"""The soak: hours of simulated navigation in fast mode, watching the process's memory and the
time one simulator step takes, so that leaks and slow-downs show before a long run meets them.

The whole perception-and-planning stack runs as in a deployment: simulator, costmap, planner and
controller (:class:`~sinav_core.stack.NavStack`, whose default navigation runs the obstacle tracker
on every scan and gives way to the moving tracks), plus the pre-processing's clusters on every costmap. The worlds take turns, one episode each (a random start
by reset seed, a reachable goal, until the navigator finishes or ``episode_timeout``); every
``bad_input_every`` ticks one malformed input from :data:`BAD_INPUTS` goes to a library entry point
the ROS nodes call with message contents, which must reject it with its typed error (ValueError) and
carry on; a time jump resets the tracker, as the tracker node does.

Each ``window_minutes`` of simulated time gives one row: resident memory (RSS, from /proc), step
time (median and 95th percentile, wall milliseconds per tick including the tracker and the
clusters), episodes, goals reached and contacts. Growth is judged after a warm-up (the first
``warmup_fraction`` of the run: allocator pools, caches and the first worlds' lookup tables fill
up first).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sinav_core.costmap import Observation
from sinav_core.params import param
from sinav_core.planner import NavStatus
from sinav_core.costgrid import CostGrid
from sinav_core.preprocessing import ClusterParams, find_clusters
from sinav_core.resources import rss_mb
from sinav_core.stack import NavStack
from sinav_core.tracking import Detection, Tracker, scan_detections
from sinav_sim.reachability import sample_reachable_goal
from sinav_sim.seeding import soak_seed
from sinav_sim.simulator import Simulator

__all__ = ["BAD_INPUTS", "SoakConfig", "SoakResult", "run_soak", "write_soak"]


@dataclass(frozen=True)
class SoakConfig:
    hours: float = param(1.0, "simulated hours to run")
    worlds: tuple[str, ...] = param(("dynamic_1", "dynamic_2", "office_dynamic"),
                                    "worlds taking turns, one episode each")
    seed: int = param(0, "seed of the episodes' starts, goals and sensor noise")
    window_minutes: float = param(5.0, "simulated minutes per reported row (at most the whole run)")
    bad_input_every: int = param(50, "simulator ticks between two malformed inputs")
    episode_timeout: float = param(60.0, "simulated seconds before an episode is given up")
    warmup_fraction: float = param(0.1, "share of the run before memory growth is measured")

    def __post_init__(self) -> None:
        if not (self.hours > 0 and math.isfinite(self.hours)):
            raise ValueError(f"hours must be > 0, got {self.hours}")
        if not self.worlds:
            raise ValueError("worlds: give at least one world")
        if not self.window_minutes > 0:
            raise ValueError(f"window_minutes must be > 0, got {self.window_minutes}")
        if self.bad_input_every < 1:
            raise ValueError(f"bad_input_every must be >= 1, got {self.bad_input_every}")
        if not self.episode_timeout > 0:
            raise ValueError(f"episode_timeout must be > 0, got {self.episode_timeout}")
        if not 0 <= self.warmup_fraction < 1:
            raise ValueError(f"warmup_fraction must be in [0, 1), got {self.warmup_fraction}")


@dataclass
class _Soaked:
    """What the soak runs on: the stack of the current world and the nodes' other libraries."""

    stack: NavStack               # with its obstacle tracker on every scan (the default navigation's)
    clusters: ClusterParams
    clustered_update: int = -1    # the costmap update the clusters were last found on

    @property
    def tracker(self) -> Tracker:
        return self.stack.tracker


def _nan_scan(s: _Soaked) -> None:
    s.stack.costmap.update((0.0, 0.0), [Observation((math.nan, 0.0), 0.0, 0.01, np.ones(10), 0.05, 5.0)])


def _empty_scan(s: _Soaked) -> None:
    s.stack.costmap.update((0.0, 0.0), [Observation((0.0, 0.0), 0.0, 0.01, np.zeros(0), 0.05, 5.0)])


def _nan_goal(s: _Soaked) -> None:
    s.stack.navigator.set_goal(math.nan, 0.0, 0.0, now=s.stack.sim.time)


def _short_grid(s: _Soaked) -> None:
    CostGrid.from_occupancy([0] * 50, 10, 10, 0.025, (0.0, 0.0))


def _robot_off_grid(s: _Soaked) -> None:
    grid = s.stack.grid
    grid.require_inside((grid.origin[0] - 100.0, grid.origin[1]))


def _time_jump(s: _Soaked) -> None:
    """A detection now (so there is a track to contradict), then a scan from 10 s before."""
    now = s.stack.sim.time
    s.tracker.update(now, [Detection((100.0, 100.0), 0.2, 5)])
    s.tracker.update(now - 10.0, [])


def _nan_detection_scan(s: _Soaked) -> None:
    scan_detections((0.0, 0.0), math.nan, 0.01, np.ones(10))


#: Malformed inputs of the kinds the ROS nodes receive, each given to the library function that
#: node calls; each must raise ValueError (the nodes' guard drops and counts it).
BAD_INPUTS: dict[str, Callable[[_Soaked], None]] = {
    "scan with a NaN pose": _nan_scan,
    "scan with no ranges": _empty_scan,
    "goal with a NaN position": _nan_goal,
    "grid shorter than width x height": _short_grid,
    "robot outside the grid": _robot_off_grid,
    "tracker time moved backwards": _time_jump,
    "detections from a NaN angle": _nan_detection_scan,
}


@dataclass(frozen=True)
class SoakResult:
    summary: dict
    rows: list[dict]


def _window_row(sim_s: float, wall_s: float, step_s: list[float], counts: Counter) -> dict:
    return {"sim_minutes": round(sim_s / 60, 2), "wall_s": round(wall_s, 1), "rss_mb": round(rss_mb(), 2),
            "step_ms_median": round(float(np.median(step_s)) * 1000, 3),
            "step_ms_p95": round(float(np.percentile(step_s, 95)) * 1000, 3),
            **{k: counts[k] for k in ("episodes", "goals_reached", "episodes_with_contact", "bad_inputs")}}


def _growth_pct(rows: list[dict], warmup_fraction: float, key: str) -> tuple[float, float, float]:
    """(value after the warm-up, value at the end, growth in %) of a row column."""
    first = min(len(rows) - 1, math.ceil(warmup_fraction * len(rows)))
    begin, end = rows[first][key], rows[-1][key]
    return begin, end, round((end - begin) / begin * 100, 2)


def run_soak(config: SoakConfig, progress: bool = True) -> SoakResult:
    """Run the soak (see the module docstring); raises nothing for a rejected bad input, and records
    any other exception of the stack as an unexpected error (a bug)."""
    sims = {name: Simulator(name, seed=config.seed) for name in config.worlds}
    soaked = {name: _Soaked(NavStack(sim), ClusterParams()) for name, sim in sims.items()}
    total_s = config.hours * 3600
    window_s = min(config.window_minutes * 60, total_s)
    counts: Counter = Counter()
    unexpected: Counter[str] = Counter()
    accepted: Counter[str] = Counter()
    bad_names = list(BAD_INPUTS)
    rows: list[dict] = []
    step_s: list[float] = []
    sim_s, next_row, ticks, episode = 0.0, window_s, 0, 0
    started = time.perf_counter()
    rss_start = rss_mb()
    bar = tqdm(total=round(total_s / 60), desc="soak", unit="sim min", disable=not progress)
    while sim_s < total_s:
        name = config.worlds[episode % len(config.worlds)]
        s = soaked[name]
        sim, stack = s.stack.sim, s.stack
        start = sim.reset(seed=soak_seed(config.seed, episode))
        stack.reset_perception()
        goal = sample_reachable_goal(sim.world, start, sim.rng, min_distance=1.0)
        stack.navigator.set_goal(*stack.goal_in_odom(goal), now=sim.time)
        stack.replan()
        begin, contact = sim.time, False
        while (stack.navigator.status is NavStatus.ACTIVE and sim.time - begin < config.episode_timeout
               and sim_s < total_s):
            t0 = time.perf_counter()
            tick = stack.step()
            if stack.costmap_updates != s.clustered_update:
                s.clustered_update = stack.costmap_updates
                find_clusters(stack.grid, sim.odom_pose[:2], s.clusters)
            step_s.append(time.perf_counter() - t0)
            contact = contact or bool(tick.collisions)
            ticks += 1
            if ticks % config.bad_input_every == 0:
                kind = bad_names[(ticks // config.bad_input_every) % len(bad_names)]
                counts["bad_inputs"] += 1
                try:
                    BAD_INPUTS[kind](s)
                    accepted[kind] += 1
                except ValueError:
                    if kind == "tracker time moved backwards":
                        s.tracker.reset()
                except Exception as exc:   # noqa: BLE001 - a soak reports bugs instead of stopping at the first
                    unexpected[f"{kind}: {type(exc).__name__}: {exc}"] += 1
            sim_s += sim.config.dt
            if sim_s >= next_row:
                rows.append(_window_row(sim_s, time.perf_counter() - started, step_s, counts))
                step_s, next_row = [], next_row + window_s
                bar.update(round(sim_s / 60) - bar.n)
        if stack.navigator.status is NavStatus.ACTIVE:
            stack.navigator.cancel()
        counts["episodes"] += 1
        counts["goals_reached"] += stack.navigator.status is NavStatus.SUCCEEDED
        counts["episodes_with_contact"] += contact
        episode += 1
    bar.close()
    wall_s = time.perf_counter() - started
    if step_s:
        rows.append(_window_row(sim_s, wall_s, step_s, counts))
    rss_warm, rss_end, rss_growth = _growth_pct(rows, config.warmup_fraction, "rss_mb")
    step_warm, step_end, step_growth = _growth_pct(rows, config.warmup_fraction, "step_ms_median")
    summary = {
        "config": {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(config).items()},
        "sim_hours": round(sim_s / 3600, 4), "wall_s": round(wall_s, 1), "real_time_factor": round(sim_s / wall_s, 1),
        "episodes": counts["episodes"], "goals_reached": counts["goals_reached"],
        "episodes_with_contact": counts["episodes_with_contact"],
        "bad_inputs": counts["bad_inputs"], "bad_inputs_accepted": dict(accepted), "unexpected_errors": dict(unexpected),
        "rss_mb_start": round(rss_start, 2), "rss_mb_after_warmup": rss_warm, "rss_mb_end": rss_end,
        "rss_growth_pct": rss_growth, "step_ms_median_after_warmup": step_warm, "step_ms_median_end": step_end,
        "step_time_growth_pct": step_growth, "windows": len(rows),
    }
    return SoakResult(summary, rows)


def write_soak(result: SoakResult, out: Path) -> dict[str, str]:
    """soak.csv (one row per window), soak.json (the summary) and soak.png (memory and step time
    over simulated time) in ``out``, each written to a temporary name and renamed."""
    import csv
    import json

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "soak.csv", "json": out / "soak.json", "plot": out / "soak.png"}
    partial = {key: path.with_name(f".{path.name}.partial") for key, path in paths.items()}
    with partial["csv"].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(result.rows[0]))
        writer.writeheader()
        writer.writerows(result.rows)
    partial["json"].write_text(json.dumps(result.summary, indent=2) + "\n")
    minutes = [r["sim_minutes"] for r in result.rows]
    fig, (memory, step) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    memory.plot(minutes, [r["rss_mb"] for r in result.rows], marker=".")
    memory.set_ylabel("RSS [MiB]")
    step.plot(minutes, [r["step_ms_median"] for r in result.rows], marker=".", label="median")
    step.plot(minutes, [r["step_ms_p95"] for r in result.rows], marker=".", label="95th percentile")
    step.set_ylabel("step [ms wall]")
    step.set_xlabel("simulated minutes")
    step.legend()
    fig.suptitle(f"sinav soak: {result.summary['sim_hours']:g} simulated h, {result.summary['episodes']} episodes")
    fig.tight_layout()
    fig.savefig(partial["plot"], format="png", dpi=100)
    plt.close(fig)
    for key, path in paths.items():
        partial[key].replace(path)
    return {key: str(path) for key, path in paths.items()}
