"""Worlds as data: YAML files with a validated schema (docs/design.md "Simulator").

A world file looks like::

    name: office
    description: free text
    walls:                      # thin boxes between two points
      - {name: north, from: [-5, 4], to: [5, 4], thickness: 0.1}
    boxes:                      # desks, shelves, tables
      - {name: desk_1, center: [1.0, 2.0], size: [1.6, 0.8], yaw: 0.0}
    cylinders:                  # chairs, bins, pillars
      - {name: chair_1, center: [1.0, 1.2], radius: 0.25}
    moving:                     # dynamic obstacles on a waypoint path at constant speed
      - {name: cart, shape: box, size: [0.6, 0.4], path: [[0, 0], [2, 0]], speed: 0.3, mode: pingpong}
      - {name: person, shape: cylinder, radius: 0.25, path: [[..], [..], [..]], speed: 0.5, mode: loop}
    start: {center: [0, 0], size: [1, 1], yaw: [-3.14, 3.14]}   # region the robot starts in
    goal: {center: [2, 1], size: [2, 2]}                        # region goals are drawn from
    targets: [[1, 1], [2, 2]]                                   # ordered targets (SI experiment)

Lengths are metres, angles radians, in the world (``map``) frame. Every validation error names the
file, the entry and the field.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "Box", "Circle", "MovingObstacle", "Region", "World", "WorldError", "load_world", "world_path",
    "shipped_worlds", "WORLDS_DIR",
]

#: Directory of the worlds shipped with sinav_sim.
WORLDS_DIR = Path(__file__).resolve().parents[2] / "worlds"


class WorldError(ValueError):
    """A world file is missing, unreadable or does not follow the schema."""


@dataclass(frozen=True)
class Box:
    """An oriented rectangle: centre, full size (length along its x, width along its y), yaw."""

    name: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    def corners(self, center: tuple[float, float] | None = None) -> np.ndarray:
        """The 4 corners (4 x 2), counter-clockwise, optionally with the box moved to ``center``."""
        cx, cy = self.center if center is None else center
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


@dataclass(frozen=True)
class Circle:
    name: str
    center: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class MovingObstacle:
    """A box or circle whose centre follows ``path`` at constant ``speed``.

    ``mode`` ``loop`` closes the path back to its first point; ``pingpong`` goes back and forth."""

    shape: Box | Circle
    path: tuple[tuple[float, float], ...]
    speed: float
    mode: str = "loop"

    @property
    def name(self) -> str:
        return self.shape.name

    @cached_property
    def _track(self) -> tuple[list[tuple[float, float]], list[float]]:
        """Path vertices (closed for loops) and the cumulative arc length at each."""
        vertices = list(self.path) + ([self.path[0]] if self.mode == "loop" else [])
        cumulative = [0.0]
        for (x0, y0), (x1, y1) in zip(vertices, vertices[1:]):
            cumulative.append(cumulative[-1] + math.hypot(x1 - x0, y1 - y0))
        return vertices, cumulative

    def position(self, t: float) -> tuple[float, float]:
        """Centre at time ``t`` seconds after the start (the path's first point at t = 0)."""
        vertices, cumulative = self._track
        total = cumulative[-1]
        if total == 0.0 or self.speed == 0.0:
            return vertices[0]
        s = self.speed * t
        s = s % total if self.mode == "loop" else total - abs(s % (2 * total) - total)
        i = min(bisect.bisect_right(cumulative, s) - 1, len(vertices) - 2)
        length = cumulative[i + 1] - cumulative[i]
        u = 0.0 if length == 0 else (s - cumulative[i]) / length
        (x0, y0), (x1, y1) = vertices[i], vertices[i + 1]
        return x0 + u * (x1 - x0), y0 + u * (y1 - y0)


@dataclass(frozen=True)
class Region:
    """An axis-aligned rectangle (centre, size) with a yaw range for poses sampled in it."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: tuple[float, float] = (-math.pi, math.pi)

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        x = self.center[0] + (rng.random() - 0.5) * self.size[0]
        y = self.center[1] + (rng.random() - 0.5) * self.size[1]
        return float(x), float(y), float(rng.uniform(*self.yaw))


@dataclass(frozen=True)
class World:
    name: str
    boxes: tuple[Box, ...]
    circles: tuple[Circle, ...]
    moving: tuple[MovingObstacle, ...]
    start: Region
    goal: Region
    targets: tuple[tuple[float, float], ...] = ()
    description: str = ""
    source: str = ""
    extent: tuple[float, float, float, float] = field(default=(0.0, 0.0, 0.0, 0.0))

    @property
    def is_dynamic(self) -> bool:
        return bool(self.moving)


def _fail(where: str, message: str) -> WorldError:
    return WorldError(f"{where}: {message}")


def _number(value: Any, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, f"expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise _fail(where, f"must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise _fail(where, f"must be >= 0, got {value!r}")
    return float(value)


def _pair(value: Any, where: str, **bounds: bool) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise _fail(where, f"expected a pair [a, b], got {value!r}")
    return (_number(value[0], f"{where}[0]", **bounds), _number(value[1], f"{where}[1]", **bounds))


class _Entry:
    """Reads the fields of one mapping, naming file/entry/field in every error."""

    def __init__(self, data: Any, where: str, allowed: set[str]) -> None:
        if not isinstance(data, dict):
            raise _fail(where, f"expected a mapping, got {type(data).__name__}")
        unknown = set(data) - allowed
        if unknown:
            raise _fail(where, f"unknown field(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        self.data, self.where = data, where

    def required(self, key: str) -> Any:
        if key not in self.data:
            raise _fail(self.where, f"missing required field '{key}'")
        return self.data[key]

    def at(self, key: str) -> str:
        return f"{self.where}, field '{key}'"


def _name(entry: _Entry, default: str) -> str:
    name = entry.data.get("name", default)
    if not isinstance(name, str) or not name:
        raise _fail(entry.at("name"), f"expected a non-empty string, got {name!r}")
    return name


def _box(data: Any, where: str, default_name: str, extra: set[str] = frozenset()) -> Box:
    entry = _Entry(data, where, {"name", "center", "size", "yaw"} | extra)
    return Box(_name(entry, default_name), _pair(entry.required("center"), entry.at("center")),
               _pair(entry.required("size"), entry.at("size"), positive=True),
               _number(entry.data.get("yaw", 0.0), entry.at("yaw")))


def _circle(data: Any, where: str, default_name: str, extra: set[str] = frozenset()) -> Circle:
    entry = _Entry(data, where, {"name", "center", "radius"} | extra)
    return Circle(_name(entry, default_name), _pair(entry.required("center"), entry.at("center")),
                  _number(entry.required("radius"), entry.at("radius"), positive=True))


def _wall(data: Any, where: str, default_name: str) -> Box:
    entry = _Entry(data, where, {"name", "from", "to", "thickness"})
    (x0, y0) = _pair(entry.required("from"), entry.at("from"))
    (x1, y1) = _pair(entry.required("to"), entry.at("to"))
    thickness = _number(entry.data.get("thickness", 0.1), entry.at("thickness"), positive=True)
    length = math.hypot(x1 - x0, y1 - y0)
    if length == 0:
        raise _fail(where, "wall 'from' and 'to' are the same point")
    return Box(_name(entry, default_name), ((x0 + x1) / 2, (y0 + y1) / 2), (length + thickness, thickness),
               math.atan2(y1 - y0, x1 - x0))


def _moving(data: Any, where: str, default_name: str) -> MovingObstacle:
    entry = _Entry(data, where, {"name", "shape", "center", "size", "yaw", "radius", "path", "speed", "mode"})
    path_data = entry.required("path")
    if not isinstance(path_data, list) or len(path_data) < 2:
        raise _fail(entry.at("path"), f"expected a list of at least 2 points, got {path_data!r}")
    path = tuple(_pair(p, f"{entry.at('path')}[{i}]") for i, p in enumerate(path_data))
    shape_kind = entry.required("shape")
    shape_data = {k: v for k, v in data.items() if k in {"name", "size", "yaw", "radius"}}
    shape_data["center"] = list(path[0])
    if shape_kind == "box":
        shape: Box | Circle = _box(shape_data, where, default_name)
    elif shape_kind == "cylinder":
        shape = _circle(shape_data, where, default_name)
    else:
        raise _fail(entry.at("shape"), f"expected 'box' or 'cylinder', got {shape_kind!r}")
    mode = entry.data.get("mode", "loop")
    if mode not in ("loop", "pingpong"):
        raise _fail(entry.at("mode"), f"expected 'loop' or 'pingpong', got {mode!r}")
    speed = _number(entry.required("speed"), entry.at("speed"), nonnegative=True)
    return MovingObstacle(shape, path, speed, mode)


def _region(data: Any, where: str) -> Region:
    entry = _Entry(data, where, {"center", "size", "yaw"})
    yaw = entry.data.get("yaw", [-math.pi, math.pi])
    yaw_range = _pair(yaw, entry.at("yaw"))
    if yaw_range[0] > yaw_range[1]:
        raise _fail(entry.at("yaw"), f"range must be [min, max] with min <= max, got {yaw!r}")
    return Region(_pair(entry.required("center"), entry.at("center")),
                  _pair(entry.data.get("size", [0.0, 0.0]), entry.at("size"), nonnegative=True), yaw_range)


def _list(document: dict, key: str, where: str) -> list:
    value = document.get(key, [])
    if not isinstance(value, list):
        raise _fail(f"{where}, '{key}'", f"expected a list, got {type(value).__name__}")
    return value


def parse_world(document: Any, source: str) -> World:
    """Validate a parsed YAML document; ``source`` names it in errors."""
    top = _Entry(document, source, {"name", "description", "walls", "boxes", "cylinders", "moving", "start",
                                    "goal", "targets"})
    boxes = [_wall(d, f"{source}, walls[{i}]", f"wall_{i}") for i, d in enumerate(_list(document, "walls", source))]
    boxes += [_box(d, f"{source}, boxes[{i}]", f"box_{i}") for i, d in enumerate(_list(document, "boxes", source))]
    circles = [_circle(d, f"{source}, cylinders[{i}]", f"cylinder_{i}")
               for i, d in enumerate(_list(document, "cylinders", source))]
    moving = [_moving(d, f"{source}, moving[{i}]", f"moving_{i}") for i, d in enumerate(_list(document, "moving", source))]
    names = [b.name for b in boxes] + [c.name for c in circles] + [m.name for m in moving]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise _fail(source, f"obstacle names must be unique, repeated: {duplicates}")
    start = _region(top.required("start"), f"{source}, start")
    goal = _region(document.get("goal", top.required("start")), f"{source}, goal")
    targets = tuple(_pair(t, f"{source}, targets[{i}]") for i, t in enumerate(_list(document, "targets", source)))
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise _fail(top.at("name"), f"expected a string, got {name!r}")
    points = [c for b in boxes for c in b.corners()] + [p for m in moving for p in m.path]
    points += [(c.center[0] + dx * c.radius, c.center[1] + dy * c.radius) for c in circles
               for dx, dy in ((-1, -1), (1, 1))]
    points += [start.center, goal.center, *targets]
    xs, ys = zip(*points)
    return World(name=name, boxes=tuple(boxes), circles=tuple(circles), moving=tuple(moving), start=start,
                 goal=goal, targets=targets, description=str(document.get("description", "")), source=source,
                 extent=(min(xs), min(ys), max(xs), max(ys)))


def world_path(name_or_path: str | Path) -> Path:
    """A shipped world's file for a bare name (``office``), else the path itself."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        return candidate
    return WORLDS_DIR / f"{name_or_path}.yaml"


def shipped_worlds() -> list[str]:
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def load_world(name_or_path: str | Path) -> World:
    """Load and validate a world by shipped name or by file path."""
    path = world_path(name_or_path)
    if not path.is_file():
        raise WorldError(f"world '{name_or_path}' not found: no file {path} (shipped: {', '.join(shipped_worlds())})")
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise WorldError(f"{path}: not valid YAML: {exc}") from exc
    except (UnicodeDecodeError, OSError) as exc:
        raise WorldError(f"{path}: cannot read a world file: {exc}") from exc
    return parse_world(document, str(path))
