"""A tiny end-to-end evaluation: well-formed tables, same results with 1 and 2 workers, resume."""

from __future__ import annotations

import json

from sinav_core.evaluation.report import write_report
from sinav_core.evaluation.runner import AgentSpec, TrialSpec, run_trials

AGENTS = [AgentSpec("planner", "planner"), AgentSpec("random", "random")]


def specs(trials=2):
    return [TrialSpec(a, "static_1", t, seed=3, max_actions=4) for a in AGENTS for t in range(trials)]


def test_tables_and_worker_independence(tmp_path):
    one = run_trials(specs(), tmp_path / "one" / "trials.jsonl", workers=1, progress=False)
    two = run_trials(specs(), tmp_path / "two" / "trials.jsonl", workers=2, progress=False)
    for agent in one:
        for (wa, a), (wb, b) in zip(one[agent], two[agent]):
            assert (wa, a.trial, a.goal, a.reached, a.collided, a.duration) == (wb, b.trial, b.goal, b.reached,
                                                                                b.collided, b.duration)
            assert (a.trajectory == b.trajectory).all()
    result = write_report(one, ["static_1"], (), tmp_path / "one", pictures=True)
    table = (tmp_path / "one" / "evaluation.md").read_text()
    assert "| planner |" in table and "| random |" in table and "Weighted summary" in table
    assert "GA / SA 95 % interval |" in table
    # the two agents trial by trial: the planner's goals that random missed count for the planner
    ga = result["paired"]["planner vs random"]["static_1"]["ga"]
    planner, random = ([r.reached for _, r in one[agent]] for agent in ("planner", "random"))
    assert ga["worse"] == [i for i, (p, q) in enumerate(zip(planner, random)) if p and not q]
    assert "| planner vs random | static_1 |" in table
    assert set(result["summary"]) == {"planner", "random"}
    assert 0 <= result["summary"]["planner"]["sa"] <= 100
    assert (tmp_path / "one" / "trajectories_static_1_planner.png").read_bytes().startswith(b"\x89PNG")
    assert json.loads((tmp_path / "one" / "evaluation.json").read_text())["worlds"]["random"]["static_1"]["trials"] == 2


def test_resume_skips_finished_trials(tmp_path):
    results = tmp_path / "trials.jsonl"
    run_trials(specs(1), results, progress=False)
    assert len(results.read_text().splitlines()) == 2
    again = run_trials(specs(2), results, progress=False)
    assert len(results.read_text().splitlines()) == 4        # only the 2 new trials were run
    assert [r.trial for _, r in again["planner"]] == [0, 1]


def test_cli_evaluates_the_shipped_policy_next_to_a_baseline(tmp_path, capsys):
    from sinav_core.cli import main
    from sinav_core.ddpg.policy import SHIPPED_POLICY

    out = tmp_path / "eval"
    assert main(["eval", "--checkpoint", f"agent4={SHIPPED_POLICY}", "--baselines", "planner", "--worlds", "static_1",
                 "--trials", "1", "--max-actions", "6", "--out", str(out), "--no-pictures"]) == 0
    summary = json.loads((out / "evaluation.json").read_text())["summary"]
    assert set(summary) == {"agent4", "planner"}
    import pytest

    with pytest.raises(SystemExit, match="missing.pt not found"):
        main(["eval", "--checkpoint", str(tmp_path / "missing.pt"), "--out", str(out)])


def test_the_move_base_baseline_plans_globally_and_an_unknown_baseline_is_a_usage_error(tmp_path, capsys):
    from sinav_core.cli import main

    specs = [TrialSpec(AgentSpec(kind, kind), "static_1", t, seed=3) for kind in ("planner", "move_base") for t in (0, 2)]
    records = run_trials(specs, tmp_path / "trials.jsonl", workers=1, progress=False)
    # trial 2: planning on the local window alone fails (no recoveries), the default navigation reaches it
    assert [(r.feasible, r.reached, r.collided) for _, r in records["move_base"]] == [(True, True, False)] * 2
    assert [r.reached for _, r in records["planner"]] == [True, False]
    assert main(["eval", "--baselines", "planner,movebase", "--out", str(tmp_path / "bad")]) == 2
    assert "unknown --baselines movebase; valid: planner, move_base, random" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
