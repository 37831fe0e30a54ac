"""Start a private, real ``roscore`` on a free port, with its own ROS_HOME and log directory.

Used by the test fixtures and by ``sinav doctor``. The master gets an isolated environment, so
tests never touch a user's running roscore.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
import xmlrpc.client
from pathlib import Path
from types import TracebackType

__all__ = ["RosCore", "RosCoreError", "free_port", "stop_process_group"]


class RosCoreError(RuntimeError):
    """The roscore could not be started or did not answer."""


def free_port() -> int:
    """A TCP port on the loopback interface that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def stop_process_group(process: subprocess.Popen, timeout_s: float) -> None:
    """SIGINT the process group (roslaunch then shuts its nodes down cleanly); SIGKILL it if it
    has not exited after ``timeout_s``."""
    if process.poll() is not None:
        return
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


class RosCore:
    """A roscore subprocess; use as a context manager or call :meth:`start` / :meth:`stop`.

    ``env`` is the environment a client process needs (ROS_MASTER_URI, ROS_HOME, ROS_LOG_DIR,
    ROS_IP); :meth:`apply_to_environ` copies it into this process before ``rospy.init_node``.
    """

    def __init__(self, home: Path, port: int | None = None, timeout_s: float = 20.0) -> None:
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}/"
        self.home = Path(home)
        self.timeout_s = timeout_s
        self._process: subprocess.Popen[bytes] | None = None
        self.env = {
            "ROS_MASTER_URI": self.uri,
            "ROS_HOME": str(self.home),
            "ROS_LOG_DIR": str(self.home / "log"),
            "ROS_IP": "127.0.0.1",
        }

    def client_env(self) -> dict[str, str]:
        """This process's environment with the master's variables applied (for subprocesses)."""
        env = {k: v for k, v in os.environ.items() if k != "ROS_HOSTNAME"}
        env.update(self.env)
        return env

    def apply_to_environ(self) -> None:
        os.environ.pop("ROS_HOSTNAME", None)
        os.environ.update(self.env)

    def is_online(self) -> bool:
        """True once the master answers and rosout publishes (roscore has finished starting)."""
        try:
            code, _, (publishers, _, _) = xmlrpc.client.ServerProxy(self.uri).getSystemState("/sinav_probe")
        except (OSError, xmlrpc.client.Error):
            return False
        return code == 1 and any(topic == "/rosout_agg" for topic, _ in publishers)

    def start(self) -> RosCore:
        (self.home / "log").mkdir(parents=True, exist_ok=True)
        self._log = open(self.home / "roscore.out", "wb")
        try:
            self._process = subprocess.Popen(
                ["roscore", "-p", str(self.port)], env=self.client_env(),
                stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)
        except FileNotFoundError as exc:
            raise RosCoreError("roscore not found on PATH: run ./setup.sh (Debian package ros-core)") from exc
        deadline = time.monotonic() + self.timeout_s
        while not self.is_online():
            if self._process.poll() is not None:
                output = (self.home / "roscore.out").read_text(errors="replace")[-2000:]
                raise RosCoreError(f"roscore exited with code {self._process.returncode}:\n{output}")
            if time.monotonic() > deadline:
                self.stop()
                raise RosCoreError(f"roscore on port {self.port} did not answer within {self.timeout_s} s")
            time.sleep(0.1)
        return self

    def stop(self) -> None:
        if self._process is not None:
            stop_process_group(self._process, timeout_s=10)
        self._process = None
        if hasattr(self, "_log"):
            self._log.close()

    def __enter__(self) -> RosCore:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
