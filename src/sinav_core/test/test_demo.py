"""`sinav demo` runs end to end and writes its table and picture."""

from __future__ import annotations

import csv

from sinav_core.cli import main


def test_demo_reaches_goals_and_writes_outputs(tmp_path, capsys):
    assert main(["demo", "--planner", "--world", "static_1", "--goals", "2", "--seed", "3", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader((tmp_path / "demo.csv").open()))
    assert [r["result"] for r in rows] == ["succeeded", "succeeded"]
    assert all(int(r["collisions"]) == 0 for r in rows)
    assert (tmp_path / "trajectory.png").read_bytes().startswith(b"\x89PNG")
    assert "| goal | x | y | result |" in capsys.readouterr().out
