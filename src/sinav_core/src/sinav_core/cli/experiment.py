"""``sinav experiment si``: the shared-intelligence experiment (thesis Table 5.9) in fast mode, and
``sinav si render``: a picture of one decision from a recorded bag (thesis Fig. 4.2)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from sinav_core.cli.types import count, usage_error

__all__ = ["add_bag_arguments", "bag_options", "register"]

log = logging.getLogger("sinav.experiment")

_PARAM_SECTIONS = ("si", "user", "experiment")


def _param_classes():
    from sinav_core.si.experiment import ExperimentParams
    from sinav_core.si.params import SIParams, UserParams

    return dict(zip(_PARAM_SECTIONS, (SIParams, UserParams, ExperimentParams)))


def _print_params() -> int:
    import dataclasses

    from sinav_core.params import field_help

    for section, cls in _param_classes().items():
        print(f"{section}:")
        docs = field_help(cls)
        for f in dataclasses.fields(cls):
            print(f"  {f.name}: {f.default!r:<10}  # {docs[f.name]}")
    return 0



def _floats(text: str, flag: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"{flag}: expected comma-separated numbers, got {text!r}") from None


def bag_options(args: argparse.Namespace, systems, runs: int, seed: int, accuracies: list[float]):
    """The campaign's BagOptions from --bag-dir / --bag-bz2 / --bag-grids (None without --bag-dir),
    checked before anything runs. Raises ValueError naming the flag."""
    from sinav_core.si.campaign import BagOptions, check_bag_dir

    if args.bag_dir is None:
        if args.bag_bz2 or args.bag_grids != 1:
            raise ValueError("--bag-bz2 and --bag-grids need --bag-dir")
        return None
    if args.bag_grids < 0:
        raise ValueError(f"--bag-grids: expected a number >= 0 (0: no policy grids), got {args.bag_grids}")
    folder = Path(args.bag_dir)
    check_bag_dir(folder, systems, runs, seed, accuracies)
    return BagOptions(folder, args.bag_bz2, args.bag_grids)


def add_bag_arguments(parser: argparse.ArgumentParser) -> None:
    """--bag-dir, --bag-bz2 and --bag-grids, the same for `sinav experiment si` and `sinav demo`."""
    parser.add_argument("--bag-dir", help="also record every run as a ROS1 bag in this directory: SYSTEM_seedS.bag "
                                          "(SYSTEM_accA_seedS.bag with several accuracies), the topics, types and "
                                          "frames ROS mode records; existing bags are never overwritten")
    parser.add_argument("--bag-bz2", action="store_true",
                        help="BZ2-compress the bags (about 3x smaller, about 5x slower to write)")
    parser.add_argument("--bag-grids", type=int, default=1, metavar="N",
                        help="record the policy grids of every N-th decision only (0: none); they are ~97%% "
                             "of a bag, 0.6 MB per decision (default: 1, every decision)")


def _handle_si(args: argparse.Namespace) -> int:
    if args.print_params:
        return _print_params()
    from sinav_core.ddpg.policy import SHIPPED_POLICY
    from sinav_core.params import ParamsError, from_mapping, from_yaml
    from sinav_core.si.campaign import parse_systems, run_campaign

    try:
        systems = parse_systems(args.systems, str(SHIPPED_POLICY))
        accuracies = _floats(args.user_accuracy, "--user-accuracy") if args.user_accuracy is not None else None
        if accuracies is not None and not (accuracies and all(0.0 <= a <= 1.0 for a in accuracies)):
            raise ValueError(f"--user-accuracy: each value must be in [0, 1], got {args.user_accuracy!r}")
        times = tuple(_floats(args.grids_at, "--grids-at")) if args.grids_at else ()
        if args.runs < 1:
            raise ValueError(f"--runs must be >= 1, got {args.runs}")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        classes = _param_classes()
        if args.params:
            params = {name: from_yaml(cls, args.params, section=name) for name, cls in classes.items()}
        else:
            params = {name: cls() for name, cls in classes.items()}
        if args.world:
            params["experiment"] = from_mapping(classes["experiment"], {**params["experiment"].__dict__,
                                                                         "world": args.world}, "--world")
        accuracies = accuracies or [params["user"].accuracy]
        bags = bag_options(args, systems, args.runs, args.seed, accuracies)
    except (ValueError, ParamsError) as exc:
        return usage_error(f"sinav experiment si: {exc}")
    out = Path(args.out)
    written = run_campaign(systems, args.runs, args.seed, accuracies, params["si"], params["user"],
                           params["experiment"], out, workers=args.workers, snapshot_times=times, bags=bags)
    tables = [p for p in written if p.name == "table5_9.md"]
    for table in tables:
        print(table.read_text().split("\n\nDefinitions:")[0])
        print()
    log.info("wrote %d files under %s (tables: %s)", len(written), out, ", ".join(map(str, tables)))
    return 0


def _render(args: argparse.Namespace) -> int:
    from sinav_core.si.recorded import RecordingError, read_decision
    from sinav_core.si.render import render_decision

    try:
        recorded = read_decision(args.bag, args.time)
    except RecordingError as exc:
        return usage_error(f"sinav si render: {exc}")
    out = render_decision(args.out, recorded.grids, recorded.extent, recorded.pose, recorded.subgoal,
                          recorded.intent, recorded.occupancy,
                          f"{Path(args.bag).name}: decision at t = {recorded.time:.1f} s")
    log.info("wrote %s (decision at %.2f s of the bag)", out, recorded.time)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    si_parser = subparsers.add_parser("si", help="shared intelligence: render a recorded decision",
                                      description="Shared-intelligence tools.")
    si_tools = si_parser.add_subparsers(title="tools", metavar="TOOL")
    render = si_tools.add_parser(
        "render", help="picture of one decision's policy grids from a recorded bag (thesis Fig. 4.2)",
        description="Read /sinav/policy_grids (and the nearest /sinav/decision, odometry and costmap) from a "
                    "bag recorded in ROS mode (si_experiment.launch record:=true, or any rosbag record of "
                    "those topics) and draw every policy grid, the fused grid and the subgoal.")
    render.add_argument("bag", help="ROS1 bag file")
    render.add_argument("--time", type=float, help="seconds after the bag's start (default: the last decision)")
    render.add_argument("--out", default="decision.png", help="PNG file to write")
    render.set_defaults(handler=_render)
    si_parser.set_defaults(handler=lambda args: si_parser.print_help() or 2)

    parser = subparsers.add_parser("experiment", help="experiments: si (shared intelligence, thesis Table 5.9)",
                                   description="Experiments that run the whole system in fast mode.")
    experiments = parser.add_subparsers(title="experiments", metavar="EXPERIMENT")
    si = experiments.add_parser(
        "si", help="the shared-intelligence experiment: a simulated user takes the robot through the targets",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="""\
