"""Obstacle tracker node: /scan and /sonar_base (posed through tf in the odom frame) -> /sinav/tracks
(sinav_msgs/TrackedObstacles: id, position, velocity, covariances, radius, box, moving, and how
long unseen: the confirmed tracks, and the lost ones still kept, where their prediction puts them;
move_base gives way to the moving ones) and
/sinav/tracks/markers (visualization_msgs/MarkerArray for RViz: a cylinder per track, an arrow
for its velocity, red when moving).

Each scan is one tracker update, with the sonar readings that came since the last one and are
stamped at most SONAR_AGE before it and not after it (each used once; one stamped after the scan
waits for the next; ~sonars false leaves them out). The simulator publishes a tick's sonars before
its scan.

Parameters (private): every field of sinav_core.tracking.DetectionParams and TrackerParams under
its own name (docs/design.md, "Tracking"), ~odom_frame ("odom"). A RESET on /sinav/event or ROS
time moving backwards forgets every track. Scans and ranges are checked and invalid ones dropped,
counted and reported on /diagnostics (sinav_sim.ros.guard).
"""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, Vector3
from sensor_msgs.msg import LaserScan, Range
from sinav_msgs.msg import Event, TrackedObstacle, TrackedObstacles
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from sinav_core.params import ParamsError
from sinav_core.ros.conversions import transform_xyyaw
from sinav_core.ros.params import private_params
from sinav_core.tracking import (DetectionParams, ScanView, SensorView, SonarReading, Track, Tracker, TrackerParams,
                                 TrackReport, scan_detections, sonar_detections)
from sinav_sim.ros.guard import Guard
from sinav_sim.validation import check_range, check_scan

__all__ = ["TrackerNode", "main"]

_MOVING, _STATIC = ColorRGBA(0.9, 0.1, 0.1, 0.8), ColorRGBA(0.3, 0.3, 0.9, 0.5)
#: [s] a sonar reading stamped longer than this before a scan is not taken in with it (the sonars
#: and the laser run at the same rate: a reading is at most one scan period old)
SONAR_AGE = 0.25


