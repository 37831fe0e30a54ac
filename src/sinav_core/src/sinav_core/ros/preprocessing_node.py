"""Pre-processing node: costmap + odom + /sinav/goal -> /sinav/clusters (sinav_msgs/ObstacleClusters).

Parameters (private): the fields of ``ClusterParams`` (~algorithm "birch" | "dbscan" |
"meanshift", ~threshold, ~boundary "closest_point" | "alpha_shape", ~unknown_probability, ~pool,
...; defaults there), ~agent ("": a policy / checkpoint file or an agent config whose state to
publish; it sets the next three), the fields of ``StateParams`` (~state_size 14 or 8, 2 + sectors,
each + 4 x movers; ~sectors 0: the thesis' cluster state, K > 0: the sector state of sinav_agent4;
~movers N > 0: the N nearest tracked moving obstacles' offsets and velocities appended, from
/sinav/tracks, sinav_agent4_movers), ~odom_frame ("odom").

One message per costmap update, in the costmap's frame: clusters nearest first (closest point,
centroid, size, distance) and, once a goal is known, the RL state. With ~movers, the tracks are
the last /sinav/tracks message's (in the odom frame; none yet: padded as no mover), predicted to
the costmap's stamp, as fast mode does.

Reliability (docs/design.md): odometry, goals and costmaps are checked (sinav_sim.validation; a
costmap must also contain the robot) and invalid ones dropped, counted and reported on
/diagnostics. ROS time moving backwards forgets the robot, the goal and the transforms.
"""

from __future__ import annotations

import threading

import rospy
import tf2_ros
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sinav_msgs.msg import ObstacleCluster, ObstacleClusters, TrackedObstacles

from sinav_core.preprocessing import L_MAX, ClusterParams, PreprocessingError, StateParams, find_clusters, rl_state
from sinav_core.tracking import Tracks
from sinav_core.ros.conversions import costgrid_from_msg, pose_xyyaw, track_reports_from_msg, transform_xyyaw
from sinav_core.ros.params import private_params
from sinav_sim.ros.guard import Guard
from sinav_sim.se2 import compose
from sinav_sim.validation import check_grid, check_odometry, goal_pose

__all__ = ["PreprocessingNode", "main"]


class PreprocessingNode:
    def __init__(self) -> None:
        self.params = private_params(ClusterParams)
        agent = rospy.get_param("~agent", "")
        if agent:     # the state the agent's policy file or config asks for
            from sinav_core.ddpg.policy import agent_config

            config = agent_config(agent)
            self.state = StateParams(config.state_size, config.sectors, config.movers)
        else:
            self.state = private_params(StateParams)
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.lock = threading.Lock()
        self.robot: tuple[float, float] | None = None
        self.goal: tuple[float, float] | None = None
        self.tracks: Tracks | None = None
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.publisher = rospy.Publisher("/sinav/clusters", ObstacleClusters, queue_size=5)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/mobile_base_controller/odom", Odometry, self._on_odom, check_odometry)
        self.guard.subscribe("/sinav/goal", PoseStamped, self._on_goal, goal_pose)
        self.guard.subscribe("/move_base/local_costmap/costmap", OccupancyGrid, self._on_costmap, check_grid)
        if self.state.movers:
            self.guard.subscribe("/sinav/tracks", TrackedObstacles, self._on_tracks)
        self.guard.on_time_jump(self._on_time_jump)

    def _on_odom(self, msg: Odometry) -> None:
        with self.lock:
            self.robot = pose_xyyaw(msg.pose.pose)[:2]

    def _on_goal(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id
        try:
            t = self.tf_buffer.lookup_transform(self.frame, frame, rospy.Time(0), rospy.Duration(1.0))
        except tf2_ros.TransformException as exc:
            raise ValueError(f"no transform {frame} -> {self.frame}: {exc}") from exc
        x, y, _ = compose(transform_xyyaw(t.transform), pose_xyyaw(msg.pose))
        with self.lock:
            self.goal = (x, y)

    def _on_tracks(self, msg: TrackedObstacles) -> None:
        tracks = track_reports_from_msg(msg, self.frame)
        with self.lock:
            self.tracks = tracks

    def _on_time_jump(self, _before: rospy.Time, _after: rospy.Time) -> None:
        with self.lock:
            self.robot = self.goal = self.tracks = None
        self.tf_buffer.clear()

    def _on_costmap(self, msg: OccupancyGrid) -> None:
        with self.lock:
            robot, goal, tracks = self.robot, self.goal, self.tracks
        if robot is None:
            return
        grid = costgrid_from_msg(msg)
        grid.require_inside(robot)
        clusters = find_clusters(grid, robot, self.params)
        state = [] if goal is None else rl_state(grid, robot, goal, clusters, self.state.state_size, self.state.sectors,
                                                 self.state.movers, tracks, msg.header.stamp.to_sec())
        out = ObstacleClusters(algorithm=self.params.algorithm, boundary=self.params.boundary,
                               threshold=self.params.threshold, robot=Point(x=robot[0], y=robot[1]),
                               state=list(state))
        out.header = msg.header
        out.clusters = [ObstacleCluster(closest_point=Point(x=c.closest_point[0], y=c.closest_point[1]),
                                        centroid=Point(x=c.centroid[0], y=c.centroid[1]), size=c.size,
                                        distance=min(c.distance, L_MAX)) for c in clusters]
        self.publisher.publish(out)


def main() -> None:
    rospy.init_node("preprocessing")
    try:
        PreprocessingNode()
    except (PreprocessingError, ValueError, FileNotFoundError) as exc:   # also an unusable ~agent file
        rospy.logfatal(f"preprocessing: {exc}")
        raise SystemExit(1) from exc
    rospy.spin()
