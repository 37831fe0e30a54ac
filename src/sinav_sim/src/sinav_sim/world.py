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

Lengths are metres, angles radians, in the world (``map``) frame. The schema is the dataclasses
below (each field's default and meaning written once, read by the typed loader
:mod:`sinav_sim.params`); every validation error names the file, the entry and the field.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sinav_sim.params import FieldError, ParamsError, from_mapping, param

__all__ = [
    "Box", "Circle", "MovingObstacle", "Region", "World", "WorldError", "load_world", "world_path",
    "shipped_worlds", "WORLDS_DIR",
]

#: Directory of the worlds shipped with sinav_sim.
WORLDS_DIR = Path(__file__).resolve().parents[2] / "worlds"


class WorldError(ParamsError):
    """A world file is missing, unreadable or does not follow the schema."""


@dataclass(frozen=True, kw_only=True)
class Box:
    """An oriented rectangle: centre, full size (length along its x, width along its y), yaw."""

    name: str = param("", "unique obstacle name (default: boxes[i] is box_i)")
    center: tuple[float, float] = param(help="centre [m]")
    size: tuple[float, float] = param(help="length along its x, width along its y [m]", above=0)
    yaw: float = param(0.0, "orientation [rad]")

    def corners(self, center: tuple[float, float] | None = None) -> np.ndarray:
        """The 4 corners (4 x 2), counter-clockwise, optionally with the box moved to ``center``."""
        cx, cy = self.center if center is None else center
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


@dataclass(frozen=True, kw_only=True)
class Circle:
    name: str = param("", "unique obstacle name (default: cylinders[i] is cylinder_i)")
    center: tuple[float, float] = param(help="centre [m]")
    radius: float = param(help="[m]", above=0)


@dataclass(frozen=True)
class MovingObstacle:
    """A box or circle whose centre follows ``path`` at constant ``speed``.

    ``mode`` ``loop`` closes the path back to its first point; ``pingpong`` goes back and forth."""

    shape: Box | Circle
    path: tuple[tuple[float, float], ...]
    speed: float
    mode: str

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

    def distance(self, point: tuple[float, float], times: np.ndarray) -> np.ndarray:
        """The distance from ``point`` to the obstacle's outline at each of ``times`` (0 inside)."""
        centres = np.array([self.position(float(t)) for t in np.atleast_1d(times)])
        offset = np.asarray(point, dtype=float) - centres
        if isinstance(self.shape, Circle):
            return np.maximum(np.hypot(offset[:, 0], offset[:, 1]) - self.shape.radius, 0.0)
        c, s = math.cos(self.shape.yaw), math.sin(self.shape.yaw)
        along = np.maximum(np.abs(c * offset[:, 0] + s * offset[:, 1]) - self.shape.size[0] / 2, 0.0)
        across = np.maximum(np.abs(c * offset[:, 1] - s * offset[:, 0]) - self.shape.size[1] / 2, 0.0)
        return np.hypot(along, across)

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

    center: tuple[float, float] = param(help="centre [m]")
    size: tuple[float, float] = param((0.0, 0.0), "extent along x and y [m] (0: the centre itself)", at_least=0)
    yaw: tuple[float, float] = param((-math.pi, math.pi), "[min, max] yaw of sampled poses [rad]")

    def __post_init__(self) -> None:
        if self.yaw[0] > self.yaw[1]:
            raise FieldError("yaw", f"range must be [min, max] with min <= max, got {list(self.yaw)}")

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


# --- the file's schema (sinav_sim.params reads it) ---------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class _Wall:
    name: str = param("", "unique obstacle name (default: walls[i] is wall_i)")
    start: tuple[float, float] = param(help="one end [m]", key="from")
    end: tuple[float, float] = param(help="the other end [m]", key="to")
    thickness: float = param(0.1, "[m]", above=0)

    def __post_init__(self) -> None:
        if self.start == self.end:
            raise ValueError("wall 'from' and 'to' are the same point")

    def box(self, name: str) -> Box:
        (x0, y0), (x1, y1) = self.start, self.end
        return Box(name=name, center=((x0 + x1) / 2, (y0 + y1) / 2),
                   size=(math.hypot(x1 - x0, y1 - y0) + self.thickness, self.thickness), yaw=math.atan2(y1 - y0, x1 - x0))


