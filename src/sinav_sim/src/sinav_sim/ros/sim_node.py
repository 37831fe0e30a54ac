"""ROS adapter of the simulator: publishes /clock, sensors, odometry, tf and events; takes cmd_vel.

Parameters (private, read once at start):
  ~world (str, "office")        shipped world name or YAML path
  ~seed (int, 0)                seed of every random source
  ~rate (float, 1.0)            real-time factor: 1 = real time, 5 = five times faster, 0 = as fast as possible;
                                a busy machine slows it down (it never bursts to catch up: sinav_sim.pacing)
  ~collision_ends_run (bool)    halt the robot at its first collision until ~reset
  ~laser_noise (float)          laser range noise std [m]
  ~odom_linear_noise, ~odom_angular_noise (float)  relative odometry noise per tick
  ~odom_yaw_drift (float)       odometry yaw drift [rad/s]
  (the last four default to sinav_sim.robot.SimConfig's values: no collision halt, 1 cm laser
  noise, exact odometry)
  ~start_pose ([x, y, yaw], none)  start here instead of sampling the world's start region
  ~localization (str, "fake_localization")  the source of map -> odom (LOCALIZATION):
      fake_localization  from the ground truth, as ROS's fake_localization does: map -> base_footprint
                         is the true pose, also with noisy odometry (perfect localisation)
      odometry           map -> odom stays where odometry started (dead reckoning: odometry errors
                         are never corrected)
      none               not published: another node (e.g. amcl) localises the robot

Frames as on TIAGo: map -> odom -> base_footprint (/tf, every tick) -> base_link -> the sensor
frames (/tf_static). Simulated time is published on /clock and never runs backwards: a reset
restarts the world's own clock (moving obstacles back to their path starts) but /clock keeps
counting. Odometry restarts at the origin on reset and teleport, which nodes see as a RESET event
on /sinav/event.

cmd_vel is checked (sinav_sim.validation: every component finite; an invalid one is dropped, counted
and reported on /diagnostics) and clamped to the base's velocity limits (RobotParams: v in
[-0.2, 1.0] m/s, |w| <= 2.09 rad/s), as a real base controller does.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import rospy
from geometry_msgs.msg import Quaternion, TransformStamped, Twist
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan as LaserScanMsg, Range
from sinav_msgs.msg import Event
from sinav_msgs.srv import Reset, ResetResponse, Teleport, TeleportResponse
from tf2_msgs.msg import TFMessage

from sinav_sim.pacing import Pacer
from sinav_sim.robot import BASE_FRAME, LaserParams, OdometryNoise, Pose2D, SimConfig
from sinav_sim.ros.guard import Guard
from sinav_sim.se2 import compose, inverse, yaw_to_quaternion
from sinav_sim.simulator import CollisionEvent, LaserScan, Simulator, SimulatorError, SonarScan
from sinav_sim.validation import check_twist
from sinav_sim.world import load_world

__all__ = ["LOCALIZATION", "SimNode", "main"]

#: The sources of map -> odom that ~localization selects (see the module docstring).
LOCALIZATION = ("fake_localization", "odometry", "none")


def _quaternion(yaw: float) -> Quaternion:
    return Quaternion(*yaw_to_quaternion(yaw))


def _transform(stamp: rospy.Time, parent: str, child: str, x: float, y: float, yaw: float) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x = x
    msg.transform.translation.y = y
    msg.transform.rotation = _quaternion(yaw)
    return msg


class SimNode:
    def __init__(self) -> None:
        world = load_world(rospy.get_param("~world", "office"))
        defaults = SimConfig()       # what an unset parameter keeps
        odometry = defaults.odometry
        config = replace(
            defaults,
            laser=replace(defaults.laser, noise_std=float(rospy.get_param("~laser_noise", defaults.laser.noise_std))),
            odometry=OdometryNoise(float(rospy.get_param("~odom_linear_noise", odometry.linear_std)),
                                   float(rospy.get_param("~odom_angular_noise", odometry.angular_std)),
                                   float(rospy.get_param("~odom_yaw_drift", odometry.yaw_drift))),
            collision_ends_run=bool(rospy.get_param("~collision_ends_run", defaults.collision_ends_run)))
        self.rate = float(rospy.get_param("~rate", 1.0))
        self.start_pose = rospy.get_param("~start_pose", None)
        self.localization = rospy.get_param("~localization", LOCALIZATION[0])
        if self.localization not in LOCALIZATION:
            raise ValueError(f"~localization {self.localization!r}: valid: {', '.join(LOCALIZATION)}")
        self.sim = Simulator(world, config, seed=int(rospy.get_param("~seed", 0)))
        if self.start_pose is not None:
            self.sim.reset(pose=Pose2D(*map(float, self.start_pose)))
        self.lock = threading.Lock()
        self.clock_offset_ns = 0   # /clock = offset + the world's own time, so /clock never runs backwards

        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.scan_pub = rospy.Publisher("/scan", LaserScanMsg, queue_size=5)
        self.sonar_pub = rospy.Publisher("/sonar_base", Range, queue_size=10)
        self.odom_pub = rospy.Publisher("/mobile_base_controller/odom", Odometry, queue_size=10)
        self.truth_pub = rospy.Publisher("/sinav/ground_truth", Odometry, queue_size=10)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
        self.event_pub = rospy.Publisher("/sinav/event", Event, queue_size=20)
        self.static_tf_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/mobile_base_controller/cmd_vel", Twist, self._on_cmd_vel, check_twist)
        rospy.Service("~reset", Reset, self._on_reset)
        rospy.Service("~teleport", Teleport, self._on_teleport)
        self._publish_static_tf()
        rospy.loginfo("sinav_sim: world '%s' (%s), real-time factor %s, start %s", world.name, world.source,
                      self.rate or "max", self.sim.pose)

    # --- inputs ----------------------------------------------------------------------------------------

    def _on_cmd_vel(self, msg: Twist) -> None:
        with self.lock:
            self.sim.set_command(msg.linear.x, msg.angular.z)   # clamped to the base's limits

    def _on_reset(self, request) -> ResetResponse:
        with self.lock:
            self.clock_offset_ns += self.sim.time_ns
            try:
                pose = self.sim.reset(seed=None if request.seed < 0 else int(request.seed),
                                      pose=None if self.start_pose is None else Pose2D(*map(float, self.start_pose)))
            except SimulatorError as exc:
                return ResetResponse(success=False, message=str(exc))
            self._publish_event(Event.RESET, pose, "reset")
        return ResetResponse(success=True, message=f"reset: robot at ({pose.x:.3f}, {pose.y:.3f}, {pose.yaw:.3f})")

    def _on_teleport(self, request) -> TeleportResponse:
        pose = Pose2D(request.pose.x, request.pose.y, request.pose.theta)
        with self.lock:
            try:
                self.sim.teleport(pose)
            except SimulatorError as exc:
                return TeleportResponse(success=False, message=str(exc))
            self._publish_event(Event.RESET, pose, "teleport")
        return TeleportResponse(success=True, message="teleported")

    # --- outputs ---------------------------------------------------------------------------------------

    def now(self) -> rospy.Time:
        """The /clock and stamp time: integer nanoseconds (no float seconds such as 78.299999999)."""
        return rospy.Time(*divmod(self.clock_offset_ns + self.sim.time_ns, 10**9))

    def _publish_static_tf(self) -> None:
        stamp = rospy.Time(0)
        transforms = [_transform(stamp, parent, child, x, y, yaw)
                      for parent, child, x, y, yaw in self.sim.config.static_frames()]
        self.static_tf_pub.publish(TFMessage(transforms=transforms))

    def _publish_event(self, kind: int, pose: Pose2D, detail: str) -> None:
        msg = Event(type=kind, detail=detail)
        msg.header.stamp = self.now()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.position.y = pose.x, pose.y
        msg.pose.orientation = _quaternion(pose.yaw)
        self.event_pub.publish(msg)

    def _odometry(self, stamp: rospy.Time, frame: str, pose: Pose2D, velocity: tuple[float, float]) -> Odometry:
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = frame
        msg.child_frame_id = BASE_FRAME
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose.x, pose.y
        msg.pose.pose.orientation = _quaternion(pose.yaw)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = velocity
        return msg

    def _publish_scan(self, stamp: rospy.Time, scan: LaserScan) -> None:
        msg = LaserScanMsg()
        msg.header.stamp = stamp
        msg.header.frame_id = self.sim.config.laser.frame_id
        msg.angle_min = scan.angle_min
        msg.angle_increment = scan.angle_increment
        msg.angle_max = scan.angle_min + scan.angle_increment * (len(scan.ranges) - 1)
        msg.scan_time = 1.0 / self.sim.config.laser.rate
        msg.range_min, msg.range_max = scan.range_min, scan.range_max
        msg.ranges = scan.ranges.tolist()
        self.scan_pub.publish(msg)

    def _publish_sonar(self, stamp: rospy.Time, sonar: SonarScan) -> None:
        params = self.sim.config.sonar
        for frame, value in zip(params.frame_ids, sonar.ranges):
            msg = Range(radiation_type=Range.ULTRASOUND, field_of_view=params.fov, min_range=params.range_min,
                        max_range=params.range_max, range=float(value))
            msg.header.stamp = stamp
            msg.header.frame_id = frame
            self.sonar_pub.publish(msg)

    def _publish_collision(self, event: CollisionEvent) -> None:
        self._publish_event(Event.COLLISION, event.pose, event.detail)

    def step(self) -> None:
        with self.lock:
            tick = self.sim.step()
            stamp = self.now()
            odom, odom_velocity, origin = self.sim.odom_pose, self.sim.odom_velocity, self.sim.odom_origin
            truth, velocity = self.sim.pose, self.sim.velocity
        self.clock_pub.publish(Clock(clock=stamp))
        self.odom_pub.publish(self._odometry(stamp, "odom", odom, odom_velocity))
        self.truth_pub.publish(self._odometry(stamp, "map", truth, velocity))
        transforms = [_transform(stamp, "odom", BASE_FRAME, odom.x, odom.y, odom.yaw)]
        if self.localization != "none":
            map_to_odom = compose(truth, inverse(odom)) if self.localization == "fake_localization" else origin
            transforms.insert(0, _transform(stamp, "map", "odom", *map_to_odom))
        self.tf_pub.publish(TFMessage(transforms=transforms))
        # the sonars before the scan: the tracker takes a scan with the sonar readings it has then
        if tick.sonar is not None:
            self._publish_sonar(stamp, tick.sonar)
        if tick.scan is not None:
            self._publish_scan(stamp, tick.scan)
        for event in tick.collisions:
            self._publish_collision(event)

    def spin(self) -> None:
        pacer = Pacer(self.sim.config.dt, self.rate)
        while not rospy.is_shutdown():
            self.step()
            wait = pacer.tick()
            if wait > 0:
                time.sleep(wait)


def main() -> None:
    rospy.init_node("sinav_sim")
    try:
        node = SimNode()
    except (ValueError, SimulatorError) as exc:   # WorldError is a ValueError
        rospy.logfatal(f"sinav_sim: {exc}")
        raise SystemExit(1) from exc
    node.spin()
