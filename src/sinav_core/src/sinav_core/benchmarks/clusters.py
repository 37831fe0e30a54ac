"""The thesis' clustering pilot (§5.1) redone: 18 costmaps from the simulator, thresholds 0.30 and
0.95, DBSCAN vs Mean Shift vs BIRCH, closest point vs alpha shape — execution time and quality
against the simulator's ground truth.

Dataset: 3 costmaps in each of office, static_1..3, dynamic_1..2, each taken after the robot was
placed at a reachable pose (seeded) and turned a full circle in place, so its laser saw all around.
It is stored in ``bags/pilot_costmaps.npz`` (made by :func:`make_dataset`, deterministic).

Quality, per map, against ground truth (the object that owns each thresholded cell, i.e. the
nearest real obstacle surface within the inflation radius):
- ``objects``: real obstacles with at least 5 thresholded cells;
- ``merged``: objects that share their main cluster with another object;
- ``split``: extra clusters beyond one per object;
- ``closest_error_m``: mean over objects of |distance to the object's nearest thresholded cell -
  distance reported for the cluster holding most of its cells| (0 = the state sees every object at
  its true distance).
"""

from __future__ import annotations

import csv
import itertools
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sinav_core.costgrid import CostGrid
from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.preprocessing import ClusterParams, build_state
from sinav_core.preprocessing.clusters import ALGORITHMS, BOUNDARIES, describe_clusters, label_cells
from sinav_sim.geometry import Scene
from sinav_sim.se2 import compose
from sinav_sim.seeding import pilot_map_seed
from sinav_sim.world import load_world

__all__ = ["DATASET", "make_dataset", "load_dataset", "bench_clusters", "bench_preprocess", "quality",
           "sklearn_subclusters"]

DATASET = WORKSPACE_ROOT / "bags" / "pilot_costmaps.npz"
PILOT_WORLDS = ("office", "static_1", "static_2", "static_3", "dynamic_1", "dynamic_2")
THRESHOLDS = (0.30, 0.95)


def make_dataset(path: Path = DATASET, seed: int = 0, per_world: int = 3) -> Path:
    """Drive the fast-mode stack to 18 places and save their costmaps (and how to score them)."""
    from sinav_core.stack import NavStack
    from sinav_sim.reachability import ReachabilityMap
    from sinav_sim.simulator import Simulator, SimulatorError

    grids, origins, robots, odom_origins, times, names = [], [], [], [], [], []
    for w, name in enumerate(PILOT_WORLDS):
        sim = Simulator(name, seed=seed)
        stack = NavStack(sim)
        for k in range(per_world):
            start = sim.reset(seed=pilot_map_seed(seed, w, k))
            reach = ReachabilityMap(sim.world, start[:2], half_width=1.5)
            for _ in range(100):   # reachability knows static obstacles only; moving ones may stand there
                try:
                    sim.teleport(reach.sample_goal(start[:2], sim.world.goal, sim.rng, min_distance=0.0))
                    break
                except SimulatorError:
                    continue
            stack.reset_perception()
            for _ in range(170):            # ~3.4 s turning in place: a full look around
                sim.set_command(0.0, 2.0)
                stack.step()
            sim.set_command(0.0, 0.0)
            stack.update_costmap()
            grids.append(stack.grid.occupancy())
            origins.append(stack.grid.origin)
            robots.append(tuple(sim.odom_pose))
            odom_origins.append(tuple(sim.odom_origin))
            times.append(sim.time)
            names.append(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, occupancy=np.array(grids, dtype=np.int8), origin=np.array(origins),
                        robot=np.array(robots), odom_origin=np.array(odom_origins), time=np.array(times),
                        world=np.array(names), resolution=np.array(0.025))
    return path


def load_dataset(path: Path = DATASET) -> list[dict]:
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path} missing: make it with `sinav bench clusters --make-dataset`")
    data = np.load(path)
    maps = []
    for i in range(len(data["world"])):
        occupancy = data["occupancy"][i]
        grid = CostGrid.from_occupancy(occupancy.ravel(), occupancy.shape[1], occupancy.shape[0],
                                       float(data["resolution"]), tuple(data["origin"][i]))
        maps.append({"grid": grid, "robot": tuple(data["robot"][i][:2]), "odom_origin": tuple(data["odom_origin"][i]),
                     "time": float(data["time"][i]), "world": str(data["world"][i])})
    return maps


