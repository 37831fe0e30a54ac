"""move_base-compatible navigation node: actionlib ``move_base`` (move_base_msgs/MoveBaseAction)
and /move_base_simple/goal, planning on /move_base/global_costmap/costmap (the local window
/move_base/local_costmap/costmap until a global costmap arrives, and always with
``global_planning: false``), controlling on the local costmap, commanding
/mobile_base_controller/cmd_vel, publishing /move_base/plan; the service /move_base/make_plan
(nav_msgs/GetPlan) plans without moving the robot. With ``moving_obstacles`` (on in the default
profile) it gives way to the moving obstacles on /sinav/tracks (the tracker node; sinav_core.planner.moving).

Parameters (private, the typed NavParams, sinav_core.planner): ~profile ("default" | "local" |
"subgoal": the base settings, NAV_PROFILES; "local" plans the shared intelligence's subgoals on the
local window without recovery behaviours, "subgoal" executes the DDPG agent's subgoals, each as fast
mode does), then
any NavParams field over them, move_base's own names where it has them (~controller_frequency,
~planner_frequency, ~planner_patience, ~recovery_behavior_enabled, ~clearing_rotation_allowed,
~conservative_reset_dist, ...), the local planner's (~max_vel_x, ~xy_goal_tolerance, ...) and the
global planner's (~cost_factor, ...) in the same namespace; ~odom_frame ("odom"); ~costmap_timeout
and ~odom_timeout (1.0 s of ROS time each); ~control_on_tracks (true; only with
``moving_obstacles``). dynamic_reconfigure (rqt_reconfigure, or
``dynamic_reconfigure.client.Client("move_base")``) changes the RECONFIGURABLE ones while it runs,
the active goal kept.

The costmaps' size and resolution come from their messages (square windows of any size).
Goals may be given in any frame tf can relate to odom (usually ``map``). A new goal replaces the
current one without stopping the robot (the old goal ends PREEMPTED); a cancel stops it. A
failure runs move_base's recovery behaviours (sinav_core.planner.recovery; the clearing ones through
the costmap node's /move_base/clear_costmaps_beyond) before the goal is aborted. Results carry the
reason in their text: SUCCEEDED "goal reached"; ABORTED "no path ...", "goal in an obstacle ...",
"no progress ...", "timeout ...", with the recovery behaviours tried or that the goal lies outside
the global costmap.

The control cycle (docs/design.md, "The control cycle in ROS"): move_base's own runs on a
free-running timer at ~controller_frequency, whose phase against the laser is arbitrary, so the
tracks it decides on are up to a scan old and a mover that has just turned is given way to a scan
late. With ~control_on_tracks the cycle runs as each /sinav/tracks message arrives (once per scan,
tracks stamped less than 0.9 periods after the last cycle's skipped), as fast mode runs it on the
scan's tick; the timer stands in whenever no
tracks have come for 1.5 control periods (a tracker that stopped or lags). Each cycle publishes its
command before it replans (but a new goal's first plan comes first).

Reliability (docs/design.md): costmaps and odometry are checked (sinav_sim.validation) and invalid
ones dropped, counted and reported on /diagnostics. Goals are checked as move_base does: a named
frame, a finite position and a quaternion of norm 1 (within 0.01; normalised) — anything else is
ABORTED with a text that echoes the goal as received. With a goal active, no costmap for
~costmap_timeout or no odometry for ~odom_timeout stops the robot and ABORTS the goal ("costmap
stale ...", "odometry stale ..."); ROS time moving backwards aborts it too and forgets the inputs
from before the jump. New goals work again once fresh inputs arrive.
"""

from __future__ import annotations

import math
import threading

import actionlib
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseGoal, MoveBaseResult
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from nav_msgs.srv import GetPlan, GetPlanResponse
from rospy.numpy_msg import numpy_msg
from sinav_msgs.msg import TrackedObstacles
from sinav_msgs.srv import ClearCostmaps

