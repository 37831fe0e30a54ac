"""``sinav doctor``: check that the runtime is complete, and say how to fix what is not."""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from sinav_core.paths import WORKSPACE_ROOT

__all__ = ["Check", "run_checks", "register"]

_SETUP_FIX = f"run {WORKSPACE_ROOT / 'setup.sh'}"


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str
    fix: str = ""


def _version(module: str, mod: object) -> str:
    version = getattr(mod, "__version__", None)
    if version is None:
        try:
            version = importlib.metadata.version(module)
        except importlib.metadata.PackageNotFoundError:
            version = ""
    return str(version)


def _import(module: str, fix: str) -> Callable[[], Check]:
    def check() -> Check:
        try:
            mod = importlib.import_module(module)
        except Exception as exc:  # noqa: BLE001 - any import failure is what the doctor reports
            return Check(module, False, f"cannot import {module}: {exc}", fix)
        return Check(module, True, f"{_version(module, mod)} {getattr(mod, '__file__', None) or ''}".strip())
    return check


def check_interpreter() -> Check:
    base = Path(sys.base_prefix)
    in_venv = sys.prefix != sys.base_prefix
    if not in_venv or base != Path("/usr"):
        return Check("interpreter", False,
                     f"{sys.executable} (base {base}) is not a venv on /usr/bin/python3",
                     f"{_SETUP_FIX}, then use {WORKSPACE_ROOT / '.venv/bin/python'} or source devel/setup.bash")
    return Check("interpreter", True, f"{sys.executable} (Python {sys.version.split()[0]}, venv on /usr/bin/python3)")


def check_pyode() -> Check:
    try:
        import ode
    except ImportError as exc:
        return Check("pyode", False, f"cannot import ode: {exc}", "apt-get install python3-pyode (or ./setup.sh)")
    missing = [name for name in ("World", "Space", "Plane2DJoint") if not hasattr(ode, name)]
    if missing:
        return Check("pyode", False, f"ode lacks {missing}", "install Debian's python3-pyode (libode 0.16)")
    return Check("pyode", True, f"{ode.__file__} (ParamFMax constant is off by 2: sinav uses 5)")


def check_torch() -> Check:
    try:
        import torch
    except ImportError as exc:
        return Check("torch", False, f"cannot import torch: {exc}", _SETUP_FIX)
    return Check("torch", True, f"{torch.__version__}, {torch.get_num_threads()} CPU threads, "
                                f"CUDA {'available' if torch.cuda.is_available() else 'not used'}")


def check_typestore() -> Check:
    try:
        from sinav_core.bags import EXTRA_PACKAGES, sinav_typestore
        store = sinav_typestore()
    except Exception as exc:  # noqa: BLE001
        return Check("rosbags typestore", False, f"cannot build the sinav typestore: {exc}", _SETUP_FIX)
    count = sum(1 for name in store.fielddefs if name.split("/")[0] in EXTRA_PACKAGES)
    return Check("rosbags typestore", True, f"{count} types registered from {', '.join(EXTRA_PACKAGES)}")


def check_devel_space() -> Check:
    setup = WORKSPACE_ROOT / "devel" / "setup.bash"
    if not setup.is_file():
        return Check("catkin devel space", False, f"{setup} missing: workspace not built", _SETUP_FIX)
    package_path = os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)
    if not {str(WORKSPACE_ROOT), str(WORKSPACE_ROOT / "src")} & set(package_path):
        return Check("catkin devel space", False,
                     f"ROS_PACKAGE_PATH={os.pathsep.join(package_path)!r} lacks the workspace {WORKSPACE_ROOT}",
                     f"source {setup}")
    try:
        from sinav_msgs.msg import Event  # noqa: F401
    except ImportError as exc:
        return Check("catkin devel space", False, f"generated messages not importable: {exc}", _SETUP_FIX)
    return Check("catkin devel space", True, f"{setup}; sinav_msgs generated")


def check_roscore() -> Check:
    from sinav_core.testing import RosCore, RosCoreError

    with tempfile.TemporaryDirectory(prefix="sinav-doctor-") as home:
        start = time.monotonic()
        try:
            with RosCore(Path(home)) as core:
                elapsed = time.monotonic() - start
                return Check("roscore", True, f"started on {core.uri} in {elapsed:.1f} s and stopped")
        except RosCoreError as exc:
            return Check("roscore", False, str(exc), "apt-get install ros-core (or ./setup.sh)")


def check_ray() -> Check:
    """Ray (sinav sweep, sinav eval --ray): an embedded local instance starts and stops."""
    try:
        import ray
    except ImportError as exc:
        return Check("ray", False, f"cannot import ray: {exc}", _SETUP_FIX)
    from sinav_core.raytasks import connect

    start = time.monotonic()
    try:
        with connect() as cluster:
            elapsed = time.monotonic() - start
    except Exception as exc:  # noqa: BLE001 - any start failure is what the doctor reports
        return Check("ray", False, f"ray {ray.__version__}: a local instance did not start: {exc}",
                     "see /tmp/ray/session_latest/logs; check free memory and /dev/shm")
    return Check("ray", True, f"{ray.__version__}: a local instance ({cluster.cpus:g} CPUs) started in "
                              f"{elapsed:.1f} s and stopped")


CHECKS: tuple[Callable[[], Check], ...] = (
    check_interpreter,
    _import("rospy", "apt-get install python3-rospy (or ./setup.sh)"),
    _import("rosbag", "apt-get install python3-rosbag (or ./setup.sh)"),
    _import("dynamic_reconfigure", "apt-get install python3-dynamic-reconfigure (or ./setup.sh)"),
    check_pyode,
    check_torch,
    _import("numpy", _SETUP_FIX),
    _import("sklearn", _SETUP_FIX),
    _import("filterpy", _SETUP_FIX),
    _import("rosbags", _SETUP_FIX),
    check_typestore,
    check_devel_space,
    check_roscore,
    check_ray,
)


def run_checks() -> list[Check]:
    return [check() for check in CHECKS]


def _handle(args: argparse.Namespace) -> int:
    checks = run_checks()
    if args.json:
        print(json.dumps([asdict(c) for c in checks], indent=2))
    else:
        color = sys.stdout.isatty()
        for c in checks:
            mark = ("\033[32m✔\033[0m" if c.ok else "\033[31m✘\033[0m") if color else ("OK  " if c.ok else "FAIL")
            print(f"{mark} {c.name}: {c.detail}")
            if not c.ok:
                print(f"     fix: {c.fix}")
        failed = sum(not c.ok for c in checks)
        print(f"{len(checks) - failed} of {len(checks)} checks passed")
    return 0 if all(c.ok for c in checks) else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "doctor", help="check the runtime (interpreter, ROS, ODE, torch, rosbags, workspace, roscore, Ray)",
        description="Check every part of the runtime sinav needs; for each failure, say what is wrong "
                    "and how to fix it. Exits 1 if any check fails.")
    parser.add_argument("--json", action="store_true", help="print the checks as a JSON list")
    parser.set_defaults(handler=_handle)
