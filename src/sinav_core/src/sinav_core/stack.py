"""Fast mode: simulator + costmaps + navigator composed in one process, stepping simulated time as
fast as the CPU allows. The same classes the ROS nodes wrap, at the same rates: physics 50 Hz,
laser/sonar 10 Hz, local costmap 5 Hz, global costmap 2.5 Hz, planner 5 Hz, controller 10 Hz. The costmaps'
grids are handed over in-process (``NavStack.grid`` and ``NavStack.global_grid``, the snapshots of
their last updates), as move_base holds its costmaps, instead of through OccupancyGrid messages.
The global costmap (``global_costmap_params``) exists when the navigation parameters plan on it
(``NavParams.global_planning``; the DDPG agent's subgoals do not): the navigator plans on it and
controls on the local one.

Everything the navigation sees comes from the sensors and odometry (never the simulator's ground
truth); ground truth is used only to score the outcome.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sinav_core.costgrid import CostGrid
from sinav_core.costmap import Costmap, CostmapParams, Observation, global_costmap_params, sonar_reading
from sinav_core.planner import NavParams, NavStatus, Navigator
from sinav_core.planner.moving import MovingObstacles
from sinav_core.tracking import (Detection, DetectionParams, ScanView, SensorView, SonarReading, Tracker, TrackReport,
                                 Tracks, moving_obstacles, scan_detections, sonar_detections)
from sinav_sim.robot import Pose2D, SonarParams
from sinav_sim.se2 import path_length, relative
from sinav_sim.simulator import CollisionEvent, LaserScan, Simulator, SonarScan, Tick

__all__ = ["NavOutcome", "NavStack", "laser_observation", "sonar_observations", "sonar_readings", "tracker_input"]


def laser_observation(scan: LaserScan, pose: Pose2D, mount_x: float) -> Observation:
    """A laser scan as an Observation in the frame of ``pose`` (the odom frame)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return Observation((pose.x + mount_x * c, pose.y + mount_x * s), pose.yaw + scan.angle_min,
                       scan.angle_increment, scan.ranges, scan.range_min, scan.range_max)


def sonar_readings(sonar: SonarScan, pose: Pose2D, params: SonarParams) -> list[SonarReading]:
    """The simulator's sonar ranges, each posed in the frame of ``pose`` (the odom frame)."""
    readings = []
    for value, mount_yaw in zip(sonar.ranges, params.yaws):
        heading = pose.yaw + mount_yaw
        origin = (pose.x + params.mount_radius * math.cos(heading), pose.y + params.mount_radius * math.sin(heading))
        readings.append(SonarReading(origin, heading, float(value), params.fov, params.range_max))
    return readings


def sonar_observations(readings: list[SonarReading], range_min: float) -> list[Observation]:
    """Sonar readings as costmap observations (see :func:`sonar_reading`)."""
    return [observation for r in readings
            for observation in sonar_reading(r.origin, r.heading, r.range, r.fov, range_min, r.range_max)]


def tracker_input(laser: Observation, sonars: list[SonarReading], params: DetectionParams | None = None
                  ) -> tuple[list[Detection], SensorView]:
    """What the tracker takes from one update of the sensors: the laser's detections and the
    sonars' echoes, and the laser and sonar cones as one view (their free space)."""
    detections = scan_detections(laser.origin, laser.angle_min, laser.angle_increment, laser.ranges, params)
    view = ScanView(laser.origin, laser.angle_min, laser.angle_increment, laser.ranges, laser.range_max)
    return detections + sonar_detections(sonars, params), SensorView((view, *(r.view() for r in sonars)))


@dataclass
class NavOutcome:
    status: NavStatus
    reason: str
    duration: float                               # simulated seconds
    trajectory: np.ndarray                        # (N, 3) ground-truth t, x, y (map frame)
    collisions: list[CollisionEvent] = field(default_factory=list)

    @property
    def path_length(self) -> float:
        return path_length(self.trajectory[:, 1:])

    @property
    def succeeded(self) -> bool:
        return self.status is NavStatus.SUCCEEDED


