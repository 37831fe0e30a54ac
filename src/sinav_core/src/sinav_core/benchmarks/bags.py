"""Offline-training speed (``sinav bench bags``): reading DDPG episode bags into transitions, and
offline gradient updates.

- ``read_mb_per_s``: bag bytes per wall second of :func:`sinav_core.bags.transitions.load_transitions`
  (open, index, read the needed topics' chunks, deserialize, build transitions); target >= 50 MB/s;
- ``transitions_per_s``: transitions built per wall second of the same pass;
- ``updates_per_s``: TD3+BC updates per second of the offline config on those transitions;
- ``write_mb_per_s``: for the bags it recorded itself, bytes per wall second of the recording
  episodes (simulation included, so a lower bound of the recorder's own speed).

Without ``bags`` it records ``episodes`` noisy-planner episodes of the office into a temporary
directory first (the files are then in the page cache: warm-cache figures; read a set larger than
memory, or drop the caches, for cold-disk ones).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from sinav_core.bags.transitions import bag_files, load_transitions
from sinav_core.benchmarks.ddpg import updates_per_second
from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.collect import collect
from sinav_core.ddpg.config import load_config
from sinav_core.ddpg.offline import buffer_of, offline_config

__all__ = ["bench_bags"]


def bench_bags(bags: list[str] | None = None, episodes: int = 20, config_name: str = "sinav_offline",
               updates: int = 300, seed: int = 0, repeats: int = 3) -> dict:
    config = load_config(config_name)
    with tempfile.TemporaryDirectory(prefix="sinav_bench_bags_") as tmp:
        result: dict = {}
        if not bags:
            stats = collect(config, Path(tmp) / "bags", episodes, "planner", noise=0.25, seed=seed, progress=False)
            bags = [str(Path(tmp) / "bags")]
            result["write_mb_per_s"] = round(stats.bytes / stats.wall_time / 1e6, 1)
        files = bag_files(bags)
        size = sum(f.stat().st_size for f in files)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            transitions, report = load_transitions(files, config)
            times.append(time.perf_counter() - start)
        best = min(times)
    config = offline_config(config, "td3bc")
    agent = DDPG(config, seed=seed)
    agent.set_state_normalization(transitions.states.mean(0), transitions.states.std(0) + 1e-3)
    buffer = buffer_of(transitions, seed)
    updates_per_s = updates_per_second({"td3bc": agent}, buffer, config.batch_size, updates)["td3bc"]
    return {"bags": len(files), "bags_used": len(report.used), "mb": round(size / 1e6, 1),
            "transitions": len(transitions), "read_mb_per_s": round(size / best / 1e6, 1),
            "read_mb_per_s_median": round(size / float(np.median(times)) / 1e6, 1),
            "transitions_per_s": round(len(transitions) / best, 1), **result,
            "config": config.name, "algorithm": "td3bc", "batch_size": config.batch_size,
            "updates_per_s": round(updates_per_s, 1), "torch_threads": torch.get_num_threads()}
