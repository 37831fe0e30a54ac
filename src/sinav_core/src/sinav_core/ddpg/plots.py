"""Training curves like the thesis' Figures 5.3-5.5, from a run's episodes.csv."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["moving_average", "plot_training"]


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` episodes (shorter at the start)."""
    values = np.asarray(values, dtype=float)
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    index = np.arange(1, len(values) + 1)
    start = np.maximum(index - window, 0)
    return (cumulative[index] - cumulative[start]) / (index - start)


def plot_training(run_dir: str | Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    path = run_dir / "episodes.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a `sinav train` run directory?")
    rows = list(csv.DictReader(path.open()))
    if not rows:
        raise ValueError(f"{path} has no episodes yet")
    episode = np.array([int(r["episode"]) for r in rows])
    column = {key: np.array([float(r[key]) for r in rows]) for key in ("reward", "mean_q", "collision", "goal")}
    outputs = []
    for key, label, name in (("reward", "accumulated reward", "reward.png"), ("mean_q", "mean Q", "q.png")):
        fig, ax = plt.subplots(figsize=(8, 4), dpi=110)
        ax.plot(episode, column[key], color="#bbbbbb", linewidth=0.6, label="per episode")
        ax.plot(episode, moving_average(column[key], 200), color="C0", label="moving average (200)")
        ax.plot(episode, moving_average(column[key], 40), color="C1", label="moving average (40)")
        ax.set_xlabel("episode")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        outputs.append(run_dir / name)
        fig.savefig(outputs[-1])
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4), dpi=110)
    ax.plot(episode, moving_average(column["collision"], 40), color="C3", label="collision ratio (40)")
    ax.plot(episode, moving_average(column["goal"], 40), color="C2", label="goal ratio (40)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("episode")
    ax.set_ylabel("ratio")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    outputs.append(run_dir / "ratios.png")
    fig.savefig(outputs[-1])
    plt.close(fig)
    return outputs
