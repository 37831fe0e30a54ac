"""The ``sinav`` command line: one entry point, one subcommand per job (listed in README.md).

Each subcommand lives in its own module with a ``register(subparsers)`` function that adds its
parser and sets ``handler``; heavy imports (torch, ODE) happen inside the handlers so that
``sinav --help`` stays instant.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

__all__ = ["main", "build_parser"]

#: Modules under sinav_core.cli that provide subcommands, in --help order.
SUBCOMMAND_MODULES = ("demo", "doctor", "sim", "bench", "train", "evaluate", "experiment", "bag")

_DESCRIPTION = """\
sinav: shared-intelligence navigation for a TIAGo-class robot, with a DDPG subgoal policy.

Every job that runs outside ROS goes through this command; ROS users get the same functionality
through roslaunch files and rosrun nodes. Run `sinav SUBCOMMAND --help` for each job's options."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sinav", description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    subparsers = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(f"sinav_core.cli.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    # rospy logs its own start-up chatter at INFO through the root logger; keep it out of the CLI.
    for noisy in ("rospy", "rosout", "rosgraph", "rosmaster"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    if not hasattr(args, "handler"):
        parser.print_help()
        return 2
    return int(args.handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
