"""`sinav sim render` and `sinav bench sim` as a user runs them."""

from __future__ import annotations

import json

import pytest

from sinav_core.cli import main
from sinav_sim.render import read_trajectory


def test_render_writes_png_with_trajectory(tmp_path):
    trajectory = tmp_path / "trajectory.csv"
    trajectory.write_text("t,x,y,yaw\n0,0,0,0\n1,0.5,0.2,0\n2,1.0,0.1,0\n")
    out = tmp_path / "office.png"
    assert main(["sim", "render", "--world", "office", "--trajectory", str(trajectory), "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 20_000


def test_bad_trajectory_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n1,oops\n")
    with pytest.raises(ValueError, match=r"bad.csv, line 3"):
        read_trajectory(bad)
    headless = tmp_path / "headless.csv"
    headless.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="columns 'x' and 'y'"):
        read_trajectory(headless)


def test_bench_sim_json(capsys):
    assert main(["bench", "sim", "--json", "--seconds", "2", "--worlds", "office,dynamic_1"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"rtf_physics", "rtf_sensors", "steps", "worlds"} <= set(result)
    assert set(result["worlds"]) == {"office", "dynamic_1"}
    assert result["steps"] == 4 * 100
    assert result["rtf_physics"] > result["rtf_sensors"] > 0
