"""Where things are: the workspace, ROS package directories, message definitions.

Works with or without a sourced ROS environment: ROS_PACKAGE_PATH is searched first, then the
workspace's own ``src/``, then the system share directories Debian's ROS packages install into.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["WORKSPACE_ROOT", "PackageNotFoundError", "package_dir", "msg_dir"]

#: The catkin workspace this module lives in (…/src/sinav_core/src/sinav_core/paths.py).
WORKSPACE_ROOT = Path(__file__).resolve().parents[4]

_SYSTEM_SHARE_DIRS = (Path("/usr/share"), *sorted(Path("/opt/ros").glob("*/share")))


class PackageNotFoundError(LookupError):
    """A ROS package's directory could not be found."""


def _candidates(package: str) -> list[Path]:
    roots = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    roots += [WORKSPACE_ROOT / "src", *_SYSTEM_SHARE_DIRS]
    return [root / package for root in roots] + [root for root in roots if root.name == package]


def package_dir(package: str) -> Path:
    """The directory holding ``package``'s package.xml (source tree or share directory)."""
    for candidate in _candidates(package):
        if (candidate / "package.xml").is_file() or (candidate / "msg").is_dir():
            return candidate
    raise PackageNotFoundError(
        f"ROS package '{package}' not found in ROS_PACKAGE_PATH, {WORKSPACE_ROOT / 'src'} or "
        f"{', '.join(map(str, _SYSTEM_SHARE_DIRS))}; run ./setup.sh (it installs Debian's ROS packages)"
    )


def msg_dir(package: str) -> Path:
    """The directory of ``package``'s .msg files."""
    path = package_dir(package) / "msg"
    if not path.is_dir():
        raise PackageNotFoundError(f"ROS package '{package}' at {path.parent} has no msg/ directory")
    return path
