"""One trial of a sweep: a (config, seed) trained by ``sinav train``'s code path, then measured like
``sinav eval-policy`` and ``sinav eval``. It runs as a Ray task, on whichever node Ray picks, and
works only in its own directory of the sweep's output:

    OUT/trials/NAME_seedS/train/         the `sinav train` run directory (checkpoints, episodes.csv, best_actor.pt)
    OUT/trials/NAME_seedS/policy.json    the best actor on fresh episodes of the training world (`sinav eval-policy`)
    OUT/trials/NAME_seedS/eval/          `sinav eval` of the best actor in the test worlds (trials.jsonl, tables)
    OUT/trials/NAME_seedS/attempt.json   where and when the latest attempt started
    OUT/trials/NAME_seedS/result.json    written last: the trial is finished
    OUT/trials/NAME_seedS/error.txt      the traceback of the latest failure (removed by a success)

Every phase resumes: training continues from its checkpoint (``resume``), the evaluation from its
trials.jsonl, so a trial killed anywhere and run again redoes at most the episodes since its last
checkpoint, which a straight run would have played the same way.
"""

from __future__ import annotations

import csv
import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path

from sinav_core.params import param, to_mapping
from sinav_core.paths import WORKSPACE_ROOT

__all__ = ["SweepError", "SweepSettings", "SweepTrial", "TrialJob", "read_json", "run_trial", "trial_dir",
           "write_json"]

TEST_WORLDS = ("static_1", "static_2", "static_3", "dynamic_1", "dynamic_2")


class SweepError(ValueError):
    """A sweep that cannot run as asked (names the flag, file or node and what is wrong)."""


@dataclass(frozen=True)
class SweepSettings:
    """What every trial of a sweep shares; stored in OUT/sweep.json, so a rerun resumes only with
    the same settings."""

    episodes: int | None = param(None, "training episodes per trial (default: each config's, 1250)")
    eval_every: int = param(50, "episodes between the noise-free selection evaluations of training")
    eval_episodes: int = param(20, "episodes per selection evaluation")
    checkpoint_every: int = param(25, "episodes between training checkpoints (what a killed trial resumes from)")
    policy_episodes: int = param(100, "fresh noise-free episodes in the training world measuring the best actor "
                                      "(`sinav eval-policy --seed 0`)")
    eval_worlds: tuple[str, ...] = param(TEST_WORLDS, "test worlds of `sinav eval --seed 0` for the best actor")
    eval_trials: int = param(25, "trials per test world")
    world: str | None = param(None, "training world (default: each config's, office)")
    max_actions: int | None = param(None, "actions per episode (default: each config's, 70)")
    cpus_per_trial: int = param(1, "CPUs Ray reserves per trial, also its torch threads")


@dataclass(frozen=True)
class SweepTrial:
    config: str        # a shipped config's name or an absolute YAML path
    name: str          # the config's name field
    seed: int
    episodes: int      # training episodes (the sweep's --episodes, else the config's)

    @property
    def key(self) -> str:
        return f"{self.name}_seed{self.seed}"


@dataclass(frozen=True)
class TrialJob:
    """What a Ray task gets: the trial, the sweep's settings and output, and who asked."""

    trial: SweepTrial
    settings: SweepSettings
    out: Path           # the sweep's output directory (absolute, on a filesystem every node sees)
    invocation: str     # the sweep run that submitted the task (attempt.json tells it apart from older ones)
    workspace: str      # the driver's sinav workspace: a node running another one would train other code


def trial_dir(out: Path, trial: SweepTrial) -> Path:
    return out / "trials" / trial.key


