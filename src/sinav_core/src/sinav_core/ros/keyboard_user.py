"""Keyboard user node: the user's LEFT / RIGHT commands typed on a terminal, like
teleop_twist_keyboard.

Publishes /sinav/user_command (sinav_msgs/UserCommand, header.stamp = now) for each key: left arrow
or ``a`` LEFT, right arrow or ``d`` RIGHT; ``q`` or Ctrl-C quits, other keys are ignored. No
parameters.

The node reads single key presses, so it needs a terminal on stdin (``rosrun sinav_core
keyboard_user``, or ``launch-prefix="xterm -e"`` in a launch file); without one it exits 1 with that
reason. The terminal is put in cbreak mode (no echo, no line buffering; Ctrl-C still raises SIGINT)
and its settings are restored however the node ends: ``q``, Ctrl-C, SIGTERM, rospy shutdown or a
closed terminal.
"""

from __future__ import annotations

import dataclasses
import os
import select
import signal
import sys
import termios
import tty

import rospy
from sinav_msgs.msg import UserCommand

from sinav_core.si.system import Command

__all__ = ["Keys", "KeyboardUser", "decode_keys", "main"]

TOPIC = "/sinav/user_command"
NO_TERMINAL = ("keyboard_user needs a terminal on stdin; run it with rosrun in a terminal, "
               "or launch it with launch-prefix='xterm -e'")
HELP = f"""\
Reading user commands from the keyboard and publishing them on {TOPIC}
---------------------------
  left arrow  or a : LEFT
  right arrow or d : RIGHT
  q or Ctrl-C      : quit
"""
# Short enough that a shutdown (SIGTERM, rosnode kill) ends the node without a noticeable delay.
POLL_S = 0.1

_ESC = 0x1B
# CSI (ESC [) is what terminals normally send for the arrows; SS3 (ESC O) in application-cursor mode.
_ARROWS = {b"\x1b[D": Command.LEFT, b"\x1b[C": Command.RIGHT,
           b"\x1bOD": Command.LEFT, b"\x1bOC": Command.RIGHT}
_LETTERS = {ord("a"): Command.LEFT, ord("d"): Command.RIGHT}
_QUIT = ord("q")


@dataclasses.dataclass(frozen=True)
class Keys:
    """What a chunk of terminal input asks for.

    ``pending`` is an escape sequence cut off at the end of the chunk: a read may split one, so the
    caller puts it in front of the next chunk instead of dropping a half arrow."""

    commands: list[Command]
    quit: bool = False
    pending: bytes = b""


def _escape_end(data: bytes, start: int) -> int | None:
    """Index just after the escape sequence starting at ``data[start]`` (an ESC); None if cut off."""
    if start + 1 == len(data):
        return None
    intro = data[start + 1]
    if intro == ord("O"):
        return start + 3 if start + 2 < len(data) else None
    if intro != ord("["):
        return start + 1   # a lone ESC (the Esc key, or Alt+key): drop only the ESC
    for end in range(start + 2, len(data)):
        if 0x40 <= data[end] <= 0x7E:   # a CSI's final byte; parameters (e.g. "1;5" of Ctrl+arrow) precede it
            return end + 1
    return None


def decode_keys(data: bytes) -> Keys:
    """The commands in terminal input, in order; everything after ``q`` is dropped with it."""
    commands: list[Command] = []
    i = 0
    while i < len(data):
        byte = data[i]
        if byte == _QUIT:
            return Keys(commands, quit=True)
        if byte != _ESC:
            if byte in _LETTERS:
                commands.append(_LETTERS[byte])
            i += 1
            continue
        end = _escape_end(data, i)
        if end is None:
            return Keys(commands, pending=data[i:])
        if data[i:end] in _ARROWS:
            commands.append(_ARROWS[data[i:end]])
        i = end
    return Keys(commands)


class KeyboardUser:
    """Publishes the commands typed on the terminal ``fd``."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.pub = rospy.Publisher(TOPIC, UserCommand, queue_size=10)

    def publish(self, command: Command) -> None:
        msg = UserCommand()
        msg.header.stamp = rospy.Time.now()
        msg.command = int(command)
        self.pub.publish(msg)
        print(command.name, flush=True)

    def run(self) -> None:
        """Reads keys until ``q``, rospy shutdown or a closed terminal.

        The SIGINT / SIGTERM (rospy's) and SIGHUP handlers only set the shutdown flag, so the loop
        polls it; the finally clause gives the terminal back in the state it was found whatever
        ended the loop."""
        saved = termios.tcgetattr(self.fd)
        try:
            tty.setcbreak(self.fd)
            # Printed once cbreak is on: from here keys are read one by one, not echoed.
            print(HELP, flush=True)
            pending = b""
            while not rospy.is_shutdown():
                ready, _, _ = select.select([self.fd], [], [], POLL_S)
                if not ready:
                    continue
                try:
                    data = os.read(self.fd, 64)
                except OSError:   # EIO: the terminal hung up
                    data = b""
                if not data:
                    # Recorded in the node's log file: the closed terminal cannot show a message.
                    rospy.signal_shutdown("the terminal was closed")
                    return
                keys = decode_keys(pending + data)
                for command in keys.commands:
                    self.publish(command)
                if keys.quit:
                    return
                pending = keys.pending
        finally:
            try:
                termios.tcsetattr(self.fd, termios.TCSADRAIN, saved)
            except termios.error:   # the terminal hung up: nothing is left to restore
                pass


def main() -> None:
    # Checked before init_node: the reason is the same with or without a master.
    if not sys.stdin.isatty():
        raise SystemExit(NO_TERMINAL)
    rospy.init_node("keyboard_user")
    # rospy handles SIGINT and SIGTERM only; a closed terminal window (SIGHUP) should end the node
    # as cleanly, unregistering it from the master.
    signal.signal(signal.SIGHUP, lambda _signum, _frame: rospy.signal_shutdown("the terminal hung up"))
    KeyboardUser(sys.stdin.fileno()).run()
