"""The simulator's pacing against a fake wall clock: rate x wall time when the machine keeps up,
small delays caught up, and after a stall no burst of sim time (it goes on from then)."""

from __future__ import annotations

import pytest

from sinav_sim.pacing import MAX_LAG_S, Pacer


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _run(pacer: Pacer, clock: FakeClock, ticks: int, cost: float = 0.0) -> list[float]:
    """Simulate ``ticks`` ticks of ``cost`` wall seconds each, sleeping as the pacer says."""
    waits = []
    for _ in range(ticks):
        clock.now += cost
        wait = pacer.tick()
        waits.append(wait)
        clock.now += wait
    return waits


def test_a_machine_that_keeps_up_runs_at_the_rate():
    clock = FakeClock()
    pacer = Pacer(0.02, 4.0, clock)
    start = clock.now
    _run(pacer, clock, 400, cost=0.001)
    assert clock.now - start == pytest.approx(400 * 0.02 / 4.0)       # 8 sim-s in 2 wall-s


def test_a_small_delay_is_caught_up():
    clock = FakeClock()
    pacer = Pacer(0.02, 4.0, clock)
    start = clock.now
    _run(pacer, clock, 10)
    clock.now += 0.8 * MAX_LAG_S                                         # descheduled briefly
    _run(pacer, clock, 90)
    assert clock.now - start == pytest.approx(100 * 0.005)


def test_after_a_stall_sim_time_goes_on_from_then_without_a_burst():
    clock = FakeClock()
    pacer = Pacer(0.02, 4.0, clock)
    _run(pacer, clock, 10)
    clock.now += 0.5                                                     # the machine was busy for 0.5 s
    waits = _run(pacer, clock, 40)
    assert waits[0] == 0.0 and all(w == pytest.approx(0.005) for w in waits[1:])   # 4x again at once
    assert waits.count(0.0) == 1


def test_rate_zero_never_waits():
    clock = FakeClock()
    assert _run(Pacer(0.02, 0.0, clock), clock, 5) == [0.0] * 5
