"""The shared-intelligence parameters, each with its value's reason (docs/shared_intelligence.md).

One typed set serves the fast-mode experiment, the ROS node (``~`` parameters of the same names)
and the experiment's YAML file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sinav_core.params import param

__all__ = ["SIParams", "UserParams"]


@dataclass(frozen=True)
class SIParams:
    obstacle_lambda: float = param(3.0, "lambda of the obstacle policy 1 - exp(-lambda d_o) [1/m]: 0.78 at 0.5 m "
                                        "from an obstacle, 0.95 at 1 m")
    safety_radius: float = param(0.4, "s_r of the obstacle policy [m]: cells closer to an obstacle score 0, and "
                                      "subgoals must be reachable through cells farther than this (the robot's "
                                      "0.27 m radius plus a margin: the SI never aims into gaps it barely fits)")
    d_min: float = param(0.8, "nearest subgoal distance [m] (the distance policy's peak): about 1.3 s of "
                              "driving at the planner's 0.6 m/s")
    d_max: float = param(1.8, "farthest subgoal distance [m]: inside the 2 m half-width of the local window")
    sigma_direction: float = param(0.6, "sigma_d of the direction policy [rad] (34 deg): keeps the heading "
                                        "smooth but lets obstacles turn the robot")
    user_distance: float = param(1.5, "d_u: distance of the user's intent point u_i from the robot [m]")
    user_angle: float = param(math.radians(45.0), "rotation of u_i from the heading for LEFT / RIGHT [rad]")
    sigma_user: float = param(0.6, "sigma_u of the user policy's Gaussian around u_i [m]")
    command_lifetime: float = param(4.0, "seconds a LEFT / RIGHT command keeps its influence (about one "
                                         "45 deg turn and 2 m of driving)")
    sigma_rl: float = param(0.5, "sigma of the RL policy's Gaussian around its attractor [m]")
    rl_reach: float = param(1.2, "the RL attractor sits this far [m] along the action's direction (the action as "
                                 "a direction vote); 0: at robot + action as in the thesis")
    rl_intent_memory: bool = param(True, "the RL goal keeps following the last command's direction after the "
                                         "command aged out (until the next one); the user grid still ages out")
    decision_rate: float = param(5.0, "decisions per second [Hz] (the costmap's update rate)")
    subgoal_min_change: float = param(0.3, "a new subgoal is sent only when it moved at least this far [m] "
                                           "or the previous one ended")
    moving_horizon: float = param(0.0, "the obstacle policy also scores 0 near where tracked moving obstacles will "
                                       "be over this many seconds (their constant-velocity predictions every "
                                       "0.25 s; 2 s covers the ~1.3 s to a subgoal at d_min): 0 = the costmap "
                                       "alone, as in the thesis")
    reachable_only: bool = param(True, "score 0 for cells not connected to the robot through cells farther than "
                                       "safety_radius from obstacles (a subgoal behind a wall or a narrow gap would "
                                       "make the planner give up)")

    def __post_init__(self) -> None:
        positive = ("obstacle_lambda", "sigma_direction", "user_distance", "sigma_user", "command_lifetime",
                    "sigma_rl", "decision_rate")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"parameter '{name}' must be > 0, got {value}")
        if not 0 <= self.d_min < self.d_max:
            raise ValueError(f"parameters 'd_min' and 'd_max' need 0 <= d_min < d_max, got {self.d_min}, {self.d_max}")
        if self.safety_radius < 0 or self.subgoal_min_change < 0 or not 0 <= self.moving_horizon <= 10:
            raise ValueError("parameters 'safety_radius' and 'subgoal_min_change' must be >= 0, "
                             f"'moving_horizon' in [0, 10] s (got {self.moving_horizon})")


@dataclass(frozen=True)
class UserParams:
    """The simulated user: a person (or a BMI decoder) who watches the robot and knows the targets."""

    accuracy: float = param(1.0, "p: probability that a command has the intended side (a wrong-side command "
                                 "with 1 - p)")
    miss_probability: float = param(0.05, "probability that an intended command is lost (nothing is sent), "
                                          "as a BMI decoder misses one")
    bearing_threshold: float = param(math.radians(30.0), "the user reacts when the target's bearing is this far "
                                                         "off the robot's heading [rad]")
    reaction_delay: float = param(0.5, "seconds the bearing error must persist before the user reacts")
    min_interval: float = param(2.0, "seconds between two commands (a 45 deg turn takes about one second)")
    target_radius: float = param(0.5, "a target counts as reached within this distance [m]")
    rate: float = param(10.0, "how often the user looks at the robot [Hz]")

    def __post_init__(self) -> None:
        for name in ("accuracy", "miss_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"parameter '{name}' must be in [0, 1], got {getattr(self, name)}")
        for name in ("bearing_threshold", "target_radius", "rate"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter '{name}' must be > 0, got {getattr(self, name)}")
        if self.reaction_delay < 0 or self.min_interval < 0:
            raise ValueError("parameters 'reaction_delay' and 'min_interval' must be >= 0")
