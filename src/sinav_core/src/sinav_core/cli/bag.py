"""``sinav bag``: tools for ROS1 bags of sinav runs (docs/bags.md): ``replay`` (replay
regression), ``references`` (the reference bags of bags/), ``collect`` (training-episode bags in
fast mode for ``sinav train --from-bags``). Each subcommand keeps its code in its own functions;
``register`` only wires them up."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from sinav_core.cli.types import count, usage_error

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
        return usage_error(f"--topics: unknown topic {unknown[0]}; valid: {', '.join(OUTPUT_TOPICS)}")
    if args.report is not None and Path(args.report).exists() and any(Path(args.report).iterdir()):
        return usage_error(f"--report {args.report}: exists and is not empty (reports are never overwritten)")
    try:
        if args.against is not None:
            tolerances = from_yaml(Tolerances, args.params, "tolerances") if args.params else Tolerances()
            report = compare_bags(args.bag, args.against, tolerances, topics=topics)
        else:
            report = replay_bag(args.bag, Path(args.params) if args.params else None, args.policy, topics)
    except (ReplayError, ParamsError) as exc:
        if args.debug:
            raise
        return usage_error(str(exc))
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
        return usage_error(f"--only: unknown reference bag {unknown[0]}; valid: {', '.join(makers)}")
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


# --- sinav bag collect ---------------------------------------------------------------------------------


def _collect(args: argparse.Namespace) -> int:
    from sinav_core.ddpg.behaviour import BEHAVIOURS
    from sinav_core.ddpg.collect import collect
    from sinav_core.ddpg.config import ConfigError, load_config
    from sinav_core.ddpg.policy import PolicyFileError, load_agent

    agent = None
    try:
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        if args.noise < 0:
            raise ValueError(f"--noise must be >= 0, got {args.noise}")
        if args.behaviour in BEHAVIOURS:
            config = load_config(args.config, world=args.world)
        else:
            if not Path(args.behaviour).is_file():
                raise ValueError(f"--behaviour {args.behaviour}: expected random, planner or a policy file")
            agent = load_agent(args.behaviour)
            config = agent.config
        if args.behaviour == "random" and args.noise:
            raise ValueError("--noise has no meaning for --behaviour random")
        from sinav_sim.world import load_world

        load_world(args.world or config.world)
        stats = collect(config, args.out, args.episodes, args.behaviour, args.noise, args.seed, args.bz2,
                        world=args.world, agent=agent)
    except (ValueError, ConfigError, PolicyFileError, FileNotFoundError) as exc:
        return usage_error(f"sinav bag collect: {exc}")
    except KeyboardInterrupt:
        return 130
    result = {"out": str(args.out), "behaviour": args.behaviour, "noise": args.noise, "seed": args.seed,
              "world": args.world or config.world, "config": config.name, **stats.as_dict()}
    print(json.dumps(result))
    return 0


def _add_collect(tools: argparse._SubParsersAction) -> None:
    collect = tools.add_parser(
        "collect", help="record training-episode bags of a behaviour policy in fast mode (for offline training)",
        description="Run EPISODES training episodes (random start, random reachable goal 0.5-2 m away, the "
                    "config's action limit) in fast mode with a behaviour policy and write each as a ROS1 bag "
                    "OUT/episode_NNNNN.bag with the topics a ddpg_sim.launch run publishes (sensors, odometry, "
                    "tf, costmap, /sinav/goal, /sinav/clusters with the state, /sinav/decision, /sinav/event); "
                    "OUT/collect.jsonl logs each episode's outcome. Behaviours: random (uniform random "
                    "subgoal offsets within the action bounds), planner (the offset toward the goal along the "
                    "global planner's path, plus --noise), or a policy file (its action plus --noise). Existing "
                    "bags are never overwritten. Prints one JSON object (goal and collision rates, decisions, "
                    "bytes, wall time).")
    collect.add_argument("--world", help="world name or file (default: the config's, office)")
    collect.add_argument("--episodes", type=count, required=True, help="number of episodes (one bag each)")
    collect.add_argument("--behaviour", required=True, help="random | planner | POLICY.pt")
    collect.add_argument("--noise", type=float, default=0.0,
                         help="std [m] of Gaussian noise added to each axis of the planner's or the policy's "
                              "offset (default 0)")
    collect.add_argument("--config", default="sinav_agent4",
                         help="agent config whose state the bags' /sinav/clusters carry (default sinav_agent4; a "
                              "policy behaviour uses its own)")
    collect.add_argument("--seed", type=int, default=0, help="selects the episodes and the noise")
    collect.add_argument("--bz2", action="store_true", help="BZ2-compress the bags (about 3x smaller, slower)")
    collect.add_argument("--out", required=True, help="directory for the bags")
    collect.set_defaults(handler=_collect)


def register(subparsers: argparse._SubParsersAction) -> None:
    bag = subparsers.add_parser("bag", help="ROS1 bags of sinav runs: replay regression, reference bags, "
                                            "training-episode collection",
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
    _add_collect(commands)
    bag.set_defaults(handler=lambda _args: bag.print_help() or 2)
