"""One way to turn a mapping (a YAML file, a ROS node's ``~`` parameters) into a typed, frozen
dataclass: unknown keys are an error, values are checked against the field's type (ints are
accepted for floats), and every message names the source and the field.

Defaults live only in the dataclass; YAML files, ROS parameters and the command line override them.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

__all__ = ["ParamsError", "add_arguments", "field_help", "from_arguments", "from_mapping", "from_yaml", "param",
           "to_mapping"]

T = TypeVar("T")


class ParamsError(ValueError):
    """A parameter set that cannot be used; names the source, the field and the value."""


def _coerce(value: Any, kind: Any, where: str) -> Any:
    origin = typing.get_origin(kind)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamsError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(f"{where}: expected an integer, got {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise ParamsError(f"{where}: expected true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ParamsError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParamsError(f"{where}: expected a list, got {value!r}")
        item = typing.get_args(kind)[0]
        return tuple(_coerce(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    return value


def param(default: Any, help: str) -> Any:
    """A dataclass field with its documentation attached (shown by --help and the ROS docs)."""
    return dataclasses.field(default=default, metadata={"help": help})


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, source: str, **overrides: Any) -> T:
    """``cls`` with the fields of ``data`` (then the non-None ``overrides``) over its defaults.

    The dataclass's own ``__post_init__`` checks ranges; its ValueErrors are re-raised naming ``source``."""
    data = dict(data or {})
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ParamsError(f"{source}: unknown parameter(s) {unknown}; valid: {sorted(names)}")
    data.update({k: v for k, v in overrides.items() if v is not None})
    values = {name: _coerce(value, hints[name], f"{source}, parameter '{name}'") for name, value in data.items()}
    try:
        return cls(**values)
    except ParamsError:
        raise
    except (TypeError, ValueError) as exc:
        raise ParamsError(f"{source}: {exc}") from exc


def from_yaml(cls: type[T], path: str | Path, section: str | None = None, **overrides: Any) -> T:
    """``cls`` from a YAML file (or one top-level ``section`` of it)."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ParamsError(f"{path}: cannot read parameters: {exc}") from exc
    if section is not None:
        document = document.get(section, {}) if isinstance(document, dict) else document
    if not isinstance(document, dict):
        raise ParamsError(f"{path}{f', section {section!r}' if section else ''}: expected a mapping of "
                          f"parameters, got {type(document).__name__}")
    return from_mapping(cls, document, f"{path}{f' [{section}]' if section else ''}", **overrides)


def to_mapping(value: Any) -> dict[str, Any]:
    """A dataclass's fields as plain YAML/JSON-friendly values (tuples become lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(value).items()}


def field_help(cls: type) -> dict[str, str]:
    """Each field's ``help`` metadata (the text after the field in its definition)."""
    return {f.name: f.metadata.get("help", "") for f in dataclasses.fields(cls)}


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
    defaults); a value out of range is a ParamsError from the dataclass's own check."""
    given = {f.name: getattr(args, f.name, None) for f in dataclasses.fields(cls)}
    return from_mapping(cls, to_mapping(base) if base is not None else {}, "command line", **given)
