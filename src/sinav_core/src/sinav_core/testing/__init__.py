"""Helpers to run real ROS (and Ray) infrastructure in tests and benchmarks (no mocks)."""

from sinav_core.testing.launch import RosLaunch
from sinav_core.testing.messages import filled_message, message_classes, rosbags_type, wire_bytes
from sinav_core.testing.raycluster import RayCluster, RayClusterError
from sinav_core.testing.roscore import RosCore, RosCoreError, free_port
from sinav_core.testing.worlds import SMALL_ROOM, record_small_room, small_room

__all__ = ["SMALL_ROOM", "RayCluster", "RayClusterError", "RosCore", "RosLaunch", "RosCoreError", "filled_message",
           "free_port", "message_classes", "record_small_room", "rosbags_type", "small_room", "wire_bytes"]
