"""Message <-> library conversions shared by the sinav_core nodes (no rospy needed)."""

from __future__ import annotations

from geometry_msgs.msg import Pose, Quaternion, Transform
from nav_msgs.msg import OccupancyGrid

from sinav_core.costgrid import CostGrid
from sinav_core.planner import MovingObstacles
from sinav_core.tracking import TrackReport, Tracks, reported_movers
from sinav_sim.se2 import quaternion_to_yaw, yaw_to_quaternion

__all__ = ["yaw_of", "quaternion_of", "pose_xyyaw", "transform_xyyaw", "costgrid_to_msg", "costgrid_from_msg",
           "moving_obstacles_from_msg", "track_reports_from_msg"]


def yaw_of(q: Quaternion) -> float:
    return quaternion_to_yaw(q.x, q.y, q.z, q.w)


def quaternion_of(yaw: float) -> Quaternion:
    return Quaternion(*yaw_to_quaternion(yaw))


def pose_xyyaw(pose: Pose) -> tuple[float, float, float]:
    return pose.position.x, pose.position.y, yaw_of(pose.orientation)


def transform_xyyaw(transform: Transform) -> tuple[float, float, float]:
    """A tf transform as the (x, y, yaw) pose of the child frame in the parent frame."""
    return transform.translation.x, transform.translation.y, yaw_of(transform.rotation)


def costgrid_to_msg(grid: CostGrid, msg: OccupancyGrid) -> OccupancyGrid:
    """Fill ``msg`` (header set by the caller) with the grid's geometry and published values (an
    int8 array: a ``numpy_msg(OccupancyGrid)`` publisher writes it as bytes at once)."""
    msg.info.resolution = grid.resolution
    msg.info.height, msg.info.width = grid.shape
    msg.info.origin.position.x, msg.info.origin.position.y = grid.origin
    msg.info.origin.orientation.w = 1.0
    msg.data = grid.occupancy().ravel()
    return msg


def costgrid_from_msg(msg: OccupancyGrid) -> CostGrid:
    """The grid a published costmap carries, geometry included (a GridError names a bad field)."""
    info = msg.info
    return CostGrid.from_occupancy(msg.data, info.width, info.height, info.resolution,
                                   (info.origin.position.x, info.origin.position.y))


def track_reports_from_msg(msg, frame: str | None = None) -> Tracks:
    """The stamp and track reports of a sinav_msgs/TrackedObstacles message (in its header's frame),
    as fast mode reports the tracker's tracks (``NavStack.track_reports``). With ``frame``, a message
    in another frame is a ValueError (the nodes' guard drops and counts it)."""
    if frame is not None and msg.header.frame_id != frame:
        raise ValueError(f"tracks in frame {msg.header.frame_id!r}, not {frame!r}")
    return msg.header.stamp.to_sec(), [TrackReport.of_message(o) for o in msg.obstacles]


def moving_obstacles_from_msg(msg, frame: str | None = None) -> MovingObstacles:
    """The moving obstacles of a sinav_msgs/TrackedObstacles message as the navigator predicts
    them, as fast mode builds them from the tracker's tracks (``frame``: as ``track_reports_from_msg``)."""
    return reported_movers(*track_reports_from_msg(msg, frame))