from sinav_core.costgrid import CostGrid
from sinav_core.planner import NAV_PROFILES, NavParams, NavStatus, Navigator
from sinav_core.planner.global_planner import BLOCKED, CostmapPlanner
from sinav_core.ros.conversions import (costgrid_from_msg, moving_obstacles_from_msg, pose_xyyaw, quaternion_of,
                                        transform_xyyaw)
from sinav_core.ros.params import private_params
from sinav_core.ros.reconfigure import Reconfigurable, serve
from sinav_sim.ros.guard import Guard
from sinav_sim.se2 import compose, quaternion_to_yaw
from sinav_sim.validation import InvalidMessage, check_grid, check_odometry, goal_pose

__all__ = ["MoveBaseNode", "RECONFIGURABLE", "main"]

#: What dynamic_reconfigure can change while the node runs (move_base's and base_local_planner's
#: names where they have them), with the ranges rqt_reconfigure offers.
RECONFIGURABLE: list[Reconfigurable] = [
    ("max_vel_x", 0.05, 1.0, "fastest forward speed [m/s]"),
    ("max_vel_theta", 0.1, 3.0, "fastest turn [rad/s]"),
    ("acc_lim_x", 0.1, 2.0, "linear acceleration limit [m/s^2]"),
    ("acc_lim_theta", 0.1, 4.0, "angular acceleration limit [rad/s^2]"),
    ("xy_goal_tolerance", 0.01, 1.0, "goal position tolerance [m]"),
    ("yaw_goal_tolerance", 0.01, 3.2, "goal orientation tolerance [rad] (>= pi: any)"),
    ("sim_time", 0.5, 5.0, "the controller's rollout horizon [s]"),
    ("occdist_scale", 0.0, 1.0, "weight of the highest cost an arc meets"),
    ("cost_factor", 0.0, 10.0, "how much cost lengthens a global plan's edge"),
    ("planner_patience", 0.5, 30.0, "seconds without a path before recovery / abort"),
    ("progress_timeout", 1.0, 60.0, "seconds without progress before recovery / abort"),
    ("recovery_behavior_enabled", 0, 1, "run the recovery behaviours before aborting"),
    ("clearing_rotation_allowed", 0, 1, "the recovery behaviours include rotating in place"),
    ("moving_obstacle_horizon", 0.5, 6.0, "how far ahead moving obstacles are predicted [s]"),
    ("moving_obstacle_clearance", 0.0, 0.5, "room kept from a predicted moving obstacle [m]"),
]


def _params_from_ros() -> NavParams:
    """~profile's settings (NAV_PROFILES: "default", or "subgoal" for the DDPG agent's short
    subgoals, the settings fast mode executes them with), then each ~parameter over them."""
    profile = rospy.get_param("~profile", "default")
    if profile not in NAV_PROFILES:
        raise ValueError(f"~profile {profile!r}: valid: {', '.join(NAV_PROFILES)}")
    return private_params(NavParams, NAV_PROFILES[profile])


