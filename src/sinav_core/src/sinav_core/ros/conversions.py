"""Message <-> library conversions shared by the sinav_core nodes (no rospy needed)."""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose, Quaternion, Transform
from nav_msgs.msg import OccupancyGrid

from sinav_core.costmap import Costmap, INSCRIBED, LETHAL, UNKNOWN
from sinav_sim.se2 import quaternion_to_yaw, yaw_to_quaternion

__all__ = ["yaw_of", "quaternion_of", "pose_xyyaw", "transform_xyyaw", "costmap_to_msg", "costmap_from_msg"]


def yaw_of(q: Quaternion) -> float:
    return quaternion_to_yaw(q.x, q.y, q.z, q.w)


def quaternion_of(yaw: float) -> Quaternion:
    return Quaternion(*yaw_to_quaternion(yaw))


def pose_xyyaw(pose: Pose) -> tuple[float, float, float]:
    return pose.position.x, pose.position.y, yaw_of(pose.orientation)


def transform_xyyaw(transform: Transform) -> tuple[float, float, float]:
    """A tf transform as the (x, y, yaw) pose of the child frame in the parent frame."""
    return transform.translation.x, transform.translation.y, yaw_of(transform.rotation)


def costmap_to_msg(costmap: Costmap, msg: OccupancyGrid) -> OccupancyGrid:
    """Fill ``msg`` (header set by the caller) with the costmap's published values."""
    msg.info.resolution = costmap.resolution
    msg.info.width = msg.info.height = costmap.size
    msg.info.origin.position.x, msg.info.origin.position.y = costmap.origin
    msg.info.origin.orientation.w = 1.0
    msg.data = costmap.occupancy().ravel().tolist()
    return msg


def costmap_from_msg(msg: OccupancyGrid, costmap: Costmap) -> None:
    """Load a published costmap (costmap_2d's value table) back into ``costmap``'s 0..255 costs.

    Raises ValueError naming the field when the grid does not match the costmap's geometry."""
    info = msg.info
    if info.width != costmap.size or info.height != costmap.size:
        raise ValueError(f"costmap size {info.width}x{info.height} != expected {costmap.size}x{costmap.size}")
    if not math.isclose(info.resolution, costmap.resolution, rel_tol=1e-6):
        raise ValueError(f"costmap resolution {info.resolution} != expected {costmap.resolution}")
    if len(msg.data) != info.width * info.height:
        raise ValueError(f"costmap data length {len(msg.data)} != width x height = {info.width * info.height}")
    origin = (info.origin.position.x, info.origin.position.y)
    if not all(math.isfinite(v) for v in origin):
        raise ValueError(f"costmap origin not finite: {origin}")
    values = np.asarray(msg.data, dtype=np.int16).reshape(costmap.size, costmap.size)
    costs = np.where(values <= 0, 0, 1 + (values.astype(np.int32) - 1) * 251 // 97)
    costs = np.where(values == 99, INSCRIBED, np.where(values >= 100, LETHAL, np.where(values < 0, UNKNOWN, costs)))
    costmap.costs = costs.astype(np.uint8)
    costmap.origin_cell = (int(round(origin[0] / costmap.resolution)), int(round(origin[1] / costmap.resolution)))
