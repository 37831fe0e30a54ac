"""Checks of incoming ROS messages, shared by every sinav node (docs/design.md, "Reliability").

A node calls the check of a message's type before using it; a message that fails raises
:class:`InvalidMessage` naming the field and the value, and the node drops it (``sinav_sim.ros.guard``
counts and logs the drop). The checks read genpy messages but need no rospy, so they are unit tested
without a roscore. They live in sinav_sim, the lowest package of the stack, because the simulator
node checks its cmd_vel too and sinav_sim must not depend on sinav_core.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["QUATERNION_TOLERANCE", "STAMP_MAX_AGE", "STAMP_MAX_AHEAD", "InvalidMessage", "check_grid", "check_odometry", "check_pose", "check_range",
           "check_scan", "check_stamp", "check_twist", "describe_goal", "goal_pose", "normalised_quaternion", "scan_beams"]

#: How far a quaternion's norm may be from 1 and still be taken (then normalised): float32
#: round-trips and hand-typed yaws ("z: 0.7071, w: 0.7071") are within it, a zero or an unscaled
#: quaternion is not.
QUATERNION_TOLERANCE = 0.01

#: How far behind the receiver's clock a message's stamp may be [s]: older data describes a world
#: that has moved on (tf2's default buffer keeps 10 s; odometry is stale after move_base's 1 s).
STAMP_MAX_AGE = 5.0
#: How far ahead of the receiver's clock a stamp may be [s]: more is another clock (wall time
#: into a simulation, a bag played without --clock) or data from before a backward time jump.
STAMP_MAX_AHEAD = 1.0


class InvalidMessage(ValueError):
    """A message field a node cannot use: ``field`` (dotted path), the ``value`` received, and why."""

    def __init__(self, field: str, value: Any, why: str) -> None:
        self.field, self.value, self.why = field, value, why
        super().__init__(f"{field} = {_short(value)}: {why}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _finite(field: str, value: float) -> float:
    if not math.isfinite(value):
        raise InvalidMessage(field, value, "must be finite")
    return value


def normalised_quaternion(q: Any, field: str = "orientation",
                          tolerance: float = QUATERNION_TOLERANCE) -> tuple[float, float, float, float]:
    """(x, y, z, w) of ``q`` scaled to unit norm. Raises InvalidMessage when a component is not
    finite, or the norm is farther than ``tolerance`` from 1 (a zero quaternion is no rotation at
    all: move_base aborts such a goal rather than guess)."""
    values = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise InvalidMessage(field, values, "quaternion must be finite")
    norm = math.sqrt(sum(v * v for v in values))
    if abs(norm - 1.0) > tolerance:
        raise InvalidMessage(field, values, f"quaternion norm {norm:.4g} is not 1 (within {tolerance})")
    return tuple(v / norm for v in values)


def check_stamp(stamp_ns: int, now_ns: int, max_age: float = STAMP_MAX_AGE,
                max_ahead: float = STAMP_MAX_AHEAD) -> None:
    """A header stamp against the receiver's clock (integer nanoseconds). A zero stamp means "the
    latest" (ROS convention, e.g. hand-sent goals) and a zero clock means none has been received
    yet (sim time before the first /clock): neither can be judged, both pass."""
    if stamp_ns == 0 or now_ns == 0:
        return
    offset = (stamp_ns - now_ns) / 1e9
    if offset > max_ahead:
        raise InvalidMessage("header.stamp", stamp_ns / 1e9,
                             f"{offset:.3f} s ahead of now ({now_ns / 1e9:.3f} s); at most {max_ahead} s")
    if -offset > max_age:
        raise InvalidMessage("header.stamp", stamp_ns / 1e9,
                             f"{-offset:.3f} s older than now ({now_ns / 1e9:.3f} s); at most {max_age} s")


def check_pose(pose: Any, field: str = "pose") -> None:
    """A geometry_msgs/Pose: finite position, normalised quaternion."""
    _check_point(pose.position, f"{field}.position")
    normalised_quaternion(pose.orientation, f"{field}.orientation")


def _check_point(point: Any, field: str) -> None:
    for axis in ("x", "y", "z"):
        _finite(f"{field}.{axis}", getattr(point, axis))


def check_odometry(msg: Any) -> None:
    """nav_msgs/Odometry: a finite pose with a normalised quaternion and a finite twist."""
    check_pose(msg.pose.pose, "pose.pose")
    check_twist(msg.twist.twist, "twist.twist")


def check_twist(msg: Any, field: str = "") -> None:
    """geometry_msgs/Twist: every component finite (limits are the receiver's to apply)."""
    prefix = f"{field}." if field else ""
    _check_point(msg.linear, f"{prefix}linear")
    _check_point(msg.angular, f"{prefix}angular")


def scan_beams(angle_min: float, angle_max: float, angle_increment: float) -> int:
    """How many beams a LaserScan header describes: round((max - min) / increment) + 1."""
    return int(round((angle_max - angle_min) / angle_increment)) + 1


def check_scan(msg: Any) -> None:
    """sensor_msgs/LaserScan: finite angles, increment > 0, and as many ranges as the header's angles
    describe (a scan of the wrong length cannot be placed beam by beam)."""
    for name in ("angle_min", "angle_max", "angle_increment", "range_min", "range_max"):
        _finite(name, getattr(msg, name))
    if msg.angle_increment <= 0:
        raise InvalidMessage("angle_increment", msg.angle_increment, "must be > 0")
    if msg.angle_max < msg.angle_min:
        raise InvalidMessage("angle_max", msg.angle_max, f"must be >= angle_min {msg.angle_min}")
    if not 0 <= msg.range_min <= msg.range_max:
        raise InvalidMessage("range_min", msg.range_min, f"must be in [0, range_max {msg.range_max}]")
    expected = scan_beams(msg.angle_min, msg.angle_max, msg.angle_increment)
    if len(msg.ranges) == 0 or len(msg.ranges) != expected:
        raise InvalidMessage("len(ranges)", len(msg.ranges),
                             f"the header's angles describe {expected} beams")


def check_range(msg: Any) -> None:
    """sensor_msgs/Range: finite field of view (> 0) and range limits (the reading itself may be
    +-inf, REP 117)."""
    for name in ("field_of_view", "min_range", "max_range"):
        _finite(name, getattr(msg, name))
    if msg.field_of_view <= 0:
        raise InvalidMessage("field_of_view", msg.field_of_view, "must be > 0")
    if not 0 <= msg.min_range <= msg.max_range:
        raise InvalidMessage("min_range", msg.min_range, f"must be in [0, max_range {msg.max_range}]")
    if math.isnan(msg.range):
        raise InvalidMessage("range", msg.range, "must not be NaN")


def check_grid(msg: Any) -> None:
    """nav_msgs/OccupancyGrid: len(data) == width x height > 0, a finite positive resolution and a
    finite origin position."""
    info = msg.info
    if info.width * info.height == 0:
        raise InvalidMessage("info.width x info.height", (info.width, info.height), "grid is empty")
    if len(msg.data) != info.width * info.height:
        raise InvalidMessage("len(data)", len(msg.data), f"!= width x height = {info.width * info.height}")
    if not (math.isfinite(info.resolution) and info.resolution > 0):
        raise InvalidMessage("info.resolution", info.resolution, "must be finite and > 0")
    # Only the origin's position: sinav's grids are axis-aligned, and hand-made grids commonly leave
    # the orientation at its all-zero default.
    _check_point(info.origin.position, "info.origin.position")


def goal_pose(msg: Any) -> tuple[float, float, tuple[float, float, float, float]]:
    """A navigation goal (geometry_msgs/PoseStamped) as move_base takes it: a named frame, a finite
    position and a quaternion normalised if it is nearly unit. Returns (x, y, (qx, qy, qz, qw)).
    Raises InvalidMessage whose text echoes the goal as received (frame and values), so a client
    sees what it sent rather than what a transform made of it."""
    try:
        if not msg.header.frame_id:
            raise InvalidMessage("header.frame_id", "", "empty: say which frame the goal is in (e.g. map)")
        _check_point(msg.pose.position, "pose.position")
        q = normalised_quaternion(msg.pose.orientation, "pose.orientation")
    except InvalidMessage as exc:
        raise InvalidMessage(exc.field, exc.value, f"{exc.why}; goal as received: {describe_goal(msg)}") from exc
    return msg.pose.position.x, msg.pose.position.y, q


def describe_goal(msg: Any) -> str:
    """A PoseStamped as it was received: frame, position and quaternion."""
    p, q = msg.pose.position, msg.pose.orientation
    return (f"frame '{msg.header.frame_id}', position ({p.x:g}, {p.y:g}, {p.z:g}), "
            f"orientation ({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g})")
