"""Pictures of the shared intelligence: one decision's grids (thesis Fig. 4.2) and the runs'
trajectories (Fig. 5.10)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sinav_core.si.system import POLICY_NAMES

__all__ = ["grid_extent", "render_decision", "render_snapshot"]


def render_decision(out: str | Path, grids: Mapping[str, np.ndarray], extent: tuple[float, float, float, float],
                    pose: tuple[float, float, float], subgoal: tuple[float, float, float] | None,
                    intent: tuple[float, float] | None = None, occupancy: np.ndarray | None = None,
                    title: str = "") -> Path:
    """One row of panels: each policy grid, then the fused grid with the subgoal. ``extent`` is
    (xmin, xmax, ymin, ymax) of the grids in the frame of ``pose``; ``occupancy`` (probabilities)
    outlines the obstacles on every panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in (*POLICY_NAMES, "fused") if n in grids]
    fig, axes = plt.subplots(1, len(names), figsize=(2.6 * len(names), 3.0), dpi=110)
    for ax, name in zip(np.atleast_1d(axes), names):
        grid = np.asarray(grids[name], dtype=float)
        shown = grid / grid.max() if grid.max() > 0 else grid
        ax.imshow(shown, origin="lower", extent=extent, cmap="jet", vmin=0.0, vmax=1.0, interpolation="nearest")
        if occupancy is not None:
            rows, cols = occupancy.shape
            xs = extent[0] + (np.arange(cols) + 0.5) * (extent[1] - extent[0]) / cols   # cell centres
            ys = extent[2] + (np.arange(rows) + 0.5) * (extent[3] - extent[2]) / rows
            ax.contour(xs, ys, occupancy >= 1.0, levels=[0.5], colors="white", linewidths=0.6)
        ax.annotate("", xy=(pose[0] + 0.4 * math.cos(pose[2]), pose[1] + 0.4 * math.sin(pose[2])),
                    xytext=pose[:2], arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.5})
        if intent is not None and name == "user":
            ax.plot(*intent, marker="o", markerfacecolor="none", color="white", markersize=7)
        if subgoal is not None and name == "fused":
            ax.plot(subgoal[0], subgoal[1], marker="x", color="black", markersize=9, markeredgewidth=2)
        ax.set_title(name + ("" if grid.max() > grid.min() else " (uniform)"), fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def grid_extent(grid) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of a CostGrid, for imshow."""
    rows, cols = grid.shape
    return (grid.origin[0], grid.origin[0] + cols * grid.resolution,
            grid.origin[1], grid.origin[1] + rows * grid.resolution)


def render_snapshot(out: str | Path, snapshot, title: str = "") -> Path:
    """A :class:`sinav_core.si.experiment.Snapshot` as a decision picture."""
    decision = snapshot.decision
    return render_decision(out, decision.grids, grid_extent(snapshot.grid), snapshot.pose, decision.subgoal,
                           decision.intent, snapshot.grid.probabilities(), title or f"t = {snapshot.time:.1f} s")
