"""``sinav soak``: hours of simulated navigation with moving obstacles, resets and malformed inputs,
reporting memory and step time over time (sinav_core.soak; docs/design.md, "Reliability")."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sinav_core.cli.types import usage_error

__all__ = ["register"]


def _handle(args: argparse.Namespace) -> int:
    from sinav_core.params import from_arguments
    from sinav_core.soak import SoakConfig, run_soak, write_soak
    from sinav_sim.world import load_world

    config = from_arguments(SoakConfig, args)
    for name in config.worlds:
        load_world(name)                        # an unknown world fails now, not an hour in
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        return usage_error(f"--out {out}: exists and is not a directory")
    result = run_soak(config, progress=not args.json)
    summary = {**result.summary, **write_soak(result, out)}
    print(json.dumps(summary, indent=None if args.json else 2))
    failed = summary["unexpected_errors"] or summary["bad_inputs_accepted"]
    if args.max_rss_growth is not None and summary["rss_growth_pct"] > args.max_rss_growth:
        failed = True
    return 1 if failed else 0


def register(subparsers) -> None:
    from sinav_core.params import add_arguments
    from sinav_core.soak import SoakConfig

    parser = subparsers.add_parser(
        "soak", help="hours of simulated navigation; memory and step time over time",
        description="Run the navigation stack (simulator, costmap, planner, tracker, clusters) in fast mode for "
                    "--hours of simulated time: worlds with moving obstacles in turn, a reset per episode, a "
                    "malformed input every --bad-input-every ticks. Prints a JSON summary (RSS growth after the "
                    "warm-up, step time, episodes, rejected inputs) and writes soak.csv, soak.json and soak.png "
                    "to --out. Exit 1 if an input was accepted that must be rejected, the stack raised anything "
                    "but its typed errors, or RSS grew more than --max-rss-growth.")
    add_arguments(parser, SoakConfig)
    parser.add_argument("--out", default="runs/soak", help="directory for soak.csv, soak.json, soak.png "
                                                          "(default: runs/soak)")
    parser.add_argument("--max-rss-growth", type=float, metavar="PCT",
                        help="fail (exit 1) if RSS grew more than PCT %% after the warm-up")
    parser.add_argument("--json", action="store_true", help="the summary as one JSON line, no progress bar")
    parser.set_defaults(handler=_handle)
