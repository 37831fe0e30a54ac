"""`sinav bench nav-ros` end to end: one far trip through sim_navigation.launch on its own roscore
(a subprocess: the benchmark makes its process a ROS node)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_one_far_trip_through_ros_reports_its_outcome_and_the_command_lag():
    done = subprocess.run([sys.executable, "-m", "sinav_core.cli", "bench", "nav-ros", "--world", "static_1",
                           "--trips", "1", "--json"], capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout)
    assert result["world"] == "static_1" and result["rate"] == 1.0 and result["trips"] == 1
    assert result["success_rate"] == 1.0 and result["contact_trips"] == [], result
    # the control cycle runs on each tracks message: the next command mostly comes in the scan's
    # own clock tick (a free-running timer's up to a scan period later; test_time_and_stale_ros.py
    # checks the mechanism itself); two ticks allowed for a loaded machine
    assert 0.0 <= result["command_after_tracks_ms_median"] <= 40.0, result
    assert result["command_after_tracks_ms_p95"] < 100.0, result