class MoveBaseNode:
    def __init__(self) -> None:
        self.params = _params_from_ros()
        self.frame = rospy.get_param("~odom_frame", "odom")
        self.costmap_timeout = float(rospy.get_param("~costmap_timeout", 1.0))
        self.odom_timeout = float(rospy.get_param("~odom_timeout", 1.0))
        self.control_on_tracks = self.params.moving_obstacles and bool(rospy.get_param("~control_on_tracks", True))
        self.cycle_lock = threading.Lock()             # one control cycle at a time: the timer's or a track's
        #: the stamp of the tracks that last ran a control cycle, and the ROS time it ran
        self.tracks_cycle: tuple[rospy.Time, rospy.Time] | None = None
        self._cycles = 0
        self._first_plan_due = False                    # a new goal is planned before its first command
        self._plan_every = max(1, round(self.params.controller_frequency / self.params.planner_frequency))
        self.grid: CostGrid | None = None               # the latest local costmap
        self.global_grid: CostGrid | None = None        # the latest global costmap
        self.navigator = Navigator(self.params, self._clear_costmaps)
        self.plan_service_planner = CostmapPlanner(self.params)   # make_plan's, apart from the navigator's
        self._recoveries_logged = 0
        self.lock = threading.Lock()
        self.odom: tuple[float, float, float] | None = None
        self.velocity = (0.0, 0.0)
        self.costmap_time: rospy.Time | None = None    # ROS time the last costmap / odometry arrived
        self.odom_time: rospy.Time | None = None
        self.goal_frame = "map"
        self.goal_time = rospy.Time(0)
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.cmd_pub = rospy.Publisher("/mobile_base_controller/cmd_vel", Twist, queue_size=1)
        self.plan_pub = rospy.Publisher("/move_base/plan", Path, queue_size=1)
        self.guard = Guard(rospy.get_name())
        self.guard.subscribe("/move_base/local_costmap/costmap", OccupancyGrid, self._on_costmap, check_grid)
        if self.params.global_planning:
            self.guard.subscribe("/move_base/global_costmap/costmap", numpy_msg(OccupancyGrid), self._on_global_costmap,
                                 check_grid)
        self.clear_beyond = rospy.ServiceProxy("/move_base/clear_costmaps_beyond", ClearCostmaps)
        self.guard.subscribe("/mobile_base_controller/odom", Odometry, self._on_odom, check_odometry)
        self.guard.subscribe("/move_base_simple/goal", PoseStamped, self._on_simple_goal)
        self.guard.on_time_jump(self._on_time_jump)
        self.server = actionlib.SimpleActionServer("move_base", MoveBaseAction, auto_start=False)
        self.server.register_goal_callback(lambda: self.guard.call("move_base/goal", self._on_goal))
        self.server.register_preempt_callback(lambda: self.guard.call("move_base/cancel", self._on_preempt))
        self.server.start()
        self._survive_time_jumps(self.server.action_server)
        if self.params.moving_obstacles:       # (after the server: a tracks message may run a control cycle)
            self.guard.subscribe("/sinav/tracks", TrackedObstacles, self._on_tracks)
        self.simple_client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        rospy.Service("/move_base/make_plan", GetPlan,
                      lambda request: self.guard.call("make_plan", self._make_plan, request) or GetPlanResponse())
        self.reconfigure_server = serve("MoveBase", self.params, RECONFIGURABLE,
                                        lambda params: bool(self.guard.call("reconfigure", self._reconfigure, params)))

    def _reconfigure(self, params: NavParams) -> bool:
        """dynamic_reconfigure: the navigator (the goal kept) and make_plan's planner take ``params``."""
        if params == self.params:       # the server's first call, with the values the node started with
            return True
        with self.lock:
            self.params = params
            self.navigator.reconfigure(params)
            self.plan_service_planner = CostmapPlanner(params)
        rospy.loginfo("move_base: reconfigured: %s", ", ".join(f"{name} {getattr(params, name)}"
                                                               for name, *_ in RECONFIGURABLE))
        return True

    @staticmethod
    def _survive_time_jumps(action_server: actionlib.ActionServer) -> None:
        """actionlib publishes /move_base/status from a rospy.Timer, whose thread dies when ROS time
        moves backwards (clients would then see no status again): run it on a timer that resets."""
        timer = action_server.status_timer
        timer.shutdown()
        action_server.status_timer = rospy.Timer(timer._period, action_server.publish_status_async, reset=True)

    # --- inputs ----------------------------------------------------------------------------------------

    def _on_costmap(self, msg: OccupancyGrid) -> None:
        """The latest costmap, with its geometry (a costmap node started with another ~width or
        ~resolution); one the planner cannot use (not square, an odd size) is dropped."""
        grid = costgrid_from_msg(msg)
        with self.lock:
            self.navigator.planner.prepare(grid)
            if self.grid is None or (self.grid.shape, self.grid.resolution) != (grid.shape, grid.resolution):
                rospy.loginfo("move_base: costmap geometry %dx%d at %.3f m", grid.shape[1], grid.shape[0],
                              grid.resolution)
            self.grid, self.costmap_time = grid, rospy.Time.now()

    def _on_global_costmap(self, msg: OccupancyGrid) -> None:
        grid = costgrid_from_msg(msg)
        with self.lock:
            self.navigator.planner.prepare(grid)
            self.global_grid = grid

    @property
    def planning_grid(self) -> CostGrid | None:
        """What the planner plans on: the global costmap once there is one, else the local window."""
        return self.global_grid if self.global_grid is not None else self.grid

    def _clear_costmaps(self, distance: float) -> None:
        """A reset recovery: the costmap node clears beyond ``distance``."""
        try:
            self.clear_beyond(keep_distance=distance)
        except (rospy.ServiceException, rospy.ROSException) as exc:
            rospy.logwarn("move_base: cannot clear the costmaps beyond %.2f m: %s", distance, exc)

    def _on_odom(self, msg: Odometry) -> None:
        with self.lock:
            self.odom = pose_xyyaw(msg.pose.pose)
            self.velocity = (msg.twist.twist.linear.x, msg.twist.twist.angular.z)
            self.odom_time = rospy.Time.now()

    def _on_tracks(self, msg: TrackedObstacles) -> None:
        """The tracker's obstacles: the moving ones are given way to (in the odom frame only)."""
        movers = moving_obstacles_from_msg(msg, self.frame)
        with self.lock:
            self.navigator.observe_moving_obstacles(movers)
        if self.control_on_tracks:
            self._control_on_tracks(msg.header.stamp)

    def _on_time_jump(self, before: rospy.Time, after: rospy.Time) -> None:
        """Like move_base on a backward jump: the goal is given up, the inputs from before are
        forgotten (their stamps lie in the future now), the robot stops."""
        with self.lock:
            self.odom, self.costmap_time, self.odom_time, self.global_grid = None, None, None, None
            self.navigator.observe_moving_obstacles(None)
        self.tf_buffer.clear()
        self._abort(f"ROS time moved backwards from {before.to_sec():.3f} to {after.to_sec():.3f} s; "
                    f"goal given up, inputs reset")

    def _abort(self, reason: str) -> None:
        """Stop and end the active goal ABORTED. Not with the lock held: the action server calls
        _on_goal with its own lock held, and _on_goal takes ours."""
        with self.lock:
            self.navigator.cancel()
        self.cmd_pub.publish(Twist())
        if self.server.is_active():
            self.server.set_aborted(MoveBaseResult(), reason)
            rospy.logwarn("move_base: goal aborted: %s", reason)

    def _stale_input(self, now: rospy.Time) -> str | None:
        """Why the costmap or odometry cannot be trusted now (None: both fresh). A new goal gives
        each input its timeout to arrive, so a goal sent as the nodes start is not aborted."""
        for name, parameter, arrived, timeout in (
                ("costmap", "costmap_timeout", self.costmap_time, self.costmap_timeout),
                ("odometry", "odom_timeout", self.odom_time, self.odom_timeout)):
            since = self.goal_time if arrived is None or arrived < self.goal_time else arrived
            age = (now - since).to_sec()
            if age > timeout:
                what = "none received" if arrived is None else "none"
                return f"{name} stale: {what} for {age:.1f} s (~{parameter} {timeout:.1f} s)"
        return None

    def _on_simple_goal(self, msg: PoseStamped) -> None:
        # Like move_base: a simple goal becomes an action goal of our own server.
        self.simple_client.send_goal(MoveBaseGoal(target_pose=msg))

    def _frame_pose(self, target: str, source: str) -> tuple[float, float, float]:
        """The pose of frame ``source`` in frame ``target`` (the latest), one of them odom; a
        ValueError naming the other (the goal's) when tf cannot relate them."""
        try:
            t = self.tf_buffer.lookup_transform(target, source, rospy.Time(0), rospy.Duration(1.0))
        except tf2_ros.TransformException as exc:
            goal_frame = source if target == self.frame else target
            raise ValueError(f"goal frame '{goal_frame}' not connected to '{self.frame}': {exc}") from exc
        return transform_xyyaw(t.transform)

    def _goal_in_odom(self, target: PoseStamped) -> tuple[float, float, float]:
        """The checked goal in the odom frame. Raises ValueError with the reason to abort."""
        x, y, q = goal_pose(target)
        return compose(self._frame_pose(self.frame, target.header.frame_id), (x, y, quaternion_to_yaw(*q)))

    def _make_plan(self, request) -> GetPlanResponse:
        """nav_msgs/GetPlan as move_base answers it: a plan from ``start`` (the robot when its frame
        is empty) to ``goal`` on the planner's costmap, in the goal's frame; a goal in an obstacle
        moves to the nearest free cell within ``tolerance``; an empty plan when there is none."""
        with self.lock:
            grid, robot = self.planning_grid, self.odom
        if grid is None or (robot is None and not request.start.header.frame_id):
            raise ValueError("make_plan: no costmap or odometry yet")
        goal = self._goal_in_odom(request.goal)
        start = self._goal_in_odom(request.start) if request.start.header.frame_id else robot
        planner = self.plan_service_planner
        attempt = planner.plan(grid, start[:2], goal[:2])
        if attempt.failure == BLOCKED and request.tolerance > 0:
            col, row = planner.nearest_passable(grid, tuple(int(v) for v in grid.world_to_cell(goal[0], goal[1])))
            x, y = (float(v) for v in grid.cell_to_world(col, row))
            if math.hypot(x - goal[0], y - goal[1]) <= request.tolerance:
                goal = (x, y, goal[2])
                attempt = planner.plan(grid, start[:2], goal[:2])
        response = GetPlanResponse()
        frame = request.goal.header.frame_id
        response.plan.header.stamp, response.plan.header.frame_id = rospy.Time.now(), frame
        if attempt.plan is None:
            rospy.logwarn("move_base: make_plan found no plan (%s)", attempt.failure)
            return response
        points = attempt.plan.waypoints()
        if not attempt.beyond:
            points[-1] = goal[:2]
        to_frame = self._frame_pose(frame, self.frame)
        for i, (x, y) in enumerate(points):
            ahead = points[min(i + 1, len(points) - 1)] - points[max(i - 1, 0)] if len(points) > 1 else (0.0, 0.0)
            yaw = goal[2] if i == len(points) - 1 else math.atan2(ahead[1], ahead[0])
            pose = PoseStamped()
            pose.header = response.plan.header
            px, py, pyaw = compose(to_frame, (float(x), float(y), yaw))
            pose.pose.position.x, pose.pose.position.y = px, py
            pose.pose.orientation = quaternion_of(pyaw)
            response.plan.poses.append(pose)
        return response

    def _on_goal(self) -> None:
        goal = self.server.accept_new_goal()
        self.goal_frame = goal.target_pose.header.frame_id
        self.goal_time = rospy.Time.now()
        try:
            target = self._goal_in_odom(goal.target_pose)
            with self.lock:
                self.navigator.set_goal(*target, now=rospy.Time.now().to_sec())
                self._first_plan_due = True
                self._recoveries_logged = 0
        except ValueError as exc:
            text = f"invalid goal: {exc}" if isinstance(exc, InvalidMessage) else str(exc)
            self.guard.drop("move_base/goal", exc)
            self.server.set_aborted(MoveBaseResult(), text)
            self.cmd_pub.publish(Twist())
            return
        rospy.loginfo("move_base: new goal (%.2f, %.2f) in %s", goal.target_pose.pose.position.x,
                      goal.target_pose.pose.position.y, self.goal_frame)

    def _on_preempt(self) -> None:
        # A new goal preempts through _on_goal (the robot keeps moving); a bare cancel stops.
        if not self.server.is_new_goal_available():
            with self.lock:
                self.navigator.cancel()
            self.server.set_preempted(MoveBaseResult(), "cancelled")
            self.cmd_pub.publish(Twist())

    # --- loop ------------------------------------------------------------------------------------------

    def _publish_plan(self, stamp: rospy.Time) -> None:
        path = Path()
        path.header.stamp, path.header.frame_id = stamp, self.frame
        for x, y in self.navigator.path_xy:
            pose = PoseStamped()
            pose.header = path.header
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self.plan_pub.publish(path)

    def _feedback(self, stamp: rospy.Time, robot: tuple[float, float, float]) -> None:
        feedback = MoveBaseFeedback()
        feedback.base_position.header.stamp = stamp
        feedback.base_position.header.frame_id = self.frame
        try:
            t = self.tf_buffer.lookup_transform(self.goal_frame, self.frame, rospy.Time(0))
            robot = compose(transform_xyyaw(t.transform), robot)
            feedback.base_position.header.frame_id = self.goal_frame
        except tf2_ros.TransformException:
            pass
        feedback.base_position.pose.position.x, feedback.base_position.pose.position.y = robot[0], robot[1]
        feedback.base_position.pose.orientation = quaternion_of(robot[2])
        self.server.publish_feedback(feedback)

    def spin(self) -> None:
        """The control loop at ~controller_frequency (a guarded loop: it survives time jumps and
        any exception of one cycle)."""
        self.guard.loop(self.params.controller_frequency, self._control_on_timer, "control").join()

    def _control_on_timer(self, now: rospy.Time) -> None:
        """The timer's cycle; with ~control_on_tracks only when no tracks ran one for 1.5 periods."""
        period = 1.0 / self.params.controller_frequency
        with self.cycle_lock:
            # (``now`` was read before the lock: a tracks cycle may have run since, a tick later)
            if self.tracks_cycle is not None and -period < (now - self.tracks_cycle[1]).to_sec() < 1.5 * period:
                return
            self._cycle(now)

    def _control_on_tracks(self, stamp: rospy.Time) -> None:
        """A cycle on the tracks of the scan stamped ``stamp``, at most at ~controller_frequency of
        scan time (a faster laser does not make a faster controller)."""
        with self.cycle_lock:
            if self.tracks_cycle is not None and \
                    0.0 <= (stamp - self.tracks_cycle[0]).to_sec() < 0.9 / self.params.controller_frequency:
                return
            now = self.guard.check_time()
            self.tracks_cycle = (stamp, now)
            self._cycle(now)

    def _replan(self, now: rospy.Time, robot: tuple[float, float, float]) -> None:
        self.navigator.replan(now.to_sec(), robot, self.planning_grid)
        self._publish_plan(now)

    def _cycle(self, now: rospy.Time) -> None:
        self._cycles += 1
        if not self.server.is_active():
            return
        with self.lock:
            stale = self._stale_input(now)
            waiting = self.odom is None or self.costmap_time is None
        if stale is not None:
            self._abort(f"{stale}: stopped for safety")
            return
        if waiting:
            return
        with self.lock:
            robot, velocity = self.odom, self.velocity
            first_plan, self._first_plan_due = self._first_plan_due, False
            if first_plan:
                self._replan(now, robot)
            command = self.navigator.control(now.to_sec(), robot, velocity, self.grid)
        # The command before the cycle's replan: a plan on the global costmap takes tens of
        # milliseconds, which the command would otherwise wait (the next cycle follows the new plan).
        self.cmd_pub.publish(Twist(linear=type(Twist().linear)(x=command[0]),
                                   angular=type(Twist().angular)(z=command[1])))
        with self.lock:
            if not first_plan and (self._cycles % self._plan_every == 0 or self.navigator.plan is None):
                self._replan(now, robot)
            status, reason = self.navigator.status, self.navigator.reason
            for _, name, failure in self.navigator.recovery_log[self._recoveries_logged:]:
                rospy.logwarn("move_base: %s: recovery behaviour %s", failure, name)
            self._recoveries_logged = len(self.navigator.recovery_log)
        if status is NavStatus.SUCCEEDED:
            self.server.set_succeeded(MoveBaseResult(), reason)
        elif status is NavStatus.ABORTED:
            self.cmd_pub.publish(Twist())
            self.server.set_aborted(MoveBaseResult(), reason)
            rospy.logwarn("move_base: goal aborted: %s", reason)
        else:
            self._feedback(now, robot)


def main() -> None:
    rospy.init_node("move_base")
    try:
        node = MoveBaseNode()
    except ValueError as exc:
        rospy.logfatal(f"move_base: {exc}")
        raise SystemExit(1) from exc
    node.spin()
