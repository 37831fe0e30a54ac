"""What the process uses of the machine: resident memory now and at its peak (Linux)."""

from __future__ import annotations

import os
import resource

__all__ = ["peak_rss_mb", "rss_mb"]


def rss_mb() -> float:
    """This process's resident memory now, in MiB (/proc/self/statm)."""
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_rss_mb() -> float:
    """This process's largest resident memory so far, in MiB (getrusage: kilobytes on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
