"""Stopping a long job cleanly however it is stopped."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["signals_interrupt"]


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """SIGTERM (kill, a batch scheduler) and SIGINT raise KeyboardInterrupt in the block, so any way
    of stopping runs the job's clean-up (a training saves its checkpoint, a sweep stops its Ray) —
    also where a non-interactive shell started the process in the background with SIGINT ignored.
    Outside the main thread (where Python cannot take signals) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {number: signal.signal(number, interrupt) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
