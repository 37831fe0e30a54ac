"""``sinav demo``: the most complete job available, end to end in fast mode.

The shipped DDPG policy (improved agent 4) chooses subgoals for the planner through a sequence of
random reachable goals in a world (``--planner``: the planner alone), with a metrics table and a
trajectory picture.
"""

from __future__ import annotations

import argparse
import csv
import logging
from pathlib import Path

__all__ = ["register"]

log = logging.getLogger("sinav.demo")


def _handle(args: argparse.Namespace) -> int:
    import numpy as np

    from sinav_core.stack import NavStack
    from sinav_sim.reachability import sample_reachable_goal
    from sinav_sim.render import render_world
    from sinav_sim.se2 import path_length
    from sinav_sim.simulator import Simulator

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.planner:
        args.policy = None
    if args.policy:
        from sinav_core.ddpg.env import SubgoalEnv
        from sinav_core.ddpg.policy import load_agent

        agent = load_agent(args.policy)
        env = SubgoalEnv(agent.config, world=args.world, seed=args.seed)
        sim = env.sim
        env.reset(seed=args.seed, options={"sim_seed": args.seed})
    else:
        sim = Simulator(args.world, seed=args.seed)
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
            env.reset(seed=args.seed + index + 1, options={"sim_seed": args.seed + index + 1})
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
    from sinav_core.ddpg.policy import SHIPPED_POLICY

    parser = subparsers.add_parser(
        "demo", help="end-to-end demo: the shipped DDPG policy drives through random goals",
        description="Drive the simulated TIAGo through a sequence of random reachable goals (1-2 m apart, "
                    "in the local window) in fast mode: the DDPG policy picks each subgoal, the costmap "
                    "and planner execute it (--planner: the planner alone). Prints a Markdown table of "
                    "the results and writes demo.csv, trajectory.csv and trajectory.png. Exits 1 if a "
                    "goal was not reached.")
    parser.add_argument("--world", default="office", help="shipped world name or YAML path")
    parser.add_argument("--goals", type=int, default=5, help="number of goals in sequence")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0, help="simulated seconds per goal")
    parser.add_argument("--policy", default=str(SHIPPED_POLICY),
                        help="DDPG policy (exported .pt or training checkpoint) that picks the subgoals "
                             "(default: the shipped improved agent 4)")
    parser.add_argument("--planner", action="store_true", help="drive with the planner alone (no RL)")
    parser.add_argument("--out", default="runs/demo", help="output directory")
    parser.set_defaults(handler=_handle)
