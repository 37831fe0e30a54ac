"""The navigator's parameters (move_base's, base_local_planner's and navfn's, by their ROS names
where one exists), shared by the navigator and the local controller."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sinav_sim.robot import RobotParams

__all__ = ["LOCAL_NAV", "NAV_PROFILES", "NavParams", "SUBGOAL_NAV"]


@dataclass(frozen=True)
class NavParams:
    controller_frequency: float = 10.0   # [Hz]
    planner_frequency: float = 5.0       # [Hz]
    xy_goal_tolerance: float = 0.1       # [m]
    yaw_goal_tolerance: float = 0.2      # [rad]; >= pi ignores the goal orientation
    max_vel_x: float = 0.6               # [m/s]
    min_vel_x: float = 0.0               # [m/s] (no reversing by default)
    escape_vel_x: float = 0.15           # [m/s] speed limit while inside the inscribed radius
    creep_after: float = 2.0             # [s] standing still before creeping through inscribed cost
    max_vel_theta: float = 1.5           # [rad/s]
    acc_lim_x: float = 1.0               # [m/s^2] (TIAGo's limit)
    acc_lim_theta: float = 2.09          # [rad/s^2]
    sim_time: float = 1.5                # rollout horizon [s]
    sim_step: float = 0.1                # rollout resolution [s]
    vx_samples: int = 7
    vth_samples: int = 15
    lookahead: float = 0.3               # [m]
    lookahead_to_goal: bool = True       # each rollout's look-ahead point stops at the goal (false: the robot's distance bounds it)
    rotate_to_plan_angle: float = 1.2    # [rad] turn in place first when the plan is further off the heading
    direct_range: float = 0.45           # [m] go-to-point control for goals this close with a free line (0: off)
    direct_turn_angle: float = 0.35      # [rad] go-to-point: turn in place first beyond this heading error
    direct_min_vel: float = 0.1          # [m/s] go-to-point: slowest approach speed
    occdist_scale: float = 0.1           # weight of the highest cost met [m per 252 cost]
    cost_factor: float = 3.0             # planner: how much cost lengthens an edge
    planner_downsample: int = 2          # plan on cells this many costmap cells wide (max-pooled costs)
    approach_gain: float = 2.5           # speed limit near the goal: v <= gain x distance
    planner_patience: float = 2.0        # [s] without a path before aborting
    goal_blocked_patience: float = 3.0   # [s] with the goal inside inscribed/lethal cost before aborting
    progress_timeout: float = 8.0        # [s] without 5 cm of progress (along the plan) before aborting
    route_change: float = 0.3            # [m] a plan this much longer than the best so far restarts the progress clock
    goal_timeout: float = 0.0            # [s] per goal, 0 = none
    window_margin: float = 0.15          # goals beyond the window are pulled this far inside [m]
    global_planning: bool = True         # plan on the global costmap (false: on the local window only)
    recovery_behavior_enabled: bool = True   # recovery behaviours before aborting (planner.recovery)
    clearing_rotation_allowed: bool = True   # ... including the in-place rotations
    conservative_reset_dist: float = 3.0     # [m] conservative_reset keeps the obstacles this close
    aggressive_reset_dist: float = 1.1       # [m] aggressive_reset keeps these (move_base: 4 x circumscribed radius)
    robot_radius: float = RobotParams.radius  # [m] the round footprint
    moving_obstacles: bool = True            # give way to tracked moving obstacles (planner.moving)
    moving_obstacle_horizon: float = 3.0     # [s] how far ahead moving obstacles are predicted
    moving_obstacle_clearance: float = 0.15  # [m] room kept between the footprint and a predicted obstacle
    evade_vel_x: float = RobotParams.v_min   # [m/s] the slowest (reversing) speed when getting out of the way


#: Navigator settings for the DDPG agent's subgoals 2..35 cm away (fast-mode training environment
#: and ``move_base`` with ``~profile subgoal`` in live runs): a tolerance below the smallest offset
#: (the lower bound exists so that the robot always moves), go-to-point control when the line is
#: free with a brisk approach (speed 2.5 x distance, at least 0.1 m/s: LOCAL_NAV's 1.2 x / 0.05 m/s
#: creep made the last centimetres of each subgoal take most of its time), orientation ignored,
#: quick give-up (3 s without progress, shorter than the environment's step time limit) without
#: recovery behaviours, planning on the local window alone (a subgoal lies inside it), no giving
#: way to tracked moving obstacles (the agent's own policy decides where to go).
SUBGOAL_NAV = NavParams(xy_goal_tolerance=0.02, yaw_goal_tolerance=math.pi, progress_timeout=3.0, direct_range=0.45,
                        max_vel_theta=2.0, approach_gain=2.5, direct_min_vel=0.1,
                        goal_blocked_patience=0.5, planner_patience=1.0, global_planning=False,
                        recovery_behavior_enabled=False, lookahead_to_goal=False, moving_obstacles=False)

#: Navigator settings for goals inside the local window that a new one soon replaces (the
#: shared-intelligence subgoals, 5 per second) and for the evaluation's planner baseline: planned
#: on the local window alone, without recovery behaviours (which would turn the robot in place while
#: the user steers), the look-ahead bounded by the robot's distance to the goal, no giving way to
#: tracked moving obstacles, and the controller's slow approach (1.2 x distance, no go-to-point)
#: the default navigation had before it took SUBGOAL_NAV's (docs/design.md, "Navigation"). These and
#: SUBGOAL_NAV's are the settings the published experiment, evaluation and training results were
#: made with (docs/shared_intelligence.md, docs/evaluation.md, docs/training.md).
LOCAL_NAV = NavParams(global_planning=False, recovery_behavior_enabled=False, lookahead_to_goal=False,
                      moving_obstacles=False, direct_range=0.0, approach_gain=1.2, direct_min_vel=0.05)

#: The named settings ``move_base``'s ``~profile`` selects (its other ~parameters override them).
NAV_PROFILES = {"default": NavParams(), "local": LOCAL_NAV, "subgoal": SUBGOAL_NAV}
