"""Ray for sinav's parallel jobs (the training sweep, evaluation trials): connect to an embedded
local Ray or an existing cluster, and run a function over items as Ray tasks.

A task is a plain module-level function of one picklable argument; Ray ships it by reference, so
every node must import the same sinav workspace (docs/sweeps.md). A task whose worker process dies
(killed, out of memory, its node lost) is retried by Ray; an exception raised by the function is
not retried but returned as the task's error, so one failing item never stops the others.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import socket
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from sinav_core.interrupts import signals_interrupt

__all__ = ["LOCAL", "RETRIES_ON_WORKER_DEATH", "ClusterInfo", "Finished", "RayConnectError", "connect",
           "imap_unordered"]

#: ``connect``'s address for a new Ray instance on this machine, started with the driver and stopped with it.
LOCAL = "local"
_ANSI_COLOUR = re.compile(r"\x1b\[[0-9;]*m")      # Ray colours the task's name in its error texts
#: Times Ray reruns a task whose worker process died (a rerun of a training resumes from its checkpoint).
RETRIES_ON_WORKER_DEATH = 2


class RayConnectError(ConnectionError):
    """No Ray cluster could be reached (or started) at the given address."""


@dataclass(frozen=True)
class ClusterInfo:
    address: str
    nodes: int
    cpus: float
    max_node_cpus: float     # the most CPUs one node has: a task asking for more never starts

    def describe(self) -> str:
        where = "an embedded local Ray" if self.address == LOCAL else f"the Ray cluster at {self.address}"
        return f"{where}: {self.nodes} node{'s' * (self.nodes != 1)}, {self.cpus:g} CPUs"


@dataclass(frozen=True)
class Finished:
    """A task that ended: its item and either its result or its error (the exception's text with the
    traceback of the worker)."""

    item: Any
    result: Any = None
    error: str = ""

    @property
    def error_line(self) -> str:
        """The error's last line (the exception type and message)."""
        lines = [line.strip() for line in self.error.splitlines() if line.strip()]
        return lines[-1] if lines else ""


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail at once when nothing listens at HOST:PORT (ray.init would retry for minutes)."""
    host, _, port = address.rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except (OSError, ValueError) as exc:
        raise RayConnectError(f"--address {address}: no Ray head answers there ({exc}); start one with "
                              f"`ray start --head` and give the address it prints (docs/sweeps.md)") from exc


@contextlib.contextmanager
def connect(address: str = LOCAL) -> Iterator[ClusterInfo]:
    """Ray for the ``with`` block: ``LOCAL`` starts an embedded instance with this machine's cores
    (no service to start beforehand), any other address (HOST:PORT) attaches to that running
    cluster (``ray start --head``). Ray is shut down (the embedded instance stopped, this driver's
    tasks ended) when the block exits, however it exits; SIGTERM and SIGINT raise KeyboardInterrupt
    in it (sinav_core.interrupts)."""
    # No usage reports to Ray's servers: sinav reaches no network beyond its package registries.
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    if address != LOCAL:
        _check_reachable(address)
    import ray

    options: dict[str, Any] = {"include_dashboard": False} if address == LOCAL else {}
    try:
        ray.init(address=address, logging_level=logging.WARNING, **options)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        message = " ".join(str(exc).split())
        raise RayConnectError(f"--address {address}: no Ray cluster could be reached there ({message}); start "
                              f"one with `ray start --head` (docs/sweeps.md)") from exc
    try:
        nodes = [node for node in ray.nodes() if node.get("Alive")]
        # After ray.init, which installs Ray's own SIGTERM handler: a SIGTERM or SIGINT interrupts the
        # block like Ctrl-C, so Ray is always shut down below.
        with signals_interrupt():
            yield ClusterInfo(address, len(nodes), float(ray.cluster_resources().get("CPU", 0.0)),
                              max((float(node["Resources"].get("CPU", 0.0)) for node in nodes), default=0.0))
    finally:
        ray.shutdown()


def imap_unordered(function: Callable[[Any], Any], items: Iterable[Any], num_cpus: float = 1,
                   max_in_flight: int | None = None, tick_s: float | None = None) -> Iterator[Finished | None]:
    """Run ``function(item)`` for every item as a Ray task needing ``num_cpus`` CPUs (inside
    ``connect``); yield each task as it finishes, in any order. At most ``max_in_flight`` tasks are
    submitted at once (default: all; Ray starts as many as the cluster's CPUs allow). With
    ``tick_s``, ``None`` is yielded every ``tick_s`` seconds in which no task finished (a caller's
    moment to report progress)."""
    import ray

    remote = ray.remote(function).options(num_cpus=num_cpus, max_retries=RETRIES_ON_WORKER_DEATH)
    waiting = list(items)
    in_flight: dict[Any, Any] = {}
    while waiting or in_flight:
        while waiting and (max_in_flight is None or len(in_flight) < max_in_flight):
            item = waiting.pop(0)
            in_flight[remote.remote(item)] = item
        done, _ = ray.wait(list(in_flight), num_returns=1, timeout=tick_s)
        if not done:
            yield None
            continue
        for ref in done:
            item = in_flight.pop(ref)
            try:
                finished = Finished(item, result=ray.get(ref))
            except ray.exceptions.RayError as exc:
                finished = Finished(item, error=_ANSI_COLOUR.sub("", str(exc)) or type(exc).__name__)
            yield finished
