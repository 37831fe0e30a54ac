"""Ground-truth reachability: which goals the robot could drive to, judged from the world's static
geometry (moving obstacles only block for a while). Used to draw "random reachable goals" for
training and benchmarks, and to report which test goals were infeasible."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from sinav_sim.geometry import Scene
from sinav_sim.robot import Pose2D, RobotParams
from sinav_sim.world import Region, World

__all__ = ["ReachabilityMap", "sample_far_trip", "sample_reachable_goal"]


class ReachabilityMap:
    """Free configuration space (footprint + margin clear of static obstacles) on a grid around
    ``center``, split into connected components."""

    def __init__(self, world: World, center: tuple[float, float], half_width: float = 2.0,
                 resolution: float = 0.05, radius: float = RobotParams.radius, margin: float = 0.1) -> None:
        static = World(world.name, world.boxes, world.circles, (), world.start, world.goal)
        self.scene = Scene(static)
        self.resolution, self.clearance_needed = resolution, radius + margin
        self.origin = (center[0] - half_width, center[1] - half_width)
        n = int(round(2 * half_width / resolution))
        xs = self.origin[0] + (np.arange(n) + 0.5) * resolution
        ys = self.origin[1] + (np.arange(n) + 0.5) * resolution
        gx, gy = np.meshgrid(xs, ys)
        clearance, _ = self.scene.clearance(np.stack([gx.ravel(), gy.ravel()], axis=1))
        self.free = clearance.reshape(n, n) >= self.clearance_needed
        self.labels, _ = ndimage.label(self.free, structure=np.ones((3, 3)))

    @classmethod
    def of_world(cls, world: World, margin: float = 0.5) -> ReachabilityMap:
        """The map over the whole world: the square round its static geometry, ``margin`` wider."""
        points = [box.corners() for box in world.boxes] + [
            np.array([[c.center[0] - c.radius, c.center[1] - c.radius], [c.center[0] + c.radius, c.center[1] + c.radius]])
            for c in world.circles]
        points = np.concatenate(points) if points else np.zeros((1, 2))
        lo, hi = points.min(axis=0), points.max(axis=0)
        return cls(world, tuple((lo + hi) / 2), half_width=float((hi - lo).max()) / 2 + margin)

    def cells_of(self, label: int) -> np.ndarray:
        """Centres (K x 2) of the cells of one connected component."""
        rows, cols = np.nonzero(self.labels == label)
        return np.stack([self.origin[0] + (cols + 0.5) * self.resolution,
                         self.origin[1] + (rows + 0.5) * self.resolution], axis=1)

    def line_clear(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether the footprint (+ margin) could drive the straight line from a to b."""
        steps = max(2, int(np.ceil(np.hypot(b[0] - a[0], b[1] - a[1]) / (self.resolution / 2))))
        t = np.linspace(0.0, 1.0, steps)[:, None]
        clearance, _ = self.scene.clearance(np.asarray(a) + t * (np.asarray(b) - np.asarray(a)))
        return bool(np.all(clearance >= self.clearance_needed))

    def _label(self, x: float, y: float) -> int:
        col = int(np.floor((x - self.origin[0]) / self.resolution))
        row = int(np.floor((y - self.origin[1]) / self.resolution))
        n = self.free.shape[0]
        return int(self.labels[row, col]) if 0 <= row < n and 0 <= col < n else 0

    def reachable(self, start: tuple[float, float], goal: tuple[float, float]) -> bool:
        """Both free, in the same connected component (inside this map)."""
        label = self._label(*start)
        if label == 0:
            # The start may sit within the margin (e.g. after sliding along a wall): use its free neighbourhood.
            col = int(np.floor((start[0] - self.origin[0]) / self.resolution))
            row = int(np.floor((start[1] - self.origin[1]) / self.resolution))
            patch = self.labels[max(row - 2, 0):row + 3, max(col - 2, 0):col + 3]
            label = int(patch.max()) if patch.size else 0
        return label != 0 and self._label(*goal) == label

    def sample_goal(self, start: tuple[float, float], region: Region, rng: np.random.Generator,
                    min_distance: float = 0.5, attempts: int = 2000) -> Pose2D:
        """A goal pose in ``region`` reachable from ``start`` and at least ``min_distance`` away."""
        for _ in range(attempts):
            x, y, yaw = region.sample(rng)
            if np.hypot(x - start[0], y - start[1]) >= min_distance and self.reachable(start, (x, y)):
                return Pose2D(x, y, yaw)
        raise ValueError(f"no reachable goal in {region} from {start} after {attempts} tries")


def sample_reachable_goal(world: World, start: tuple[float, float], rng: np.random.Generator,
                          min_distance: float = 0.5) -> Pose2D:
    """A random goal in the world's goal region that the robot at ``start`` can drive to (within
    the default map around it) and at least ``min_distance`` away."""
    return ReachabilityMap(world, start[:2]).sample_goal(start[:2], world.goal, rng, min_distance=min_distance)


def sample_far_trip(world: World, rng: np.random.Generator, min_distance: float = 5.0, max_distance: float = 8.0,
                    attempts: int = 2000) -> tuple[Pose2D, Pose2D]:
    """A start and a goal anywhere in the world's free space (the component its start region lies
    in), ``min_distance`` to ``max_distance`` apart, with an obstacle on the straight line between
    them (a detour is needed); random headings."""
    reach = ReachabilityMap.of_world(world)
    label = reach._label(*world.start.center)
    if label == 0:
        raise ValueError(f"world '{world.name}': its start region's centre {world.start.center} is not free")
    cells = reach.cells_of(label)
    for _ in range(attempts):
        start, goal = cells[rng.integers(len(cells))], cells[rng.integers(len(cells))]
        distance = float(np.hypot(*(goal - start)))
        if min_distance <= distance <= max_distance and not reach.line_clear(tuple(start), tuple(goal)):
            return (Pose2D(float(start[0]), float(start[1]), float(rng.uniform(-np.pi, np.pi))),
                    Pose2D(float(goal[0]), float(goal[1]), float(rng.uniform(-np.pi, np.pi))))
    raise ValueError(f"world '{world.name}': no start and goal {min_distance}-{max_distance} m apart behind an "
                     f"obstacle after {attempts} tries")
