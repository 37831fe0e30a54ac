"""``sinav eval``: evaluate agents and baselines in test worlds (thesis Tables 5.3-5.8)."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from sinav_core.cli.types import count, ray_address, usage_error

__all__ = ["register"]

log = logging.getLogger("sinav.eval")

#: --baselines names (sinav_core.evaluation.runner.AgentSpec kinds other than ddpg)
BASELINES = ("planner", "move_base", "random")


def _check_bags(args: argparse.Namespace, specs, results: Path) -> None:
    """--bag-dir: none of the bags of the trials still to run may exist (ValueError naming the flag)."""
    from sinav_core.bags.episodes import check_bag_dir, trial_bag_name
    from sinav_core.evaluation.runner import PLANNER_KINDS

    if args.bag_dir is None:
        if args.bag_bz2:
            raise ValueError("--bag-bz2 needs --bag-dir")
        return
    done = set()
    if results.is_file():
        done = {json.loads(line)["key"] for line in results.read_text().splitlines() if line.strip()}
    check_bag_dir(args.bag_dir, [trial_bag_name(s.agent.name, s.world, s.trial) for s in specs
                                 if s.key not in done and s.agent.kind not in PLANNER_KINDS])


def _handle(args: argparse.Namespace) -> int:
    from sinav_core.evaluation.report import resolve_worlds, write_report
    from sinav_core.evaluation.runner import AgentSpec, TrialSpec, run_trials
    from sinav_core.raytasks import LOCAL, RayConnectError

    baselines = [name for name in args.baselines.split(",") if name]
    unknown = [name for name in baselines if name not in BASELINES]
    if unknown:
        return usage_error(f"sinav eval: unknown --baselines {', '.join(unknown)}; valid: {', '.join(BASELINES)}")
    agents = [AgentSpec(name, name) for name in baselines]
    for entry in args.checkpoint:
        name, _, path = entry.rpartition("=")
        if not Path(path).is_file():
            raise SystemExit(f"checkpoint {path} not found")
        # A run's checkpoint.pt is named after its run directory, a policy file after itself.
        default = Path(path).parent.name if Path(path).stem == "checkpoint" else Path(path).stem
        # Absolute: Ray tasks and worker processes may run in another working directory.
        agents.append(AgentSpec(name or default, "ddpg", str(Path(path).resolve())))
    if (args.ray or args.address) and args.workers > 1:
        return usage_error("sinav eval: --workers is for local worker processes; with --ray or --address the trials "
                           "run as Ray tasks on every CPU of the Ray instance")
    worlds, dynamic = resolve_worlds(args.worlds.split(","))
    out = Path(args.out)
    bag_dir = str(Path(args.bag_dir).resolve()) if args.bag_dir else ""
    specs = [TrialSpec(agent, world, trial, args.seed, args.max_actions, bag_dir, args.bag_bz2)
             for agent in agents for world in worlds for trial in range(args.trials)]
    try:
        _check_bags(args, specs, out / "trials.jsonl")
    except ValueError as exc:
        return usage_error(f"sinav eval: {exc}")
    try:
        by_agent = run_trials(specs, out / "trials.jsonl", workers=args.workers,
                              ray_address=args.address or (LOCAL if args.ray else None))
    except RayConnectError as exc:
        return usage_error(f"sinav eval: {exc}")
    write_report(by_agent, worlds, dynamic, out, pictures=not args.no_pictures)
    print((out / "evaluation.md").read_text())
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    from sinav_core.ddpg.config import AgentConfig

    parser = subparsers.add_parser(
        "eval", help="evaluate agents and baselines in test worlds (GA, SA, APL, MD, AT)",
        description="Run every agent (DDPG checkpoints and the baselines) for --trials trials in each world, "
                    "with the same start and goal per (world, trial) for all agents. Goals are drawn in the "
                    "world's goal region and may lie on obstacles (as in the thesis); feasibility by ground "
                    "truth is reported. Writes evaluation.md/.csv/.json (one table per world, rows = agents, "
                    "and the weighted summary of Table 5.8), trajectory PNGs and trials.jsonl (an interrupted "
                    "run resumes without redoing finished trials). Results do not depend on --workers, --ray or "
                    "--address (for the same torch thread count, OMP_NUM_THREADS).")
    parser.add_argument("--checkpoint", action="append", default=[], help="a `sinav train` checkpoint.pt or an exported policy, optionally "
                        "NAME=PATH to name its rows (repeatable)")
    parser.add_argument("--baselines", default="planner,random",
                        help="comma-separated: planner (navigator straight to the goal on the local window, the "
                             "thesis' baseline), move_base (the default navigation: global planner, recovery "
                             "behaviours, giving way to moving obstacles), random (random subgoals); empty for none")
    parser.add_argument("--worlds", default="static_1,static_2,static_3,dynamic_1,dynamic_2",
                        help="comma-separated world names or YAML paths (held-out worlds work)")
    parser.add_argument("--trials", type=count, default=25, help="trials per world and agent")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-actions", type=count, default=AgentConfig.max_actions,
                        help="subgoal actions per trial (RL and random; default: an agent config's)")
    parser.add_argument("--workers", type=count, default=1, help="processes running trials in parallel")
    ray = parser.add_mutually_exclusive_group()
    ray.add_argument("--ray", action="store_true",
                     help="run the trials as Ray tasks on an embedded local Ray with this machine's cores")
    ray.add_argument("--address", type=ray_address,
                     help="run the trials as Ray tasks on the Ray cluster whose head is at HOST:PORT "
                          "(`ray start --head`; docs/sweeps.md)")
    parser.add_argument("--out", default="runs/eval", help="output directory")
    parser.add_argument("--no-pictures", action="store_true", help="skip the trajectory PNGs")
    parser.add_argument("--bag-dir", help="also record every RL and random trial as a ROS1 bag "
                                          "DIR/AGENT_WORLD_trialNNN.bag (the planner baseline makes no decisions "
                                          "and is not recorded); bags are never overwritten")
    parser.add_argument("--bag-bz2", action="store_true", help="BZ2-compress those bags")
    parser.set_defaults(handler=_handle)