@dataclass(frozen=True, kw_only=True)
class _Moving:
    name: str = param("", "unique obstacle name (default: moving[i] is moving_i)")
    shape: str = param(help="box (needs size, may have yaw) or cylinder (needs radius)", choices=("box", "cylinder"))
    size: tuple[float, float] | None = param(None, "a box's length and width [m]", above=0)
    yaw: float | None = param(None, "a box's orientation [rad] (default 0)")
    radius: float | None = param(None, "a cylinder's radius [m]", above=0)
    path: tuple[tuple[float, float], ...] = param(help="waypoints of the centre [m]; it starts at the first",
                                                  min_items=2)
    speed: float = param(help="[m/s]", at_least=0)
    mode: str = param("loop", "loop (back to the first point) or pingpong (back and forth)",
                      choices=("loop", "pingpong"))

    def __post_init__(self) -> None:
        box = self.shape == "box"
        for field_name, needed in (("size", box), ("radius", not box)):
            if needed and getattr(self, field_name) is None:
                raise FieldError(field_name, f"required for shape '{self.shape}'")
        for field_name, allowed in (("size", box), ("yaw", box), ("radius", not box)):
            if not allowed and getattr(self, field_name) is not None:
                raise FieldError(field_name, f"not for shape '{self.shape}'")

    def obstacle(self, name: str) -> MovingObstacle:
        if self.shape == "box":
            box = Box(name=name, center=self.path[0], size=self.size)
            shape: Box | Circle = box if self.yaw is None else replace(box, yaw=self.yaw)
        else:
            shape = Circle(name=name, center=self.path[0], radius=self.radius)
        return MovingObstacle(shape, self.path, self.speed, self.mode)


@dataclass(frozen=True, kw_only=True)
class _WorldFile:
    name: str = param("", "the world's name (default: the file's name)")
    description: str = param("", "free text")
    walls: tuple[_Wall, ...] = param((), "thin boxes between two points")
    boxes: tuple[Box, ...] = param((), "desks, shelves, tables")
    cylinders: tuple[Circle, ...] = param((), "chairs, bins, pillars")
    moving: tuple[_Moving, ...] = param((), "obstacles moving on a waypoint path at constant speed")
    start: Region = param(help="the region the robot starts in")
    goal: Region | None = param(None, "the region goals are drawn from (default: start)")
    targets: tuple[tuple[float, float], ...] = param((), "ordered targets (the shared-intelligence experiment) [m]")


def _named(default: str, i: int, name: str) -> str:
    return name or f"{default}_{i}"


def parse_world(document: Any, source: str) -> World:
    """Validate a parsed YAML document; ``source`` names it in errors."""
    spec = from_mapping(_WorldFile, document, source, error=WorldError)
    boxes = [w.box(_named("wall", i, w.name)) for i, w in enumerate(spec.walls)]
    boxes += [replace(b, name=_named("box", i, b.name)) for i, b in enumerate(spec.boxes)]
    circles = [replace(c, name=_named("cylinder", i, c.name)) for i, c in enumerate(spec.cylinders)]
    moving = [m.obstacle(_named("moving", i, m.name)) for i, m in enumerate(spec.moving)]
    names = [b.name for b in boxes] + [c.name for c in circles] + [m.name for m in moving]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise WorldError(f"{source}: obstacle names must be unique, repeated: {duplicates}")
    goal = spec.goal or spec.start
    points = [c for b in boxes for c in b.corners()] + [p for m in moving for p in m.path]
    points += [(c.center[0] + dx * c.radius, c.center[1] + dy * c.radius) for c in circles
               for dx, dy in ((-1, -1), (1, 1))]
    points += [spec.start.center, goal.center, *spec.targets]
    xs, ys = zip(*points)
    return World(name=spec.name or Path(source).stem, boxes=tuple(boxes), circles=tuple(circles),
                 moving=tuple(moving), start=spec.start, goal=goal, targets=spec.targets,
                 description=spec.description, source=source, extent=(min(xs), min(ys), max(xs), max(ys)))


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
