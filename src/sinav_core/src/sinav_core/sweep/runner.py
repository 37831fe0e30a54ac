"""``sinav sweep``'s driver: every (config, seed) of the sweep is a Ray task (sinav_core.sweep.trial)
on an embedded local Ray or an existing cluster; trials finished in an earlier run of the same
output directory are skipped, the others (re)started, where they resume from their checkpoints.
Progress (trials done / running / failed / waiting, the running ones' episodes) is logged; a failed
trial is logged with its error and the others go on. At the end the results table is written
(sinav_core.sweep.report), with the sweep's core usage: CPU-seconds of its trials / wall seconds.
"""

from __future__ import annotations

import csv
import logging
import time
import uuid
from collections.abc import Sequence
from pathlib import Path

from sinav_core.params import from_mapping, to_mapping
from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.raytasks import LOCAL, connect, imap_unordered
from sinav_core.sweep.report import write_results
from sinav_core.sweep.trial import (SweepError, SweepSettings, SweepTrial, TrialJob, read_json, run_trial, trial_dir,
                                    write_json)

__all__ = ["run_sweep"]

log = logging.getLogger("sinav.sweep")

TICK_S = 5.0               # [s] between looks at the trials' directories
STATUS_EVERY_S = 60.0      # [s] between status lines while nothing else happens


def _record_settings(out: Path, settings: SweepSettings) -> None:
    """A new sweep's settings, in OUT/sweep.json (which also shows the trials that they see OUT)."""
    if not (out / "sweep.json").is_file():
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "sweep.json", {"settings": to_mapping(settings)})


def _check_settings(out: Path, settings: SweepSettings) -> None:
    """A rerun must have the settings the sweep in ``out`` was started with (its trials resume)."""
    path = out / "sweep.json"
    if not path.is_file():
        return
    stored = from_mapping(SweepSettings, read_json(path)["settings"], str(path))
    changed = [f"{name} {getattr(stored, name)!r} (now {getattr(settings, name)!r})"
               for name in to_mapping(settings) if getattr(stored, name) != getattr(settings, name)]
    if changed:
        raise SweepError(f"{out} holds a sweep run with other settings: {', '.join(changed)}; rerun with its "
                         f"settings to resume it, or give another --out")


class _Progress:
    """Which trials run (their attempt.json names this invocation), and a status line now and then."""

    def __init__(self, out: Path, trials: Sequence[SweepTrial], todo: Sequence[SweepTrial], invocation: str) -> None:
        self.out, self.invocation, self.total = out, invocation, len(trials)
        self.done, self.failed = len(trials) - len(todo), 0
        self.waiting = {t.key: t for t in todo}
        self.running: dict[str, SweepTrial] = {}
        self.last_status = time.monotonic()

    def _look(self) -> None:
        for key, trial in list(self.waiting.items()):
            attempt = trial_dir(self.out, trial) / "attempt.json"
            info = read_json(attempt) if attempt.is_file() else {}
            if info.get("invocation") == self.invocation:
                self.running[key] = self.waiting.pop(key)
                log.info("%s started on %s (node %s, pid %d)", key, info["host"], info["node"][:8], info["pid"])

    def _episode(self, trial: SweepTrial) -> str:
        episodes = trial_dir(self.out, trial) / "train" / "episodes.csv"
        done = sum(1 for _ in csv.DictReader(episodes.open())) if episodes.is_file() else 0
        return f"episode {done}/{trial.episodes}" if done < trial.episodes else "evaluating"

    def status(self) -> None:
        self._look()
        running = ", ".join(f"{key} {self._episode(trial)}" for key, trial in self.running.items())
        log.info("%d/%d done, %d running, %d failed, %d waiting%s", self.done, self.total, len(self.running),
                 self.failed, len(self.waiting), f" | {running}" if running else "")
        self.last_status = time.monotonic()

    def tick(self) -> None:
        self._look()
        if time.monotonic() - self.last_status >= STATUS_EVERY_S:
            self.status()

    def finished(self, trial: SweepTrial, ok: bool) -> None:
        self.running.pop(trial.key, None)
        self.waiting.pop(trial.key, None)
        self.done += ok
        self.failed += not ok
        self.status()


