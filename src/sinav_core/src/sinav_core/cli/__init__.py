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
SUBCOMMAND_MODULES = ("demo", "doctor", "sim", "bench", "train", "sweep", "evaluate", "experiment", "bag", "soak")

_DESCRIPTION = """\
sinav: shared-intelligence navigation for a TIAGo-class robot, with a DDPG subgoal policy.

Every job that runs outside ROS goes through this command; ROS users get the same functionality
through roslaunch files and rosrun nodes. Run `sinav SUBCOMMAND --help` for each job's options."""


def _user_errors() -> tuple[type[BaseException], ...]:
    """The typed errors that mean a bad argument or input file (each names the file, field and
    value); anything else is a bug and keeps its traceback."""
    from sinav_core.bags.recorder import BagError
    from sinav_core.bags.replay import ReplayError
    from sinav_core.benchmarks.nav import NavCompareError
    from sinav_core.ddpg.config import ConfigError
    from sinav_core.ddpg.policy import PolicyFileError
    from sinav_core.params import ParamsError
    from sinav_core.paths import PackageNotFoundError
    from sinav_core.si.recorded import RecordingError
    from sinav_sim.simulator import SimulatorError
    from sinav_sim.world import WorldError

    return (BagError, ConfigError, FileNotFoundError, NavCompareError, PackageNotFoundError, ParamsError,
            PolicyFileError, RecordingError, ReplayError, SimulatorError, WorldError)


class _Parser(argparse.ArgumentParser):
    """A usage error is one line on stderr (what is wrong and where to look), exit code 2; every
    subcommand's parser is one of these (add_subparsers makes them of the parent's class)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="sinav", description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    parser.add_argument("--debug", action="store_true", dest="debug_traceback",
                        help="show the traceback of an error in the arguments or input files")
    subparsers = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", dest="command")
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
    try:
        return int(args.handler(args) or 0)
    except _user_errors() as exc:
        if args.debug_traceback:
            raise
        # One line: what is wrong, with the file / field / value the error names.
        message = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        print(f"{parser.prog} {args.command}: {message}" if getattr(args, "command", None) else message,
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
