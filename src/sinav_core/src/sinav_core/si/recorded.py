"""One shared-intelligence decision read back from a recorded bag (rosbags, the sinav typestore):
the PolicyGrids message nearest a time, with the Decision, odometry and costmap nearest it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sinav_core.bags import sinav_typestore
from sinav_core.costgrid import CostGrid, GridError
from sinav_sim.se2 import quaternion_to_yaw

__all__ = ["RecordedDecision", "RecordingError", "read_decision"]

GRIDS_TOPIC = "/sinav/policy_grids"
DECISION_TOPIC = "/sinav/decision"
ODOM_TOPIC = "/mobile_base_controller/odom"
COSTMAP_TOPIC = "/move_base/local_costmap/costmap"


class RecordingError(ValueError):
    """A bag that does not hold what is asked for; names the file and the topic."""


@dataclass(frozen=True)
class RecordedDecision:
    time: float                                   # seconds since the bag's start
    grids: dict[str, np.ndarray]
    extent: tuple[float, float, float, float]
    pose: tuple[float, float, float]
    subgoal: tuple[float, float, float] | None
    intent: tuple[float, float] | None
    occupancy: np.ndarray | None                  # obstacle probabilities (value / 100) on the grids' cells


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _nearest(messages: list, stamp: int):
    return min(messages, key=lambda m: abs(_stamp(m) - stamp)) if messages else None


def read_decision(path: str | Path, at: float | None = None) -> RecordedDecision:
    """The decision recorded nearest ``at`` seconds after the bag's start (default: the last one)."""
    from rosbags.rosbag1 import Reader, ReaderError

    path = Path(path)
    store = sinav_typestore()
    wanted = (GRIDS_TOPIC, DECISION_TOPIC, ODOM_TOPIC, COSTMAP_TOPIC)
    messages: dict[str, list] = {topic: [] for topic in wanted}
    try:
        with Reader(path) as reader:
            start = reader.start_time
            connections = [c for c in reader.connections if c.topic in wanted]
            for connection, _, raw in reader.messages(connections=connections):
                messages[connection.topic].append(store.deserialize_ros1(raw, connection.msgtype))
    except (ReaderError, OSError) as exc:
        raise RecordingError(f"{path}: cannot read bag: {exc}") from exc
    if not messages[GRIDS_TOPIC]:
        raise RecordingError(f"{path}: no {GRIDS_TOPIC} messages (record the shared-intelligence node's output)")
    grids_messages = messages[GRIDS_TOPIC]
    target = start + int(at * 1e9) if at is not None else _stamp(grids_messages[-1])
    grids_msg = _nearest(grids_messages, target)
    stamp = _stamp(grids_msg)
    info = grids_msg.info
    shape = (info.height, info.width)
    grids = {name: np.asarray(g.data, dtype=np.float32).reshape(shape) for name, g in zip(grids_msg.names,
                                                                                           grids_msg.grids)}
    ox, oy = info.origin.position.x, info.origin.position.y
    extent = (ox, ox + info.width * info.resolution, oy, oy + info.height * info.resolution)
    decision, odom, costmap = (_nearest(messages[t], stamp) for t in (DECISION_TOPIC, ODOM_TOPIC, COSTMAP_TOPIC))
    pose = (0.0, 0.0, 0.0)
    if odom is not None:
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        pose = (p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
    subgoal = intent = None
    if decision is not None:
        p, q = decision.subgoal.position, decision.subgoal.orientation
        subgoal = (p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
        intent = (decision.intent.x, decision.intent.y)
    occupancy = None
    if costmap is not None and (costmap.info.height, costmap.info.width) == shape:
        info = costmap.info
        try:
            occupancy = CostGrid.from_occupancy(costmap.data, info.width, info.height, info.resolution,
                                                (info.origin.position.x, info.origin.position.y)).probabilities()
        except GridError as exc:
            raise RecordingError(f"{path}: {COSTMAP_TOPIC}: {exc}") from exc
    return RecordedDecision((stamp - start) / 1e9, grids, extent, pose, subgoal, intent, occupancy)
