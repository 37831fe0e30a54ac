"""`sinav demo` runs end to end and writes its table and picture."""

from __future__ import annotations

import csv
import json

import pytest

from sinav_core.cli import main


def test_demo_reaches_goals_and_writes_outputs(tmp_path, capsys):
    assert main(["demo", "--planner", "--world", "static_1", "--goals", "2", "--seed", "3", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader((tmp_path / "demo.csv").open()))
    assert [r["result"] for r in rows] == ["succeeded", "succeeded"]
    assert all(int(r["collisions"]) == 0 for r in rows)
    assert (tmp_path / "trajectory.png").read_bytes().startswith(b"\x89PNG")
    assert "| goal | x | y | result |" in capsys.readouterr().out


@pytest.mark.slow
def test_shared_intelligence_demo_compares_si_with_si_rl(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "table5_9.json").read_text())
    assert [s["system"] for s in table["systems"]] == ["si", "si+sinav_agent4"]
    assert all(s["ga_p"] >= 70.0 for s in table["systems"]), table["systems"]
    assert (tmp_path / "trajectories.png").read_bytes().startswith(b"\x89PNG")
    assert "| si+sinav_agent4 | 1 |" in capsys.readouterr().out
