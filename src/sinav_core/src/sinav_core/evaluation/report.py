"""Evaluation tables (thesis Tables 5.3-5.8 layout) as Markdown, CSV and JSON, and trajectory PNGs."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from sinav_core.evaluation.metrics import TrialRecord, WorldMetrics, paired, weighted_summary, world_metrics

__all__ = ["DEFINITIONS", "resolve_worlds", "write_report"]

DEFINITIONS = """Metrics (per world, over its trials; sinav_core/evaluation/metrics.py):
GA = goals reached / trials [%] (GA_f: over the goals feasible by ground truth); SA = trials without
collision / trials [%]; APL = mean path length [m]; MD = mean distance between the robot's footprint
and the nearest obstacle along the path [m]; AT = mean time of the trials that reached the goal [s].
Summary = weighted mean over worlds (1 static, 1.5 dynamic; thesis Table 5.8). Per world, the 95 %
Wilson intervals of GA and SA: over a few dozen trials a difference of a few lies within them."""

_COLUMNS = [("GA %", "ga"), ("GA_f %", "ga_feasible"), ("SA %", "sa"), ("APL m", "apl"), ("MD m", "md"), ("AT s", "at")]


def resolve_worlds(names: Sequence[str]) -> tuple[list[str], tuple[str, ...]]:
    """The worlds of an evaluation (shipped worlds by name, others by YAML path) and the dynamic
    ones among them (weight 1.5 in the summary); an unknown world raises WorldError."""
    from sinav_core.benchmarks.nav import DYNAMIC_WORLDS
    from sinav_sim.world import load_world

    worlds = [load_world(w).name if not Path(w).suffix else w for w in names]
    return worlds, tuple(w for w in worlds if w in DYNAMIC_WORLDS or load_world(w).is_dynamic)


def _fmt(value) -> str:
    return "–" if value is None else f"{value:.2f}" if isinstance(value, float) else str(value)


def _paired(by_agent: dict[str, list[tuple[str, TrialRecord]]], worlds: list[str]) -> dict[str, dict[str, dict]]:
    """Every agent against each one before it, per world (``paired``), keyed "FIRST vs SECOND"."""
    agents = list(by_agent)
    return {f"{a} vs {b}": {w: paired([r for world, r in by_agent[a] if world == w],
                                      [r for world, r in by_agent[b] if world == w]) for w in worlds}
            for i, a in enumerate(agents) for b in agents[i + 1:]}


def write_report(by_agent: dict[str, list[tuple[str, TrialRecord]]], worlds: list[str], dynamic: tuple[str, ...],
                 out: Path, pictures: bool = True) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    metrics: dict[str, dict[str, WorldMetrics]] = {
        agent: {w: world_metrics([r for world, r in records if world == w]) for w in worlds}
        for agent, records in by_agent.items()}
    summary = {agent: weighted_summary(list(per_world.values()), dynamic) for agent, per_world in metrics.items()}
    lines = ["# Evaluation", "", DEFINITIONS, ""]
    rows = []
    for w in worlds:
        infeasible = next(iter(metrics.values()))[w].infeasible_goals
        lines += [f"## {w}{' (dynamic)' if w in dynamic else ''} — {next(iter(metrics.values()))[w].trials} trials, "
                  f"{infeasible} goals infeasible by ground truth", "",
                  "| agent | " + " | ".join(c for c, _ in _COLUMNS) + " | GA / SA 95 % interval |",
                  "|---|" + "---|" * (len(_COLUMNS) + 1)]
        for agent in metrics:
            m = metrics[agent][w]
            interval = f"{m.ga_ci95_low:.0f}–{m.ga_ci95_high:.0f} / {m.sa_ci95_low:.0f}–{m.sa_ci95_high:.0f}"
            cells = " | ".join(_fmt(getattr(m, key)) for _, key in _COLUMNS)
            lines.append(f"| {agent} | {cells} | {interval} |")
            rows.append({"agent": agent, **asdict(m)})
        lines.append("")
    lines += ["## Weighted summary (Table 5.8 layout)", "", "| agent | " + " | ".join(c for c, _ in _COLUMNS) + " |",
              "|---|" + "---|" * len(_COLUMNS)]
    for agent, values in summary.items():
        lines.append(f"| {agent} | " + " | ".join(_fmt(values[key]) for _, key in _COLUMNS) + " |")
    pairs = _paired(by_agent, worlds)
    if pairs:
        lines += ["", "## Trial by trial", "",
                  "Each agent against each one listed before it, on the same trials: the trials where the second "
                  "did better / worse (GA: goal reached; SA: no collision) and the sign test's p-value of that split.",
                  "", "| agents | world | GA better / worse (p) | SA better / worse (p) |", "|---|---|---|---|"]
        for agents, per_world in pairs.items():
            for w, m in per_world.items():
                cells = [f"{len(m[k]['better'])} / {len(m[k]['worse'])} ({m[k]['p_value']:.2f})"
                         for k in ("ga", "sa")]
                lines.append(f"| {agents} | {w} | {cells[0]} | {cells[1]} |")
    (out / "evaluation.md").write_text("\n".join(lines) + "\n")
    with (out / "evaluation.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    result = {"worlds": {agent: {w: asdict(m) for w, m in per.items()} for agent, per in metrics.items()},
              "summary": summary, "dynamic": list(dynamic), "paired": pairs}
    (out / "evaluation.json").write_text(json.dumps(result, indent=2))
    if pictures:
        from sinav_sim.render import render_world
        from sinav_sim.world import load_world

        for w in worlds:
            world = load_world(w)
            for agent, records in by_agent.items():
                trials = [r for world_name, r in records if world_name == w]
                render_world(world, out / f"trajectories_{world.name}_{agent}.png",
                             trajectories=[(f"{r.trial}: {'goal' if r.reached else 'collision' if r.collided else 'no goal'}",
                                            r.trajectory) for r in trials],
                             goals=[r.goal for r in trials], title=f"{agent} in {world.name}")
    return result
