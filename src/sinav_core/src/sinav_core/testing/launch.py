"""Run a real ``roslaunch`` against a :class:`RosCore` and wait for its topics."""

from __future__ import annotations

import subprocess
import time
import xmlrpc.client
from pathlib import Path
from types import TracebackType

from sinav_core.testing.roscore import RosCore, RosCoreError, stop_process_group

__all__ = ["RosLaunch"]


class RosLaunch:
    """``roslaunch PACKAGE FILE ARG:=VALUE ...`` as a subprocess with the core's environment.

    On exit it stops the launch (SIGINT, then SIGKILL) and deletes ``/use_sim_time`` so that later
    nodes on the same master start on wall time again."""

    def __init__(self, core: RosCore, package: str, launch_file: str, log: Path, **args: object) -> None:
        self.core = core
        self.command = ["roslaunch", "--wait", package, launch_file, *(f"{k}:={v}" for k, v in args.items())]
        self.log_path = log

    def start(self) -> RosLaunch:
        self._log = open(self.log_path, "wb")
        self.process = subprocess.Popen(self.command, env=self.core.client_env(), stdout=self._log,
                                        stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for_topics(self, *topics: str, timeout_s: float = 30.0) -> None:
        master = xmlrpc.client.ServerProxy(self.core.uri)
        deadline = time.monotonic() + timeout_s
        while True:
            _, _, published = master.getPublishedTopics("/sinav_test", "")
            missing = set(topics) - {name for name, _ in published}
            if not missing:
                return
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise RosCoreError(f"{' '.join(self.command)}: topics {sorted(missing)} never appeared "
                                   f"(exit code {self.process.poll()}):\n{self.output()[-3000:]}")
            time.sleep(0.1)

    def stop(self) -> None:
        stop_process_group(self.process, timeout_s=15)
        self._log.close()
        master = xmlrpc.client.ServerProxy(self.core.uri)
        if master.hasParam("/sinav_test", "/use_sim_time")[2]:
            master.deleteParam("/sinav_test", "/use_sim_time")

    def __enter__(self) -> RosLaunch:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
