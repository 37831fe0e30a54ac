"""Deterministically filled genpy messages, so tests cover every field of every message type.

Values are chosen to survive every wire format exactly (float32-representable floats, ASCII text).
"""

from __future__ import annotations

import importlib
import inspect
import random
import re
from io import BytesIO

import genpy
from genpy.message import get_message_class

__all__ = ["filled_message", "message_classes", "rosbags_type", "wire_bytes"]

_INTS = {"int8": 7, "uint8": 8, "byte": 8, "char": 8, "int16": 15, "uint16": 16, "int32": 31,
         "uint32": 32, "int64": 62, "uint64": 63}
_ARRAY = re.compile(r"^(?P<base>[^\[]+)\[(?P<size>\d*)\]$")


def _value(slot_type: str, rng: random.Random):
    array = _ARRAY.match(slot_type)
    if array:
        base, size = array["base"], int(array["size"] or 3)
        if base in ("uint8", "char"):
            return bytes(rng.randrange(256) for _ in range(size))
        return [_value(base, rng) for _ in range(size)]
    if slot_type == "bool":
        return rng.random() < 0.5
    if slot_type in _INTS:
        bits = _INTS[slot_type]
        return rng.randrange(2 ** min(bits, 31)) * (-1 if slot_type.startswith("int") and rng.random() < 0.5 else 1)
    if slot_type in ("float32", "float64"):
        return rng.randrange(-4000, 4000) / 8.0
    if slot_type == "string":
        return "".join(rng.choice("abcdefghijklmnopqrstuvwxyz_") for _ in range(rng.randrange(1, 12)))
    if slot_type == "time":
        return genpy.Time(rng.randrange(1, 2**31), rng.randrange(10**9))
    if slot_type == "duration":
        return genpy.Duration(rng.randrange(2**30), rng.randrange(10**9))
    message_class = get_message_class("std_msgs/Header" if slot_type == "Header" else slot_type)
    if message_class is None:
        raise LookupError(f"no message class for field type {slot_type!r}")
    return filled_message(message_class, rng)


def filled_message(message_class: type[genpy.Message], rng: random.Random | int = 0) -> genpy.Message:
    """An instance of ``message_class`` with every field (recursively) set from ``rng``."""
    rng = rng if isinstance(rng, random.Random) else random.Random(rng)
    message = message_class()
    for slot, slot_type in zip(message.__slots__, message._slot_types):
        setattr(message, slot, _value(slot_type, rng))
    return message


def message_classes(package: str) -> list[type[genpy.Message]]:
    """Every genpy message class generated for ``package``, sorted by type name."""
    module = importlib.import_module(f"{package}.msg")
    classes = [cls for _, cls in inspect.getmembers(module, inspect.isclass) if issubclass(cls, genpy.Message)]
    return sorted(classes, key=lambda cls: cls._type)


def rosbags_type(genpy_type: str) -> str:
    """``pkg/Name`` (genpy, rosbag) as rosbags spells it: ``pkg/msg/Name``."""
    package, name = genpy_type.split("/")
    return f"{package}/msg/{name}"


def wire_bytes(message: genpy.Message) -> bytes:
    """The ROS1 wire serialization of a genpy message."""
    buffer = BytesIO()
    message.serialize(buffer)
    return buffer.getvalue()
