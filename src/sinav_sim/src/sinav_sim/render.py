"""Top-view pictures of a world: obstacles, moving obstacles' paths, regions, targets, a laser scan
from the robot's pose, and trajectories."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sinav_sim.robot import LaserParams, Pose2D, RobotParams
from sinav_sim.simulator import LaserScan
from sinav_sim.world import Box, Circle, World

__all__ = ["read_trajectory", "render_world"]


def read_trajectory(path: str | Path) -> np.ndarray:
    """An (N x 2) array of x, y from a CSV file with a header naming columns ``x`` and ``y``."""
    path = Path(path)
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None or not {"x", "y"} <= set(reader.fieldnames):
            raise ValueError(f"{path}: a trajectory CSV needs columns 'x' and 'y', found {reader.fieldnames}")
        rows = []
        for line, row in enumerate(reader, start=2):
            try:
                rows.append((float(row["x"]), float(row["y"])))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{path}, line {line}: x/y not numbers: {row}") from exc
    return np.array(rows).reshape(-1, 2)


def _draw_shape(ax, shape: Box | Circle, center, **style) -> None:
    from matplotlib.patches import Circle as CirclePatch, Polygon

    if isinstance(shape, Box):
        ax.add_patch(Polygon(shape.corners(center), closed=True, **style))
    else:
        ax.add_patch(CirclePatch(center, shape.radius, **style))


def render_world(world: World, out: str | Path, *, pose: Pose2D | None = None, scan: LaserScan | None = None,
                 trajectories: Sequence[tuple[str, np.ndarray]] = (), title: str | None = None,
                 goals: Sequence[tuple[float, float]] = ()) -> Path:
    """Write a PNG top view of ``world`` to ``out``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle as CirclePatch, Rectangle

    xmin, ymin, xmax, ymax = world.extent
    fig, ax = plt.subplots(figsize=(8, 8 * (ymax - ymin + 1) / (xmax - xmin + 1) + 0.6), dpi=110)
    for shape in (*world.boxes, *world.circles):
        _draw_shape(ax, shape, shape.center, facecolor="#6b6b6b", edgecolor="#303030", linewidth=0.8)
    for i, mover in enumerate(world.moving):
        path = np.array(mover.path + ((mover.path[0],) if mover.mode == "loop" else ()))
        ax.plot(path[:, 0], path[:, 1], "--", color="#d98c1f", linewidth=1.2, label="moving path" if i == 0 else None)
        ax.annotate("", xy=path[1], xytext=path[0], arrowprops={"arrowstyle": "->", "color": "#d98c1f"})
        _draw_shape(ax, mover.shape, mover.path[0], facecolor="#f2b45c", edgecolor="#a86210", alpha=0.9)
        for point in mover.path[1:]:
            _draw_shape(ax, mover.shape, point, facecolor="none", edgecolor="#d98c1f", linestyle=":", alpha=0.7)
    for region, color, label in ((world.start, "#2a9d3a", "start region"), (world.goal, "#2a5d9d", "goal region")):
        (cx, cy), (w, h) = region.center, region.size
        ax.add_patch(Rectangle((cx - w / 2, cy - h / 2), max(w, 0.05), max(h, 0.05), fill=False, edgecolor=color,
                               linestyle="--", linewidth=1.2, label=label))
    for i, (x, y) in enumerate(world.targets, start=1):
        ax.plot(x, y, marker="*", markersize=14, color="#c0392b", label="targets" if i == 1 else None)
        ax.annotate(str(i), (x, y), textcoords="offset points", xytext=(6, 6), fontsize=9, color="#c0392b")
    for i, (x, y) in enumerate(goals):
        ax.plot(x, y, marker="x", markersize=8, color="#2a5d9d", label="goals" if i == 0 else None)
    if pose is not None and scan is not None:
        laser_x = pose.x + LaserParams.mount_x * math.cos(pose.yaw)
        laser_y = pose.y + LaserParams.mount_x * math.sin(pose.yaw)
        angles = pose.yaw + scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
        hit = np.isfinite(scan.ranges)
        xs = laser_x + scan.ranges[hit] * np.cos(angles[hit])
        ys = laser_y + scan.ranges[hit] * np.sin(angles[hit])
        for x, y in zip(xs[::12], ys[::12]):
            ax.plot([laser_x, x], [laser_y, y], color="#e74c3c", linewidth=0.3, alpha=0.35)
        ax.plot(xs, ys, ".", color="#e74c3c", markersize=2, label="laser scan")
    for i, (label, points) in enumerate(trajectories):
        ax.plot(points[:, 0], points[:, 1], "-", linewidth=1.6, label=label, color=f"C{i}")
        ax.plot(points[-1, 0], points[-1, 1], "o", color=f"C{i}", markersize=4)
    if pose is not None:
        ax.add_patch(CirclePatch((pose.x, pose.y), RobotParams.radius, facecolor="#3498db", edgecolor="#1b4f72",
                                 alpha=0.8, label="robot"))
        ax.annotate("", xy=(pose.x + 0.45 * math.cos(pose.yaw), pose.y + 0.45 * math.sin(pose.yaw)),
                    xytext=(pose.x, pose.y), arrowprops={"arrowstyle": "->", "color": "#1b4f72", "lw": 1.5})
    ax.set_xlim(xmin - 0.3, xmax + 0.3)
    ax.set_ylim(ymin - 0.3, ymax + 0.3)
    ax.set_aspect("equal")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{world.name}" + (f" — {world.description[:70]}" if world.description else ""), fontsize=9)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out

