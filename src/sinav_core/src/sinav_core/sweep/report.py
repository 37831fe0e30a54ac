"""A sweep's results: the table in the layout of the thesis' Tables 5.1/5.2 (one row per config
with its hyperparameters and mean ± std over seeds, then one row per seed) as Markdown, CSV and
JSON, training curves per config, and the choice of RLP1-RLP4 for the shared-intelligence
experiment (docs/sweeps.md)."""

from __future__ import annotations

import csv
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from sinav_core.sweep.trial import write_json

__all__ = ["METRICS", "RLP_RULE", "choose_rlp", "hyperparameters", "write_results"]

#: (CSV/JSON key, Markdown header, value of a trial's result.json).
METRICS: tuple[tuple[str, str, Callable[[dict], float | None]], ...] = (
    ("selection_goals", "best selection goals %", lambda r: 100 * r["best"]["goal_rate"]),
    ("selection_collision_free", "best selection CF %", lambda r: 100 * r["best"]["collision_free_rate"]),
    ("policy_goals", "{world} goals %", lambda r: 100 * r["policy"]["goal_rate"]),
    ("policy_collision_free", "{world} CF %", lambda r: 100 * r["policy"]["collision_free_rate"]),
    ("ga", "GA %", lambda r: r["test_worlds"]["ga"]),
    ("ga_feasible", "GA_f %", lambda r: r["test_worlds"]["ga_feasible"]),
    ("sa", "SA %", lambda r: r["test_worlds"]["sa"]),
    ("train_minutes", "training min", lambda r: r["train_minutes"]),
)

RLP_RULE = ("Trials are ranked by the weighted test-world GA, then SA, then the goal and collision-free rates "
            "on the fresh training-world episodes; RLP4 is the first, RLP3 the second, and so on, taking the "
            "best trial of each config before a second seed of any config.")


def hyperparameters(config: dict) -> dict[str, str]:
    """The columns of the thesis' tables (and the options beyond them) for one config."""
    def layers(sizes: Sequence[int]) -> str:
        return "-".join(map(str, sizes))

    state = f"{config['state_size']} ({'sectors' if config['sectors'] else 'clusters'}" \
            f"{' + goal direction' if config['goal_direction'] else ''})"
    return {"state": state, "BN": "yes" if config["batch_norm"] else "no",
            "r_col": f"{config['collision_reward']:g}", "δ": f"{config['repulsion']:g}",
            "α": f"{config['attraction']:g}", "actor": layers(config["actor_hidden"]),
            "critic": layers(config["critic_hidden"]), "algorithm": "TD3" if config["twin_critics"] else "DDPG"}


def _rank_key(result: dict) -> tuple[float, ...]:
    return (result["test_worlds"]["ga"], result["test_worlds"]["sa"], result["policy"]["goal_rate"],
            result["policy"]["collision_free_rate"])


def choose_rlp(results: Sequence[dict]) -> dict[int, dict]:
    """{k: the trial chosen as RLPk} by RLP_RULE, for k = 4, 3, 2, 1 (fewer with fewer trials)."""
    ranked = sorted(results, key=_rank_key, reverse=True)
    firsts, seen = [], set()
    for result in ranked:
        if result["config_name"] not in seen:
            seen.add(result["config_name"])
            firsts.append(result)
    chosen = (firsts + [r for r in ranked if r not in firsts])[:4]
    return {4 - rank: result for rank, result in enumerate(chosen)}


def _stats(values: list[float | None]) -> tuple[float | None, float | None]:
    known = [v for v in values if v is not None]
    if not known:
        return None, None
    return float(np.mean(known)), float(np.std(known, ddof=1)) if len(known) > 1 else None


def _cell(mean: float | None, std: float | None) -> str:
    if mean is None:
        return "–"
    return f"{mean:.1f}" if std is None else f"{mean:.1f} ± {std:.1f}"


