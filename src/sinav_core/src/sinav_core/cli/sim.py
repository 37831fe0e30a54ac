"""``sinav sim``: look at the simulator's worlds."""

from __future__ import annotations

import argparse
import logging

__all__ = ["register"]

log = logging.getLogger("sinav.sim")


def _render(args: argparse.Namespace) -> int:
    from sinav_sim.render import read_trajectory, render_world
    from sinav_sim.robot import Pose2D
    from sinav_sim.simulator import Simulator
    from sinav_sim.world import load_world

    world = load_world(args.world)
    sim = Simulator(world, seed=args.seed)
    if args.pose is not None:
        sim.teleport(Pose2D(*args.pose))
    if args.time:
        sim.advance(args.time)
    trajectories = [(path, read_trajectory(path)) for path in args.trajectory]
    out = render_world(world, args.out, pose=sim.pose, scan=sim.laser_scan(), trajectories=trajectories)
    log.info("wrote %s", out)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("sim", help="simulator tools (render a world)",
                                   description="Tools for the ODE simulator and its worlds.")
    sim_sub = parser.add_subparsers(title="sim subcommands", metavar="COMMAND", required=True)
    render = sim_sub.add_parser(
        "render", help="top-view PNG of a world",
        description="Draw a world from above: obstacles, moving obstacles with their paths (solid: where "
                    "they are now, dotted: path waypoints), start and goal regions, targets, the robot at "
                    "its start pose with a laser scan, and optional trajectories.")
    render.add_argument("--world", required=True, help="shipped world name (office, static_1, ...) or a YAML path")
    render.add_argument("--out", required=True, help="PNG file to write")
    render.add_argument("--trajectory", action="append", default=[], metavar="CSV",
                        help="CSV with columns x,y (e.g. from sinav eval); may be repeated")
    render.add_argument("--seed", type=int, default=0, help="seed for the sampled start pose and laser noise")
    render.add_argument("--pose", type=float, nargs=3, metavar=("X", "Y", "YAW"),
                        help="put the robot here instead of a sampled start pose")
    render.add_argument("--time", type=float, default=0.0,
                        help="simulate this many seconds first (moving obstacles move; the robot stands)")
    render.set_defaults(handler=_render)
