"""The typed parameter loader (:mod:`sinav_sim.params`, which sinav_sim's world files use too), under
the name sinav_core's modules import it by: one mechanism for YAML files, ROS ``~`` parameters,
policy files and, with :func:`add_arguments` / :func:`from_arguments`, command-line flags."""

from __future__ import annotations

import argparse
import dataclasses
import typing
from typing import Any, TypeVar

from sinav_sim.params import FieldError, ParamsError, field_help, from_mapping, from_yaml, param, to_mapping

__all__ = ["FieldError", "ParamsError", "add_arguments", "field_help", "from_arguments", "from_mapping", "from_yaml",
           "param", "to_mapping"]

T = TypeVar("T")


def add_arguments(parser: argparse.ArgumentParser, cls: type) -> None:
    """One ``--field-name`` flag per field of ``cls``, its help the field's ``help`` with the default
    (the dataclass stays the one place of each default: an unset flag is None and keeps it).
    Tuples take comma-separated values; booleans are ``--name`` / ``--no-name``."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        flag, kind = "--" + f.name.replace("_", "-"), hints[f.name]
        default = ",".join(map(str, f.default)) if isinstance(f.default, tuple) else f.default
        text = f"{f.metadata.get('help', '')} (default: {default})".replace("%", "%%")
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=text)
        elif typing.get_origin(kind) is tuple:
            parser.add_argument(flag, type=_comma_list(typing.get_args(kind)[0]), default=None,
                                metavar=f.name.upper(), help=text)
        else:
            parser.add_argument(flag, type=kind, default=None, metavar=f.name.upper(), help=text)


def _comma_list(item: type):
    def parse(text: str) -> tuple:
        try:
            return tuple(item(v.strip()) for v in text.split(",") if v.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated {item.__name__} values, got {text!r}") from None
    parse.__name__ = f"comma-separated {item.__name__} list"
    return parse


def from_arguments(cls: type[T], args: argparse.Namespace, base: Any = None) -> T:
    """``cls`` from the flags :func:`add_arguments` made (those given override ``base`` or the
    defaults); a value out of range is a ParamsError from the loader's or the dataclass's checks."""
    given = {f.name: getattr(args, f.name, None) for f in dataclasses.fields(cls)}
    return from_mapping(cls, to_mapping(base) if base is not None else {}, "command line", **given)
