"""Table 5.9 of the shared-intelligence experiment: metrics per system over its runs, written as
Markdown, CSV and JSON with each metric's definition next to the table."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sinav_core.si.experiment import RunResult

__all__ = ["DEFINITIONS", "SystemMetrics", "markdown_table", "system_metrics", "write_table"]

DEFINITIONS = {
    "GA_P": "targets reached / targets tried, over all runs [%] (a leg that collides or needs more than "
            "max_decisions decisions fails; the run restarts at that target)",
    "SA": "target legs without a collision / legs [%]",
    "APL": "mean path length driven per run (all targets) [m]",
    "MD": "mean distance between the robot's footprint and the nearest obstacle along the path "
          "(simulator ground truth, sampled at 10 Hz) [m]",
    "AT_P": "mean time to complete the whole path (all targets, failed legs included) [s, simulated]",
    "ANUI": "mean number of user inputs per run (every command the user gave: delivered, wrong-side or lost)",
}


@dataclass(frozen=True)
class SystemMetrics:
    system: str
    runs: int
    ga_p: float
    sa: float
    apl: float
    md: float
    at_p: float
    anui: float
    at_p_std: float
    anui_std: float
    failures: str           # "target:reason" of every failed leg, e.g. "4:collision with moving_table_2"


def system_metrics(results: Sequence[RunResult]) -> SystemMetrics:
    if not results:
        raise ValueError("system_metrics needs at least one run")
    legs = [leg for run in results for leg in run.legs]
    durations = np.array([run.duration for run in results])
    inputs = np.array([run.inputs for run in results], dtype=float)
    clearance = np.concatenate([run.clearance for run in results]) if legs else np.zeros(0)
    failures = [f"seed {run.seed} target {leg.target}: {leg.reason}" for run in results for leg in run.legs
                if not leg.reached]
    return SystemMetrics(
        system=results[0].system, runs=len(results),
        ga_p=100.0 * sum(leg.reached for leg in legs) / len(legs),
        sa=100.0 * sum(not leg.collided for leg in legs) / len(legs),
        apl=float(np.mean([run.path_length for run in results])),
        md=float(clearance.mean()) if clearance.size else 0.0,
        at_p=float(durations.mean()), anui=float(inputs.mean()),
        at_p_std=float(durations.std()), anui_std=float(inputs.std()),
        failures="; ".join(failures))


_HEADER = ("system", "runs", "GA_P [%]", "SA [%]", "APL [m]", "MD [m]", "AT_P [s]", "ANUI")


def _row(m: SystemMetrics) -> list[str]:
    return [m.system, str(m.runs), f"{m.ga_p:.2f}", f"{m.sa:.2f}", f"{m.apl:.2f}", f"{m.md:.3f}",
            f"{m.at_p:.1f} ± {m.at_p_std:.1f}", f"{m.anui:.1f} ± {m.anui_std:.1f}"]


def markdown_table(metrics: Sequence[SystemMetrics]) -> str:
    lines = ["| " + " | ".join(_HEADER) + " |", "|" + "---|" * len(_HEADER)]
    lines += ["| " + " | ".join(_row(m)) + " |" for m in metrics]
    return "\n".join(lines)


def write_table(metrics: Sequence[SystemMetrics], out: str | Path, title: str, setup: dict) -> list[Path]:
    """``out``.md (table, definitions, failed legs), ``out``.csv and ``out``.json."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    md = [f"# {title}", "", markdown_table(metrics), "", "Definitions:", ""]
    md += [f"- **{name}**: {text}" for name, text in DEFINITIONS.items()]
    md += ["", "Failed legs (reason):", ""]
    md += [f"- {m.system}: {m.failures or 'none'}" for m in metrics]
    md += ["", "Set-up: " + ", ".join(f"{k} = {v}" for k, v in setup.items()), ""]
    paths = [out.with_suffix(".md"), out.with_suffix(".csv"), out.with_suffix(".json")]
    paths[0].write_text("\n".join(md))
    with paths[1].open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(asdict(metrics[0])))
        writer.writeheader()
        writer.writerows(asdict(m) for m in metrics)
    paths[2].write_text(json.dumps({"title": title, "setup": setup, "definitions": DEFINITIONS,
                                    "systems": [asdict(m) for m in metrics]}, indent=2))
    return paths