def write_json(path: Path, value) -> None:
    """Atomically (a reader never sees half a file; a kill never leaves one)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2) + "\n")
    os.replace(tmp, path)


def read_json(path: Path):
    return json.loads(path.read_text())


def _node() -> str:
    import ray

    return ray.get_runtime_context().get_node_id() if ray.is_initialized() else ""


def _checkpoint_episode(run: Path) -> int:
    import torch

    checkpoint = run / "checkpoint.pt"
    return int(torch.load(checkpoint, weights_only=False)["episode"]) if checkpoint.is_file() else 0


def _train_minutes(run: Path) -> float:
    """Wall time of the training episodes (episodes.csv; the periodic evaluations aside), summed over
    every attempt of a resumed run."""
    with (run / "episodes.csv").open() as handle:
        return sum(float(row["wall_time"]) for row in csv.DictReader(handle)) / 60


def run_trial(job: TrialJob) -> dict:
    """Train, measure and record one trial (its Ray task); returns result.json's content."""
    wall, cpu = time.perf_counter(), time.process_time()
    import torch

    from sinav_core.ddpg.config import load_config
    from sinav_core.ddpg.policy import load_agent
    from sinav_core.ddpg.rollout import held_out_episodes
    from sinav_core.ddpg.train import TrainArgs, train
    from sinav_core.evaluation.report import resolve_worlds, write_report
    from sinav_core.evaluation.runner import AgentSpec, TrialSpec, run_trials

    settings, trial = job.settings, job.trial
    host = socket.gethostname()
    if not (job.out / "sweep.json").is_file():
        raise SweepError(f"node {host} ({_node()}): {job.out}/sweep.json not found: the sweep's --out must be a "
                         f"directory every node sees at the same path (a shared filesystem; docs/sweeps.md)")
    if str(WORKSPACE_ROOT) != job.workspace:
        raise SweepError(f"node {host} ({_node()}) runs the sinav workspace {WORKSPACE_ROOT}, the sweep's driver "
                         f"{job.workspace}: start Ray on every node from the same workspace path (docs/sweeps.md)")
    folder = trial_dir(job.out, trial)
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / "attempt.json", {"invocation": job.invocation, "node": _node(), "host": host,
                                         "pid": os.getpid(), "started": time.time()})
    torch.set_num_threads(settings.cpus_per_trial)
    config = load_config(trial.config, world=settings.world, max_actions=settings.max_actions)
    run = folder / "train"
    resumed_from = _checkpoint_episode(run)
    # Evaluations inline: a forked evaluation worker would take a core Ray did not give the trial, and
    # fork a process full of Ray's threads. The updates in a learner process only when Ray gave the
    # trial a second CPU for it. The results are the same either way.
    train(config, TrainArgs(out=run, seed=trial.seed, episodes=trial.episodes, resume=True,
                            checkpoint_every=settings.checkpoint_every, eval_every=settings.eval_every,
                            eval_episodes=settings.eval_episodes, progress=False, background_eval=False,
                            learner_process=settings.cpus_per_trial >= 2))
    best = run / "best_actor.pt"
    policy_path = folder / "policy.json"
    if not policy_path.is_file():
        stats = held_out_episodes(load_agent(best), config, settings.policy_episodes)
        write_json(policy_path, {"world": config.world, **stats.as_dict()})
    worlds, dynamic = resolve_worlds(settings.eval_worlds)
    specs = [TrialSpec(AgentSpec(trial.key, "ddpg", str(best)), world, index, 0, config.max_actions)
             for world in worlds for index in range(settings.eval_trials)]
    by_agent = run_trials(specs, folder / "eval" / "trials.jsonl", progress=False)
    evaluation = write_report(by_agent, worlds, dynamic, folder / "eval", pictures=False)
    selected = torch.load(best, weights_only=False)
    result = {
        "trial": trial.key, "config_name": trial.name, "seed": trial.seed, "config": to_mapping(config),
        "best": {"episode": int(selected["episodes"]), **selected["training_eval"]},
        "policy": read_json(policy_path),
        "test_worlds": evaluation["summary"][trial.key],
        "train_minutes": round(_train_minutes(run), 3),
        "resumed_from": resumed_from, "node": _node(), "host": host,
        "wall_seconds": round(time.perf_counter() - wall, 3), "cpu_seconds": round(time.process_time() - cpu, 3),
    }
    write_json(folder / "result.json", result)
    (folder / "error.txt").unlink(missing_ok=True)
    return result
