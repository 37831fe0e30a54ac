"""argparse value types that refuse what makes no sense before anything runs (argparse then prints
one usage line naming the flag and exits 2), and the one way a handler reports a user error."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable

__all__ = ["count", "non_negative_float", "positive_float", "ray_address", "usage_error"]


def usage_error(message: str) -> int:
    """A user error found by a handler: one line on stderr, exit code 2 (nothing written yet)."""
    print(message.replace("\n", "; "), file=sys.stderr)
    return 2


def count(text: str) -> int:
    """An integer >= 1 (episodes, trials, runs, goals, repeats)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _finite(text: str, admits: Callable[[float], bool], requirement: str) -> float:
    """``text`` as a finite number that ``admits``, else the usage error naming ``requirement``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number {requirement}, got {text!r}") from None
    if not math.isfinite(value) or not admits(value):
        raise argparse.ArgumentTypeError(f"must be a finite number {requirement}, got {text}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (durations, timeouts)."""
    return _finite(text, lambda value: value > 0, "> 0")


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (delays)."""
    return _finite(text, lambda value: value >= 0, ">= 0")


def ray_address(text: str) -> str:
    """A Ray cluster's address as `ray start --head` prints it: HOST:PORT."""
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT of a Ray head (as `ray start --head` prints it), "
                                         f"got {text!r}")
    return text
