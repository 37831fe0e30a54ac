"""The keyboard user node on a real roscore, typed at through a pseudo-terminal: arrows and a/d
arrive as /sinav/user_command in order, q / Ctrl-C / SIGTERM end it with code 0 and the terminal's
settings restored, a closed terminal ends it cleanly, and without a terminal it exits 1 with the
reason."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import termios
import time
import xmlrpc.client
from collections.abc import Callable
from pathlib import Path
from typing import IO

import pytest
import rosgraph

from sinav_core.ros.keyboard_user import NO_TERMINAL
from sinav_core.si.system import Command

pytestmark = pytest.mark.ros

NODE = ["rosrun", "sinav_core", "keyboard_user"]
SHIM = Path(__file__).resolve().parents[1] / "src" / "sinav_core" / "nodes" / "keyboard_user"
KEYS = [b"\x1b[D", b"d", b"a", b"\x1b[C"]
EXPECTED = [Command.LEFT, Command.RIGHT, Command.LEFT, Command.RIGHT]


class Terminal:
    """A pseudo-terminal: the node gets the slave side, the test types on and reads the master."""

    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        self.output = b""

    def drain(self) -> None:
        """Collects what the node wrote so far (a node writing to a full terminal would block)."""
        while select.select([self.master], [], [], 0)[0]:
            self.output += os.read(self.master, 4096)

    def wait(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            self.drain()
            assert time.monotonic() < deadline, f"{what} within {timeout_s} s; terminal: {self.text()!r}"
            time.sleep(0.05)
        self.drain()

    def text(self) -> str:
        return self.output.decode(errors="replace")

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:   # a test closed the master to hang the terminal up
                pass


@pytest.fixture
def terminal():
    term = Terminal()
    yield term
    term.close()


def start_in(terminal: Terminal, roscore, stderr: IO[str] | None = None) -> subprocess.Popen:
    # setsid --ctty: the node leads its own session with the pty as its controlling terminal, so a
    # typed Ctrl-C becomes SIGINT as in a real terminal.
    return subprocess.Popen(["setsid", "--ctty", *NODE], stdin=terminal.slave, stdout=terminal.slave,
                            stderr=stderr or terminal.slave, env=roscore.client_env())


def publishing_to(subscriber: str) -> bool:
    """True once the node's publisher holds the connection to ``subscriber``.

    The subscriber side counts the connection a little earlier; a message published in between is
    dropped, so the publisher's own bus info is asked."""
    probe = "/sinav_keyboard_probe"
    try:
        uri = rosgraph.Master(probe).lookupNode("/keyboard_user")
        code, _, connections = xmlrpc.client.ServerProxy(uri).getBusInfo(probe)
    except (rosgraph.MasterError, OSError, xmlrpc.client.Error):
        return False
    return code == 1 and any(c[1] == subscriber and c[2] == "o" and c[4] == "/sinav/user_command"
                             for c in connections)


@pytest.mark.parametrize("ending", ["q", "ctrl-c", "sigterm"])
def test_keys_are_published_in_order_and_the_terminal_is_restored(rospy_node, roscore, terminal, ending):
    from sinav_msgs.msg import UserCommand

    received: list[UserCommand] = []
    sub = rospy_node.Subscriber("/sinav/user_command", UserCommand, received.append)
    before = termios.tcgetattr(terminal.slave)
    node = start_in(terminal, roscore)
    try:
        terminal.wait(lambda: "q or Ctrl-C" in terminal.text() or node.poll() is not None, 60, "help text")
        assert node.poll() is None, terminal.text()
        assert "/sinav/user_command" in terminal.text()
        assert not termios.tcgetattr(terminal.slave)[3] & termios.ECHO, "the node runs the terminal without echo"
        terminal.wait(lambda: publishing_to(rospy_node.get_name()), 30, "the node's publisher connected")
        for key in KEYS:
            os.write(terminal.master, key)
            time.sleep(0.05)
        terminal.wait(lambda: len(received) >= len(KEYS), 10, "four /sinav/user_command messages")
        assert [m.command for m in received] == EXPECTED
        assert all(not m.header.stamp.is_zero() for m in received)
        echoed = [line.strip() for line in terminal.text().splitlines() if line.strip() in ("LEFT", "RIGHT")]
        assert echoed == [c.name for c in EXPECTED]

        if ending == "q":
            os.write(terminal.master, b"q")
        elif ending == "ctrl-c":
            os.write(terminal.master, b"\x03")
        else:
            node.send_signal(signal.SIGTERM)
        terminal.wait(lambda: node.poll() is not None, 5, f"exit after {ending}")
        assert node.returncode == 0, terminal.text()
        assert "Traceback" not in terminal.text()
        assert termios.tcgetattr(terminal.slave) == before
    finally:
        sub.unregister()
        if node.poll() is None:
            node.kill()
            node.wait()


def test_without_a_terminal_it_exits_1_with_the_reason(roscore):
    result = subprocess.run(NODE, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                            env=roscore.client_env(), timeout=60)
    assert result.returncode == 1
    assert NO_TERMINAL in result.stderr
    assert "Traceback" not in result.stdout + result.stderr


@pytest.mark.parametrize("controlling", [True, False], ids=["controlling-terminal", "no-controlling-terminal"])
def test_a_closed_terminal_ends_the_node_cleanly(roscore, terminal, tmp_path, controlling):
    """Closing the terminal window: SIGHUP when it is the node's controlling terminal (rosrun in
    a terminal, xterm -e), end of input otherwise."""
    stderr = tmp_path / "stderr.txt"
    with stderr.open("w") as err:
        if controlling:
            node = start_in(terminal, roscore, stderr=err)
        else:
            node = subprocess.Popen([SHIM], stdin=terminal.slave, stdout=terminal.slave, stderr=err,
                                    env=roscore.client_env(), start_new_session=True)
    try:
        terminal.wait(lambda: "q or Ctrl-C" in terminal.text() or node.poll() is not None, 60, "help text")
        os.close(terminal.master)
        assert node.wait(timeout=5) == 0, stderr.read_text()
        assert "Traceback" not in stderr.read_text()
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
