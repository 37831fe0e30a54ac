"""Simulator speed: real-time factor with physics only and with the laser and sonars at their rates."""

from __future__ import annotations

import math
import time
from dataclasses import replace

from sinav_sim.robot import SimConfig
from sinav_sim.simulator import Simulator
from sinav_sim.world import load_world

__all__ = ["bench_sim"]


def _wander(sim: Simulator, sim_seconds: float) -> tuple[int, float]:
    """Drive a fixed, deterministic weaving pattern; returns (ticks, wall seconds)."""
    ticks = round(sim_seconds / sim.config.dt)
    start = time.perf_counter()
    for i in range(ticks):
        t = i * sim.config.dt
        sim.set_command(0.5 if (t % 8.0) < 6.0 else -0.2, 1.2 * math.sin(t / 2.0))
        sim.step()
    return ticks, time.perf_counter() - start


def bench_sim(worlds: tuple[str, ...] = ("office", "dynamic_1"), sim_seconds: float = 60.0, seed: int = 0) -> dict:
    """Real-time factors per world and their minimum over the worlds (the figure the target is about)."""
    results: dict[str, dict] = {}
    for name in worlds:
        world = load_world(name)
        entry: dict[str, float | int] = {}
        for key, sensors in (("rtf_physics", False), ("rtf_sensors", True)):
            sim = Simulator(world, replace(SimConfig(), sensors=sensors), seed=seed)
            ticks, wall = _wander(sim, sim_seconds)
            entry[key] = round(ticks * sim.config.dt / wall, 1)
            entry[f"steps_{key.split('_')[1]}"] = ticks
            entry["collisions"] = len(sim.collisions)
        results[name] = entry
    return {
        "rtf_physics": min(r["rtf_physics"] for r in results.values()),
        "rtf_sensors": min(r["rtf_sensors"] for r in results.values()),
        "steps": sum(r["steps_physics"] + r["steps_sensors"] for r in results.values()),
        "sim_seconds_per_run": sim_seconds,
        "dt": SimConfig().dt,
        "worlds": results,
    }
