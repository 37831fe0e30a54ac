"""The simulator: ODE dynamics and contacts for a planar TIAGo base in a world, plus its sensors.

The base is one rigid cylinder held in the floor plane by an ODE ``Plane2DJoint`` whose three motors
(x, y, yaw) play the differential drive: every tick they are asked for the commanded body velocity
(forward along the heading, zero sideways), ramped within the acceleration limits, with a bounded
force, so that ODE resolves contacts and a wall really stops the robot. Obstacles are static ODE
geoms; moving obstacles are kinematic geoms moved along their paths each tick.

Time advances in fixed ticks (``SimConfig.dt``); the same seed gives the same run bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import ode

from sinav_sim.geometry import Scene
from sinav_sim.robot import Pose2D, SimConfig
from sinav_sim.se2 import compose, relative, wrap_angle, yaw_to_quaternion
from sinav_sim.world import Box, Circle, World, load_world

__all__ = ["CollisionEvent", "LaserScan", "SonarScan", "Tick", "Simulator", "SimulatorError"]

# pyode's joint parameter constants from ParamFMax on are off by 2 against libode 0.16
# (dParamLoVel and dParamHiVel were inserted): the right number for FMax is 5 (docs/design.md).
_PARAM_VEL = ode.ParamVel
_PARAM_FMAX = 5
_OBSTACLE_HEIGHT = 1.0


class SimulatorError(RuntimeError):
    """A request the simulator cannot honour (e.g. teleporting into an obstacle)."""


@dataclass(frozen=True)
class CollisionEvent:
    time: float
    obstacle: str
    point: tuple[float, float]   # contact point in the world frame
    pose: Pose2D                  # robot ground-truth pose at contact

    @property
    def detail(self) -> str:
        """The human-readable detail of its sinav_msgs/Event (the ROS node and fast-mode bags alike)."""
        return f"hit '{self.obstacle}' at ({self.point[0]:.3f}, {self.point[1]:.3f})"


@dataclass(frozen=True)
class LaserScan:
    stamp: float
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray            # inf where nothing was hit within range_max (REP 117)


@dataclass(frozen=True)
class SonarScan:
    stamp: float
    ranges: np.ndarray            # one per sonar; inf when nothing within range_max


@dataclass(frozen=True)
class Tick:
    time: float
    collisions: list[CollisionEvent] = field(default_factory=list)
    scan: LaserScan | None = None
    sonar: SonarScan | None = None


def _ode_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """ODE orders quaternions (w, x, y, z)."""
    x, y, z, w = yaw_to_quaternion(yaw)
    return w, x, y, z


class Simulator:
    """A world, a TIAGo base, its laser, sonars and odometry; steps deterministically for a seed."""

    def __init__(self, world: World | str, config: SimConfig | None = None, seed: int = 0) -> None:
        self.world = load_world(world) if isinstance(world, str) else world
        self.config = config or SimConfig()
        self.scene = Scene(self.world)
        self._ticks_per_scan = max(1, round(1.0 / (self.config.laser.rate * self.config.dt)))
        self._ticks_per_sonar = max(1, round(1.0 / (self.config.sonar.rate * self.config.dt)))
        self._build_ode()
        self.reset(seed=seed)

    # --- set-up ----------------------------------------------------------------------------------------

    def _build_ode(self) -> None:
        robot = self.config.robot
        self._ode_world = ode.World()
        self._ode_world.setGravity((0.0, 0.0, 0.0))
        self._ode_world.setERP(0.4)
        self._ode_world.setCFM(1e-6)
        self._body = ode.Body(self._ode_world)
        mass = ode.Mass()
        mass.setCylinderTotal(robot.mass, 3, robot.radius, robot.height)
        self._body.setMass(mass)
        self._plane = ode.Plane2DJoint(self._ode_world)
        self._plane.attach(self._body, ode.environment)
        # Bounded motor forces: enough to follow the acceleration limit with margin, not to push walls.
        self._plane.setXParam(_PARAM_FMAX, 3.0 * robot.mass * robot.accel_max)
        self._plane.setYParam(_PARAM_FMAX, 3.0 * robot.mass * robot.accel_max)
        inertia_z = 0.5 * robot.mass * robot.radius ** 2
        self._plane.setAngleParam(_PARAM_FMAX, 3.0 * inertia_z * robot.alpha_max)

        self._robot_space = ode.SimpleSpace()
        self._robot_geom = ode.GeomCylinder(self._robot_space, robot.radius, robot.height)
        self._robot_geom.setBody(self._body)
        self._obstacle_space = ode.HashSpace()
        self._geom_names: dict[int, str] = {}
        # pyode drops a geom from its space when the Python object dies: keep every one referenced.
        self._static_geoms = [self._add_obstacle(s, s.center) for s in (*self.world.boxes, *self.world.circles)]
        self._moving_geoms = [self._add_obstacle(m.shape, m.path[0]) for m in self.world.moving]
        self._contacts = ode.JointGroup()

    def _add_obstacle(self, shape: Box | Circle, center: tuple[float, float]) -> ode.Geom:
        if isinstance(shape, Box):
            geom = ode.GeomBox(self._obstacle_space, (shape.size[0], shape.size[1], _OBSTACLE_HEIGHT))
            c, s = math.cos(shape.yaw), math.sin(shape.yaw)
            geom.setRotation((c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0))
        else:
            geom = ode.GeomCylinder(self._obstacle_space, shape.radius, _OBSTACLE_HEIGHT)
        geom.setPosition((center[0], center[1], _OBSTACLE_HEIGHT / 2))
        self._geom_names[id(geom)] = shape.name
        return geom

    # --- episode control -------------------------------------------------------------------------------

    def reset(self, seed: int | None = None, pose: Pose2D | tuple[float, float, float] | None = None) -> Pose2D:
        """Start over: time 0, moving obstacles at their path starts, robot at ``pose`` or a free pose
        sampled in the world's start region. ``seed`` re-seeds every random source."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.time = 0.0
        self._tick = 0
        self._move_obstacles()
        self._command = (0.0, 0.0)
        self._command_time = -math.inf
        self._velocity = (0.0, 0.0)    # ramped command actually given to the motors
        self.halted = False
        self._touching: set[str] = set()
        self.collisions: list[CollisionEvent] = []
        start = Pose2D(*pose) if pose is not None else self.sample_free_pose(self.world.start)
        self.teleport(start)
        return start

    @property
    def time_ns(self) -> int:
        """The simulated time in whole nanoseconds: ticks x dt, exact (dt is a whole number of
        nanoseconds), for message stamps that compare and replay exactly."""
        return self._tick * round(self.config.dt * 1e9)

    def sample_free_pose(self, region, attempts: int = 1000) -> Pose2D:
        """A pose in ``region`` whose footprint (plus the start clearance) touches no obstacle now."""
        margin = self.config.robot.radius + self.config.start_clearance
        for _ in range(attempts):
            candidate = Pose2D(*region.sample(self.rng))
            if self.scene.clearance(np.array([candidate[:2]]))[0][0] >= margin:
                return candidate
        raise SimulatorError(f"{self.world.source or self.world.name}: no free pose for the robot in region "
                             f"{region} after {attempts} tries (move the region off the obstacles)")

    def teleport(self, pose: Pose2D | tuple[float, float, float]) -> None:
        """Place the robot at rest at ``pose`` (world frame); odometry restarts at the origin."""
        pose = Pose2D(*map(float, pose))
        clearance, owner = self.scene.clearance(np.array([pose[:2]]))
        if clearance[0] < self.config.robot.radius:
            raise SimulatorError(f"cannot teleport to ({pose.x:.2f}, {pose.y:.2f}): the footprint overlaps "
                                 f"'{self.scene.names[owner[0]]}'")
        self._body.setPosition((pose.x, pose.y, self.config.robot.height / 2))
        self._body.setQuaternion(_ode_quaternion(pose.yaw))
        self._body.setLinearVel((0.0, 0.0, 0.0))
        self._body.setAngularVel((0.0, 0.0, 0.0))
        self._velocity = (0.0, 0.0)
        self._command = (0.0, 0.0)
        self.odom_pose = Pose2D(0.0, 0.0, 0.0)
        self.odom_velocity = (0.0, 0.0)
        self._odom_origin = pose

    def set_command(self, linear: float, angular: float) -> None:
        """A cmd_vel: forward speed [m/s] and turn rate [rad/s], clipped to the base's limits."""
        robot = self.config.robot
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f"non-finite velocity command ({linear}, {angular})")
        self._command = (min(max(linear, robot.v_min), robot.v_max), min(max(angular, -robot.w_max), robot.w_max))
        self._command_time = self.time

    # --- state -----------------------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2D:
        """Ground-truth pose in the world (map) frame."""
        x, y, _ = self._body.getPosition()
        r = self._body.getRotation()
        return Pose2D(x, y, math.atan2(r[3], r[0]))

    @property
    def velocity(self) -> tuple[float, float]:
        """Ground-truth (forward speed, yaw rate) in the body frame."""
        vx, vy, _ = self._body.getLinearVel()
        yaw = self.pose.yaw
        return vx * math.cos(yaw) + vy * math.sin(yaw), self._body.getAngularVel()[2]

    @property
    def odom_origin(self) -> Pose2D:
        """Where odometry started (its origin) in the world frame: map -> odom at t = 0."""
        return self._odom_origin

    # --- stepping --------------------------------------------------------------------------------------

    def step(self) -> Tick:
        """Advance one tick; returns collisions that started in it and any sensor data that fell due."""
        dt, robot = self.config.dt, self.config.robot
        target = self._command if self.time - self._command_time <= robot.cmd_timeout + 1e-9 else (0.0, 0.0)
        if self.halted:
            target = (0.0, 0.0)
        v, w = self._velocity
        v += min(max(target[0] - v, -robot.accel_max * dt), robot.accel_max * dt)
        w += min(max(target[1] - w, -robot.alpha_max * dt), robot.alpha_max * dt)
        self._velocity = (v, w)

        previous = self.pose
        yaw = previous.yaw
        self._plane.setXParam(_PARAM_VEL, v * math.cos(yaw))
        self._plane.setYParam(_PARAM_VEL, v * math.sin(yaw))
        self._plane.setAngleParam(_PARAM_VEL, w)

        self._tick += 1
        self.time = self._tick * dt
        self._move_obstacles()
        touching: dict[str, tuple[float, float]] = {}
        ode.collide2(self._robot_geom, self._obstacle_space, touching, self._near_callback)
        self._ode_world.quickStep(dt)
        self._contacts.empty()
        self._keep_planar()
        self._integrate_odometry(previous, dt)

        tick = Tick(self.time, self._collision_events(touching))
        if self.config.sensors:
            if self._tick % self._ticks_per_scan == 0:
                tick = Tick(tick.time, tick.collisions, self.laser_scan(), tick.sonar)
            if self._tick % self._ticks_per_sonar == 0:
                tick = Tick(tick.time, tick.collisions, tick.scan, self.sonar_scan())
        return tick

    def advance(self, duration: float) -> list[Tick]:
        """Step for ``duration`` seconds; returns the ticks that carried events or sensor data."""
        ticks = []
        for _ in range(max(0, round(duration / self.config.dt))):
            tick = self.step()
            if tick.collisions or tick.scan is not None or tick.sonar is not None:
                ticks.append(tick)
        return ticks

    def _move_obstacles(self) -> None:
        self.scene.set_time(self.time)
        for geom, (x, y) in zip(self._moving_geoms, self.scene.moving_positions):
            geom.setPosition((x, y, _OBSTACLE_HEIGHT / 2))

    def _near_callback(self, touching: dict, robot_geom: ode.Geom, other: ode.Geom) -> None:
        contacts = ode.collide(robot_geom, other)
        if not contacts:
            return
        name = self._geom_names[id(other)]
        position = contacts[0].getContactGeomParams()[0]
        touching.setdefault(name, (position[0], position[1]))
        for contact in contacts:
            contact.setMu(0.2)
            contact.setBounce(0.0)
            joint = ode.ContactJoint(self._ode_world, self._contacts, contact)
            joint.attach(self._body, None)

    def _keep_planar(self) -> None:
        # Plane2DJoint does not stop numerical drift of the roll/pitch axes: re-project every tick.
        yaw = self.pose.yaw
        self._body.setQuaternion(_ode_quaternion(yaw))
        self._body.setAngularVel((0.0, 0.0, self._body.getAngularVel()[2]))
        x, y, _ = self._body.getPosition()
        self._body.setPosition((x, y, self.config.robot.height / 2))

    def _collision_events(self, touching: dict[str, tuple[float, float]]) -> list[CollisionEvent]:
        events = []
        pose = self.pose
        for name in sorted(set(touching) - self._touching):
            events.append(CollisionEvent(self.time, name, touching[name], pose))
        self._touching = set(touching)
        if events:
            self.collisions.extend(events)
            if self.config.collision_ends_run:
                self.halted = True
        return events

    def _integrate_odometry(self, previous: Pose2D, dt: float) -> None:
        """Wheel odometry: the tick's true displacement in the body frame (what encoders measure),
        with relative noise and yaw drift, composed onto the odometry pose."""
        noise = self.config.odometry
        forward, lateral, turn = relative(previous, self.pose)
        turn = wrap_angle(turn)
        if noise.linear_std:
            scale = 1.0 + noise.linear_std * self.rng.standard_normal()
            forward, lateral = forward * scale, lateral * scale
        if noise.angular_std:
            turn *= 1.0 + noise.angular_std * self.rng.standard_normal()
        turn += noise.yaw_drift * dt
        x, y, yaw = compose(self.odom_pose, (forward, lateral, turn))
        self.odom_pose = Pose2D(x, y, wrap_angle(yaw))
        self.odom_velocity = (forward / dt, turn / dt)

    # --- sensors ---------------------------------------------------------------------------------------

    def laser_scan(self) -> LaserScan:
        """The laser's scan now, from the world geometry (moving obstacles included), with noise."""
        laser = self.config.laser
        x, y, yaw = self.pose
        origin = (x + laser.mount_x * math.cos(yaw), y + laser.mount_x * math.sin(yaw))
        ranges, _ = self.scene.cast(origin, yaw + laser.angle_min, laser.angle_increment, laser.beams,
                                    laser.range_max)
        ranges = self._noisy(ranges, laser.noise_std, laser.range_min, laser.range_max)
        return LaserScan(self.time, laser.angle_min, laser.angle_increment, laser.range_min, laser.range_max,
                         ranges.astype(np.float32))

    def sonar_scan(self) -> SonarScan:
        """The rear sonars: nearest echo in each cone. The sonars sit on the rim facing outwards, so
        their rays are cast as one fan from the base centre, less the mount radius."""
        sonar = self.config.sonar
        x, y, yaw = self.pose
        step = sonar.fov / (sonar.rays_per_cone - 1)
        lowest = min(sonar.yaws) - sonar.fov / 2
        yaws = [(m - lowest) % (2 * math.pi) for m in sonar.yaws]   # cone centres from the fan start
        span = max(yaws) + sonar.fov / 2
        count = int(math.ceil(span / step)) + 1
        fan, _ = self.scene.cast((x, y), yaw + lowest, step, count, sonar.range_max + sonar.mount_radius)
        fan = fan - sonar.mount_radius
        angles = np.arange(count) * step
        ranges = np.array([fan[np.abs(angles - c) <= sonar.fov / 2 + 1e-9].min() for c in yaws])
        return SonarScan(self.time, self._noisy(ranges, sonar.noise_std, sonar.range_min, sonar.range_max))

    def _noisy(self, ranges: np.ndarray, std: float, range_min: float, range_max: float) -> np.ndarray:
        hit = np.isfinite(ranges)
        if std:
            ranges = ranges + np.where(hit, std * self.rng.standard_normal(ranges.shape), 0.0)
        ranges = np.where(hit, np.maximum(ranges, range_min), np.inf)
        return np.where(ranges > range_max, np.inf, ranges)