def _curves(results: Sequence[dict], trials: Path, out: Path) -> None:
    """One PNG per config: reward, goal and collision ratios (40-episode moving averages), a line per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sinav_core.ddpg.plots import moving_average

    out.mkdir(parents=True, exist_ok=True)
    for name in dict.fromkeys(r["config_name"] for r in results):
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), dpi=100, sharex=True)
        for result in (r for r in results if r["config_name"] == name):
            with (trials / result["trial"] / "train" / "episodes.csv").open() as handle:
                rows = list(csv.DictReader(handle))
            episode = [int(row["episode"]) for row in rows]
            for ax, key in zip(axes, ("reward", "goal", "collision")):
                ax.plot(episode, moving_average([float(row[key]) for row in rows], 40), label=f"seed {result['seed']}")
        for ax, label in zip(axes, ("reward (40-episode mean)", "goal ratio (40)", "collision ratio (40)")):
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[1].set_ylim(-0.02, 1.02)
        axes[2].set_ylim(-0.02, 1.02)
        axes[0].legend()
        axes[0].set_title(f"{name}: training curves")
        axes[-1].set_xlabel("episode")
        fig.tight_layout()
        fig.savefig(out / f"{name}.png")
        plt.close(fig)


def write_results(results: Sequence[dict], failed: dict[str, str], out: Path, settings: dict, usage: dict) -> dict:
    """results.md/.csv/.json, curves/CONFIG.png and rlp/ in ``out`` from the finished trials'
    result.json contents (in the sweep's order); returns results.json's content."""
    trained_in = {r["config"]["world"] for r in results}
    world = trained_in.pop() if len(trained_in) == 1 else ""        # "": the configs' worlds differ
    headers = [header.format(world=world or "training-world") for _, header, _ in METRICS]
    configs: list[dict] = []
    for name in dict.fromkeys(r["config_name"] for r in results):
        runs = [r for r in results if r["config_name"] == name]
        stats = {key: _stats([value(r) for r in runs]) for key, _, value in METRICS}
        configs.append({"config": name, "seeds": [r["seed"] for r in runs],
                        "hyperparameters": hyperparameters(runs[0]["config"]),
                        "mean": {k: m for k, (m, _) in stats.items()}, "std": {k: s for k, (_, s) in stats.items()}})
    rlp = choose_rlp(results)
    (out / "rlp").mkdir(parents=True, exist_ok=True)
    for stale in (out / "rlp").glob("rlp*.pt"):       # an earlier run's choice
        stale.unlink()
    systems = []
    for index, result in sorted(rlp.items()):
        path = out / "rlp" / f"rlp{index}_{result['trial']}.pt"
        shutil.copyfile(out / "trials" / result["trial"] / "train" / "best_actor.pt", path)
        systems.append({"system": f"SI+RLP{index}", "trial": result["trial"], "policy": str(path)})
    if results:
        _curves(results, out / "trials", out / "curves")

    hyper_names = list(hyperparameters(results[0]["config"])) if results else []
    lines = ["# Sweep results", "",
             f"{len(results)} finished trial{'s' * (len(results) != 1)} of {len(configs)} "
             f"config{'s' * (len(configs) != 1)}; every trial trained "
             f"{settings['episodes'] or 'its config’s'} episodes in {world or 'its config’s world'}, selected its "
             f"best actor on {settings['eval_episodes']} noise-free episodes every {settings['eval_every']} "
             f"episodes, measured it on {settings['policy_episodes']} fresh episodes of "
             f"{world or 'its training world'} and in "
             f"{', '.join(settings['eval_worlds'])} ({settings['eval_trials']} trials each; GA / GA_f / SA are "
             f"the weighted summary of Table 5.8). CF = collision-free. Training min = wall time of the "
             f"training episodes.", "",
             "## Per config (Tables 5.1/5.2 layout; mean ± std over seeds)", "",
             "| config | " + "".join(f"{name} | " for name in hyper_names) + "seeds | " + " | ".join(headers) + " |",
             "|---|" + "---|" * (len(hyper_names) + 1 + len(headers))]
    for c in configs:
        lines.append(f"| {c['config']} | " + " | ".join(c["hyperparameters"].values()) + f" | {len(c['seeds'])} | "
                     + " | ".join(_cell(c["mean"][key], c["std"][key]) for key, _, _ in METRICS) + " |")
    lines += ["", "## Per seed", "", "| trial | seed | best episode | " + " | ".join(headers) + " |",
              "|---|---|---|" + "---|" * len(headers)]
    for r in results:
        lines.append(f"| {r['trial']} | {r['seed']} | {r['best']['episode']} | "
                     + " | ".join(_cell(value(r), None) for _, _, value in METRICS) + " |")
    lines += ["", "## RLP1–RLP4 for the shared-intelligence experiment", "", RLP_RULE, "",
              "| system | trial | policy file |", "|---|---|---|"]
    lines += [f"| {s['system']} | {s['trial']} | `{s['policy']}` |" for s in systems]
    if systems:
        lines += ["", "```bash", "sinav experiment si --systems si," + ",".join(
            f"{s['system'].lower()}={s['policy']}" for s in systems) + " --runs 10 --seed 100 --out runs/si_sweep",
            "```"]
    if failed:
        lines += ["", "## Failed (a rerun with the same --out retries them)", ""]
        lines += [f"- {name}: {error}" for name, error in failed.items()]
    lines += ["", f"Usage of this run: {usage['trials_run']} trials in {usage['wall_seconds']:.0f} s, "
                  f"{usage['trial_cpu_seconds']:.0f} CPU-seconds in trials, "
                  f"{usage['cores_busy']:.2f} cores busy on average ({usage['cluster']}); each trial computed "
                  f"{100 * (usage['trial_cpu_share'] or 0):.0f} % of its wall time."]
    (out / "results.md").write_text("\n".join(lines) + "\n")

    fields = ["config", "seed", *hyper_names, "best_episode", *(key for key, _, _ in METRICS)]
    with (out / "results.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for c in configs:
            for r in (r for r in results if r["config_name"] == c["config"]):
                writer.writerow({"config": c["config"], "seed": r["seed"], **c["hyperparameters"],
                                 "best_episode": r["best"]["episode"],
                                 **{key: value(r) for key, _, value in METRICS}})
            for kind in ("mean", "std"):
                writer.writerow({"config": c["config"], "seed": kind, **c["hyperparameters"], **c[kind]})
    summary = {"settings": settings, "configs": configs, "trials": list(results), "failed": failed, "rlp": systems,
               "rlp_rule": RLP_RULE, "usage": usage}
    write_json(out / "results.json", summary)
    return summary
