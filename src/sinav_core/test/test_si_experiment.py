"""End to end, the shared-intelligence experiment on a small world: a 6 x 4 m room with one box and
two targets 2.0 and 2.6 m apart. ``run_si`` reaches both targets without a collision; ``sinav
experiment si`` writes a well-formed Table 5.9 (Markdown, CSV, JSON with the six metric
definitions), the trajectory picture and runs.jsonl, and a second identical run gives the same
runs.jsonl (same seed, same results)."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import pytest

from sinav_core.cli import main
from sinav_core.si.experiment import ExperimentParams, run_si
from sinav_core.testing import small_room

ROOT = Path(__file__).resolve().parents[3]        # the workspace: ./sinav lives here

METRICS = {"GA_P", "SA", "APL", "MD", "AT_P", "ANUI"}


@pytest.fixture
def world(tmp_path: Path) -> Path:
    return small_room(tmp_path)


def test_run_si_reaches_both_targets_without_a_collision(world):
    run = run_si("si", seed=0, params=ExperimentParams(world=str(world)))
    assert [leg.target for leg in run.legs] == [1, 2]
    assert all(leg.reached and not leg.collided for leg in run.legs), run.legs
    assert [leg.reason for leg in run.legs] == ["reached", "reached"]
    assert run.path_length > 3.0                      # at least the 2.0 + 2.6 m minus the target radii
    assert run.clearance.size > 0 and run.clearance.min() > 0.0


def test_cli_writes_table_5_9_and_repeats_itself(world, tmp_path):
    out = tmp_path / "out"
    args = ["experiment", "si", "--runs", "1", "--systems", "si", "--world", str(world)]
    done = subprocess.run([str(ROOT / "sinav"), *args, "--out", str(out)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert "| si | 1 | 100.00 |" in done.stdout

    md = (out / "table5_9.md").read_text()
    lines = md.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| system |"))
    assert lines[header].count("|") == 9 and lines[header + 1] == "|" + "---|" * 8
    assert lines[header + 2].startswith("| si | 1 | 100.00 | 100.00 |")
    assert all(f"**{name}**" in md for name in METRICS)
    assert "- si: none" in md

    rows = list(csv.DictReader((out / "table5_9.csv").open()))
    assert len(rows) == 1
    assert rows[0]["system"] == "si" and float(rows[0]["ga_p"]) == 100.0 and float(rows[0]["sa"]) == 100.0

    table = json.loads((out / "table5_9.json").read_text())
    assert set(table["definitions"]) == METRICS
    assert all(isinstance(text, str) and text for text in table["definitions"].values())
    assert len(table["systems"]) == 1
    assert table["systems"][0]["system"] == "si" and table["systems"][0]["ga_p"] == 100
    assert table["setup"]["targets"] == 2

    assert (out / "trajectories.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(records) == 1 and [leg["reached"] for leg in records[0]["legs"]] == [True, True]

    again = tmp_path / "again"
    assert main([*args, "--out", str(again)]) == 0       # in process this time: the same result
    assert (again / "runs.jsonl").read_text() == (out / "runs.jsonl").read_text()


@pytest.mark.slow
def test_accuracy_sweep_with_rl_writes_one_table_per_accuracy_and_the_plot(world, tmp_path):
    """Two user accuracies, SI and SI + the shipped policy, two worker processes: one Table 5.9 per
    accuracy, the sweep table and plot, decision pictures, and the same results as one worker."""
    out = tmp_path / "sweep"
    args = ["experiment", "si", "--runs", "1", "--systems", "si,si+rl", "--world", str(world),
            "--user-accuracy", "1.0,0.6", "--grids-at", "1.0"]
    assert main([*args, "--workers", "2", "--out", str(out)]) == 0
    for folder in ("accuracy_1.00", "accuracy_0.60"):
        table = json.loads((out / folder / "table5_9.json").read_text())
        assert [s["system"] for s in table["systems"]] == ["si", "si+rl"]
        assert (out / folder / "decisions" / "si+rl_t0001.00.png").read_bytes().startswith(b"\x89PNG")
    rows = list(csv.DictReader((out / "accuracy.csv").open()))
    assert [(r["accuracy"], r["system"]) for r in rows] == [("1.0", "si"), ("1.0", "si+rl"), ("0.6", "si"),
                                                            ("0.6", "si+rl")]
    assert (out / "accuracy.png").read_bytes().startswith(b"\x89PNG")
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    assert (tmp_path / "serial" / "runs.jsonl").read_text() == (out / "runs.jsonl").read_text()


@pytest.mark.parametrize("systems, message", [("si,si", "duplicate"), ("rl", "cannot read 'rl'"),
                                               ("si+x=/no/such.pt", "not found")])
def test_bad_systems_are_one_clear_line(systems, message, capsys):
    assert main(["experiment", "si", "--systems", systems, "--out", "/nonexistent/never_written"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not Path("/nonexistent/never_written").exists()
