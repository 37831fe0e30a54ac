"""Local costmap node: /scan + /sonar_base + odom/tf -> /move_base/local_costmap/costmap.

Parameters (private; defaults from CostmapParams): ~update_rate [Hz], ~obstacle_range,
~raytrace_range, ~inflation_radius, ~cost_scaling_factor, ~robot_radius (the inscribed radius),
~width, ~resolution [m]; ~odom_frame ("odom").

Sensor poses come from tf (odom -> the scan's / range's frame at its stamp), so the node works
with any robot that publishes them. A RESET on /sinav/event (simulator reset or teleport) clears
the map. Malformed messages are logged and dropped.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan, Range
from sinav_msgs.msg import Event

from sinav_core.costmap import Costmap, CostmapParams, Observation, sonar_reading
from sinav_core.ros.conversions import costmap_to_msg, pose_xyyaw, transform_xyyaw

__all__ = ["CostmapNode", "main"]


class CostmapNode:
    def __init__(self) -> None:
        defaults = CostmapParams()
        self.params = CostmapParams(
            width_m=float(rospy.get_param("~width", defaults.width_m)),
            resolution=float(rospy.get_param("~resolution", defaults.resolution)),
            obstacle_range=float(rospy.get_param("~obstacle_range", defaults.obstacle_range)),
            raytrace_range=float(rospy.get_param("~raytrace_range", defaults.raytrace_range)),
            inscribed_radius=float(rospy.get_param("~robot_radius", defaults.inscribed_radius)),
            inflation_radius=float(rospy.get_param("~inflation_radius", defaults.inflation_radius)),
            cost_scaling_factor=float(rospy.get_param("~cost_scaling_factor", defaults.cost_scaling_factor)),
            update_rate=float(rospy.get_param("~update_rate", defaults.update_rate)))
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.costmap = Costmap(self.params)
        self.lock = threading.Lock()
        self.laser: Observation | None = None
        self.sonars: dict[str, list[Observation]] = {}
        self.robot: tuple[float, float] | None = None
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.publisher = rospy.Publisher("/move_base/local_costmap/costmap", OccupancyGrid, queue_size=1, latch=True)
        rospy.Subscriber("/scan", LaserScan, self._on_scan, queue_size=1)
        rospy.Subscriber("/sonar_base", Range, self._on_sonar, queue_size=6)
        rospy.Subscriber("/mobile_base_controller/odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("/sinav/event", Event, self._on_event, queue_size=10)
        rospy.Timer(rospy.Duration(1.0 / self.params.update_rate), self._update)

    def _sensor_pose(self, frame: str, stamp: rospy.Time) -> tuple[float, float, float] | None:
        try:
            t = self.tf_buffer.lookup_transform(self.frame, frame, stamp, rospy.Duration(0.2))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
            rospy.logwarn_throttle(5.0, f"costmap: no transform {self.frame} -> {frame}: {exc}")
            return None
        return transform_xyyaw(t.transform)

    def _on_scan(self, msg: LaserScan) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        try:
            observation = Observation(pose[:2], pose[2] + msg.angle_min, msg.angle_increment,
                                      np.asarray(msg.ranges, dtype=float), msg.range_min, msg.range_max)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f"costmap: dropped /scan: {exc}")
            return
        with self.lock:
            self.laser = observation

    def _on_sonar(self, msg: Range) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        try:
            observations = sonar_reading(pose[:2], pose[2], msg.range, msg.field_of_view, msg.min_range, msg.max_range)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f"costmap: dropped /sonar_base from {msg.header.frame_id}: {exc}")
            return
        with self.lock:
            self.sonars[msg.header.frame_id] = observations

    def _on_odom(self, msg: Odometry) -> None:
        x, y, _ = pose_xyyaw(msg.pose.pose)
        if math.isfinite(x) and math.isfinite(y):
            with self.lock:
                self.robot = (x, y)

    def _on_event(self, msg: Event) -> None:
        if msg.type == Event.RESET:
            with self.lock:
                self.costmap.reset()
                self.laser, self.sonars = None, {}

    def _update(self, _event) -> None:
        with self.lock:
            if self.robot is None:
                return
            observations = ([self.laser] if self.laser else []) + [o for pair in self.sonars.values() for o in pair]
            self.costmap.update(self.robot, observations)
            msg = OccupancyGrid()
            msg.header.stamp = rospy.Time.now()
            msg.header.frame_id = self.frame
            costmap_to_msg(self.costmap, msg)
        self.publisher.publish(msg)


def main() -> None:
    rospy.init_node("local_costmap")
    CostmapNode()
    rospy.spin()
