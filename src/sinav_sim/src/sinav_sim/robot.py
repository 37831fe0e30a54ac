"""The TIAGo (PMB2) base and its sensors, as numbers (docs/design.md "Simulator")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

__all__ = ["BASE_FRAME", "BODY_FRAME", "Pose2D", "RobotParams", "LaserParams", "SonarParams", "OdometryNoise",
           "SimConfig"]


class Pose2D(NamedTuple):
    x: float
    y: float
    yaw: float


#: The frame odometry moves (REP-105) and the body frame the sensors are mounted on (TIAGo's names).
BASE_FRAME = "base_footprint"
BODY_FRAME = "base_link"


@dataclass(frozen=True)
class RobotParams:
    radius: float = 0.27              # footprint circle [m]
    height: float = 0.3               # collision cylinder height [m] (obstacles are taller)
    mass: float = 45.0                # [kg]
    wheel_radius: float = 0.0985      # [m] (documented; the drive is modelled as a planar motor)
    wheel_separation: float = 0.4044  # [m]
    v_min: float = -0.2               # [m/s]
    v_max: float = 1.0                # [m/s]
    accel_max: float = 1.0            # [m/s^2]
    w_max: float = 2.09               # [rad/s] (120 deg/s)
    alpha_max: float = 2.09           # [rad/s^2]
    cmd_timeout: float = 0.25         # [s] without a command the base stops


@dataclass(frozen=True)
class LaserParams:
    rate: float = 10.0                      # [Hz]
    fov: float = math.radians(220.0)        # centred on the heading
    beams: int = 667
    range_min: float = 0.05                 # [m]
    range_max: float = 10.0                 # [m]
    noise_std: float = 0.01                 # Gaussian range noise [m]
    mount_x: float = 0.202                  # base_laser_link in base_link [m]
    frame_id: str = "base_laser_link"

    @property
    def angle_min(self) -> float:
        return -self.fov / 2

    @property
    def angle_increment(self) -> float:
        return self.fov / (self.beams - 1)


@dataclass(frozen=True)
class SonarParams:
    """The 3 rear sonars: each returns the nearest echo inside its cone."""

    rate: float = 10.0
    yaws: tuple[float, ...] = (math.radians(150.0), math.radians(180.0), math.radians(-150.0))
    mount_radius: float = 0.25              # sonars sit on the base's rim [m]
    fov: float = 0.5                        # cone opening [rad]
    rays_per_cone: int = 7
    range_min: float = 0.03
    range_max: float = 1.0
    noise_std: float = 0.01
    frame_ids: tuple[str, ...] = ("base_sonar_01_link", "base_sonar_02_link", "base_sonar_03_link")


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel odometry errors: relative (multiplicative) noise per tick and a constant yaw drift."""

    linear_std: float = 0.0    # fraction of the distance travelled
    angular_std: float = 0.0   # fraction of the angle turned
    yaw_drift: float = 0.0     # [rad/s]


@dataclass(frozen=True)
class SimConfig:
    dt: float = 0.02                           # physics tick = base controller period (50 Hz)
    robot: RobotParams = field(default_factory=RobotParams)
    laser: LaserParams = field(default_factory=LaserParams)
    sonar: SonarParams = field(default_factory=SonarParams)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    sensors: bool = True                       # compute laser and sonar at their rates
    collision_ends_run: bool = False           # halt the robot at its first collision until reset
    start_clearance: float = 0.1               # free space around the footprint for sampled poses [m]
    # [s] a command reaches the motors this long after it is given: the delay of a ROS graph (sensor
    # to node to cmd_vel) and of a base controller, which fast mode otherwise does not have
    command_latency: float = 0.0

    def static_frames(self) -> list[tuple[str, str, float, float, float]]:
        """The robot's static tf as (parent, child, x, y, yaw), as on TIAGo: ``base_footprint``
        (REP-105's base frame, on the floor) -> ``base_link`` (the base's body; TIAGo's is only
        raised above the footprint, so here, in the plane, it coincides with it) -> each sensor."""
        laser, sonar = self.laser, self.sonar
        frames = [(BASE_FRAME, BODY_FRAME, 0.0, 0.0, 0.0), (BODY_FRAME, laser.frame_id, laser.mount_x, 0.0, 0.0)]
        for frame, yaw in zip(sonar.frame_ids, sonar.yaws):
            r = sonar.mount_radius
            frames.append((BODY_FRAME, frame, r * math.cos(yaw), r * math.sin(yaw), yaw))
        return frames
