"""The evaluation metrics on hand-made trials."""

from __future__ import annotations

import numpy as np
import pytest

from sinav_core.evaluation import TrialRecord, paired, sign_test, weighted_summary, wilson_interval, world_metrics


def trial(world="static_1", reached=True, collided=False, feasible=True, duration=10.0, path=((0, 0), (3, 4)),
          clearance=(0.5, 0.3)):
    return TrialRecord(world, 0, (3.0, 4.0), feasible, reached, collided, duration, np.array(path, dtype=float),
                       np.array(clearance, dtype=float))


def test_metrics_of_hand_made_trials():
    records = [trial(), trial(reached=False, collided=True, duration=30.0, path=((0, 0), (1, 0), (1, 1))),
               trial(reached=False, feasible=False, path=((0, 0),), clearance=(1.0,))]
    m = world_metrics(records)
    assert m.trials == 3
    assert m.ga == pytest.approx(100 / 3)
    assert m.ga_feasible == pytest.approx(50.0)
    assert m.sa == pytest.approx(200 / 3)
    assert m.apl == pytest.approx((5.0 + 2.0 + 0.0) / 3)
    assert m.md == pytest.approx((0.4 + 0.4 + 1.0) / 3)
    assert m.at == pytest.approx(10.0)           # only trials that reached their goal
    assert m.infeasible_goals == 1
    assert (m.sa_ci95_low, m.sa_ci95_high) == pytest.approx(tuple(100 * b for b in wilson_interval(2, 3)))
    assert m.ga_ci95_low < m.ga < m.ga_ci95_high


def test_no_goal_reached_has_no_time():
    assert world_metrics([trial(reached=False)]).at is None


def test_weighted_summary_weights_dynamic_worlds():
    static = world_metrics([trial(world="static_1")])                       # GA 100
    dynamic = world_metrics([trial(world="dynamic_1", reached=False)])      # GA 0, AT None
    summary = weighted_summary([static, dynamic], dynamic=("dynamic_1",))
    assert summary["ga"] == pytest.approx(100 * 1 / 2.5)
    assert summary["at"] == pytest.approx(10.0)                             # only the static world has one
    assert summary["sa"] == pytest.approx(100.0)


def test_mixed_worlds_are_rejected():
    with pytest.raises(ValueError, match="one world"):
        world_metrics([trial(world="a"), trial(world="b")])


def test_a_rates_interval_is_wilsons():
    assert wilson_interval(0, 20) == pytest.approx((0.0, 1.96 ** 2 / (20 + 1.96 ** 2)))     # not empty at 0
    low, high = wilson_interval(59, 60)
    assert (round(low, 3), round(high, 3)) == (0.911, 0.997)
    assert wilson_interval(9, 60) == pytest.approx(tuple(1 - b for b in reversed(wilson_interval(51, 60))))
    assert wilson_interval(30, 60, z=2.576)[0] < wilson_interval(30, 60)[0]                 # 99 % is wider
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(3, 2)


def test_two_agents_on_the_same_trials_are_compared_trial_by_trial():
    first = [trial(), trial(reached=False), trial(collided=True, reached=False)]
    second = [trial(reached=False, collided=True), trial(), trial()]
    first = [TrialRecord(**{**r.__dict__, "trial": i}) for i, r in enumerate(first)]
    second = [TrialRecord(**{**r.__dict__, "trial": i}) for i, r in enumerate(second)]
    result = paired(first, second)
    assert (result["ga"]["better"], result["ga"]["worse"]) == ([1, 2], [0])
    assert (result["sa"]["better"], result["sa"]["worse"]) == ([2], [0])
    assert result["ga"]["p_value"] == pytest.approx(sign_test(2, 1)) == 1.0
    assert sign_test(0, 5) == pytest.approx(2 / 32) and sign_test(0, 0) == 1.0
    with pytest.raises(ValueError, match="same trials"):
        paired(first, second[:2])