def _ground_truth(entry: dict, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's ground-truth owner (-1: no obstacle within 0.6 m) and distance from the robot."""
    in_map = np.stack(compose(entry["odom_origin"], (cells[:, 0], cells[:, 1], 0.0))[:2], axis=1)
    scene = Scene(load_world(entry["world"]))
    scene.set_time(entry["time"])
    clearance, owner = scene.clearance(in_map)
    distance = np.hypot(cells[:, 0] - entry["robot"][0], cells[:, 1] - entry["robot"][1])
    return np.where(clearance <= 0.6, owner, -1), distance


Labeller = Callable[[CostGrid, ClusterParams], tuple[np.ndarray, np.ndarray]]   # label_cells' signature


def sklearn_subclusters(points: np.ndarray, threshold: float) -> np.ndarray:
    """scikit-learn's BIRCH subclusters, the reference the pipeline's own implementation follows."""
    from sklearn.cluster import Birch

    return Birch(threshold=threshold, n_clusters=None, compute_labels=False).fit(points).subcluster_centers_


def _sklearn_pipeline(grid: CostGrid, params: ClusterParams) -> tuple[np.ndarray, np.ndarray]:
    return label_cells(grid, params, subclusters=sklearn_subclusters)


def _naive_birch(grid: CostGrid, params: ClusterParams) -> tuple[np.ndarray, np.ndarray]:
    """Plain sklearn on every occupied cell: BIRCH whose subclusters single linkage merges."""
    from sklearn.cluster import AgglomerativeClustering, Birch

    rows, cols = np.nonzero(grid.at_least(params.threshold, params.unknown_probability))
    cells = np.stack(grid.cell_to_world(cols, rows), axis=1)
    if len(cells) < 2:
        return cells, np.zeros(len(cells), dtype=int)
    merge = AgglomerativeClustering(n_clusters=None, linkage="single", distance_threshold=params.merge_distance)
    birch = Birch(threshold=params.birch_threshold, n_clusters=merge)
    try:
        labels = birch.fit_predict(cells)
    except ValueError:   # a single subcluster: nothing to merge
        labels = np.zeros(len(cells), dtype=int)
    return cells, np.unique(labels, return_inverse=True)[1].ravel()


def _clusters(entry: dict, params: ClusterParams, labeller: Labeller):
    cells, labels = labeller(entry["grid"], params)
    if labels.size == 0:
        return []
    return sorted(describe_clusters(cells, labels, entry["robot"], params), key=lambda c: c.distance)


def quality(entry: dict, params: ClusterParams, labeller: Labeller = label_cells) -> dict:
    """Ground-truth quality of one clustering (see the module docstring)."""
    cells, labels = labeller(entry["grid"], params)
    if labels.size == 0:
        return {"objects": 0, "merged": 0, "split": 0, "closest_error_m": 0.0}
    clusters = describe_clusters(cells, labels, entry["robot"], params)
    owner, distance = _ground_truth(entry, cells)
    objects = [o for o in np.unique(owner[owner >= 0]) if np.sum(owner == o) >= 5]
    main_cluster = {o: int(np.bincount(labels[owner == o]).argmax()) for o in objects}
    holders = np.bincount(list(main_cluster.values()), minlength=len(clusters))
    errors = [abs(distance[owner == o].min() - clusters[main_cluster[o]].distance) for o in objects]
    return {"objects": len(objects), "merged": int(sum(holders[main_cluster[o]] > 1 for o in objects)),
            "split": max(0, len(clusters) - len(objects)),
            "closest_error_m": float(np.mean(errors)) if errors else 0.0}


def _time_runs(maps: list[dict], params: ClusterParams, repeats: int, with_state: bool = False,
               labeller: Labeller = label_cells):
    times, results = [], []
    for entry in maps:
        for r in range(repeats):
            start = time.perf_counter()
            clusters = _clusters(entry, params, labeller)
            if with_state:
                build_state(entry["robot"], (entry["robot"][0] + 1.0, entry["robot"][1]), clusters, size=14)
            times.append(time.perf_counter() - start)
            if r == 0:
                results.append(clusters)
    return np.array(times), results


def _summary(maps, params, repeats, with_state=False, labeller: Labeller = label_cells) -> dict:
    times, results = _time_runs(maps, params, repeats, with_state, labeller)
    scores = [quality(entry, params, labeller) for entry in maps]
    return {
        "median_ms": round(float(np.median(times)) * 1000, 3),
        "p95_ms": round(float(np.percentile(times, 95)) * 1000, 3),
        "clusters_mean": round(float(np.mean([len(r) for r in results])), 2),
        "objects_mean": round(float(np.mean([s["objects"] for s in scores])), 2),
        "merged_mean": round(float(np.mean([s["merged"] for s in scores])), 2),
        "split_mean": round(float(np.mean([s["split"] for s in scores])), 2),
        "closest_error_m": round(float(np.mean([s["closest_error_m"] for s in scores])), 4),
    }


def _plot_times(rows: list[dict], threshold: float, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    subset = [r for r in rows if r["threshold"] == threshold]
    labels = [f"{r['algorithm']}\n{r['boundary'].replace('_', ' ')}" for r in subset]
    fig, ax = plt.subplots(figsize=(8, 4), dpi=110)
    ax.bar(labels, [r["median_ms"] for r in subset], color=[f"C{ALGORITHMS.index(r['algorithm'])}" for r in subset],
           yerr=[[0] * len(subset), [r["p95_ms"] - r["median_ms"] for r in subset]], capsize=3)
    ax.set_ylabel("execution time per costmap [ms] (median, bar to p95)")
    ax.set_title(f"Clustering + closest point, threshold {threshold:.2f}, 18 costmaps (cf. thesis Fig. 5.1/5.2)")
    ax.set_yscale("log")
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    path = out / f"time_threshold_{int(round(threshold * 100)):03d}.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def _plot_clusters(entry: dict, params: ClusterParams, out: Path, name: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = entry["grid"]
    cells, label = label_cells(grid, params)
    clusters = describe_clusters(cells, label, entry["robot"], params)
    to_cell = lambda xy: ((np.asarray(xy)[..., 0] - grid.origin[0]) / grid.resolution - 0.5,
                          (np.asarray(xy)[..., 1] - grid.origin[1]) / grid.resolution - 0.5)
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    ax.imshow(grid.probabilities(), origin="lower", cmap="viridis", alpha=0.35)
    cx, cy = to_cell(cells)
    ax.scatter(cx, cy, c=label, cmap="tab20", s=2)
    for c in clusters:
        px, py = to_cell(c.closest_point)
        ax.plot(px, py, "o", color="#8e44ad", markersize=6, markeredgecolor="white")
        mx, my = to_cell(c.centroid)
        ax.plot(mx, my, "k+", markersize=7)
    rx, ry = to_cell(entry["robot"])
    ax.plot(rx, ry, "ko", markersize=6)
    ax.set_title(f"{params.algorithm}, threshold {params.threshold:.2f}: {len(clusters)} clusters "
                 f"({entry['world']})\npurple: closest point, +: centroid, black: robot", fontsize=9)
    ax.set_xlabel("cell x")
    ax.set_ylabel("cell y")
    fig.tight_layout()
    path = out / name
    fig.savefig(path)
    plt.close(fig)
    return path


def bench_clusters(out: Path, repeats: int = 3, progress: bool = True) -> dict:
    maps = load_dataset()
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    combos = list(itertools.product(THRESHOLDS, ALGORITHMS, BOUNDARIES))
    for threshold, algorithm, boundary in tqdm(combos, desc="bench clusters", disable=not progress):
        params = ClusterParams(algorithm=algorithm, threshold=threshold, boundary=boundary)
        rows.append({"threshold": threshold, "algorithm": algorithm, "boundary": boundary,
                     **_summary(maps, params, repeats)})
    fields = list(rows[0])
    with (out / "clusters.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    (out / "clusters.json").write_text(json.dumps(rows, indent=2))
    lines = ["| " + " | ".join(fields) + " |", "|" + "---|" * len(fields)]
    lines += ["| " + " | ".join(str(r[f]) for f in fields) + " |" for r in rows]
    (out / "clusters.md").write_text("\n".join(lines) + "\n")
    pictures = [str(_plot_times(rows, t, out)) for t in THRESHOLDS]
    example = maps[9]   # static_3: the robot surrounded
    pictures.append(str(_plot_clusters(example, ClusterParams(algorithm="birch"), out, "clusters_birch.png")))
    pictures.append(str(_plot_clusters(example, ClusterParams(algorithm="meanshift"), out, "clusters_meanshift.png")))
    return {"maps": len(maps), "repeats": repeats, "rows": rows, "table": str(out / "clusters.md"), "pictures": pictures}


QUALITY_FIELDS = ("clusters_mean", "merged_mean", "split_mean", "closest_error_m")


def bench_preprocess(repeats: int = 5) -> dict:
    """The default pipeline (0.30 -> BIRCH on pooled cells -> closest points -> 14-state), timed in
    alternating rounds beside the same pipeline with sklearn's BIRCH (``sklearn_birch_*``), and
    plain sklearn BIRCH + single linkage on every occupied cell (``naive_birch_*``)."""
    maps = load_dataset()
    default = ClusterParams()
    own, reference = [], []
    for _ in range(repeats):   # alternating: the machine's speed drifts
        own.append(_time_runs(maps, default, 1, with_state=True)[0])
        reference.append(_time_runs(maps, default, 1, with_state=True, labeller=_sklearn_pipeline)[0])
    fast = _summary(maps, default, 1, with_state=True)
    with_sklearn = _summary(maps, default, 1, with_state=True, labeller=_sklearn_pipeline)
    plain = _summary(maps, default, max(1, repeats // 2), with_state=True, labeller=_naive_birch)
    median_ms, sklearn_ms = (round(float(np.median(np.concatenate(t))) * 1000, 3) for t in (own, reference))
    return {"median_ms": median_ms, "p95_ms": round(float(np.percentile(np.concatenate(own), 95)) * 1000, 3),
            "sklearn_birch_median_ms": sklearn_ms, "speedup_vs_sklearn_birch": round(sklearn_ms / median_ms, 2),
            "naive_birch_median_ms": plain["median_ms"], "naive_birch_p95_ms": plain["p95_ms"], "maps": len(maps),
            "quality": {"default": {k: fast[k] for k in QUALITY_FIELDS},
                        "sklearn_birch": {k: with_sklearn[k] for k in QUALITY_FIELDS},
                        "naive_birch": {k: plain[k] for k in QUALITY_FIELDS}}}
