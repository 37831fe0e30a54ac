"""The simulator: ODE dynamics and contacts for a planar TIAGo base in a world, plus its sensors.

The base is one rigid cylinder held in the floor plane by an ODE ``Plane2DJoint`` whose three motors
(x, y, yaw) play the differential drive: every tick they are asked for the commanded body velocity
(forward along the heading, zero sideways), ramped within the acceleration limits, with a bounded
force, so that ODE resolves contacts and a wall really stops the robot. Obstacles are static ODE
geoms; moving obstacles are kinematic geoms moved along their paths each tick.

Time advances in fixed ticks (``SimConfig.dt``); the same seed gives the same run bit for bit, whatever
else the process simulated before or alongside: ODE's quickstep shuffles its constraint rows with one
process-wide generator (dRand), and each simulator installs its own generator state for the ticks
with contacts (docs/design.md "Simulator"). Simulators must not step concurrently in two threads.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import ode

from sinav_sim.geometry import Fan, Scene
from sinav_sim.robot import Pose2D, SimConfig, SonarParams
from sinav_sim.seeding import physics_seed
from sinav_sim.se2 import compose, relative, wrap_angle, yaw_to_quaternion
from sinav_sim.world import Box, Circle, World, load_world

__all__ = ["CollisionEvent", "LaserScan", "SonarScan", "Tick", "Simulator", "SimulatorError"]

# pyode's joint parameter constants from ParamFMax on are off by 2 against libode 0.16
# (dParamLoVel and dParamHiVel were inserted): the right number for FMax is 5 (docs/design.md).
_PARAM_VEL = ode.ParamVel
_PARAM_FMAX = 5
_OBSTACLE_HEIGHT = 1.0
_GEOM_MARGIN = 0.1   # [m] a moving obstacle's geom is kept current once it is this close to the robot
# ODE's quickstep shuffles its constraint rows with one process-wide generator (dRand), which pyode
# does not expose: a contact's outcome would depend on every simulation the process ran before.
# Each Simulator keeps its own generator state and installs it for the quickStep of a tick with
# contacts (without them the shuffle does not change the solution: the test below compares runs),
# through the libode pyode itself is linked against. PyDLL: a call keeps the GIL.
_LIBODE = ctypes.PyDLL(ctypes.util.find_library("ode") or "libode.so.8")
_LIBODE.dRandGetSeed.restype = ctypes.c_ulong
_LIBODE.dRandSetSeed.argtypes = [ctypes.c_ulong]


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


@dataclass(frozen=True, slots=True)
class Tick:
    time: float
    collisions: list[CollisionEvent] = field(default_factory=list)
    scan: LaserScan | None = None
    sonar: SonarScan | None = None


def _yaw(w: float, z: float) -> float:
    """The yaw of a rotation about z given by the quaternion (w, 0, 0, z), of any norm."""
    return math.atan2(2.0 * w * z, w * w - z * z)


def _ode_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """ODE orders quaternions (w, x, y, z)."""
    x, y, z, w = yaw_to_quaternion(yaw)
    return w, x, y, z


@dataclass(frozen=True)
class _SonarFan:
    """The sonars' rays as one fan: its start angle in the base frame, step, ray count, and the rays
    of each cone (a row of indices per sonar)."""

    start: float
    step: float
    count: int
    cones: np.ndarray

    @staticmethod
    def of(sonar: SonarParams) -> _SonarFan:
        step = sonar.fov / (sonar.rays_per_cone - 1)
        lowest = min(sonar.yaws) - sonar.fov / 2
        yaws = [(m - lowest) % (2 * math.pi) for m in sonar.yaws]   # cone centres from the fan start
        count = int(math.ceil((max(yaws) + sonar.fov / 2) / step)) + 1
        angles = np.arange(count) * step
        cones = [np.flatnonzero(np.abs(angles - c) <= sonar.fov / 2 + 1e-9) for c in yaws]
        width = max(len(c) for c in cones)
        # Pad a shorter cone with its own first ray (a repeat does not change the minimum).
        return _SonarFan(lowest, step, count, np.array([np.concatenate([c, c[:1].repeat(width - len(c))]) for c in cones]))


class Simulator:
    """A world, a TIAGo base, its laser, sonars and odometry; steps deterministically for a seed."""

    def __init__(self, world: World | str, config: SimConfig | None = None, seed: int = 0) -> None:
        self.world = load_world(world) if isinstance(world, str) else world
        self.config = config or SimConfig()
        if not (math.isfinite(self.config.command_latency) and self.config.command_latency >= 0):
            raise ValueError(f"command_latency must be >= 0 s, got {self.config.command_latency}")
        self.scene = Scene(self.world)
        #: commands given but not yet at the motors: (time they arrive, command), oldest first
        self._pending: deque[tuple[float, tuple[float, float]]] = deque()
        self._ticks_per_scan = max(1, round(1.0 / (self.config.laser.rate * self.config.dt)))
        self._ticks_per_sonar = max(1, round(1.0 / (self.config.sonar.rate * self.config.dt)))
        self._sonar_fan = _SonarFan.of(self.config.sonar)
        noise = self.config.odometry
        self._exact_odometry = not (noise.linear_std or noise.angular_std or noise.yaw_drift)
        self._body_z = self.config.robot.height / 2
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
        self._moving_bounds = [math.hypot(*m.shape.size) / 2 if isinstance(m.shape, Box) else m.shape.radius
                               for m in self.world.moving]
        # The robot's speed is capped by its commands, a contact's push adds little: twice the cap.
        self._robot_speed_bound = 2.0 * max(robot.v_max, -robot.v_min) + 1.0
        self._contacts = ode.JointGroup()

    #: The ODE objects, in the order they are freed: what holds a reference before what it holds.
    _ODE_ATTRIBUTES = ("_contacts", "_robot_geom", "_static_geoms", "_moving_geoms", "_robot_space",
                       "_obstacle_space", "_plane", "_body", "_ode_world")

    def close(self) -> None:
        """Free the ODE objects now, each body before its world; the simulator cannot step after.
        Left to the garbage collector, a simulator in a reference cycle (a NavStack's navigator
        holds a method of the stack) has pyode's objects cleared in any order: a World freed first
        destroys its bodies in libode, and the Body freed next destroys its own again — a SIGSEGV,
        now and then, mostly in the interpreter's teardown."""
        for name in self._ODE_ATTRIBUTES:
            self.__dict__.pop(name, None)

    def __del__(self) -> None:
        # Runs before the collector clears a cycle's objects (PEP 442), so the order above holds.
        self.close()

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
            self._ode_random = physics_seed(seed)
        self.time = 0.0
        self._tick = 0
        self._pose = self._read_pose()
        self._place_all_obstacles()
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
        self._pose = self._previous_pose = self._read_pose()
        self._velocity = (0.0, 0.0)
        self._command = (0.0, 0.0)
        self._pending.clear()
        self._odom_pose = Pose2D(0.0, 0.0, 0.0)
        self._odom_velocity = (0.0, 0.0)
        self._odom_origin = pose
        self._place_all_obstacles()

    def _place_all_obstacles(self) -> None:
        self._geom_due = [-math.inf] * len(self._moving_geoms)
        self._next_geom_due = -math.inf
        self._move_obstacles()

    def set_command(self, linear: float, angular: float) -> None:
        """A cmd_vel: forward speed [m/s] and turn rate [rad/s], clipped to the base's limits."""
        robot = self.config.robot
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f"non-finite velocity command ({linear}, {angular})")
        command = (min(max(linear, robot.v_min), robot.v_max), min(max(angular, -robot.w_max), robot.w_max))
        if self.config.command_latency > 0:
            self._pending.append((self.time + self.config.command_latency, command))
        else:
            self._command, self._command_time = command, self.time

    # --- state -----------------------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2D:
        """Ground-truth pose in the world (map) frame (read from ODE once per tick)."""
        return self._pose

    def _read_pose(self) -> Pose2D:
        x, y, _ = self._body.getPosition()
        w, _, _, z = self._body.getQuaternion()
        return Pose2D(x, y, _yaw(w, z))

    @property
    def velocity(self) -> tuple[float, float]:
        """Ground-truth (forward speed, yaw rate) in the body frame."""
        vx, vy, _ = self._body.getLinearVel()
        yaw = self.pose.yaw
        return vx * math.cos(yaw) + vy * math.sin(yaw), self._body.getAngularVel()[2]

    @property
    def odom_pose(self) -> Pose2D:
        """Wheel odometry: the pose in the odom frame (origin where the robot was last teleported)."""
        if self._exact_odometry:
            x, y, yaw = relative(self._odom_origin, self._pose)
            return Pose2D(x, y, wrap_angle(yaw))
        return self._odom_pose

    @property
    def odom_velocity(self) -> tuple[float, float]:
        """Wheel odometry's (forward speed, yaw rate): the last tick's displacement over dt."""
        if self._exact_odometry:
            forward, _, turn = relative(self._previous_pose, self._pose)
            return forward / self.config.dt, wrap_angle(turn) / self.config.dt
        return self._odom_velocity

    @property
    def odom_origin(self) -> Pose2D:
        """Where odometry started (its origin) in the world frame: map -> odom at t = 0."""
        return self._odom_origin

    # --- stepping --------------------------------------------------------------------------------------

    def step(self) -> Tick:
        """Advance one tick; returns collisions that started in it and any sensor data that fell due."""
        dt, robot = self.config.dt, self.config.robot
        while self._pending and self._pending[0][0] <= self.time + 1e-9:   # (the timeout counts from arrival)
            self._command_time, self._command = self._pending.popleft()
        if self.halted or self.time - self._command_time > robot.cmd_timeout + 1e-9:
            target_v = target_w = 0.0
        else:
            target_v, target_w = self._command
        v, w = self._velocity
        step_v, step_w = robot.accel_max * dt, robot.alpha_max * dt
        v += min(max(target_v - v, -step_v), step_v)
        w += min(max(target_w - w, -step_w), step_w)
        self._velocity = (v, w)

        self._previous_pose = previous = self._pose
        self._plane.setXParam(_PARAM_VEL, v * math.cos(previous.yaw))
        self._plane.setYParam(_PARAM_VEL, v * math.sin(previous.yaw))
        self._plane.setAngleParam(_PARAM_VEL, w)

        self._tick += 1
        self.time = self._tick * dt
        self._move_obstacles()
        touching: dict[str, tuple[float, float]] = {}
        ode.collide2(self._robot_geom, self._obstacle_space, touching, self._near_callback)
        if touching:
            _LIBODE.dRandSetSeed(self._ode_random)
            self._ode_world.quickStep(dt)
            self._ode_random = _LIBODE.dRandGetSeed()
        else:
            self._ode_world.quickStep(dt)
        self._contacts.empty()
        self._pose = self._keep_planar()
        if not self._exact_odometry:
            self._integrate_odometry(dt)

        collisions = self._collision_events(touching) if touching or self._touching else []
        if self.config.sensors:
            laser_due, sonar_due = self._tick % self._ticks_per_scan == 0, self._tick % self._ticks_per_sonar == 0
            if laser_due or sonar_due:
                return Tick(self.time, collisions, *self._sense(laser_due, sonar_due))
        return Tick(self.time, collisions)

    def advance(self, duration: float) -> list[Tick]:
        """Step for ``duration`` seconds; returns the ticks that carried events or sensor data."""
        ticks = []
        for _ in range(max(0, round(duration / self.config.dt))):
            tick = self.step()
            if tick.collisions or tick.scan is not None or tick.sonar is not None:
                ticks.append(tick)
        return ticks

    def _move_obstacles(self) -> None:
        """Move the scene's obstacles to now, and the ODE geoms of those that could touch the robot.

        A geom only matters to ODE when it overlaps the robot's, so a moving obstacle far from the
        robot keeps its stale geom until it could have closed the gap: the gap over the fastest
        closing speed (its speed plus a bound on the robot's). Contacts are the same as with every
        geom moved every tick, and the ticks of a world with many moving obstacles cost less."""
        self.scene.set_time(self.time)
        if self.time < self._next_geom_due:
            return
        x, y = self._pose.x, self._pose.y
        reach = self.config.robot.radius + _GEOM_MARGIN
        for i, (obstacle, geom) in enumerate(zip(self.world.moving, self._moving_geoms)):
            if self.time < self._geom_due[i]:
                continue
            ox, oy = obstacle.position(self.time)
            geom.setPosition((ox, oy, _OBSTACLE_HEIGHT / 2))
            gap = math.hypot(ox - x, oy - y) - self._moving_bounds[i] - reach
            self._geom_due[i] = self.time + gap / (obstacle.speed + self._robot_speed_bound) if gap > 0 else -math.inf
        self._next_geom_due = min(self._geom_due, default=math.inf)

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

    def _keep_planar(self) -> Pose2D:
        """Plane2DJoint does not stop numerical drift of the roll/pitch axes: re-project every tick
        (the quaternion's rotation about z, renormalised). Returns the pose after it."""
        body = self._body
        x, y, _ = body.getPosition()
        w, _, _, z = body.getQuaternion()
        norm = math.hypot(w, z)
        body.setQuaternion((w / norm, 0.0, 0.0, z / norm))
        body.setAngularVel((0.0, 0.0, body.getAngularVel()[2]))
        body.setPosition((x, y, self._body_z))
        return Pose2D(x, y, _yaw(w, z))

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

    def _integrate_odometry(self, dt: float) -> None:
        """Noisy wheel odometry: the tick's true displacement in the body frame (what encoders
        measure), with relative noise and yaw drift, composed onto the odometry pose. (Without noise
        the composition telescopes to the pose relative to the origin: computed when read.)"""
        noise = self.config.odometry
        forward, lateral, turn = relative(self._previous_pose, self._pose)
        turn = wrap_angle(turn)
        if noise.linear_std:
            scale = 1.0 + noise.linear_std * self.rng.standard_normal()
            forward, lateral = forward * scale, lateral * scale
        if noise.angular_std:
            turn *= 1.0 + noise.angular_std * self.rng.standard_normal()
        turn += noise.yaw_drift * dt
        x, y, yaw = compose(self._odom_pose, (forward, lateral, turn))
        self._odom_pose = Pose2D(x, y, wrap_angle(yaw))
        self._odom_velocity = (forward / dt, turn / dt)

    # --- sensors ---------------------------------------------------------------------------------------

    def laser_scan(self) -> LaserScan:
        """The laser's scan now, from the world geometry (moving obstacles included), with noise."""
        return self._sense(laser=True, sonar=False)[0]

    def sonar_scan(self) -> SonarScan:
        """The rear sonars now: the nearest echo in each cone, with noise."""
        return self._sense(laser=False, sonar=True)[1]

    def _sense(self, laser: bool, sonar: bool) -> tuple[LaserScan | None, SonarScan | None]:
        """The due sensors' readings from one cast. The sonars sit on the rim facing outwards, so
        their rays are cast as one fan from the base centre, less the mount radius."""
        x, y, yaw = self.pose
        lp, sp, fan = self.config.laser, self.config.sonar, self._sonar_fan
        fans = []
        if laser:
            origin = (x + lp.mount_x * math.cos(yaw), y + lp.mount_x * math.sin(yaw))
            fans.append(Fan(origin, yaw + lp.angle_min, lp.angle_increment, lp.beams, lp.range_max))
        if sonar:
            fans.append(Fan((x, y), yaw + fan.start, fan.step, fan.count, sp.range_max + sp.mount_radius))
        ranges = self.scene.cast_fans(fans)
        scan = echoes = None
        if laser:
            noisy = self._noisy(ranges.pop(0), lp.noise_std, lp.range_min, lp.range_max)
            scan = LaserScan(self.time, lp.angle_min, lp.angle_increment, lp.range_min, lp.range_max,
                             noisy.astype(np.float32))
        if sonar:
            nearest = (ranges.pop(0) - sp.mount_radius)[fan.cones].min(axis=1)
            echoes = SonarScan(self.time, self._noisy(nearest, sp.noise_std, sp.range_min, sp.range_max))
        return scan, echoes

    def _noisy(self, ranges: np.ndarray, std: float, range_min: float, range_max: float) -> np.ndarray:
        """Gaussian range noise on the hits (a miss stays inf), clamped to [range_min, range_max]."""
        if std:
            ranges = ranges + std * self.rng.standard_normal(ranges.shape)
        ranges = np.maximum(ranges, range_min)
        ranges[ranges > range_max] = np.inf
        return ranges
