"""One way to turn a mapping (a YAML file, a ROS node's ``~`` parameters, a policy file's config)
into a typed, frozen dataclass: unknown keys are an error, missing required fields too, values are
checked against the field's type (ints are accepted for floats, numbers must be finite) and the
bounds its :func:`param` declares, and every message names the source and the field.

Nested structure (a world file) is the same thing one level down: a field whose type is a dataclass
takes a mapping, a ``tuple[X, ...]`` a list, a ``tuple[X, Y]`` a list of exactly that length, and
``X | None`` also takes nothing; their errors name the entry (``file, boxes[2], field 'size'[0]``).
A dataclass's own ``__post_init__`` checks what involves several fields; a :class:`FieldError` it
raises names the field, any other ValueError the entry.

Defaults live only in the dataclass; files, ROS parameters and the command line override them.
(In sinav_sim because the simulator's world files use it too and sinav_sim does not depend on
sinav_core; sinav_core uses it as ``sinav_core.params``.)
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

__all__ = ["FieldError", "ParamsError", "field_help", "from_mapping", "from_yaml", "param", "to_mapping"]

T = TypeVar("T")


class ParamsError(ValueError):
    """A parameter set that cannot be used; names the source, the field and the value."""


class FieldError(ValueError):
    """Raised by a dataclass's ``__post_init__`` for a value that does not fit the others: names the field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"field '{field}': {message}")
        self.field = field


def param(default: Any = dataclasses.MISSING, help: str = "", *, key: str | None = None, above: float | None = None,
          at_least: float | None = None, at_most: float | None = None, choices: tuple | None = None,
          min_items: int | None = None) -> Any:
    """A dataclass field with its documentation attached (shown by --help and the ROS docs) and
    what the loader checks: ``above`` / ``at_least`` / ``at_most`` bound a number (each number of a
    tuple), ``choices`` lists the valid values, ``min_items`` the shortest tuple; ``key`` is the
    name in files when it is not the field's (a Python keyword such as ``from``). Without a default
    the field is required."""
    checks = {"key": key, "above": above, "at_least": at_least, "at_most": at_most, "choices": choices,
              "min_items": min_items}
    metadata = {"help": help, **{k: v for k, v in checks.items() if v is not None}}
    return dataclasses.field(default=default, metadata=metadata)


def _key(f: dataclasses.Field) -> str:
    return f.metadata.get("key", f.name)


def _coerce(value: Any, kind: Any, source: str, key: str, error: type[ParamsError], index: str = "") -> Any:
    """``value`` as ``kind``; errors name ``source``, the field's ``key`` and the item ``index``."""
    where = f"{source}, field '{key}'{index}"
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        if value is None:
            return None
        (kind,) = [a for a in args if a is not type(None)]
        return _coerce(value, kind, source, key, error, index)
    if dataclasses.is_dataclass(kind):
        return from_mapping(kind, value, f"{source}, {key}{index}", error=error)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise error(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"{where}: expected an integer, got {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise error(f"{where}: expected true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise error(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise error(f"{where}: expected a list, got {value!r}")
        fixed = not (len(args) == 2 and args[1] is Ellipsis)
        if fixed and len(value) != len(args):
            raise error(f"{where}: expected a list of {len(args)} values, got {value!r}")
        items = args if fixed else [args[0]] * len(value)
        return tuple(_coerce(v, item, source, key, error, f"{index}[{i}]") for i, (v, item) in enumerate(zip(value, items)))
    return value


def _numbers(value: Any) -> list[tuple[str, float]]:
    """The numbers in a field's value, with their item index (a tuple's numbers, nested too)."""
    if isinstance(value, tuple):
        return [(f"[{i}]{sub}", n) for i, v in enumerate(value) for sub, n in _numbers(v)]
    return [("", value)] if isinstance(value, (int, float)) and not isinstance(value, bool) else []


def _check(f: dataclasses.Field, value: Any, source: str, error: type[ParamsError]) -> None:
    """The bounds ``param`` declared for field ``f``."""
    m, where = f.metadata, f"{source}, field '{_key(f)}'"
    if value is None:
        return
    if "choices" in m and value not in m["choices"]:
        raise error(f"{where}: expected {' or '.join(map(repr, m['choices']))}, got {value!r}")
    if "min_items" in m and len(value) < m["min_items"]:
        raise error(f"{where}: expected a list of at least {m['min_items']} entries, got {list(value)!r}")
    low, high = m.get("at_least"), m.get("at_most")
    for index, number in _numbers(value):
        if "above" in m and not number > m["above"]:
            raise error(f"{where}{index}: must be > {m['above']}, got {number!r}")
        if low is not None and high is not None:
            if not low <= number <= high:
                raise error(f"{where}{index}: must be in [{low}, {high}], got {number!r}")
        elif low is not None and not number >= low:
            raise error(f"{where}{index}: must be >= {low}, got {number!r}")
        elif high is not None and not number <= high:
            raise error(f"{where}{index}: must be <= {high}, got {number!r}")


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, source: str, *, error: type[ParamsError] = ParamsError,
                 **overrides: Any) -> T:
    """``cls`` with the fields of ``data`` (then the non-None ``overrides``, by field name) over its
    defaults. Every problem is an ``error`` (ParamsError or a subclass) naming ``source``; the
    dataclass's own ``__post_init__`` checks what involves several fields."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise error(f"{source}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {_key(f): f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise error(f"{source}: unknown field(s) {unknown}; valid: {sorted(fields)}")
    values = {fields[k].name: _coerce(v, hints[fields[k].name], source, k, error) for k, v in data.items()}
    by_name = {f.name: f for f in fields.values()}
    for name, value in overrides.items():
        if name not in by_name:
            raise TypeError(f"{cls.__name__} has no field {name!r}")
        if value is not None:
            values[name] = _coerce(value, hints[name], source, _key(by_name[name]), error)
    missing = [k for k, f in fields.items() if f.name not in values and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    if missing:
        raise error(f"{source}: missing required field{'s' if len(missing) > 1 else ''} "
                    f"{', '.join(repr(k) for k in missing)}")
    for name, value in values.items():
        _check(by_name[name], value, source, error)
    try:
        return cls(**values)
    except ParamsError:
        raise
    except (TypeError, ValueError) as exc:
        raise error(f"{source}, {exc}" if isinstance(exc, FieldError) else f"{source}: {exc}") from exc


def from_yaml(cls: type[T], path: str | Path, section: str | None = None, *, error: type[ParamsError] = ParamsError,
              **overrides: Any) -> T:
    """``cls`` from a YAML file (or one top-level ``section`` of it)."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise error(f"{path}: cannot read parameters: {exc}") from exc
    if section is not None:
        document = document.get(section, {}) if isinstance(document, dict) else document
    if not isinstance(document, dict):
        raise error(f"{path}{f', section {section!r}' if section else ''}: expected a mapping of "
                    f"parameters, got {type(document).__name__}")
    return from_mapping(cls, document, f"{path}{f' [{section}]' if section else ''}", error=error, **overrides)


def to_mapping(value: Any) -> dict[str, Any]:
    """A dataclass's fields as plain YAML/JSON-friendly values (tuples become lists), by their keys."""
    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return to_mapping(v)
        return [plain(i) for i in v] if isinstance(v, tuple) else v
    return {_key(f): plain(getattr(value, f.name)) for f in dataclasses.fields(value)}


def field_help(cls: type) -> dict[str, str]:
    """Each field's ``help`` metadata (the text after the field in its definition)."""
    return {_key(f): f.metadata.get("help", "") for f in dataclasses.fields(cls)}
