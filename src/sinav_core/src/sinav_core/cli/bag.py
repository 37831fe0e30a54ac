"""``sinav bag``: tools for ROS1 bags of sinav runs. ``collect`` records training-episode bags in
fast mode for offline training (``sinav train --from-bags``).

Each subcommand keeps its code in its own functions (``_add_collect``, ``_collect``); ``register``
only wires them up."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

__all__ = ["register"]

log = logging.getLogger("sinav.bag")


def _usage_error(message: str) -> int:
    """A user error: one line on stderr, exit code 2, nothing written."""
    print(message, file=sys.stderr)
    return 2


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
        return _usage_error(f"sinav bag collect: {exc}")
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
    collect.add_argument("--episodes", type=int, required=True, help="number of episodes (one bag each)")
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
    parser = subparsers.add_parser("bag", help="ROS1 bags of sinav runs: collect training episodes",
                                   description="Tools for ROS1 bags of sinav runs.")
    tools = parser.add_subparsers(title="tools", metavar="TOOL")
    _add_collect(tools)
    parser.set_defaults(handler=lambda args: parser.print_help() or 2)
