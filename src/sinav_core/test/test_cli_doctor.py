"""The sinav command line: help texts, and a doctor that is green on a set-up workspace."""

from __future__ import annotations

import json
import subprocess

import pytest

from sinav_core.cli import build_parser, main
from sinav_core.cli.doctor import run_checks
from sinav_core.paths import WORKSPACE_ROOT, PackageNotFoundError, msg_dir, package_dir


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    assert "doctor" in capsys.readouterr().out


def test_no_subcommand_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "subcommands" in capsys.readouterr().out


def test_every_subcommand_has_help():
    parser = build_parser()
    choices = parser._subparsers._group_actions[0].choices
    for name, subparser in choices.items():
        assert subparser.description, f"sinav {name} has no description"


def test_doctor_all_green():
    failed = [c for c in run_checks() if not c.ok]
    assert not failed, "\n".join(f"{c.name}: {c.detail} (fix: {c.fix})" for c in failed)


def test_wrapper_doctor_json():
    result = subprocess.run([str(WORKSPACE_ROOT / "sinav"), "doctor", "--json"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    checks = json.loads(result.stdout)
    assert {c["name"] for c in checks} >= {"interpreter", "rospy", "pyode", "torch", "roscore"}
    assert all(c["ok"] for c in checks)


@pytest.mark.parametrize("argv", [["--help"], ["bench", "nav", "--help"], ["train", "--help"]])
def test_wrapper_help(argv):
    # The wrapper sources devel/setup.bash, which must not see the user's arguments.
    result = subprocess.run([str(WORKSPACE_ROOT / "sinav"), *argv], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "usage: sinav" in result.stdout


def test_setup_second_run_is_quiet():
    result = subprocess.run([str(WORKSPACE_ROOT / "setup.sh"), "--quiet"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""


def test_package_lookup():
    assert (package_dir("sinav_msgs") / "package.xml").is_file()
    assert (msg_dir("tf2_msgs") / "TFMessage.msg").is_file()
    with pytest.raises(PackageNotFoundError, match="no_such_pkg"):
        package_dir("no_such_pkg")
