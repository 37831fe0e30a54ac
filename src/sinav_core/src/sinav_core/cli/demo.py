"""``sinav demo``: the whole system end to end in fast mode.

By default the shared-intelligence demo: a simulated user takes the robot through the 7 targets of
``si_experiment`` with SI alone and with SI + the shipped DDPG policy; the side-by-side table and
the trajectory picture. ``--goal-driven``: the DDPG policy (or ``--planner`` alone) drives through
random reachable goals that the program knows.
"""

from __future__ import annotations

import argparse
import csv
import logging
from pathlib import Path

from sinav_core.cli.types import count

__all__ = ["register"]

log = logging.getLogger("sinav.demo")


def _handle(args: argparse.Namespace) -> int:
    goal_driven = args.goal_driven or args.planner
    if goal_driven and (args.bag_dir or args.bag_bz2):
        raise SystemExit("sinav demo: --bag-dir records the shared-intelligence demo only, not --goal-driven")
    return _goal_driven(args) if goal_driven else _shared_intelligence(args)


def _shared_intelligence(args: argparse.Namespace) -> int:
    from sinav_core.cli.experiment import bag_options
    from sinav_core.si.campaign import SystemSpec, run_campaign
    from sinav_core.si.experiment import ExperimentParams
    from sinav_core.si.params import SIParams, UserParams

    if args.runs < 1:
        raise SystemExit(f"sinav demo: --runs must be >= 1, got {args.runs}")
    systems = [SystemSpec("si", None), SystemSpec(f"si+{Path(args.policy).stem}", args.policy)]
    try:
        bags = bag_options(args, systems, args.runs, args.seed, [args.user_accuracy])
    except ValueError as exc:
        raise SystemExit(f"sinav demo: {exc}") from None
    out = Path(args.out)
    written = run_campaign(systems, args.runs, args.seed, [args.user_accuracy], SIParams(), UserParams(),
                           ExperimentParams(world=args.world or "si_experiment"), out, bags=bags)
    print((out / "table5_9.md").read_text().split("\n\nDefinitions:")[0])
    print(f"\nwrote {', '.join(str(p) for p in written if p.suffix in ('.md', '.png', '.bag'))}")
    return 0