The thesis' shared-intelligence experiment (Table 5.9) in fast mode. A simulated user knows the
world's targets and gives LEFT / RIGHT commands (noisy at --user-accuracy < 1); the shared
intelligence fuses its policy grids (obstacle, distance, direction, user and, for si+NAME
systems, a DDPG policy) into subgoals for the planner. A target leg that collides or needs too
many decisions fails and the run restarts at that target. Writes table5_9.md/.csv/.json (GA_P,
SA, APL, MD, AT_P, ANUI with their definitions), trajectories.png (all systems, first seed),
runs.jsonl (every leg of every run), decision pictures for --grids-at, and with several
accuracies one folder per accuracy plus accuracy.md/.csv/.json/.png. Same seeds, same results.

Parameters: --params FILE.yaml with sections si:, user:, experiment: (see --print-params for
every parameter, its default and why; docs/shared_intelligence.md).""")
    si.add_argument("--systems", default="si,si+rl",
                    help="comma-separated: si (no RL), si+NAME (the shipped policy), si+NAME=POLICY.pt "
                         "(default: si,si+rl)")
    si.add_argument("--runs", type=count, default=3, help="runs per system (seeds SEED..SEED+RUNS-1; thesis: 3)")
    si.add_argument("--seed", type=int, default=0, help="first seed")
    si.add_argument("--user", choices=["simulated"], default="simulated",
                    help="who commands: the simulated user (the keyboard user runs in ROS: si_experiment.launch)")
    si.add_argument("--user-accuracy",
                    help="probability that a command has the intended side (default: the params' user accuracy, "
                         "1.0); several (1.0,0.9,0.8) sweep it")
    si.add_argument("--world", help="world with targets (default: si_experiment)")
    si.add_argument("--params", help="YAML file with si:, user:, experiment: sections overriding the defaults")
    si.add_argument("--grids-at", help="simulated times [s] (comma-separated) at which the first run of each "
                                       "system saves a picture of its decision grids (thesis Fig. 4.2)")
    si.add_argument("--workers", type=count, default=1, help="processes running runs in parallel")
    si.add_argument("--out", default="runs/si_experiment", help="output directory")
    add_bag_arguments(si)
    si.add_argument("--print-params", action="store_true", help="print every parameter with its default and exit")
    si.set_defaults(handler=_handle_si)
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)
