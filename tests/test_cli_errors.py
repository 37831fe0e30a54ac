"""Misusing the command line gives one clear line on stderr (naming what is wrong: the file, field
or value, and what is valid), exit code 2, no traceback, and nothing written."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from sinav_core.paths import WORKSPACE_ROOT

SINAV = str(WORKSPACE_ROOT / "sinav")


def _run(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([SINAV, *argv], cwd=cwd, capture_output=True, text=True, timeout=120)


def _worlds(folder: Path) -> dict[str, Path]:
    files = {
        "binary": b"\x00\x01\x02 not yaml",
        "field": b"name: bad\nwalls: 3\n",
        "start_in_box": (b"name: blocked\nwalls: []\nboxes:\n  - {name: crate, center: [0, 0], size: [2, 2]}\n"
                         b"start: {center: [0.0, 0.0], size: [0.2, 0.2]}\ngoal: {center: [3, 3], size: [1, 1]}\n"),
    }
    paths = {}
    for name, data in files.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_bytes(data)
    return paths


@pytest.mark.parametrize(("case", "expected"), [
    ("binary", "binary.yaml"), ("field", "'walls'"), ("start_in_box", "start_in_box.yaml"),
])
def test_a_bad_world_file_is_one_line(tmp_path, case, expected):
    world = _worlds(tmp_path)[case]
    out = tmp_path / "out"
    result = _run("demo", "--goal-driven", "--planner", "--world", str(world), "--goals", "1", "--out", str(out),
                  cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and expected in lines[0] and "Traceback" not in result.stderr, result.stderr
    assert not (out / "demo.csv").exists()


@pytest.mark.parametrize("content", [b"", b"\x15\x03 not a torch file"])
def test_a_corrupt_or_empty_policy_names_the_file(tmp_path, content):
    policy = tmp_path / "broken.pt"
    policy.write_bytes(content)
    result = _run("eval-policy", str(policy), "--episodes", "1", cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "broken.pt" in lines[0], result.stderr


def test_an_unknown_config_lists_the_shipped_ones(tmp_path):
    result = _run("train", "--config", "nonexistent", "--episodes", "1", "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert result.returncode == 2 and "sinav_agent4" in result.stderr and len(result.stderr.splitlines()) == 1
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("argv", [
    ("demo", "--goal-driven", "--goals", "-3"),
    ("bench", "nav", "--trials", "0"),
    ("experiment", "si", "--runs", "0"),
    ("train", "--episodes", "-5", "--out", "run"),
    ("eval", "--trials", "-1", "--out", "evaluation"),
    ("nonsense",),
])
def test_bad_arguments_are_one_line_and_write_nothing(tmp_path, argv):
    result = _run(*argv, cwd=tmp_path)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--help" in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []


def test_debug_shows_the_traceback(tmp_path):
    world = _worlds(tmp_path)["field"]
    result = _run("--debug", "demo", "--goal-driven", "--planner", "--world", str(world), cwd=tmp_path)
    assert result.returncode != 0 and "Traceback" in result.stderr


def test_soak_out_of_range_is_one_line_and_writes_nothing(tmp_path):
    result = _run("soak", "--hours", "-1", "--out", "soak", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == ["sinav soak: command line: hours must be > 0, got -1.0"]
    assert list(tmp_path.iterdir()) == []
