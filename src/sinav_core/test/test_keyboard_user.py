"""The keyboard user's key decoder: arrows and letters to commands, q, split and unknown sequences."""

from __future__ import annotations

import pytest

from sinav_core.ros.keyboard_user import Keys, decode_keys
from sinav_core.si.system import Command

LEFT, RIGHT = Command.LEFT, Command.RIGHT


@pytest.mark.parametrize("data, command", [
    (b"\x1b[D", LEFT), (b"\x1b[C", RIGHT),      # arrows as terminals normally send them
    (b"\x1bOD", LEFT), (b"\x1bOC", RIGHT),      # arrows in application-cursor mode
    (b"a", LEFT), (b"d", RIGHT),
])
def test_single_keys(data, command):
    assert decode_keys(data) == Keys([command])


def test_mixed_sequence_keeps_the_order():
    assert decode_keys(b"\x1b[Dda\x1b[C") == Keys([LEFT, RIGHT, LEFT, RIGHT])


def test_unknown_keys_are_ignored():
    # up / down arrows, Ctrl+left, F5, upper-case letters, digits, Enter, a lone Esc before "d"
    data = b"\x1b[A\x1b[B\x1b[1;5D\x1b[15~AD1\n\x1bd"
    assert decode_keys(data) == Keys([RIGHT])


def test_q_quits_and_drops_what_follows():
    assert decode_keys(b"aqd") == Keys([LEFT], quit=True)
    assert decode_keys(b"q") == Keys([], quit=True)


@pytest.mark.parametrize("head, tail, commands", [
    (b"\x1b", b"[D", [LEFT]), (b"\x1b[", b"D", [LEFT]), (b"\x1bO", b"C", [RIGHT]),
    (b"\x1b[1;5", b"D", []),   # Ctrl+left, split: still not a plain arrow
])
def test_split_escape_sequence_is_pending_until_the_next_read(head, tail, commands):
    first = decode_keys(b"d" + head)
    assert first == Keys([RIGHT], pending=head)
    assert decode_keys(first.pending + tail) == Keys(commands)


def test_empty_input():
    assert decode_keys(b"") == Keys([])
