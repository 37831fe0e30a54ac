"""``sinav bag``: replay regression of recorded runs (docs/bags.md)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

__all__ = ["register"]

log = logging.getLogger("sinav.bag")

_REPLAY_DESCRIPTION = """\
Recompute a bag's outputs from its recorded inputs with the library, stage by stage (the costmap
from scans, sonar and odometry; the clusters and shared-intelligence decisions from the recorded
costmap, odometry and user commands), and compare each with the recorded message: counts,
median / 95 % / max difference per topic, the first time it exceeds the tolerance, and (with
--report) a picture of the worst difference. With --against OTHER.bag the outputs of two
recordings of the same inputs are compared instead (e.g. fast mode against the ROS nodes).

Parameters come from the bag's /sinav/run_config when it has one (fast-mode bags do), else the
defaults; --params YAML overrides them (sections costmap, si, clusters, preprocessing,
tolerances)."""


def _replay(args: argparse.Namespace) -> int:
    from sinav_core.bags.replay import OUTPUT_TOPICS, ReplayError, Tolerances, compare_bags, replay_bag
    from sinav_core.params import ParamsError, from_yaml

    topics = args.topics.split(",") if args.topics else list(OUTPUT_TOPICS)
    unknown = [t for t in topics if t not in OUTPUT_TOPICS]
    if unknown:
        print(f"--topics: unknown topic {unknown[0]}; valid: {', '.join(OUTPUT_TOPICS)}", file=sys.stderr)
        return 2
    if args.report is not None and Path(args.report).exists() and any(Path(args.report).iterdir()):
        print(f"--report {args.report}: exists and is not empty (reports are never overwritten)", file=sys.stderr)
        return 2
    try:
        if args.against is not None:
            tolerances = from_yaml(Tolerances, args.params, "tolerances") if args.params else Tolerances()
            report = compare_bags(args.bag, args.against, tolerances, topics=topics)
        else:
            report = replay_bag(args.bag, Path(args.params) if args.params else None, args.policy, topics)
    except (ReplayError, ParamsError) as exc:
        if args.debug:
            raise
        print(exc, file=sys.stderr)
        return 2
    print(report.to_markdown(), end="")
    if args.report is not None:
        for path in report.write(args.report):
            log.info("wrote %s", path)
    if args.check and not report.passed:
        print(f"check failed: {', '.join(report.failing()) or 'nothing to compare'} beyond tolerance",
              file=sys.stderr)
        return 1
    return 0


def _references(args: argparse.Namespace) -> int:
    import multiprocessing
    import os
    import tempfile

    from sinav_core.bags.references import REFERENCE_BAGS, REFERENCE_DIR, make_nav_ros, make_si_fast

    makers = {"si_fast.bag": make_si_fast, "nav_ros.bag": make_nav_ros}
    names = args.only.split(",") if args.only else list(makers)
    if unknown := [n for n in names if n not in makers]:
        print(f"--only: unknown reference bag {unknown[0]}; valid: {', '.join(makers)}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else REFERENCE_DIR
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        log.info("making %s: %s", name, REFERENCE_BAGS[name])
        with tempfile.TemporaryDirectory(dir=out, prefix=".making_") as scratch, \
                multiprocessing.get_context("spawn").Pool(1) as pool:    # rospy stays out of this process
            made = pool.apply(makers[name], (Path(scratch) / name,))
            os.replace(made, out / name)          # the old reference stays until the new one is complete
        log.info("wrote %s (%.2f MB)", out / name, (out / name).stat().st_size / 1e6)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    bag = subparsers.add_parser("bag", help="replay regression of recorded bags",
                                description="Work with recorded runs (ROS1 bags of fast mode or of the ROS graph).")
    commands = bag.add_subparsers(title="bag commands", metavar="COMMAND")
    replay = commands.add_parser("replay", help="recompute a bag's outputs from its inputs and compare",
                                 description=_REPLAY_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    replay.add_argument("bag", help="the recorded bag")
    replay.add_argument("--check", action="store_true",
                        help="exit 1 when a topic is beyond its tolerance (docs/bags.md lists them)")
    replay.add_argument("--report", metavar="DIR", help="write report.json, report.md and worst_TOPIC.png here")
    replay.add_argument("--params", metavar="YAML", help="parameter overrides (sections costmap, si, clusters, "
                                                         "preprocessing, tolerances)")
    replay.add_argument("--policy", help="DDPG policy for the RL grid / DDPG decisions (default: the one the "
                                         "bag's run_config names; 'none' for none)")
    replay.add_argument("--against", metavar="BAG", help="compare BAG's outputs with this bag's instead of "
                                                         "recomputing them")
    replay.add_argument("--topics", help="comma-separated output topics to compare (default: all)")
    replay.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    replay.set_defaults(handler=_replay)
    references = commands.add_parser(
        "references", help="make the reference bags of bags/ again (after a deliberate change of behaviour)",
        description="Make the reference bags the replay tests check (bags/README.md says how each is made): "
                    "si_fast.bag in fast mode, nav_ros.bag from the ROS graph on a private roscore. Each "
                    "replaces the old one only once it is complete.")
    references.add_argument("--out", help="directory (default: the workspace's bags/)")
    references.add_argument("--only", help="comma-separated names (si_fast.bag, nav_ros.bag)")
    references.set_defaults(handler=_references)
    bag.set_defaults(handler=lambda _args: bag.print_help() or 2)
