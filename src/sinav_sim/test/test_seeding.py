"""The derived seed streams are deterministic, keep their shipped values and do not overlap."""

from __future__ import annotations

from sinav_sim.seeding import (BENCHMARK_WORLDS, benchmark_world_index, episode_seed, far_trip_seed, held_out_seed, nav_benchmark_seed, pilot_map_seed,
                               selection_seed, trial_seed)

WORLDS = ("office", "static_1", "static_2", "static_3", "dynamic_1", "dynamic_2")


def test_streams_keep_the_values_shipped_results_were_made_with():
    assert episode_seed(1, 7) == 1_000_010
    assert selection_seed(3) == 2**30 + 3
    assert held_out_seed(0, 5) == 2**30 + 100_008
    assert trial_seed(0, "office", 2) == sum(map(ord, "office")) * 7919 + 2
    assert nav_benchmark_seed(1, "static_3", 3) == 102_003
    assert pilot_map_seed(0, 5, 2) == 52


def test_streams_are_deterministic_and_distinct():
    for stream in (lambda: [episode_seed(s, e) for s in range(3) for e in range(2000)],
                   lambda: [held_out_seed(s, e) for s in range(3) for e in range(2000)],
                   lambda: [trial_seed(s, w, t) for s in range(3) for w in WORLDS for t in range(100)],
                   lambda: [nav_benchmark_seed(s, w, t) for s in range(3) for w in WORLDS for t in range(100)],
                   lambda: [pilot_map_seed(s, w, k) for s in range(3) for w in range(6) for k in range(3)],
                   lambda: [far_trip_seed(s, w, t) for s in range(3) for w in WORLDS for t in range(100)]):
        seeds = stream()
        assert seeds == stream()
        assert len(set(seeds)) == len(seeds)
        assert all(0 <= seed < 2**31 for seed in seeds)


def test_training_selection_and_held_out_episodes_never_share_a_seed():
    training = {episode_seed(s, e) for s in range(10) for e in range(5000)}
    selection = {selection_seed(e) for e in range(1000)}
    held_out = {held_out_seed(s, e) for s in range(10) for e in range(1000)}
    assert not training & selection and not training & held_out and not selection & held_out


def test_a_benchmark_worlds_seeds_depend_on_its_name_alone():
    """``--worlds dynamic_2`` runs the trials a full run gives dynamic_2, not those of its first world."""
    assert [benchmark_world_index(w) for w in BENCHMARK_WORLDS] == [0, 1, 2, 3, 4]
    others = [benchmark_world_index(w) for w in ("office", "office_dynamic", "lobby", "si_experiment")]
    assert all(len(BENCHMARK_WORLDS) <= i < 100 for i in others)
    assert nav_benchmark_seed(0, "dynamic_2", 7) == 4007 and far_trip_seed(0, "office", 1) != far_trip_seed(0, "static_1", 1)
