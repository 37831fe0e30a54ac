"""Planar rigid-body geometry (SE(2)) and the few pose helpers every layer needs, in one place.

Poses are (x, y, yaw) tuples or :class:`sinav_sim.robot.Pose2D`; angles are radians. Quaternions
are (x, y, z, w) tuples (a yaw about +z), so this module needs neither ROS nor ODE; the ROS
adapters turn them into geometry_msgs/Quaternion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["compose", "inverse", "path_length", "quaternion_to_yaw", "relative", "wrap_angle", "yaw_to_quaternion"]

Pose = Sequence[float]


_TWO_PI = 2 * math.pi


def wrap_angle(angle):
    """``angle`` wrapped to [-pi, pi) (floats or arrays; a float32 array stays float32).

    Arrays within one turn of [-pi, pi) (differences of two wrapped angles: the common case) skip
    numpy's float remainder, which costs ~10x a subtraction; the two branches are the remainder's
    own arithmetic, so results are bit-identical. A Python float takes Python's float remainder,
    which is numpy's algorithm (fmod, then a sign fix) at a tenth of the cost."""
    if type(angle) is float:
        return (angle + math.pi) % _TWO_PI - math.pi
    shifted = np.asarray(angle) + math.pi
    if shifted.ndim and shifted.size and -_TWO_PI <= shifted.min() and shifted.max() < 2 * _TWO_PI:
        turned = np.where(shifted >= _TWO_PI, shifted - _TWO_PI, np.where(shifted < 0, shifted + _TWO_PI, shifted))
    else:
        turned = shifted % _TWO_PI
    wrapped = turned - math.pi
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about +z."""
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """The rotation about +z of a quaternion (roll and pitch ignored)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def compose(a: Pose, b: Pose) -> tuple[float, float, float]:
    """a (+) b: pose ``b`` given in the frame whose pose is ``a``, expressed in a's parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def inverse(a: Pose) -> tuple[float, float, float]:
    """The pose of the parent frame seen from the frame whose pose is ``a`` (a (+) inverse(a) = 0)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2]


def relative(origin: Pose, pose: Pose) -> tuple[float, float, float]:
    """``pose`` (given in the parent frame) expressed in the frame whose pose is ``origin``:
    compose(inverse(origin), pose), with the offset taken first (fewer rounding steps)."""
    c, s = math.cos(origin[2]), math.sin(origin[2])
    dx, dy = pose[0] - origin[0], pose[1] - origin[1]
    return c * dx + s * dy, -s * dx + c * dy, pose[2] - origin[2]


def path_length(points) -> float:
    """Length of a polyline given as an (N, 2) array of (x, y) [m]; 0 for fewer than two points. A
    NaN row breaks the line (a jump such as a restart, not a path): the steps to and from it count 0."""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.nansum(np.hypot(*np.diff(points[:, :2], axis=0).T)))
