"""A real multi-node Ray cluster on this machine: a head and worker nodes, each a ``ray start
--block`` process as a person would start them (docs/sweeps.md), for the sweep's cluster tests.

Ray refuses loopback addresses for a cluster of several nodes, so the nodes use this machine's own
network address (traffic to it stays on the machine). The nodes get this process's environment
(the workspace's, from ./test.sh). Stopping sends each ``ray start --block``
SIGTERM, which stops that node's processes (raylet, object store, its workers) and only those;
whatever is left after the timeout is SIGKILLed by process group.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

from sinav_core.testing.roscore import free_port

__all__ = ["RayCluster", "RayClusterError"]

_READY = "This command will now block forever"
_ADDRESS = re.compile(r"ray start --address='([^']+)'")


class RayClusterError(RuntimeError):
    """A node did not start."""


class RayCluster:
    """``cpus``: one entry per node, the head first. ``address`` (HOST:PORT) once started."""

    def __init__(self, cpus: tuple[int, ...] = (1, 1), timeout_s: float = 60.0) -> None:
        self.cpus = cpus
        self.timeout_s = timeout_s
        self.address = ""
        self._nodes: list[tuple[subprocess.Popen, Path]] = []
        # Short: Ray's socket paths under it must fit in 107 characters.
        self.temp_dir = Path(tempfile.mkdtemp(prefix="sinav-ray-"))

    def _start_node(self, index: int, arguments: list[str]) -> str:
        log = self.temp_dir / f"node{index}.log"
        with log.open("wb") as handle:
            process = subprocess.Popen(
                [str(Path(sys.executable).parent / "ray"), "start", "--block", "--num-cpus", str(self.cpus[index]),
                 "--disable-usage-stats", "--temp-dir", str(self.temp_dir),
                 "--dashboard-agent-listen-port", str(free_port()), *arguments],
                stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)
        self._nodes.append((process, log))
        deadline = time.monotonic() + self.timeout_s
        while _READY not in (text := log.read_text(errors="replace")):
            if process.poll() is not None or time.monotonic() > deadline:
                raise RayClusterError(f"Ray node {index} did not start (exit code {process.poll()}):\n{text[-3000:]}")
            time.sleep(0.2)
        return text

    def start(self) -> RayCluster:
        # Ray's token authentication, where on, makes `ray start` refuse to run without a token;
        # the nodes on this machine share ~/.ray/auth_token (made once, kept if it exists).
        subprocess.run([str(Path(sys.executable).parent / "ray"), "get-auth-token", "--generate"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, timeout=60)
        try:
            text = self._start_node(0, ["--head", "--port", str(free_port()), "--include-dashboard", "false",
                                        "--ray-client-server-port", str(free_port())])
            match = _ADDRESS.search(text)
            if match is None:
                raise RayClusterError(f"the Ray head printed no address:\n{text[-3000:]}")
            self.address = match.group(1)
            for index in range(1, len(self.cpus)):
                self._start_node(index, ["--address", self.address])
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        for process, _ in reversed(self._nodes):
            if process.poll() is None:
                process.terminate()
        for process, _ in reversed(self._nodes):
            try:
                process.wait(timeout=self.timeout_s)
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            process.wait()
        self._nodes.clear()
        shutil.rmtree(self.temp_dir, ignore_errors=True)

    def logs(self) -> str:
        return "\n".join(log.read_text(errors="replace")[-2000:] for _, log in self._nodes if log.is_file())

    def __enter__(self) -> RayCluster:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
