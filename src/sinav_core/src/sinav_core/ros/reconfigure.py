"""dynamic_reconfigure for a node's typed parameters (rqt_reconfigure, ``dynamic_reconfigure.client``).

A dynamic_reconfigure server takes the description module a ``.cfg`` file generates at build time
(``NAMEConfig.py``: ``config_description``, ``defaults``, ``min``, ``max``, ``level``, ``type``).
Here the same description is built from the dataclass fields a node exposes, so each default and
its reason stay written once, in the dataclass, and no generation step is needed. Every parameter
is level 0 (the callback gets the whole set each time).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from types import SimpleNamespace
from typing import TypeVar

from dynamic_reconfigure.server import Server

__all__ = ["Reconfigurable", "config_type", "serve"]

T = TypeVar("T")

#: A reconfigurable field: its name, the smallest and largest value, and what it does.
Reconfigurable = tuple[str, float, float, str]

_TYPES = {bool: "bool", int: "int", float: "double", str: "str"}


def config_type(name: str, params: object, fields: list[Reconfigurable]) -> SimpleNamespace:
    """The description module dynamic_reconfigure's generator would write for ``fields`` of the
    dataclass instance ``params`` (its values are the defaults)."""
    parameters = []
    for field, low, high, description in fields:
        value = getattr(params, field)
        kind, convert = _TYPES[type(value)], type(value)
        if kind == "str":
            low = high = ""
        else:       # the range holds the value the node started with (the server clamps to it)
            low, high = convert(min(low, value)), convert(max(high, value))
        parameters.append({"name": field, "type": kind, "default": value, "level": 0, "description": description,
                           "min": low, "max": high, "srcline": 0, "srcfile": __file__, "edit_method": "",
                           "ctype": kind, "cconsttype": f"const {kind}"})
    description = {"name": "Default", "type": "", "state": True, "cstate": "true", "id": 0, "parent": 0,
                   "parameters": parameters, "groups": [], "srcline": 0, "srcfile": __file__, "class": "DEFAULT",
                   "parentclass": "", "parentname": "Default", "field": "default", "upper": "DEFAULT",
                   "lower": "groups"}
    by_name = {p["name"]: p for p in parameters}
    return SimpleNamespace(__name__=f"{name}Config", config_description=description,
                           defaults={n: p["default"] for n, p in by_name.items()},
                           min={n: p["min"] for n, p in by_name.items()}, max={n: p["max"] for n, p in by_name.items()},
                           level={n: 0 for n in by_name}, type={n: p["type"] for n, p in by_name.items()}, all_level=0)


def serve(name: str, params: T, fields: list[Reconfigurable], on_change: Callable[[T], bool]) -> Server:
    """A dynamic_reconfigure server in the node's private namespace for ``fields`` of ``params``:
    each change (clamped to the field's range) calls ``on_change`` with ``params`` and the new
    values, which says whether it took them; the server then reports the values in use (the new
    ones, or the last it took). Values set on the parameter server before start are taken, as the
    generated servers take them."""
    names = [field for field, *_ in fields]
    accepted = {n: getattr(params, n) for n in names}

    def callback(config: dict, _level: int) -> dict:
        values = {n: type(getattr(params, n))(config[n]) for n in names}
        if on_change(dataclasses.replace(params, **values)):
            accepted.update(values)
        config.update(accepted)
        return config

    return Server(config_type(name, params, fields), callback)