def _goal_driven(args: argparse.Namespace) -> int:
    import numpy as np

    from sinav_core.stack import NavStack
    from sinav_sim.reachability import sample_reachable_goal
    from sinav_sim.render import render_world
    from sinav_sim.se2 import path_length
    from sinav_sim.seeding import run_seed
    from sinav_sim.simulator import Simulator

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.planner:
        args.policy = None
    if args.policy:
        from sinav_core.ddpg.env import SubgoalEnv
        from sinav_core.ddpg.policy import load_agent

        agent = load_agent(args.policy)
        env = SubgoalEnv(agent.config, world=args.world or "office", seed=args.seed)
        sim = env.sim
        env.reset(seed=args.seed, options={"sim_seed": args.seed})
    else:
        sim = Simulator(args.world or "office", seed=args.seed)
        stack = NavStack(sim)
    rows, trajectories, goals = [], [], []
    for index in range(args.goals):
        start = sim.pose
        goal = sample_reachable_goal(sim.world, start, sim.rng, min_distance=1.0)
        if args.policy:
            result, reason, duration, trajectory, collisions = _drive_policy(env, agent, goal)
        else:
            outcome = stack.navigate(goal, timeout=args.timeout)
            result, reason, duration = outcome.status.value, outcome.reason, outcome.duration
            trajectory, collisions = outcome.trajectory[:, 1:], len(outcome.collisions)
        goals.append(goal[:2])
        trajectories.append((f"goal {index + 1}: {result}", trajectory))
        clearance = sim.scene.clearance(trajectory)[0] - sim.config.robot.radius
        rows.append({"goal": index + 1, "x": round(goal.x, 2), "y": round(goal.y, 2), "result": result,
                     "reason": reason, "time_s": round(duration, 2), "path_m": round(path_length(trajectory), 2),
                     "min_clearance_m": round(float(clearance.min()), 3), "collisions": collisions})
        if collisions and args.policy:
            restart = run_seed(args.seed, index + 1)
            env.reset(seed=restart, options={"sim_seed": restart})
    with (out / "demo.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    with (out / "trajectory.csv").open("w", newline="") as handle:
        handle.write("x,y\n")
        for _, points in trajectories:
            np.savetxt(handle, points, fmt="%.4f", delimiter=",")
    driver = f"DDPG policy {Path(args.policy).name}" if args.policy else "planner-only navigation"
    picture = render_world(sim.world, out / "trajectory.png", pose=sim.pose, trajectories=trajectories, goals=goals,
                           title=f"sinav demo — {driver} in {sim.world.name} (seed {args.seed})")
    print(f"| goal | x | y | result | time [s] | path [m] | min clearance [m] | collisions |")
    print(f"|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['goal']} | {r['x']} | {r['y']} | {r['result']} | {r['time_s']} | {r['path_m']} | "
              f"{r['min_clearance_m']} | {r['collisions']} |")
    reached = sum(r["result"] in ("succeeded", "goal reached") for r in rows)
    print(f"\n{reached}/{len(rows)} goals reached, {sum(r['collisions'] for r in rows)} collisions; "
          f"wrote {out / 'demo.csv'}, {picture}")
    return 0 if reached == len(rows) else 1


def _drive_policy(env, agent, goal) -> tuple[str, str, float, "np.ndarray", int]:
    """Let the DDPG policy reach ``goal`` from where the robot is (up to its action budget)."""
    import numpy as np

    observation, _ = env.reset(options={"continue": True, "goal": goal[:2]})
    start, done = env.sim.time, False
    while not done:
        observation, _, terminated, truncated, info = env.step(agent.act(observation, explore=False))
        done = terminated or truncated
    result = "goal reached" if info["goal_reached"] else "collision" if info["collision"] else "action limit"
    return result, info["reason"], env.sim.time - start, np.array(env.trajectory)[:, 1:], int(info["collision"])


def register(subparsers: argparse._SubParsersAction) -> None:
    from sinav_core.cli.experiment import add_bag_arguments
    from sinav_core.ddpg.policy import SHIPPED_POLICY

    parser = subparsers.add_parser(
        "demo", help="end-to-end demo: shared intelligence with and without RL, with a simulated user",
        description="Shared intelligence in fast mode: a simulated user takes the robot through the targets of "
                    "si_experiment with LEFT / RIGHT commands, once with SI alone and once with SI + the DDPG "
                    "policy (--policy); prints the thesis' Table 5.9 side by side and writes table5_9.md/.csv/"
                    ".json, trajectories.png and runs.jsonl (the full experiment: `sinav experiment si`). "
                    "--goal-driven instead drives through random reachable goals (1-2 m apart) that the "
                    "program knows: the DDPG policy picks each subgoal (--planner: the planner alone), with "
                    "demo.csv, trajectory.csv and trajectory.png; it exits 1 if a goal was not reached.")
    parser.add_argument("--goal-driven", action="store_true",
                        help="the goal-driven demo (random goals, the policy or --planner drives)")
    parser.add_argument("--world", help="world: si_experiment (shared intelligence) or office (--goal-driven) "
                                        "by default")
    parser.add_argument("--runs", type=count, default=1, help="shared intelligence: runs per system")
    parser.add_argument("--user-accuracy", type=float, default=1.0,
                        help="shared intelligence: probability that a user command has the intended side")
    parser.add_argument("--goals", type=count, default=5, help="--goal-driven: number of goals in sequence")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0, help="simulated seconds per goal")
    parser.add_argument("--policy", default=str(SHIPPED_POLICY),
                        help="DDPG policy (exported .pt or training checkpoint) that picks the subgoals "
                             "(default: the shipped improved agent 4)")
    parser.add_argument("--planner", action="store_true", help="--goal-driven with the planner alone (no RL)")
    parser.add_argument("--out", default="runs/demo", help="output directory")
    add_bag_arguments(parser)
    parser.set_defaults(handler=_handle)
