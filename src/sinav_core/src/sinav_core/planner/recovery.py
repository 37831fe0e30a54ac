"""move_base's recovery behaviours, in move_base's order.

When the navigator fails — no path for ``planner_patience``, the goal inside an obstacle for
``goal_blocked_patience``, no progress for ``progress_timeout`` — it does not abort at once but runs
the next recovery behaviour and tries again; only when the failure comes back after the last one
does it abort (move_base's default list, ``recovery_behaviors`` unset):

1. ``conservative_reset``: clear the costmaps' obstacles farther than ``conservative_reset_dist``
   (3 m) from the robot (outside the square of that half-width: clear_costmap_recovery's rule);
2. ``rotate_recovery``: one full turn in place, so the sensors look all round (when
   ``clearing_rotation_allowed``);
3. ``aggressive_reset``: the same clearing beyond ``aggressive_reset_dist`` (1.1 m: move_base's
   4 x the circumscribed radius);
4. ``rotate_recovery`` again (when ``clearing_rotation_allowed``);

then ABORTED, the reason naming the behaviours tried. ``recovery_behavior_enabled: false`` aborts at
the first failure. The sequence runs once per goal, so every goal ends within a bounded time of
failing (move_base starts it over after a valid control command, which lets a robot that explores
unknown space towards an unreachable goal go on for ever). Cleared cells become unknown
(costmap_2d with ``track_unknown_space``) and are rebuilt from the sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sinav_core.planner.local_controller import rotate_in_place
from sinav_core.planner.params import NavParams
from sinav_sim.se2 import wrap_angle

__all__ = ["AGGRESSIVE_RESET", "CONSERVATIVE_RESET", "ROTATE_RECOVERY", "InPlaceRotation", "Recovery",
           "recovery_behaviours"]

CONSERVATIVE_RESET = "conservative_reset"
ROTATE_RECOVERY = "rotate_recovery"
AGGRESSIVE_RESET = "aggressive_reset"

#: [rad] a turn this close to the full circle counts as done (the P-controlled turn slows to stop).
ROTATION_TOLERANCE = 0.1
#: A rotation that takes this many times its nominal duration (2 pi / max_vel_theta) gives up:
#: something holds the robot.
ROTATION_TIME_FACTOR = 3.0


@dataclass(frozen=True)
class Recovery:
    name: str
    reset_distance: float = 0.0   # [m] resets: obstacles outside the square of this half-width are cleared


def recovery_behaviours(params: NavParams) -> tuple[Recovery, ...]:
    """The behaviours to try, in move_base's order, for ``params`` (empty when disabled)."""
    if not params.recovery_behavior_enabled:
        return ()
    rotate = (Recovery(ROTATE_RECOVERY),) if params.clearing_rotation_allowed else ()
    return (Recovery(CONSERVATIVE_RESET, params.conservative_reset_dist), *rotate,
            Recovery(AGGRESSIVE_RESET, params.aggressive_reset_dist), *rotate)


class InPlaceRotation:
    """rotate_recovery: one full turn (counter-clockwise) in place within the acceleration limits,
    counted from the headings it is shown. A round footprint sweeps no new cells turning in place,
    so no collision check is needed."""

    def __init__(self, params: NavParams, yaw: float, now: float) -> None:
        self.params, self.last_yaw, self.start = params, yaw, now
        self.turned = 0.0

    def command(self, now: float, robot: tuple[float, float, float],
                velocity: tuple[float, float]) -> tuple[float, float] | None:
        """The velocity command, or None once the turn is complete (or has taken too long)."""
        self.turned += wrap_angle(robot[2] - self.last_yaw)
        self.last_yaw = robot[2]
        remaining = 2 * math.pi - self.turned
        limit = ROTATION_TIME_FACTOR * 2 * math.pi / self.params.max_vel_theta
        if remaining <= ROTATION_TOLERANCE or now - self.start > limit:
            return None
        return rotate_in_place(self.params, remaining, velocity)