class NavStack:
    def __init__(self, sim: Simulator, costmap_params: CostmapParams | None = None,
                 nav_params: NavParams | None = None, profile: bool = False, track: bool | None = None,
                 keep_costmap_tracks: bool = False) -> None:
        """``track``: run the obstacle tracker (default: when the navigator gives way to moving
        obstacles); its moving obstacles are :attr:`movers`. ``keep_costmap_tracks``: keep the
        tracker's report at each costmap update (:attr:`costmap_tracks`, for a state with mover
        features; a report costs ~80 µs, so only when asked)."""
        self.sim = sim
        self._keep_costmap_tracks = keep_costmap_tracks
        self.costmap_tracks: Tracks | None = None
        #: Wall seconds of each costmap update and replan, when profiling (for the benchmarks).
        self.timings: dict[str, list[float]] | None = defaultdict(list) if profile else None
        self.costmap = Costmap(costmap_params)
        #: The costmap's latest grid: what the navigator, the pre-processing and the recorder read.
        self.grid: CostGrid = self.costmap.grid
        nav_params = nav_params or NavParams()
        self.global_costmap = Costmap(global_costmap_params(self.costmap.params)) \
            if nav_params.global_planning else None
        #: The global costmap's latest grid (None without one): what the navigator plans on.
        self.global_grid: CostGrid | None = None if self.global_costmap is None else self.global_costmap.grid
        self.navigator = Navigator(nav_params, self.clear_costmaps)
        #: The obstacle tracker on every laser scan (by default when the navigator gives way to
        #: moving obstacles), and the moving obstacles of its latest update (None without it).
        self.tracker = Tracker() if (nav_params.moving_obstacles if track is None else track) else None
        self.movers: MovingObstacles | None = None
        dt = sim.config.dt
        self._costmap_every = max(1, round(1.0 / (self.costmap.params.update_rate * dt)))
        if self.global_costmap is not None:
            self._global_every = max(1, round(1.0 / (self.global_costmap.params.update_rate * dt)))
        self._plan_every = max(1, round(1.0 / (self.navigator.params.planner_frequency * dt)))
        self._control_every = max(1, round(1.0 / (self.navigator.params.controller_frequency * dt)))
        #: How many times the costmap took in the sensors; a listener (the bag recorder) compares it
        #: with what it saw last to publish each fresh costmap once, as the costmap node does.
        self.costmap_updates = 0
        self.reset_perception()

    def reset_perception(self) -> None:
        """Forget the costmap and sensor buffers (after the simulator was reset or teleported)."""
        self.costmap.reset()
        if self.tracker is not None:
            self.tracker.reset()
            self.movers = None
            self.navigator.observe_moving_obstacles(None)
        if self.global_costmap is not None:
            self.global_costmap.reset()
        self.navigator.cancel()
        self._ticks = 0
        # Look once before moving, as a robot that was just placed would (kept for the bag recorder:
        # these readings are published like any other).
        self.first_look = (self.sim.laser_scan(), self.sim.sonar_scan())
        self._sense(*self.first_look)
        self.update_costmap()
        if self.global_costmap is not None:
            self.update_global_costmap()

    def track_reports(self) -> tuple[float, list[TrackReport]] | None:
        """The tracker's known tracks as the tracker node reports them, with the time of their scan
        (None without a tracker): what /sinav/tracks carries."""
        if self.tracker is None or self.movers is None:
            return None
        return self.movers.time, [TrackReport.of(track) for track in self.tracker.known]

    def goal_in_odom(self, goal_map: tuple[float, float, float]) -> tuple[float, float, float]:
        return relative(self.sim.odom_origin, goal_map)

    def _sense(self, scan: LaserScan | None, sonar: SonarScan | None) -> None:
        """Turn fresh sensor data into costmap observations, posed at the current odometry."""
        odom, config = self.sim.odom_pose, self.sim.config
        # the sonars of this tick (the simulator's come with the laser's scans) go to the tracker too
        readings = sonar_readings(sonar, odom, config.sonar) if sonar is not None else []
        if sonar is not None:
            self._sonars = sonar_observations(readings, config.sonar.range_min)
        if scan is not None:
            self._laser = laser_observation(scan, odom, config.laser.mount_x)
            if self.tracker is not None:
                self._timed("tracking", self._track, readings if self.tracker.params.sonars else [])

    def _track(self, sonars: list[SonarReading]) -> None:
        self.tracker.update(self.sim.time, *tracker_input(self._laser, sonars))
        self.movers = moving_obstacles(self.tracker.known, self.sim.time)
        self.navigator.observe_moving_obstacles(self.movers)

    def _timed(self, name: str, function, *args):
        if self.timings is None:
            return function(*args)
        start = time.perf_counter()
        result = function(*args)
        self.timings[name].append(time.perf_counter() - start)
        return result

    def update_costmap(self) -> None:
        self.grid = self._timed("costmap_update", self.costmap.update, self.sim.odom_pose[:2],
                                [self._laser, *self._sonars])
        self.costmap_updates += 1
        #: The latest costmap's simulated time (its message's stamp) and, when kept, the tracker's
        #: report then: what the pre-processing node makes the state of that costmap from.
        self.costmap_time = self.sim.time
        if self._keep_costmap_tracks:
            self.costmap_tracks = self.track_reports()

    def update_global_costmap(self) -> None:
        self.global_grid = self._timed("global_costmap_update", self.global_costmap.update,
                                       self.sim.odom_pose[:2], [self._laser, *self._sonars])

    def clear_costmaps(self, distance: float) -> None:
        """The navigator's reset recoveries: forget the obstacles farther than ``distance``."""
        x, y, _ = self.sim.odom_pose
        self.grid = self.costmap.clear_outside(x, y, distance)
        if self.global_costmap is not None:
            self.global_grid = self.global_costmap.clear_outside(x, y, distance)

    def replan(self) -> None:
        grid = self.grid if self.global_grid is None else self.global_grid
        self._timed("plan", self.navigator.replan, self.sim.time, self.sim.odom_pose, grid)

    def step(self):
        """One simulator tick with perception, planning and control at their rates."""
        sim = self.sim
        tick = sim.step()
        self._ticks += 1
        odom = sim.odom_pose
        self._sense(tick.scan, tick.sonar)
        if self._ticks % self._costmap_every == 0:
            self.update_costmap()
        if self.global_costmap is not None and self._ticks % self._global_every == 0:
            self.update_global_costmap()
        if self._ticks % self._plan_every == 0:
            self.replan()
        if self._ticks % self._control_every == 0:
            sim.set_command(*self.navigator.control(sim.time, odom, sim.odom_velocity, self.grid))
        return tick

    def navigate(self, goal_map: tuple[float, float, float], timeout: float = 60.0,
                 stop_on_collision: bool = False, observe: Callable[[Tick], None] | None = None) -> NavOutcome:
        """Drive to ``goal_map`` (map frame) until the navigator finishes, ``timeout`` passes, or
        (optionally) the first collision; ``observe`` is called after every tick (a benchmark
        keeping what the stack knew)."""
        start_time = self.sim.time
        self.navigator.set_goal(*self.goal_in_odom(goal_map), now=self.sim.time)
        self.replan()
        trajectory = [(self.sim.time, *self.sim.pose[:2])]
        collisions: list[CollisionEvent] = []
        while self.navigator.status is NavStatus.ACTIVE:
            tick = self.step()
            if observe is not None:
                observe(tick)
            trajectory.append((self.sim.time, *self.sim.pose[:2]))
            collisions.extend(tick.collisions)
            if stop_on_collision and collisions:
                self.navigator.cancel()
                self.sim.set_command(0.0, 0.0)
                return NavOutcome(NavStatus.ABORTED, f"collision with '{collisions[0].obstacle}'",
                                  self.sim.time - start_time, np.array(trajectory), collisions)
            if self.sim.time - start_time > timeout:
                self.navigator.cancel()
                return NavOutcome(NavStatus.ABORTED, f"timeout after {timeout:.0f} s", self.sim.time - start_time,
                                  np.array(trajectory), collisions)
        return NavOutcome(self.navigator.status, self.navigator.reason, self.sim.time - start_time,
                          np.array(trajectory), collisions)
