"""A simulated user: knows the target list, watches the robot, and commands LEFT / RIGHT like a
person with a keyboard or a BMI decoder would (noisy, late, and not too often).

Rule: when the bearing of the current target differs from the robot's heading by more than
``bearing_threshold`` for ``reaction_delay`` seconds, and ``min_interval`` has passed since the last
command, the user commands towards the target (LEFT for a target to the left). The interface then
loses the command with ``miss_probability`` (nothing is sent) or delivers the other side with
probability 1 - ``accuracy``. Every decision draws from the user's own seeded generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sinav_core.si.params import UserParams
from sinav_core.si.system import Command
from sinav_sim.se2 import wrap_angle

__all__ = ["SimulatedUser"]


class SimulatedUser:
    def __init__(self, targets: Sequence[tuple[float, float]], params: UserParams | None = None,
                 seed: int = 0) -> None:
        if not targets:
            raise ValueError("the simulated user needs at least one target")
        self.targets = [tuple(map(float, t)) for t in targets]
        self.params = params or UserParams()
        self.rng = np.random.default_rng(seed)
        self.index = 0
        self.inputs = 0            # commands the user meant to give (delivered, wrong or lost)
        self.delivered = 0
        self._error_since: float | None = None
        self._last_command = -math.inf

    @property
    def target(self) -> tuple[float, float] | None:
        return self.targets[self.index] if self.index < len(self.targets) else None

    @property
    def done(self) -> bool:
        return self.index >= len(self.targets)

    def reached(self, pose: Sequence[float]) -> bool:
        target = self.target
        return target is not None and math.hypot(target[0] - pose[0], target[1] - pose[1]) <= self.params.target_radius

    def next_target(self) -> None:
        self.index += 1
        self._error_since = None

    def restart_clock(self) -> None:
        """Forget the times of the reaction delay and of the last command (time jumped back: they
        lie in the future now and would silence the user); the targets visited stay visited."""
        self._error_since = None
        self._last_command = -math.inf

    def bearing_error(self, pose: Sequence[float]) -> float:
        """Angle from the robot's heading to the current target, in [-pi, pi) (> 0: target to the left)."""
        target = self.target
        return wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2])

    def observe(self, pose: Sequence[float], now: float) -> Command:
        """Look at the robot (ground-truth pose in the targets' frame) at time ``now``; the command
        sent, or NONE."""
        p = self.params
        if self.done:
            return Command.NONE
        error = self.bearing_error(pose)
        if abs(error) <= p.bearing_threshold:
            self._error_since = None
            return Command.NONE
        if self._error_since is None:
            self._error_since = now
        if now - self._error_since < p.reaction_delay or now - self._last_command < p.min_interval:
            return Command.NONE
        self._last_command = now
        self._error_since = None
        self.inputs += 1
        missed, wrong = self.rng.random() < p.miss_probability, self.rng.random() >= p.accuracy
        if missed:
            return Command.NONE
        self.delivered += 1
        intended = Command.LEFT if error > 0 else Command.RIGHT
        if wrong:
            return Command.RIGHT if intended is Command.LEFT else Command.LEFT
        return intended