def run_sweep(trials: Sequence[SweepTrial], settings: SweepSettings, out: Path, address: str = LOCAL,
              max_concurrent: int | None = None) -> dict:
    """Run the sweep's unfinished trials on Ray (``address``: ``LOCAL`` or a cluster's), at most
    ``max_concurrent`` at once (default: as many as the CPUs allow); write and return the results
    (results.json's content; ``failed`` names the trials that failed, with their errors)."""
    started = time.perf_counter()
    out = Path(out).resolve()
    _check_settings(out, settings)
    results = {t.key: read_json(trial_dir(out, t) / "result.json") for t in trials
               if (trial_dir(out, t) / "result.json").is_file()}
    todo = [t for t in trials if t.key not in results]
    failed: dict[str, str] = {}
    cpu_seconds, trial_seconds, cluster = 0.0, 0.0, "nothing to run"
    if todo:
        with connect(address) as info:
            if info.max_node_cpus < settings.cpus_per_trial:
                raise SweepError(f"--cpus-per-trial {settings.cpus_per_trial}: no node of {info.describe()} has "
                                 f"that many CPUs")
            _record_settings(out, settings)
            cluster = info.describe()
            log.info("%d trials: %d finished in an earlier run (skipped), %d to run on %s; %d CPU(s) per trial",
                     len(trials), len(results), len(todo), cluster, settings.cpus_per_trial)
            invocation = uuid.uuid4().hex
            progress = _Progress(out, trials, todo, invocation)
            jobs = [TrialJob(t, settings, out, invocation, str(WORKSPACE_ROOT)) for t in todo]
            for finished in imap_unordered(run_trial, jobs, num_cpus=settings.cpus_per_trial,
                                           max_in_flight=max_concurrent, tick_s=TICK_S):
                if finished is None:
                    progress.tick()
                    continue
                trial = finished.item.trial
                if finished.error:
                    failed[trial.key] = finished.error_line
                    trial_dir(out, trial).mkdir(parents=True, exist_ok=True)
                    (trial_dir(out, trial) / "error.txt").write_text(finished.error + "\n")
                    log.error("%s FAILED: %s (traceback: %s)", trial.key, finished.error_line,
                              trial_dir(out, trial) / "error.txt")
                else:
                    results[trial.key] = finished.result
                    cpu_seconds += finished.result["cpu_seconds"]
                    trial_seconds += finished.result["wall_seconds"]
                    log.info("%s done in %.1f min%s: GA %.1f %%, SA %.1f %%", trial.key,
                             finished.result["wall_seconds"] / 60,
                             f" (resumed at episode {finished.result['resumed_from']})"
                             if finished.result["resumed_from"] else "",
                             finished.result["test_worlds"]["ga"], finished.result["test_worlds"]["sa"])
                progress.finished(trial, ok=not finished.error)
    else:
        log.info("all %d trials finished in an earlier run", len(trials))
    wall = time.perf_counter() - started
    # cores_busy: the cores the trials kept busy on average over the whole run; trial_cpu_share: the
    # share of its wall time a trial computed (below 1 when other work competed for the cores).
    usage = {"trials_run": len(todo) - len(failed), "wall_seconds": round(wall, 3),
             "trial_cpu_seconds": round(cpu_seconds, 3), "trial_wall_seconds": round(trial_seconds, 3),
             "cores_busy": round(cpu_seconds / wall, 3),
             "trial_cpu_share": round(cpu_seconds / trial_seconds, 3) if trial_seconds else None,
             "cluster": cluster, "max_concurrent": max_concurrent}
    summary = write_results([results[t.key] for t in trials if t.key in results], failed, out, to_mapping(settings),
                            usage)
    log.info("results: %s (%.2f cores busy on average over %.0f s)", out / "results.md", usage["cores_busy"], wall)
    return summary
