"""Fast-mode runs written as ROS1 bags: the same topics, types, frames and stamps the ROS nodes
publish (sim_node, costmap_node, tracker_node, si_node, simulated_user), so one set of tools (``rosbag info``,
``rosbag play``, ``sinav si render``) reads both.

The bag is written with rosbags and :func:`sinav_typestore`, uncompressed or BZ2: native ``rosbag``
reads both (tests/test_bag_interop.py) but not rosbags' LZ4 chunks. Stamps are integer nanoseconds
of simulated time: the simulator's time is ``tick * dt`` and ``dt`` (20 ms) is a whole number of
nanoseconds, so rounding once to the nanosecond gives the exact tick time (scans exactly 0.1 s
apart), where ``rospy.Time.from_sec`` would carry float error into the stamps.

Frames (REP-105): the simulator's ground truth and events are in ``map``; odometry, the costmap,
the decisions and their grids in ``odom``; the robot is ``base_footprint``, its body ``base_link``
on it and each sensor has its own frame on that (``/tf_static``). Axes and units follow REP-103 (x forward, y left, metres,
radians).

The bag is written as ``NAME.bag.partial`` and renamed to ``NAME.bag`` only when the ``with``
block ends normally. On an exception the bag is closed (so it is a complete, readable bag of what
was recorded until then, for finding out what went wrong) but keeps the ``.partial`` name: an
interrupted run never looks like a finished one.

A restart (a RESET event: the robot was placed elsewhere) happens within one simulator tick, but
bag readers order messages of equal stamps by topic, not by the order they were written; so the
messages written after a RESET at its stamp (the robot's first look from the new place) are
stamped 1 ns later, which keeps them after the reset for rosbags, ``rosbag play`` and the replay.

A run's parameters go to ``/sinav/run_config`` (std_msgs/String, YAML, latched), so that a replay
recomputes the outputs with the parameters that made them.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml
from rosbags.rosbag1 import Writer, WriterError

from sinav_core.bags.typestore import sinav_typestore
from sinav_core.si.system import POLICY_NAMES
from sinav_sim.robot import SimConfig
from sinav_sim.se2 import yaw_to_quaternion

if TYPE_CHECKING:
    from collections.abc import Sequence

    from sinav_core.costgrid import CostGrid
    from sinav_core.preprocessing import Cluster, ClusterParams
    from sinav_core.si.system import SIDecision
    from sinav_core.stack import NavStack
    from sinav_core.tracking import TrackReport
    from sinav_sim.robot import Pose2D
    from sinav_sim.simulator import LaserScan, Simulator, SonarScan, Tick

__all__ = ["BagError", "BagRecorder", "PARTIAL_SUFFIX", "RECORDED_TYPES", "stamp_ns"]

#: Appended to the bag's name while it is written, and kept when the run was interrupted.
PARTIAL_SUFFIX = ".partial"

#: The topics of RUN_TOPICS a fast-mode run has, with their types (fast mode has no move_base action
#: or cmd_vel topics: the planner and controller are called, not messaged). A shared-intelligence run
#: records no /sinav/goal or /sinav/clusters; a DDPG episode (SubgoalEnv with a recorder) does; a run
#: whose stack tracks obstacles records /sinav/tracks.
RECORDED_TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/sonar_base": "sensor_msgs/msg/Range",
    "/mobile_base_controller/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/sinav/ground_truth": "nav_msgs/msg/Odometry",
    "/sinav/event": "sinav_msgs/msg/Event",
    "/sinav/user_command": "sinav_msgs/msg/UserCommand",
    "/move_base/local_costmap/costmap": "nav_msgs/msg/OccupancyGrid",
    "/sinav/policy_grids": "sinav_msgs/msg/PolicyGrids",
    "/sinav/decision": "sinav_msgs/msg/Decision",
    "/sinav/run_config": "std_msgs/msg/String",
    "/sinav/goal": "geometry_msgs/msg/PoseStamped",
    "/sinav/clusters": "sinav_msgs/msg/ObstacleClusters",
    "/sinav/tracks": "sinav_msgs/msg/TrackedObstacles",
}
#: Published latched in ROS mode (rosbag record keeps the flag, rosbag play latches them again).
_LATCHED = ("/tf_static", "/move_base/local_costmap/costmap", "/sinav/run_config")


class BagError(ValueError):
    """A bag that cannot be written as asked; names the file."""


def stamp_ns(t: float) -> int:
    """Simulated seconds as the integer nanoseconds of a bag stamp (exact at the simulator's ticks)."""
    return round(t * 1e9)


class BagRecorder:
    """Writes one fast-mode run as a ROS1 bag (a context manager; see the module docstring).

    ``config`` is the simulator's (default: the default one, as fast mode uses): sensor frames,
    rates and ranges go into the messages as the simulator node fills them. Every method takes the
    simulated time ``t`` [s] of what it records; each message's header stamp and bag time are that
    time (what ``rosbag record`` stores with ``use_sim_time``)."""

    def __init__(self, path: str | Path, config: SimConfig | None = None, bz2: bool = False,
                 odom_frame: str = "odom", grids_every: int = 1) -> None:
        self.path = Path(path)
        if self.path.suffix != ".bag":
            raise BagError(f"{self.path}: a ROS1 bag's name must end in .bag")
        self.partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        if grids_every < 0:
            raise BagError(f"{self.path}: grids_every must be >= 0 (0: no policy grids), got {grids_every}")
        self.config, self.bz2, self.odom_frame = config or SimConfig(), bz2, odom_frame
        #: Policy grids of every n-th decision only (0: none): six float grids per decision are
        #: ~97 % of a shared-intelligence bag (0.6 MB per decision on the 160 x 160 window).
        self.grids_every = grids_every
        self.store = sinav_typestore()
        self._writer: Writer | None = None
        self._connections: dict[str, object] = {}
        self._static_written = False
        self._costmap_updates = 0
        self._costmap_time: float | None = None
        self._decisions = 0
        self._reset_ns: int | None = None      # stamp of the last RESET written

    # --- lifetime --------------------------------------------------------------------------------------

    def __enter__(self) -> BagRecorder:
        if self.path.exists():
            raise BagError(f"{self.path}: already exists (bags are never overwritten)")
        self.partial.unlink(missing_ok=True)      # a leftover of an earlier interrupted run
        writer = Writer(self.partial)
        if self.bz2:
            writer.set_compression(Writer.CompressionFormat.BZ2)
        try:
            writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"{self.partial}: cannot write bag: {exc}") from exc
        self._writer = writer
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        writer, self._writer = self._writer, None
        if writer is None:
            return
        writer.close()
        if exc_type is None:
            os.replace(self.partial, self.path)

    def _write(self, topic: str, t: float, message) -> None:
        if self._writer is None:
            raise BagError(f"{self.path}: not open (use the recorder in a with block)")
        msgtype = RECORDED_TYPES[topic]
        connection = self._connections.get(topic)
        if connection is None:
            msgdef, md5sum = self._definition(msgtype)
            connection = self._writer.add_connection(topic, msgtype, msgdef=msgdef, md5sum=md5sum,
                                                     latching=1 if topic in _LATCHED else None)
            self._connections[topic] = connection
        # rosbag drops messages at bag time 0 ("invalid time"): those of the start are stored at 1 ns
        # (their header stamps stay 0).
        self._writer.write(connection, max(self._stamp(t), 1), self.store.serialize_ros1(message, msgtype))

    def _stamp(self, t: float) -> int:
        """The bag stamp of simulated time ``t``: 1 ns later at a RESET's stamp (module docstring)."""
        ns = stamp_ns(t)
        return ns + 1 if ns == self._reset_ns else ns

    def _definition(self, msgtype: str) -> tuple[str, str]:
        """The message definition and md5 sum a rospy publisher sends (genpy's full text), so that
        ``rosbag check`` finds the bag's definitions identical to the installed ones; rosbags' own
        rendering has the same md5 sum but drops comments, and rosbag would ask for a migration.
        Without the generated classes on the path (ROS not sourced), rosbags' rendering."""
        generated, md5sum = self.store.generate_msgdef(msgtype)
        package, _, name = msgtype.split("/")
        try:
            cls = getattr(importlib.import_module(f"{package}.msg"), name)
        except (ImportError, AttributeError):
            return generated, md5sum
        if cls._md5sum != md5sum:
            raise BagError(f"{self.path}: {msgtype}: md5 sum {md5sum} of the typestore != {cls._md5sum} of the "
                           f"generated class (rebuild the workspace)")
        return cls._full_text, md5sum

    # --- message parts ---------------------------------------------------------------------------------

    def _type(self, name: str):
        return self.store.types[name]

    def _time(self, ns: int):
        return self._type("builtin_interfaces/msg/Time")(sec=ns // 10**9, nanosec=ns % 10**9)

    def _header(self, t: float, frame: str):
        return self._type("std_msgs/msg/Header")(seq=0, stamp=self._time(self._stamp(t)), frame_id=frame)

    def _quaternion(self, yaw: float):
        x, y, z, w = yaw_to_quaternion(yaw)
        return self._type("geometry_msgs/msg/Quaternion")(x=x, y=y, z=z, w=w)

    def _pose(self, x: float, y: float, yaw: float):
        point = self._type("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0)
        return self._type("geometry_msgs/msg/Pose")(position=point, orientation=self._quaternion(yaw))

    def _transform(self, t: float, parent: str, child: str, x: float, y: float, yaw: float):
        types = self.store.types
        transform = types["geometry_msgs/msg/Transform"](
            translation=types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0),
            rotation=self._quaternion(yaw))
        return types["geometry_msgs/msg/TransformStamped"](header=self._header(t, parent), child_frame_id=child,
                                                           transform=transform)

    def _odometry(self, t: float, frame: str, pose: Pose2D, velocity: tuple[float, float]):
        """An Odometry of ``base_footprint`` in ``frame``, covariances zero (the simulator's are unknown)."""
        types = self.store.types
        vector = types["geometry_msgs/msg/Vector3"]
        twist = types["geometry_msgs/msg/Twist"](linear=vector(x=float(velocity[0]), y=0.0, z=0.0),
                                                 angular=vector(x=0.0, y=0.0, z=float(velocity[1])))
        return types["nav_msgs/msg/Odometry"](
            header=self._header(t, frame), child_frame_id="base_footprint",
            pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose(*pose), covariance=np.zeros(36)),
            twist=types["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))

    def _map_info(self, resolution: float, width: int, height: int, origin: tuple[float, float]):
        return self._type("nav_msgs/msg/MapMetaData")(map_load_time=self._time(0), resolution=float(resolution),
                                                      width=int(width), height=int(height),
                                                      origin=self._pose(origin[0], origin[1], 0.0))

    # --- what the simulator node publishes -------------------------------------------------------------

    def run_config(self, t: float, config: dict) -> None:
        """The run's parameters (plain YAML-able values), once per bag, for the replay."""
        self._write("/sinav/run_config", t, self._type("std_msgs/msg/String")(data=yaml.safe_dump(config)))

    def clock(self, t: float) -> None:
        self._write("/clock", t, self._type("rosgraph_msgs/msg/Clock")(clock=self._time(self._stamp(t))))

    def tf_static(self, t: float) -> None:
        """base_footprint -> base_link -> the sensor frames, once per bag (latched; stamp 0 as the node
        sends them)."""
        if self._static_written:
            raise BagError(f"{self.path}: /tf_static is written once per bag")
        transforms = [self._transform(0.0, parent, child, x, y, yaw)
                      for parent, child, x, y, yaw in self.config.static_frames()]
        self._write("/tf_static", t, self._type("tf2_msgs/msg/TFMessage")(transforms=transforms))
        self._static_written = True

    def odom(self, t: float, pose: Pose2D, velocity: tuple[float, float], origin: Pose2D) -> None:
        """Wheel odometry and its tf: map -> odom (where odometry started; perfect localisation) and
        odom -> base_footprint, in one /tf message as the simulator node sends them."""
        self._write("/mobile_base_controller/odom", t, self._odometry(t, "odom", pose, velocity))
        transforms = [self._transform(t, "map", "odom", *origin), self._transform(t, "odom", "base_footprint", *pose)]
        self._write("/tf", t, self._type("tf2_msgs/msg/TFMessage")(transforms=transforms))

    def ground_truth(self, t: float, pose: Pose2D, velocity: tuple[float, float]) -> None:
        self._write("/sinav/ground_truth", t, self._odometry(t, "map", pose, velocity))

    def scan(self, t: float, scan: LaserScan) -> None:
        laser = self.config.laser
        count = len(scan.ranges)
        self._write("/scan", t, self._type("sensor_msgs/msg/LaserScan")(
            header=self._header(t, laser.frame_id), angle_min=scan.angle_min,
            angle_max=scan.angle_min + scan.angle_increment * (count - 1), angle_increment=scan.angle_increment,
            time_increment=0.0, scan_time=1.0 / laser.rate, range_min=scan.range_min, range_max=scan.range_max,
            ranges=np.asarray(scan.ranges, dtype=np.float32), intensities=np.zeros(0, np.float32)))

    def sonar(self, t: float, sonar: SonarScan) -> None:
        """One sensor_msgs/Range per sonar, each in its own frame."""
        params = self.config.sonar
        range_type = self._type("sensor_msgs/msg/Range")
        for frame, value in zip(params.frame_ids, sonar.ranges):
            self._write("/sonar_base", t, range_type(
                header=self._header(t, frame), radiation_type=range_type.ULTRASOUND, field_of_view=params.fov,
                min_range=params.range_min, max_range=params.range_max, range=float(value)))

    def event(self, t: float, kind: str, pose: Pose2D, detail: str) -> None:
        """A sinav_msgs/Event in the map frame; ``kind`` is a constant's name, e.g. "COLLISION"."""
        event_type = self._type("sinav_msgs/msg/Event")
        value = getattr(event_type, kind, None) if kind.isupper() else None
        if not isinstance(value, int):
            raise BagError(f"{self.path}: no sinav_msgs/Event type {kind!r}")
        self._write("/sinav/event", t, event_type(header=self._header(t, "map"), type=value,
                                                  pose=self._pose(*pose), detail=detail))
        if kind == "RESET":
            self._reset_ns = stamp_ns(t)

    def simulator_tick(self, sim: Simulator, tick: Tick) -> None:
        """Everything the simulator node publishes for one tick, in its order."""
        t = tick.time
        self.clock(t)
        self.odom(t, sim.odom_pose, sim.odom_velocity, sim.odom_origin)
        self.ground_truth(t, sim.pose, sim.velocity)
        if tick.scan is not None:
            self.scan(t, tick.scan)
        if tick.sonar is not None:
            self.sonar(t, tick.sonar)
        for collision in tick.collisions:
            self.event(t, "COLLISION", collision.pose, collision.detail)

    # --- what the costmap, shared-intelligence and user nodes publish ----------------------------------

    def costmap(self, t: float, grid: CostGrid) -> None:
        """The local costmap as the costmap node publishes it (costmap_2d's 0..100, -1 values)."""
        height, width = grid.shape
        info = self._map_info(grid.resolution, width, height, grid.origin)
        self._costmap_time = t
        self._write("/move_base/local_costmap/costmap", t, self._type("nav_msgs/msg/OccupancyGrid")(
            header=self._header(t, self.odom_frame), info=info, data=grid.occupancy().ravel()))

    def stack_step(self, stack: NavStack, tick: Tick | None = None) -> None:
        """After a NavStack step: the simulator's tick (if any) and the costmap when it was updated
        since the last call. Without a tick (at the start, after a reset) the stack has just looked
        around from where it was placed: that look's odometry, scan and sonar come first."""
        sim = stack.sim
        if tick is not None:
            self.simulator_tick(sim, tick)
        elif stack.costmap_updates != self._costmap_updates:
            scan, sonar = stack.first_look
            self.odom(sim.time, sim.odom_pose, sim.odom_velocity, sim.odom_origin)
            self.ground_truth(sim.time, sim.pose, sim.velocity)
            self.scan(sim.time, scan)
            self.sonar(sim.time, sonar)
        reports = stack.track_reports()
        if reports is not None and (tick is None or tick.scan is not None):
            self.tracks(*reports)
        if stack.costmap_updates != self._costmap_updates:
            self._costmap_updates = stack.costmap_updates
            self.costmap(stack.sim.time, stack.grid)

    def tracks(self, t: float, reports: list[TrackReport]) -> None:
        """The tracker node's sinav_msgs/TrackedObstacles of one scan."""
        types = self.store.types
        point, vector, obstacle = (types[kind] for kind in ("geometry_msgs/msg/Point", "geometry_msgs/msg/Vector3",
                                                                  "sinav_msgs/msg/TrackedObstacle"))
        obstacles = [obstacle(id=r.id, position=point(x=r.x, y=r.y, z=0.0), velocity=vector(x=r.vx, y=r.vy, z=0.0),
                              position_covariance=np.asarray(r.position_covariance, np.float32),
                              velocity_covariance=np.asarray(r.velocity_covariance, np.float32), radius=r.radius,
                              moving=r.moving, hits=r.hits, box_yaw=r.box_yaw, box_length=r.box_length,
                              box_width=r.box_width, unseen=r.unseen) for r in reports]
        self._write("/sinav/tracks", t, types["sinav_msgs/msg/TrackedObstacles"](
            header=self._header(t, self.odom_frame), obstacles=obstacles))

    def policy_grids(self, t: float, decision: SIDecision, grid: CostGrid) -> None:
        """Every policy's grid and the fused one, with the geometry of the costmap they came from
        (for every ``grids_every``-th decision; call it before :meth:`decision`)."""
        if not self.grids_every or self._decisions % self.grids_every:
            return
        names = [*POLICY_NAMES, "fused"]
        height, width = grid.shape
        float_grid = self._type("sinav_msgs/msg/FloatGrid")
        self._write("/sinav/policy_grids", t, self._type("sinav_msgs/msg/PolicyGrids")(
            header=self._header(t, self.odom_frame), info=self._map_info(grid.resolution, width, height, grid.origin),
            names=names, grids=[float_grid(data=np.asarray(decision.grids[n], np.float32).ravel()) for n in names]))

    def decision(self, t: float, decision: SIDecision) -> None:
        """A sinav_msgs/Decision (source si), numbered from 1 per bag as the node numbers them; without
        a subgoal the pose stays all zero, as in the node."""
        self._decisions += 1
        types = self.store.types
        decision_type = types["sinav_msgs/msg/Decision"]
        subgoal = self._pose(*decision.subgoal) if decision.subgoal is not None else types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0))
        self._write("/sinav/decision", t, decision_type(
            header=self._header(t, self.odom_frame), source=decision_type.SOURCE_SI, episode=0, step=self._decisions,
            state=np.asarray(decision.state, np.float32), action=np.asarray(decision.action, np.float32),
            subgoal=subgoal, policies=list(decision.active), fused_max=float(decision.fused_max),
            intent=types["geometry_msgs/msg/Point"](x=float(decision.intent[0]), y=float(decision.intent[1]), z=0.0)))

    def user_command(self, t: float, command: int) -> None:
        """A delivered LEFT / RIGHT command (no frame: a command is not a place)."""
        self._write("/sinav/user_command", t, self._type("sinav_msgs/msg/UserCommand")(
            header=self._header(t, ""), command=int(command)))

    # --- what the DDPG node and the pre-processing node publish ----------------------------------------

    @property
    def static_written(self) -> bool:
        """Whether this bag has its /tf_static message (written once per bag)."""
        return self._static_written

    def goal(self, t: float, x: float, y: float, yaw: float = 0.0, frame: str = "map") -> None:
        """The episode's goal on /sinav/goal (geometry_msgs/PoseStamped), in the map frame as the DDPG
        node publishes it (orientation: yaw 0, w = 1, unless given)."""
        self._write("/sinav/goal", t, self._type("geometry_msgs/msg/PoseStamped")(
            header=self._header(t, frame), pose=self._pose(x, y, yaw)))

    def clusters(self, t: float, robot: tuple[float, float], clusters: Sequence[Cluster], state,
                 params: ClusterParams, stamp: float | None = None) -> None:
        """A sinav_msgs/ObstacleClusters as the pre-processing node fills it: the costmap's header
        (stamp ``stamp``, default the last costmap this recorder wrote, else ``t``; the odom frame),
        the clustering parameters, the robot position the distances are relative to, the clusters
        nearest first with distances clipped to l_max, and the RL state (empty without a goal).
        The bag time is ``t`` (when the message was published)."""
        from sinav_core.preprocessing.state import L_MAX

        types = self.store.types
        point = types["geometry_msgs/msg/Point"]
        cluster_type = types["sinav_msgs/msg/ObstacleCluster"]
        if stamp is None:
            stamp = self._costmap_time if self._costmap_time is not None else t
        items = [cluster_type(closest_point=point(x=float(c.closest_point[0]), y=float(c.closest_point[1]), z=0.0),
                              centroid=point(x=float(c.centroid[0]), y=float(c.centroid[1]), z=0.0),
                              size=int(c.size), distance=float(min(c.distance, L_MAX))) for c in clusters]
        self._write("/sinav/clusters", t, types["sinav_msgs/msg/ObstacleClusters"](
            header=self._header(stamp, self.odom_frame), algorithm=params.algorithm, boundary=params.boundary,
            threshold=float(params.threshold), robot=point(x=float(robot[0]), y=float(robot[1]), z=0.0),
            clusters=items, state=np.asarray(state, np.float32)))

    def rl_decision(self, t: float, episode: int, step: int, state, action, subgoal: tuple[float, float]) -> None:
        """A sinav_msgs/Decision of the DDPG agent as the DDPG node publishes it: source rl, the
        episode and the step (from 1 in each episode), the state and the executed action (dx, dy), the
        subgoal in the odom frame facing along the action; no policies, fused maximum or intent."""
        types = self.store.types
        decision_type = types["sinav_msgs/msg/Decision"]
        action = np.asarray(action, np.float32)
        self._write("/sinav/decision", t, decision_type(
            header=self._header(t, self.odom_frame), source=decision_type.SOURCE_RL, episode=int(episode),
            step=int(step), state=np.asarray(state, np.float32), action=action,
            subgoal=self._pose(subgoal[0], subgoal[1], math.atan2(float(action[1]), float(action[0]))),
            policies=[], fused_max=0.0, intent=types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0)))
