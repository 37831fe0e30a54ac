"""Many runs of the shared-intelligence experiment: systems x user accuracies x seeds, in worker
processes, written out as Table 5.9 per accuracy, the accuracy sweep, per-run details and pictures;
with :class:`BagOptions`, each run also as a ROS1 bag (sinav_core.bags.BagRecorder).

A system is ``si`` (the four model-based policies) or ``si+NAME`` with a DDPG policy file. Run
``i`` of every system uses seed ``seed + i``: the same start, sensor noise and simulated user's
random draws for every system, so systems compare on the same conditions.
"""

from __future__ import annotations

import json
import multiprocessing
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from sinav_core.si.experiment import ExperimentParams, RunResult, run_si
from sinav_core.si.params import SIParams, UserParams
from sinav_core.si.report import SystemMetrics, system_metrics, write_table
from sinav_sim.seeding import run_seed

__all__ = ["BagOptions", "Job", "SystemSpec", "bag_path", "check_bag_dir", "parse_systems", "run_campaign"]


@dataclass(frozen=True)
class SystemSpec:
    name: str                   # "si" or "si+..."
    policy: str | None          # DDPG policy file (None: SI alone)


def parse_systems(text: str, shipped_policy: str) -> list[SystemSpec]:
    """``si,si+rl,si+rlp1=PATH``: ``si`` alone, ``si+NAME`` with the shipped policy, ``si+NAME=PATH``."""
    systems = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        label, _, path = item.partition("=")
        if label == "si" and not path:
            systems.append(SystemSpec("si", None))
        elif label.startswith("si+") and len(label) > 3:
            if path and not Path(path).is_file():
                raise ValueError(f"--systems {item}: policy file {path} not found")
            systems.append(SystemSpec(label, path or shipped_policy))
        else:
            raise ValueError(f"--systems: cannot read {item!r}; valid: si, si+NAME (the shipped policy) or "
                             f"si+NAME=POLICY.pt")
    if not systems:
        raise ValueError("--systems: no system given")
    if len({s.name for s in systems}) != len(systems):
        raise ValueError(f"--systems: duplicate names in {text!r}")
    return systems


@dataclass(frozen=True)
class BagOptions:
    """Record every run as a ROS1 bag in ``folder`` (see :func:`bag_path`), BZ2-compressed or not."""

    folder: Path
    bz2: bool = False
    grids_every: int = 1                # policy grids of every n-th decision (0: none)


def bag_path(folder: Path, system: str, seed: int, accuracy: float | None) -> Path:
    """``SYSTEM_seedS.bag``, or ``SYSTEM_accA_seedS.bag`` when the campaign sweeps accuracies."""
    accuracy_part = "" if accuracy is None else f"_acc{accuracy:.2f}"
    return folder / f"{system}{accuracy_part}_seed{seed}.bag"


def check_bag_dir(folder: Path, systems: list[SystemSpec], runs: int, seed: int, accuracies: list[float]) -> None:
    """Before anything runs: ``folder`` can hold the bags and none of them exists yet (a bag is
    never overwritten). Raises ValueError naming the problem."""
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--bag-dir {folder}: not a directory")
    several = len(accuracies) > 1
    existing = [path for accuracy in accuracies for system in systems for i in range(runs)
                if (path := bag_path(folder, system.name, run_seed(seed, i), accuracy if several else None)).exists()]
    if existing:
        raise ValueError(f"--bag-dir {folder}: {existing[0].name} already exists"
                         f"{f' (and {len(existing) - 1} more)' if len(existing) > 1 else ''}; bags are never "
                         f"overwritten")


@dataclass(frozen=True)
class Job:
    system: SystemSpec
    seed: int
    accuracy: float
    si: SIParams
    user: UserParams
    experiment: ExperimentParams
    snapshot_times: tuple[float, ...] = ()
    bag: Path | None = None             # record the run as this ROS1 bag
    bag_options: BagOptions | None = None


_AGENTS: dict[str, object] = {}


def _run(job: Job) -> tuple[Job, RunResult]:
    from sinav_core.si.system import RLProposal

    rl = None
    if job.system.policy is not None:
        if job.system.policy not in _AGENTS:
            from sinav_core.ddpg.policy import load_agent

            _AGENTS[job.system.policy] = load_agent(job.system.policy)
        rl = RLProposal(_AGENTS[job.system.policy], name=job.system.name, source=job.system.policy)
    arguments = (job.system.name, job.seed, rl, job.si, replace(job.user, accuracy=job.accuracy), job.experiment,
                 job.snapshot_times)
    if job.bag is None:
        return job, run_si(*arguments)
    from sinav_core.bags.recorder import BagRecorder

    options = job.bag_options or BagOptions(job.bag.parent)
    with BagRecorder(job.bag, bz2=options.bz2, grids_every=options.grids_every) as recorder:
        return job, run_si(*arguments, recorder=recorder)


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def run_jobs(jobs: list[Job], workers: int = 1, progress: bool = True) -> list[tuple[Job, RunResult]]:
    """All jobs, results in job order whatever the number of workers."""
    results: dict[int, tuple[Job, RunResult]] = {}
    with tqdm(total=len(jobs), desc="runs", unit="run", disable=not progress) as bar:
        if workers > 1 and len(jobs) > 1:
            context = multiprocessing.get_context("spawn")
            with context.Pool(workers, initializer=_worker_init) as pool:
                for index, result in pool.imap_unordered(_indexed, list(enumerate(jobs))):
                    results[index] = result
                    bar.update()
        else:
            for index, job in enumerate(jobs):
                results[index] = _run(job)
                bar.update()
    return [results[i] for i in range(len(jobs))]


