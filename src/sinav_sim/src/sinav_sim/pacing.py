"""Pacing a simulation against the wall clock at a real-time factor, without bursts."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["MAX_LAG_S", "Pacer"]

#: [s of wall time] how far the simulation may fall behind its rate and still catch up; beyond it
#: sim time goes on from now, so it never runs faster than the rate for longer than this.
MAX_LAG_S = 0.05


class Pacer:
    """Keeps ``dt`` of simulated time per tick at ``rate`` times the wall clock (``rate`` 0: as
    fast as possible). A busy machine slows the simulation down: once it is more than MAX_LAG_S
    behind it goes on from now, as Gazebo does, instead of bursting through the lost time faster
    than the nodes downstream can follow (their inputs would look stale in sim time)."""

    def __init__(self, dt: float, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.dt, self.rate, self.clock = dt, rate, clock
        self.start, self.ticks = clock(), 0

    def tick(self) -> float:
        """One more tick was simulated: the wall seconds to wait before the next (0: go on now)."""
        if self.rate <= 0:
            return 0.0
        self.ticks += 1
        ahead = self.start + self.ticks * self.dt / self.rate - self.clock()
        if ahead < -MAX_LAG_S:
            self.start, self.ticks = self.clock(), 0
        return max(ahead, 0.0)
