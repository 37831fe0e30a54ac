"""Fixtures shared by every test directory of the workspace (see pytest.ini's testpaths)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

try:
    import sinav_msgs.msg
except ImportError as exc:  # pragma: no cover - a set-up problem, reported clearly
    raise pytest.UsageError(
        f"sinav_msgs is not importable ({exc}): run the tests with ./test.sh, or source devel/setup.bash first"
    ) from exc

from sinav_core.testing import RosCore


@pytest.fixture(scope="session")
def roscore(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RosCore]:
    """A real roscore on a free port with its own ROS_HOME and log dir, for the whole session.

    The session's environment points at it (rospy can only init once per process)."""
    with RosCore(tmp_path_factory.mktemp("ros_home")) as core:
        core.apply_to_environ()
        yield core


@pytest.fixture(scope="session")
def rospy_node(roscore: RosCore):
    """This test process as a rospy node attached to the session's roscore."""
    import rospy

    rospy.init_node("sinav_pytest", anonymous=True, disable_signals=True)
    yield rospy
    rospy.signal_shutdown("pytest session finished")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--run-slow", action="store_true",
                     help="also run the tests marked slow (CI runs them always: CI=true in the environment)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Slow tests (> ~20 s each) run in CI and with --run-slow; the default run stays fast."""
    if config.getoption("--run-slow") or os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow (CI=true runs it)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