def _indexed(item: tuple[int, Job]) -> tuple[int, tuple[Job, RunResult]]:
    return item[0], _run(item[1])


def _run_record(job: Job, run: RunResult) -> dict:
    return {"system": job.system.name, "policy": job.system.policy, "seed": job.seed, "accuracy": job.accuracy,
            "duration_s": round(run.duration, 2), "path_m": round(run.path_length, 2), "inputs": run.inputs,
            "delivered_commands": len(run.commands),
            "legs": [{"target": leg.target, "reached": leg.reached, "collided": leg.collided, "reason": leg.reason,
                      "duration_s": round(leg.duration, 2), "decisions": leg.decisions, "inputs": leg.inputs}
                     for leg in run.legs]}


def _accuracy_dir(out: Path, accuracy: float, several: bool) -> Path:
    return out / f"accuracy_{accuracy:.2f}" if several else out


def _plot_sweep(rows: list[tuple[float, SystemMetrics]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), dpi=110)
    systems = list(dict.fromkeys(m.system for _, m in rows))
    for name in systems:
        points = sorted((a, m) for a, m in rows if m.system == name)
        accuracies = [a for a, _ in points]
        for ax, key, label in zip(axes, ("ga_p", "at_p", "anui"), ("GA_P [%]", "AT_P [s]", "ANUI")):
            ax.plot(accuracies, [getattr(m, key) for _, m in points], "o-", label=name)
            ax.set_xlabel("user command accuracy p")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.4)
    axes[0].legend(fontsize=8)
    fig.suptitle("Shared intelligence with a noisy interface (simulated user)", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def run_campaign(systems: list[SystemSpec], runs: int, seed: int, accuracies: list[float], si: SIParams,
                 user: UserParams, experiment: ExperimentParams, out: Path, workers: int = 1,
                 snapshot_times: tuple[float, ...] = (), bags: BagOptions | None = None) -> list[Path]:
    """Run everything and write the outputs; returns the written files (with the bags, if asked)."""
    from sinav_core.si.render import render_snapshot
    from sinav_sim.render import render_world
    from sinav_sim.world import load_world

    several = len(accuracies) > 1
    if bags is not None:
        check_bag_dir(bags.folder, systems, runs, seed, accuracies)
        bags.folder.mkdir(parents=True, exist_ok=True)
    jobs = [Job(system, run_seed(seed, i), accuracy, si, user, experiment, snapshot_times if i == 0 else (),
                None if bags is None else bag_path(bags.folder, system.name, run_seed(seed, i),
                                                   accuracy if several else None),
                bags)
            for accuracy in accuracies for system in systems for i in range(runs)]
    done = run_jobs(jobs, workers)
    written: list[Path] = [job.bag for job in jobs if job.bag is not None]
    out.mkdir(parents=True, exist_ok=True)
    with (out / "runs.jsonl").open("w") as handle:
        for job, run in done:
            handle.write(json.dumps(_run_record(job, run)) + "\n")
    written.append(out / "runs.jsonl")
    world = load_world(experiment.world)
    sweep: list[tuple[float, SystemMetrics]] = []
    for accuracy in accuracies:
        folder = _accuracy_dir(out, accuracy, several)
        metrics = []
        for system in systems:
            results = [run for job, run in done if job.accuracy == accuracy and job.system == system]
            metrics.append(system_metrics(results))
        sweep += [(accuracy, m) for m in metrics]
        setup = {"world": world.name, "runs per system": runs, "seeds": f"{seed}..{seed + runs - 1}",
                 "user accuracy": accuracy, "miss probability": user.miss_probability,
                 "targets": len(world.targets), "max decisions per target": experiment.max_decisions}
        written += write_table(metrics, folder / "table5_9", "Shared-intelligence experiment (thesis Table 5.9 "
                               "layout)", setup)
        first = [(job.system.name, run) for job, run in done if job.accuracy == accuracy and job.seed == seed]
        written.append(render_world(world, folder / "trajectories.png",
                                    trajectories=[(name, run.trajectory[:, 1:]) for name, run in first],
                                    title=f"{world.name}: seed {seed}, user accuracy {accuracy:.2f} "
                                          f"(thesis Fig. 5.10 style)"))
        for name, run in first:
            for snapshot in run.snapshots:
                written.append(render_snapshot(folder / "decisions" / f"{name}_t{snapshot.time:07.2f}.png", snapshot,
                                               f"{name}, seed {seed}: decision at t = {snapshot.time:.1f} s"))
    if several:
        rows = [{"accuracy": a, **{k: v for k, v in m.__dict__.items() if k != "failures"}} for a, m in sweep]
        (out / "accuracy.json").write_text(json.dumps(rows, indent=2))
        header = ["accuracy", "system", "GA_P [%]", "SA [%]", "AT_P [s]", "ANUI"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += [f"| {a:.2f} | {m.system} | {m.ga_p:.1f} | {m.sa:.1f} | {m.at_p:.1f} | {m.anui:.1f} |"
                  for a, m in sweep]
        (out / "accuracy.md").write_text("\n".join(lines) + "\n")
        with (out / "accuracy.csv").open("w") as handle:
            handle.write("accuracy,system,ga_p,sa,apl,md,at_p,anui\n")
            for a, m in sweep:
                handle.write(f"{a},{m.system},{m.ga_p:.4f},{m.sa:.4f},{m.apl:.4f},{m.md:.4f},{m.at_p:.4f},"
                             f"{m.anui:.4f}\n")
        written += [out / "accuracy.md", out / "accuracy.csv", out / "accuracy.json",
                    _plot_sweep(sweep, out / "accuracy.png")]
    return written

