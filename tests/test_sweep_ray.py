"""`sinav sweep` and `sinav eval --ray` on real Ray: a two-node cluster started with `ray start` on
this machine, an embedded local Ray, a sweep killed mid-trial and resumed, and results identical to
the same runs without Ray (`sinav train`, `sinav eval --workers 1`)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.testing import RayCluster

SINAV = str(WORKSPACE_ROOT / "sinav")
TINY = "actor_hidden: [16]\ncritic_hidden: [16]\nmax_actions: 3\nwarmup_steps: 2\nbatch_size: 2\nworld: static_1\n"
#: A tiny sweep: few short episodes, one selection episode pair, one test world.
SWEEP_FLAGS = ("--seeds", "0", "--eval-every", "10", "--eval-episodes", "2", "--checkpoint-every", "10",
               "--policy-episodes", "2", "--eval-worlds", "static_1", "--eval-trials", "2")


def _env() -> dict[str, str]:
    # One torch thread, as the sweep's one CPU per trial gives its trials.
    return {**os.environ, "OMP_NUM_THREADS": "1"}


def _sinav(*argv: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([SINAV, *argv], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)


def _configs(folder: Path, *names: str, extra: str = "") -> list[Path]:
    paths = []
    for name in names:
        paths.append(folder / f"{name}.yaml")
        paths[-1].write_text(f"name: {name}\n{TINY}{extra}")
    return paths


def _rows(path: Path, drop: str = "wall_time") -> list[dict]:
    return [{k: v for k, v in row.items() if k != drop} for row in csv.DictReader(path.open())]


def _train_outside(tmp_path: Path, config: Path, episodes: int) -> Path:
    """`sinav train` of a sweep trial's config, seed and settings, outside the sweep."""
    outside = tmp_path / f"outside_{config.stem}_{episodes}"
    result = _sinav("train", "--config", str(config), "--seed", "0", "--episodes", str(episodes), "--eval-every", "10",
                    "--eval-episodes", "2", "--checkpoint-every", "10", "--out", str(outside), cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    return outside


def _same_as_sinav_train(tmp_path: Path, config: Path, trial: Path, episodes: int) -> None:
    """The trial's training equals `sinav train` of the same config and seed outside the sweep."""
    outside = _train_outside(tmp_path, config, episodes)
    for name in ("episodes.csv", "evaluations.csv"):
        assert _rows(trial / "train" / name) == _rows(outside / name), name
    assert len(_rows(outside / "episodes.csv")) == episodes


@pytest.mark.slow
def test_tiny_sweep_on_a_two_node_cluster(tmp_path):
    good = _configs(tmp_path, "tiny_a", "tiny_b")
    # A world that loads but leaves the robot no free start pose: its trial fails as the simulator starts.
    (tmp_path / "blocked.yaml").write_text("name: blocked\nwalls: []\nboxes:\n  - {name: crate, center: [0, 0], "
                                           "size: [2, 2]}\nstart: {center: [0.0, 0.0], size: [0.2, 0.2]}\n"
                                           "goal: {center: [3, 3], size: [1, 1]}\n")
    broken = _configs(tmp_path, "tiny_broken", extra=f"world: {tmp_path / 'blocked.yaml'}\n")
    out = tmp_path / "sweep"
    with RayCluster(cpus=(1, 1)) as cluster:
        result = _sinav("sweep", "--configs", ",".join(map(str, good + broken)), "--episodes", "20", *SWEEP_FLAGS,
                        "--address", cluster.address, "--out", str(out), cwd=tmp_path)
        logs = cluster.logs()
    assert result.returncode == 1, result.stderr[-3000:] + logs    # one trial failed, the others finished
    assert "to run on the Ray cluster at" in result.stderr and "2 nodes, 2 CPUs" in result.stderr, result.stderr
    assert "tiny_broken_seed0 FAILED: sinav_sim.simulator.SimulatorError: " in result.stderr, result.stderr
    summary = json.loads((out / "results.json").read_text())
    assert [t["trial"] for t in summary["trials"]] == ["tiny_a_seed0", "tiny_b_seed0"]
    assert list(summary["failed"]) == ["tiny_broken_seed0"]
    assert "blocked.yaml: no free pose for the robot" in summary["failed"]["tiny_broken_seed0"]
    traceback = (out / "trials" / "tiny_broken_seed0" / "error.txt").read_text()
    assert traceback.startswith("ray::run_trial()") and 'sinav_core/sweep/trial.py", line' in traceback
    # The three trials started on both nodes (two single-CPU nodes run two trials at once).
    nodes = {json.loads((out / "trials" / f"{name}_seed0" / "attempt.json").read_text())["node"]
             for name in ("tiny_a", "tiny_b", "tiny_broken")}
    assert len(nodes) == 2
    # The table: Tables 5.1/5.2 columns, one row per config, one per seed, RLP4 and RLP3 chosen.
    table = (out / "results.md").read_text()
    header = next(line for line in table.splitlines() if line.startswith("| config |"))
    assert header.split(" | ")[1:9] == ["state", "BN", "r_col", "δ", "α", "actor", "critic", "algorithm"]
    for name in ("tiny_a", "tiny_b"):
        row = next(line for line in table.splitlines() if line.startswith(f"| {name} |")).split(" | ")
        assert row[1:10] == ["14 (clusters)", "no", "-200", "4", "100", "16", "16", "DDPG", "1"], row
        assert f"| {name}_seed0 | 0 | " in table
        assert (out / "curves" / f"{name}.png").stat().st_size > 1000
    assert [s["system"] for s in summary["rlp"]] == ["SI+RLP3", "SI+RLP4"]
    assert all(Path(s["policy"]).is_file() for s in summary["rlp"])
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [(r["config"], r["seed"]) for r in rows] == [("tiny_a", "0"), ("tiny_a", "mean"), ("tiny_a", "std"),
                                                         ("tiny_b", "0"), ("tiny_b", "mean"), ("tiny_b", "std")]
    assert summary["usage"]["trials_run"] == 2 and summary["usage"]["trial_cpu_seconds"] > 0
    _same_as_sinav_train(tmp_path, good[0], out / "trials" / "tiny_a_seed0", 20)


def _wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


@pytest.mark.slow
def test_a_stopped_sweep_resumes_where_it_stopped(tmp_path):
    first, second = _configs(tmp_path, "tiny_a", "tiny_b")
    out = tmp_path / "sweep"
    argv = [SINAV, "sweep", "--configs", f"{first},{second}", "--episodes", "40", *SWEEP_FLAGS,
            "--max-concurrent", "1", "--out", str(out)]
    trials = out / "trials"
    with (tmp_path / "killed.log").open("wb") as log:
        sweep = subprocess.Popen(argv, cwd=tmp_path, env=_env(), stdout=log, stderr=subprocess.STDOUT,
                                 start_new_session=True)
        try:
            # The first trial finished, the second checkpointed at least once: stop the sweep as
            # `kill` or a batch scheduler does; its embedded Ray and the running trial stop with it.
            _wait_for(lambda: (trials / "tiny_b_seed0" / "train" / "checkpoint.pt").is_file(), 240,
                      "the second trial's first checkpoint")
            assert (trials / "tiny_a_seed0" / "result.json").is_file()
            assert not (trials / "tiny_b_seed0" / "result.json").is_file()
            os.kill(sweep.pid, signal.SIGTERM)
            assert sweep.wait(timeout=60) == 130
        finally:
            if sweep.poll() is None:
                os.killpg(sweep.pid, signal.SIGKILL)
                sweep.wait()
    assert "interrupted: rerun the same command to resume" in (tmp_path / "killed.log").read_text()
    worker = json.loads((trials / "tiny_b_seed0" / "attempt.json").read_text())["pid"]
    _wait_for(lambda: not Path(f"/proc/{worker}").exists(), 30, "the stopped trial's worker to exit")
    finished_before = (trials / "tiny_a_seed0" / "result.json").read_text()

    rerun = subprocess.run(argv, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert "2 trials: 1 finished in an earlier run (skipped), 1 to run" in rerun.stderr
    assert (trials / "tiny_a_seed0" / "result.json").read_text() == finished_before
    resumed = json.loads((trials / "tiny_b_seed0" / "result.json").read_text())
    assert 10 <= resumed["resumed_from"] < 40
    assert "tiny_b_seed0 done in" in rerun.stderr and f"(resumed at episode {resumed['resumed_from']})" in rerun.stderr
    summary = json.loads((out / "results.json").read_text())
    assert [t["trial"] for t in summary["trials"]] == ["tiny_a_seed0", "tiny_b_seed0"] and not summary["failed"]
    # Every episode once; those before the stop as `sinav train` in one go plays them. (From a
    # periodic checkpoint the rest would be the same too; a trial that saved its checkpoint as it
    # was stopped, in the middle of an episode, goes on from there, as `sinav train` after Ctrl-C.)
    episodes = _rows(trials / "tiny_b_seed0" / "train" / "episodes.csv")
    assert [int(row["episode"]) for row in episodes] == list(range(40))
    outside = _train_outside(tmp_path, second, resumed["resumed_from"])
    assert episodes[:resumed["resumed_from"]] == _rows(outside / "episodes.csv")


@pytest.mark.slow
def test_a_trial_whose_worker_is_killed_is_rerun_by_ray_from_its_checkpoint(tmp_path):
    (config,) = _configs(tmp_path, "tiny_a")
    out = tmp_path / "sweep"
    trial = out / "trials" / "tiny_a_seed0"
    with (tmp_path / "sweep.log").open("wb") as log:
        sweep = subprocess.Popen([SINAV, "sweep", "--configs", str(config), "--episodes", "40", *SWEEP_FLAGS,
                                  "--out", str(out)], cwd=tmp_path, env=_env(), stdout=log, stderr=subprocess.STDOUT,
                                 start_new_session=True)
        try:
            _wait_for(lambda: (trial / "train" / "checkpoint.pt").is_file(), 240, "the trial's first checkpoint")
            worker = json.loads((trial / "attempt.json").read_text())["pid"]
            os.kill(worker, signal.SIGKILL)         # the trial's process dies; the sweep goes on
            assert sweep.wait(timeout=240) == 0, (tmp_path / "sweep.log").read_text()[-3000:]
        finally:
            if sweep.poll() is None:
                os.killpg(sweep.pid, signal.SIGKILL)
                sweep.wait()
    result = json.loads((trial / "result.json").read_text())
    assert result["resumed_from"] >= 10 and json.loads((trial / "attempt.json").read_text())["pid"] != worker
    _same_as_sinav_train(tmp_path, config, trial, 40)


@pytest.mark.slow
def test_eval_on_ray_equals_one_worker(tmp_path):
    from sinav_core.ddpg.policy import SHIPPED_POLICY

    common = ["eval", "--checkpoint", f"shipped={SHIPPED_POLICY}", "--baselines", "random", "--worlds",
              "static_1,dynamic_1", "--trials", "2", "--max-actions", "8", "--no-pictures"]
    outputs = {}
    for name, flags in (("one", ["--workers", "1"]), ("ray", ["--ray"])):
        result = _sinav(*common, *flags, "--out", str(tmp_path / name), cwd=tmp_path)
        assert result.returncode == 0, result.stderr[-3000:]
        lines = (tmp_path / name / "trials.jsonl").read_text().splitlines()
        outputs[name] = sorted(lines)
        assert len(lines) == 8
    assert outputs["ray"] == outputs["one"]
    assert (tmp_path / "ray" / "evaluation.json").read_text() == (tmp_path / "one" / "evaluation.json").read_text()
