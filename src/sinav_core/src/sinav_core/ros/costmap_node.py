"""Costmap node: /scan + /sonar_base + odom/tf -> move_base's local and global costmaps.

It runs both of move_base's costmaps, fed by the same readings, each publishing what costmap_2d
publishes under its namespace NAME = local_costmap | global_costmap:

  /move_base/NAME/costmap          nav_msgs/OccupancyGrid, the whole window at every update
  /move_base/NAME/costmap_updates  map_msgs/OccupancyGridUpdate, the cells that changed since the
                                   last update when the window did not move (it moved: only the
                                   full costmap, as costmap_2d does)
  /move_base/NAME/footprint        geometry_msgs/PolygonStamped, the robot's round footprint

Parameters: each costmap's CostmapParams from the parameter server under /move_base/NAME/ (names of
the dataclass fields: width_m, resolution, obstacle_range, raytrace_range, inscribed_radius,
inflation_radius, cost_scaling_factor, update_rate), over the defaults: CostmapParams() for the
local one, global_costmap_params() of the local one for the global one. Private: ~global_costmap
(true: run the global costmap too), ~odom_frame ("odom"), ~scan_timeout (1.0 s of ROS time).

Sensor poses come from tf (odom -> the scan's / range's frame at its stamp), so the node works
with any robot that publishes them. A RESET on /sinav/event (simulator reset or teleport) clears
both costmaps, as does the service /move_base/clear_costmaps (std_srvs/Empty, move_base's name), and
so does ROS time moving backwards (a second ``rosbag play``), which also forgets the sensor
readings and transforms from before the jump. /move_base/clear_costmaps_beyond
(sinav_msgs/ClearCostmaps) clears the obstacles farther than a distance from the robot: move_base's
clearing recovery behaviours.

Reliability (docs/design.md): every message is checked (sinav_sim.validation) and an invalid one
dropped, counted and reported on /diagnostics. Without a /scan for ~scan_timeout the costmaps are
not current (costmap_2d's expected_update_rate): they stop publishing and say so on /diagnostics, so
move_base's own costmap timeout stops the robot instead of driving on an old map; the next scan
makes them current again.
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point32, PolygonStamped
from map_msgs.msg import OccupancyGridUpdate
from nav_msgs.msg import OccupancyGrid, Odometry
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import LaserScan, Range
from sinav_msgs.msg import Event
from sinav_msgs.srv import ClearCostmaps, ClearCostmapsResponse
from std_srvs.srv import Empty, EmptyResponse

from sinav_core.costgrid import CostGrid, changed_region
from sinav_core.costmap import (Costmap, CostmapParams, Observation, footprint_polygon, global_costmap_params,
                                sonar_reading)
from sinav_core.ros.conversions import costgrid_to_msg, pose_xyyaw, transform_xyyaw
from sinav_core.ros.params import params_at
from sinav_sim.ros.guard import Guard
from sinav_sim.validation import check_odometry, check_range, check_scan

__all__ = ["CostmapNode", "main"]

#: The costmaps' topics and parameters live under NAMESPACE/NAME, as move_base's do.
NAMESPACE = "/move_base"


class _Published:
    """One costmap and what it publishes."""

    def __init__(self, name: str, params: CostmapParams) -> None:
        self.name, self.costmap = name, Costmap(params)
        self.lock = threading.Lock()     # the costmap's: an update of the global one takes ~10 ms
        topic = f"{NAMESPACE}/{name}"
        # numpy messages: a 400 x 400 grid as a list of ints costs ~10 ms to publish, as bytes nothing.
        self.costmap_pub = rospy.Publisher(f"{topic}/costmap", numpy_msg(OccupancyGrid), queue_size=1, latch=True)
        self.updates_pub = rospy.Publisher(f"{topic}/costmap_updates", numpy_msg(OccupancyGridUpdate), queue_size=1)
        self.footprint_pub = rospy.Publisher(f"{topic}/footprint", PolygonStamped, queue_size=1)
        self.last: CostGrid | None = None

    def publish(self, grid: CostGrid, robot: tuple[float, float], stamp: rospy.Time, frame: str) -> None:
        msg = OccupancyGrid()
        msg.header.stamp, msg.header.frame_id = stamp, frame
        costgrid_to_msg(grid, msg)
        self.costmap_pub.publish(msg)
        if self.last is not None and (self.last.shape, self.last.origin) == (grid.shape, grid.origin):
            region = changed_region(self.last, grid)
            if region is not None:
                x, y, width, height = region
                update = OccupancyGridUpdate(x=x, y=y, width=width, height=height,
                                             data=grid.occupancy()[y:y + height, x:x + width].ravel())
                update.header = msg.header
                self.updates_pub.publish(update)
        self.last = grid
        footprint = PolygonStamped()
        footprint.header = msg.header
        footprint.polygon.points = [Point32(x=float(px), y=float(py), z=0.0) for px, py in
                                    footprint_polygon(*robot, self.costmap.params.inscribed_radius)]
        self.footprint_pub.publish(footprint)


class CostmapNode:
    def __init__(self) -> None:
        local = params_at(CostmapParams, f"{NAMESPACE}/local_costmap")
        self.costmaps = [_Published("local_costmap", local)]
        if rospy.get_param("~global_costmap", True):
            global_ = params_at(CostmapParams, f"{NAMESPACE}/global_costmap", global_costmap_params(local))
            self.costmaps.append(_Published("global_costmap", global_))
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.scan_timeout = float(rospy.get_param("~scan_timeout", 1.0))
        self.lock = threading.Lock()
        self.laser: Observation | None = None
        self.sonars: dict[str, list[Observation]] = {}
        self.robot: tuple[float, float] | None = None
        self.scan_time: rospy.Time | None = None     # ROS time the last scan arrived
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/scan", LaserScan, self._on_scan, check_scan)
        self.guard.subscribe("/sonar_base", Range, self._on_sonar, check_range, queue_size=6)
        self.guard.subscribe("/mobile_base_controller/odom", Odometry, self._on_odom, check_odometry)
        self.guard.subscribe("/sinav/event", Event, self._on_event, queue_size=10)
        self.guard.on_time_jump(self._on_time_jump)
        for published in self.costmaps:
            self.guard.loop(published.costmap.params.update_rate,
                            lambda now, published=published: self._update(published, now), f"update {published.name}")
        # move_base's service name: what its users call to wipe the obstacles it has marked.
        rospy.Service(f"{NAMESPACE}/clear_costmaps", Empty,
                      lambda _request: self.guard.call("clear_costmaps", self._clear) or EmptyResponse())
        rospy.Service(f"{NAMESPACE}/clear_costmaps_beyond", ClearCostmaps,
                      lambda request: self.guard.call("clear_costmaps_beyond", self._clear_beyond,
                                                      request.keep_distance) or ClearCostmapsResponse())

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
        """Forget the maps and the readings; the next updates start from the sensors alone."""
        with self.lock:
            self.laser, self.sonars = None, {}
        for published in self.costmaps:
            with published.lock:
                published.costmap.reset()

    def _clear_beyond(self, distance: float) -> None:
        """Forget the obstacles farther than ``distance`` from the robot (a recovery behaviour)."""
        if not np.isfinite(distance) or distance < 0:
            raise ValueError(f"keep_distance must be a distance >= 0, got {distance}")
        with self.lock:
            robot = self.robot
        for published in self.costmaps:
            with published.lock:
                if robot is not None:
                    published.costmap.clear_outside(*robot, distance)

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        """Like costmap_2d: nothing from before the jump is kept (its stamps lie in the future now)."""
        with self.lock:
            self.laser, self.sonars, self.robot, self.scan_time = None, {}, None, None
        for published in self.costmaps:
            with published.lock:
                published.costmap.reset()
                published.last = None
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

    def _update(self, published: _Published, now: rospy.Time) -> None:
        with self.lock:
            # After a clear, wait for the next scan rather than publish an empty window.
            if self.robot is None or not self._current(now) or self.laser is None:
                return
            observations = [self.laser] + [o for pair in self.sonars.values() for o in pair]
            robot = self.robot
        with published.lock:
            grid = published.costmap.update(robot, observations)
            published.publish(grid, robot, now, self.frame)


def main() -> None:
    rospy.init_node("local_costmap")
    try:
        CostmapNode()
    except ValueError as exc:
        rospy.logfatal(f"costmap: {exc}")
        raise SystemExit(1) from exc
    rospy.spin()
