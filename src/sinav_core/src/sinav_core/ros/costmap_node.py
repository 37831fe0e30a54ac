"""Local costmap node: /scan + /sonar_base + odom/tf -> /move_base/local_costmap/costmap.

Parameters (private; defaults from CostmapParams): ~update_rate [Hz], ~obstacle_range,
~raytrace_range, ~inflation_radius, ~cost_scaling_factor, ~robot_radius (the inscribed radius),
~width, ~resolution [m]; ~odom_frame ("odom"); ~scan_timeout (1.0 s of ROS time).

Sensor poses come from tf (odom -> the scan's / range's frame at its stamp), so the node works
with any robot that publishes them. A RESET on /sinav/event (simulator reset or teleport) clears
the map, as does the service /move_base/clear_costmaps (std_srvs/Empty, move_base's name), and so does ROS time moving backwards (a second ``rosbag play``), which also forgets the
sensor readings and transforms from before the jump.

Reliability (docs/design.md): every message is checked (sinav_sim.validation) and an invalid one
dropped, counted and reported on /diagnostics. Without a /scan for ~scan_timeout the costmap is not
current (costmap_2d's expected_update_rate): it stops publishing and says so on /diagnostics, so
move_base's own costmap timeout stops the robot instead of driving on an old map; the next scan
makes it current again.
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan, Range
from diagnostic_msgs.msg import DiagnosticStatus
from sinav_msgs.msg import Event
from std_srvs.srv import Empty, EmptyResponse

from sinav_core.costmap import Costmap, CostmapParams, Observation, sonar_reading
from sinav_core.ros.conversions import costgrid_to_msg, pose_xyyaw, transform_xyyaw
from sinav_sim.ros.guard import Guard
from sinav_sim.validation import check_odometry, check_range, check_scan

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
        self.scan_timeout = float(rospy.get_param("~scan_timeout", 1.0))
        self.costmap = Costmap(self.params)
        self.lock = threading.Lock()
        self.laser: Observation | None = None
        self.sonars: dict[str, list[Observation]] = {}
        self.robot: tuple[float, float] | None = None
        self.scan_time: rospy.Time | None = None     # ROS time the last scan arrived
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.publisher = rospy.Publisher("/move_base/local_costmap/costmap", OccupancyGrid, queue_size=1, latch=True)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/scan", LaserScan, self._on_scan, check_scan)
        self.guard.subscribe("/sonar_base", Range, self._on_sonar, check_range, queue_size=6)
        self.guard.subscribe("/mobile_base_controller/odom", Odometry, self._on_odom, check_odometry)
        self.guard.subscribe("/sinav/event", Event, self._on_event, queue_size=10)
        self.guard.on_time_jump(self._on_time_jump)
        self.guard.loop(self.params.update_rate, self._update, "update")
        # move_base's service name: what its users call to wipe the obstacles it has marked.
        rospy.Service("/move_base/clear_costmaps", Empty,
                      lambda _request: self.guard.call("clear_costmaps", self._clear) or EmptyResponse())

    def _sensor_pose(self, frame: str, stamp: rospy.Time) -> tuple[float, float, float]:
        """The sensor's pose in the costmap frame at ``stamp``; a ValueError (a dropped reading)
        when tf cannot say (unknown frame, a stamp too old or too new)."""
        try:
            t = self.tf_buffer.lookup_transform(self.frame, frame, stamp, rospy.Duration(0.2))
        except tf2_ros.TransformException as exc:
            raise ValueError(f"no transform {self.frame} -> '{frame}' at {stamp.to_sec():.3f} s: {exc}") from exc
        return transform_xyyaw(t.transform)

    def _on_scan(self, msg: LaserScan) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        observation = Observation(pose[:2], pose[2] + msg.angle_min, msg.angle_increment,
                                  np.asarray(msg.ranges, dtype=float), msg.range_min, msg.range_max)
        with self.lock:
            self.laser, self.scan_time = observation, rospy.Time.now()

    def _on_sonar(self, msg: Range) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        observations = sonar_reading(pose[:2], pose[2], msg.range, msg.field_of_view, msg.min_range, msg.max_range)
        with self.lock:
            self.sonars[msg.header.frame_id] = observations

    def _on_odom(self, msg: Odometry) -> None:
        x, y, _ = pose_xyyaw(msg.pose.pose)
        with self.lock:
            self.robot = (x, y)

    def _on_event(self, msg: Event) -> None:
        if msg.type == Event.RESET:
            self._clear()

    def _clear(self) -> None:
        """Forget the map and the readings; the next update starts from the sensors alone."""
        with self.lock:
            self.costmap.reset()
            self.laser, self.sonars = None, {}

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        """Like costmap_2d: nothing from before the jump is kept (its stamps lie in the future now)."""
        with self.lock:
            self.costmap.reset()
            self.laser, self.sonars, self.robot, self.scan_time = None, {}, None, None
        self.tf_buffer.clear()

    def _current(self, now: rospy.Time) -> bool:
        """Whether a scan arrived within ~scan_timeout; reports the state on /diagnostics."""
        if self.scan_time is None:
            self.guard.set_status(DiagnosticStatus.WARN, "not current: no /scan yet")
            return False
        age = (now - self.scan_time).to_sec()
        if age > self.scan_timeout:
            self.guard.set_status(DiagnosticStatus.WARN, f"not current: no /scan for {age:.1f} s "
                                                         f"(~scan_timeout {self.scan_timeout:.1f} s)")
            return False
        self.guard.set_status(DiagnosticStatus.OK, "current")
        return True

    def _update(self, now: rospy.Time) -> None:
        with self.lock:
            if self.robot is None or not self._current(now):
                return
            observations = ([self.laser] if self.laser else []) + [o for pair in self.sonars.values() for o in pair]
            grid = self.costmap.update(self.robot, observations)
        msg = OccupancyGrid()
        msg.header.stamp = now
        msg.header.frame_id = self.frame
        costgrid_to_msg(grid, msg)
        self.publisher.publish(msg)


def main() -> None:
    rospy.init_node("local_costmap")
    CostmapNode()
    rospy.spin()