class TrackerNode:
    def __init__(self) -> None:
        self.detection = private_params(DetectionParams)
        self.tracker = Tracker(private_params(TrackerParams))
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.lock = threading.Lock()
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.tracks_pub = rospy.Publisher("/sinav/tracks", TrackedObstacles, queue_size=2)
        self.markers_pub = rospy.Publisher("/sinav/tracks/markers", MarkerArray, queue_size=2)
        self._shown: set[int] = set()
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/scan", LaserScan, self._on_scan, check_scan)
        #: the latest reading of each sonar not yet taken in, with its stamp [s]
        self.sonars: dict[str, tuple[float, SonarReading]] = {}
        #: readings stamped before this (the last RESET's stamp) describe a robot placed elsewhere [s]
        self.forgotten_at = -math.inf
        if self.tracker.params.sonars:
            self.guard.subscribe("/sonar_base", Range, self._on_sonar, check_range, queue_size=6)
        self.guard.subscribe("/sinav/event", Event, self._on_event, queue_size=10)
        self.guard.on_time_jump(self._on_time_jump)

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        """Nothing from before the jump is kept: tracks and transforms (their stamps lie in the future now)."""
        self._forget()
        self.tf_buffer.clear()

    def _forget(self, stamp: float = -math.inf) -> None:
        """After a RESET (at ``stamp``) or ROS time moving backwards: no track or reading survives."""
        with self.lock:
            self.tracker.reset()
            self.sonars = {}
            self.forgotten_at = stamp

    def _on_event(self, msg: Event) -> None:
        if msg.type == Event.RESET:
            self._forget(msg.header.stamp.to_sec())

    def _sensor_pose(self, frame: str, stamp: rospy.Time) -> tuple[float, float, float] | None:
        try:
            t = self.tf_buffer.lookup_transform(self.frame, frame, stamp, rospy.Duration(0.2))
        except tf2_ros.TransformException as exc:
            rospy.logwarn_throttle(5.0, f"tracker: no transform {self.frame} -> {frame}: {exc}")
            return None
        return transform_xyyaw(t.transform)

    def _on_sonar(self, msg: Range) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        reading = SonarReading(pose[:2], pose[2], float(msg.range), float(msg.field_of_view), float(msg.max_range))
        reading.check()               # a ValueError: the guard drops and counts the message
        stamp = msg.header.stamp.to_sec()
        with self.lock:
            if stamp >= self.forgotten_at:
                self.sonars[msg.header.frame_id] = (stamp, reading)

    def _on_scan(self, msg: LaserScan) -> None:
        pose = self._sensor_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        x, y, yaw = pose
        stamp = msg.header.stamp.to_sec()
        # A ValueError (a scan the detection cannot use, a stamp older than the tracks) is a drop the
        # guard counts; time moving backwards as a whole resets the tracker (on_time_jump).
        ranges = np.asarray(msg.ranges, dtype=float)
        detections = scan_detections((x, y), yaw + msg.angle_min, msg.angle_increment, ranges, self.detection)
        view = ScanView((x, y), yaw + msg.angle_min, msg.angle_increment, ranges, msg.range_max)
        with self.lock:
            due = {frame for frame, (at, _) in self.sonars.items() if at <= stamp}
            sonars = [r for frame, (at, r) in self.sonars.items()
                      if frame in due and at >= max(stamp - SONAR_AGE, self.forgotten_at)]
            self.sonars = {frame: kept for frame, kept in self.sonars.items() if frame not in due}
            self.tracker.update(stamp, detections + sonar_detections(sonars, self.detection),
                                SensorView((view, *(r.view() for r in sonars))))
            tracks = self.tracker.known
        self._publish(tracks, msg.header.stamp)

    def _publish(self, tracks: list[Track], stamp: rospy.Time) -> None:
        out = TrackedObstacles(obstacles=[self._obstacle(track) for track in tracks])
        out.header.stamp, out.header.frame_id = stamp, self.frame
        self.tracks_pub.publish(out)
        markers = MarkerArray()
        for track in tracks:
            markers.markers += self._markers(track, stamp)
        for gone in self._shown - {track.id for track in tracks}:
            for namespace in ("tracks", "velocities"):
                markers.markers.append(Marker(ns=namespace, id=gone, action=Marker.DELETE))
        self._shown = {track.id for track in tracks}
        self.markers_pub.publish(markers)

    @staticmethod
    def _obstacle(track: Track) -> TrackedObstacle:
        r = TrackReport.of(track)
        return TrackedObstacle(id=r.id, position=Point(x=r.x, y=r.y), velocity=Vector3(x=r.vx, y=r.vy),
                               position_covariance=list(r.position_covariance),
                               velocity_covariance=list(r.velocity_covariance), radius=r.radius, moving=r.moving,
                               hits=r.hits, box_yaw=r.box_yaw, box_length=r.box_length, box_width=r.box_width,
                               unseen=r.unseen)

    def _markers(self, track: Track, stamp: rospy.Time) -> list[Marker]:
        (x, y), (vx, vy) = track.position, track.velocity
        colour = _MOVING if track.moving else _STATIC
        body = Marker(ns="tracks", id=track.id, type=Marker.CYLINDER, action=Marker.ADD, color=colour,
                      scale=Vector3(2 * track.radius, 2 * track.radius, 0.3))
        body.pose.position = Point(x=x, y=y, z=0.15)
        body.pose.orientation.w = 1.0
        arrow = Marker(ns="velocities", id=track.id, type=Marker.ARROW, action=Marker.ADD, color=colour,
                       scale=Vector3(0.04, 0.08, 0.1), points=[Point(x=x, y=y, z=0.3), Point(x=x + vx, y=y + vy, z=0.3)])
        for marker in (body, arrow):
            marker.header.stamp, marker.header.frame_id = stamp, self.frame
            marker.lifetime = rospy.Duration(1.0)
        if math.hypot(vx, vy) < 1e-3:
            arrow.action = Marker.DELETE
        return [body, arrow]


def main() -> None:
    rospy.init_node("obstacle_tracker")
    try:
        TrackerNode()
    except ParamsError as exc:
        rospy.logfatal(f"tracker: {exc}")
        raise SystemExit(1) from exc
    rospy.spin()
