"""The soak (sinav_core.soak): every malformed input is rejected with a typed error, and a
quarter of a simulated hour shows no memory growth and no error behind the typed ones."""

from __future__ import annotations

import json

import pytest

from sinav_core.params import ParamsError, from_mapping
from sinav_core.preprocessing import ClusterParams
from sinav_core.soak import BAD_INPUTS, SoakConfig, _Soaked, run_soak, write_soak
from sinav_core.stack import NavStack
from sinav_core.tracking import Tracker
from sinav_sim.simulator import Simulator


@pytest.mark.parametrize("kind", sorted(BAD_INPUTS))
def test_each_bad_input_is_rejected_with_a_value_error(kind):
    sim = Simulator("dynamic_1", seed=0)
    sim.reset(seed=1)
    soaked = _Soaked(NavStack(sim), Tracker(), ClusterParams())
    with pytest.raises(ValueError):
        BAD_INPUTS[kind](soaked)


@pytest.mark.parametrize("values", [{"hours": 0}, {"worlds": []}, {"bad_input_every": 0}, {"window_minutes": -1},
                                    {"warmup_fraction": 1.0}])
def test_a_config_out_of_range_is_a_params_error(values):
    with pytest.raises(ParamsError):
        from_mapping(SoakConfig, values, "test")


def test_the_same_seed_gives_the_same_soak():
    config = SoakConfig(hours=0.004, window_minutes=0.1, worlds=("dynamic_2",), seed=3)
    first, second = run_soak(config, progress=False), run_soak(config, progress=False)
    keys = ("episodes", "goals_reached", "episodes_with_contact", "bad_inputs")
    assert [first.summary[k] for k in keys] == [second.summary[k] for k in keys]
    assert first.summary["episodes"] >= 1


@pytest.mark.slow
def test_a_quarter_hour_soak_keeps_memory_flat_and_rejects_every_bad_input(tmp_path):
    result = run_soak(SoakConfig(hours=0.25, window_minutes=1.5, seed=0), progress=False)
    summary = result.summary
    print(json.dumps(summary))
    assert summary["unexpected_errors"] == {} and summary["bad_inputs_accepted"] == {}
    assert summary["bad_inputs"] >= 10 * len(BAD_INPUTS)
    assert summary["episodes"] >= 30 and summary["goals_reached"] >= summary["episodes"] // 3
    assert summary["windows"] == 10
    assert summary["rss_growth_pct"] < 5.0, result.rows
    files = write_soak(result, tmp_path)
    assert json.loads((tmp_path / "soak.json").read_text())["episodes"] == summary["episodes"]
    assert len((tmp_path / "soak.csv").read_text().splitlines()) == 1 + len(result.rows)
    assert (tmp_path / "soak.png").read_bytes()[:4] == b"\x89PNG" and set(files) == {"csv", "json", "plot"}
