"""The sweep without Ray: its results table (Tables 5.1/5.2 layout, mean ± std over seeds), the RLP
rule, the settings a rerun must keep, and the command line's one-line usage errors. The sweep on
Ray itself (a two-node cluster, a killed and resumed sweep) is tests/test_sweep_ray.py."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest

from sinav_core.ddpg import AgentConfig
from sinav_core.params import to_mapping
from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.sweep import RLP_RULE, SweepError, SweepSettings, choose_rlp, write_results
from sinav_core.sweep.runner import _check_settings, _record_settings
from sinav_core.testing import free_port

SETTINGS = to_mapping(SweepSettings(episodes=40, eval_worlds=("static_1",), eval_trials=2))
USAGE = {"trials_run": 3, "wall_seconds": 10.0, "trial_cpu_seconds": 19.0, "trial_wall_seconds": 20.0,
         "cores_busy": 1.9, "trial_cpu_share": 0.95, "cluster": "test",
         "max_concurrent": None}


def _result(out, config: AgentConfig, seed: int, ga: float, sa: float, goals: float = 0.9) -> dict:
    key = f"{config.name}_seed{seed}"
    run = out / "trials" / key / "train"
    run.mkdir(parents=True)
    (run / "best_actor.pt").write_bytes(key.encode())
    with (run / "episodes.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=["episode", "reward", "goal", "collision"])
        writer.writeheader()
        writer.writerows({"episode": e, "reward": e - seed, "goal": e % 2, "collision": 0} for e in range(50))
    return {"trial": key, "config_name": config.name, "seed": seed, "config": to_mapping(config),
            "best": {"episode": 25, "goal_rate": goals, "collision_free_rate": 1.0},
            "policy": {"world": config.world, "goal_rate": goals, "collision_free_rate": 0.95},
            "test_worlds": {"ga": ga, "ga_feasible": None if seed else ga, "sa": sa},
            "train_minutes": 10.0 + seed}


def test_results_table_has_the_thesis_layout_with_mean_and_std(tmp_path):
    thesis = AgentConfig(name="thesis", state_size=8, batch_norm=True, collision_reward=-150, repulsion=4,
                         attraction=100, actor_hidden=(600, 600, 600))
    improved = AgentConfig(name="improved", state_size=18, sectors=16, goal_direction=True, twin_critics=True)
    results = [_result(tmp_path, thesis, 0, 40.0, 60.0), _result(tmp_path, thesis, 1, 44.0, 64.0),
               _result(tmp_path, improved, 0, 50.0, 50.0)]
    summary = write_results(results, {"broken_seed0": "ValueError: bad"}, tmp_path, SETTINGS, USAGE)
    table = (tmp_path / "results.md").read_text()
    row = next(line for line in table.splitlines() if line.startswith("| thesis |")).split(" | ")
    # config | state | BN | r_col | δ | α | actor | critic | algorithm | seeds | metrics ...
    assert row[1:10] == ["8 (clusters)", "yes", "-150", "4", "100", "600-600-600", "400-400-400", "DDPG", "2"]
    headers = next(line for line in table.splitlines() if line.startswith("| config |")).split(" | ")
    assert row[headers.index("GA %")] == "42.0 ± 2.8" and row[headers.index("SA %")] == "62.0 ± 2.8"
    assert row[headers.index("GA_f %")] == "40.0"            # the seed without feasible goals is left out
    assert row[headers.index("office goals %")] == "90.0 ± 0.0"
    improved_row = next(line for line in table.splitlines() if line.startswith("| improved |")).split(" | ")
    assert improved_row[1] == "18 (sectors + goal direction)" and improved_row[8] == "TD3"
    assert "| thesis_seed1 | 1 | 25 |" in table and "- broken_seed0: ValueError: bad" in table
    assert "1.90 cores busy on average (test); each trial computed 95 % of its wall time" in table
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    assert [(r["config"], r["seed"]) for r in rows] == [
        ("thesis", "0"), ("thesis", "1"), ("thesis", "mean"), ("thesis", "std"),
        ("improved", "0"), ("improved", "mean"), ("improved", "std")]
    assert float(rows[2]["ga"]) == 42.0 and rows[6]["ga"] == ""          # one seed: no std
    assert json.loads((tmp_path / "results.json").read_text()) == summary
    assert summary["configs"][0]["std"]["train_minutes"] == pytest.approx(0.7071, abs=1e-4)
    assert (tmp_path / "curves" / "thesis.png").is_file() and (tmp_path / "curves" / "improved.png").is_file()


def test_rlp_rule_takes_each_configs_best_before_a_second_seed(tmp_path):
    a, b, c = (AgentConfig(name=name) for name in "abc")
    results = [_result(tmp_path, a, 0, 60.0, 70.0), _result(tmp_path, a, 1, 58.0, 90.0),
               _result(tmp_path, b, 0, 50.0, 80.0), _result(tmp_path, b, 1, 50.0, 81.0),
               _result(tmp_path, c, 0, 30.0, 99.0)]
    chosen = choose_rlp(results)
    # GA first, then SA; the best of each config (a0, b1, c0) before any second seed (a1).
    assert {k: r["trial"] for k, r in chosen.items()} == {4: "a_seed0", 3: "b_seed1", 2: "c_seed0", 1: "a_seed1"}
    assert {k: r["trial"] for k, r in choose_rlp(results[:2]).items()} == {4: "a_seed0", 3: "a_seed1"}
    summary = write_results(results, {}, tmp_path, SETTINGS, USAGE)
    assert [(s["system"], s["trial"]) for s in summary["rlp"]] == [
        ("SI+RLP1", "a_seed1"), ("SI+RLP2", "c_seed0"), ("SI+RLP3", "b_seed1"), ("SI+RLP4", "a_seed0")]
    assert (tmp_path / "rlp" / "rlp4_a_seed0.pt").read_bytes() == b"a_seed0"    # that trial's best actor
    assert RLP_RULE in (tmp_path / "results.md").read_text()
    write_results(results[2:3], {}, tmp_path, SETTINGS, USAGE)                # a later choice replaces it
    assert sorted(p.name for p in (tmp_path / "rlp").iterdir()) == ["rlp4_b_seed0.pt"]


def test_a_rerun_must_keep_the_sweeps_settings(tmp_path):
    settings = SweepSettings(episodes=40)
    _record_settings(tmp_path / "sweep", settings)
    _check_settings(tmp_path / "sweep", settings)                # the same settings: resumes
    with pytest.raises(SweepError, match=r"other settings: episodes 40 \(now 50\), eval_trials 25 \(now 3\)"):
        _check_settings(tmp_path / "sweep", SweepSettings(episodes=50, eval_trials=3))


def _sinav(*argv: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([str(WORKSPACE_ROOT / "sinav"), *argv], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(("argv", "expected"), [
    (["sweep", "--configs", "nosuch", "--out", "sweep"], "nosuch: no such agent config"),
    (["sweep", "--configs", "all", "--seeds", "0,x", "--out", "sweep"], "--seeds: expected comma-separated"),
    (["sweep", "--configs", "all", "--seeds", "1,1", "--out", "sweep"], "seeds must be distinct"),
    (["sweep", "--configs", "sinav_agent4", "--episodes", "10", "--eval-every", "20", "--out", "sweep"],
     "--eval-every 20 is more than sinav_agent4's 10 episodes"),
    (["sweep", "--configs", "sinav_agent4,sinav_agent4.yaml", "--out", "sweep"], "both named 'sinav_agent4'"),
    (["sweep", "--configs", "all", "--eval-worlds", "static_1,atlantis", "--out", "sweep"], "atlantis"),
    (["sweep", "--configs", "all", "--address", "headnode", "--out", "sweep"], "expected HOST:PORT"),
    (["sweep", "--configs", "all", "--address", f"127.0.0.1:{free_port()}", "--out", "sweep"],
     "no Ray head answers there"),
    (["eval", "--ray", "--workers", "2", "--out", "evaluation"], "--workers is for local worker processes"),
    (["eval", "--ray", "--address", "127.0.0.1:6379", "--out", "evaluation"], "not allowed with argument --ray"),
])
def test_sweep_and_eval_misuse_is_one_line(tmp_path, argv, expected):
    (tmp_path / "sinav_agent4.yaml").write_text("name: sinav_agent4\n")
    result = _sinav(*argv, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and expected in lines[0], result.stderr
    assert not (tmp_path / "sweep").exists() and not (tmp_path / "evaluation").exists()
