"""Shared-intelligence speed on real costmaps: the five policy grids + fusion + argmax on the
160 x 160 window (fusion_ms), and a whole decision with the pre-processing and the RL actor
(decision_ms). The costmaps and poses come from a fast-mode run of the experiment."""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from sinav_core.ddpg.policy import SHIPPED_POLICY, load_agent
from sinav_core.si.experiment import run_si
from sinav_core.si.params import SIParams
from sinav_core.si.system import Command, RLProposal, SharedIntelligence, fuse_policies

__all__ = ["bench_fusion"]


def _median_ms(samples: list[float]) -> float:
    return round(1000.0 * float(np.median(samples)), 3)


def bench_fusion(policy: str | None = None, repeats: int = 5, seed: int = 0) -> dict:
    params = SIParams()
    policy = policy or str(SHIPPED_POLICY)
    rl = RLProposal(load_agent(policy))
    run = run_si("si+rl", seed, rl, params, snapshot_times=tuple(float(t) for t in range(2, 60, 2)))
    snapshots = run.snapshots
    fusion, decision = [], []
    si = SharedIntelligence(params, rl)
    for _ in range(repeats):
        for snap in snapshots:
            x, y, yaw = snap.pose
            user_point = (x + params.user_distance * math.cos(yaw + params.user_angle),
                          y + params.user_distance * math.sin(yaw + params.user_angle))
            start = time.perf_counter()
            fuse_policies(params, snap.grid, snap.pose, user_point, (x + 0.2, y + 0.1))
            fusion.append(time.perf_counter() - start)
            si.command(Command.LEFT, snap.time, snap.pose)
            start = time.perf_counter()
            si.decide(snap.grid, snap.pose, snap.time)
            decision.append(time.perf_counter() - start)
    rows, cols = snapshots[0].grid.p.shape
    return {"grid": f"{cols}x{rows}", "costmaps": len(snapshots), "repeats": repeats,
            "fusion_ms_median": _median_ms(fusion), "fusion_ms_p95": round(1000 * float(np.percentile(fusion, 95)), 3),
            "decision_ms_median": _median_ms(decision),
            "decision_ms_p95": round(1000 * float(np.percentile(decision, 95)), 3),
            "policy": str(policy), "torch_threads": torch.get_num_threads()}
