"""Running evaluation trials: agents (the planner baseline, a random-subgoal baseline, DDPG
checkpoints) in test worlds, with the same start pose and goal per (world, trial) for every agent.

A trial's seed fixes the simulator's start pose, noise and the goal, drawn uniformly in the world's
goal region — so, as in the thesis, a goal may lie on an obstacle; its ground-truth feasibility is
recorded. Trials are independent, so they run in any number of worker processes (or as Ray tasks,
on this machine or a cluster) with identical results; finished trials are appended to a JSON-lines
file, and a re-run skips them (resume).
A spec with ``bag_dir`` also records an RL or random trial as a ROS1 bag (``AGENT_WORLD_trialNNN.bag``,
sinav_core.bags.episodes); the planner baseline makes no subgoal decisions and is not recorded.
"""

from __future__ import annotations

import json
import multiprocessing
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sinav_core.bags.episodes import EpisodeBags, maybe_recording, trial_bag_name
from sinav_core.ddpg.config import AgentConfig
from sinav_core.evaluation.metrics import TrialRecord
from sinav_sim.seeding import trial_seed

__all__ = ["AGENT_KINDS", "PLANNER_KINDS", "AgentSpec", "TrialSpec", "run_trial", "run_trials"]

PLANNER_TIMEOUT = 120.0      # [s] simulated, for the planner baselines
#: Baselines that drive straight to the goal with the navigator (no subgoal decisions, not recorded).
PLANNER_KINDS = ("planner", "move_base")
AGENT_KINDS = (*PLANNER_KINDS, "random", "ddpg")
CLEARANCE_PERIOD = 0.2       # [s] between ground-truth clearance samples along a trajectory


@dataclass(frozen=True)
class AgentSpec:
    """``kind``: "planner" (navigator straight to the goal, planning on the local window as the
    thesis' baseline: ``LOCAL_NAV``), "move_base" (the default navigation: global costmap and
    planner, recovery behaviours, giving way to tracked moving obstacles), "random" (random subgoals)
    or "ddpg" (a `sinav train` checkpoint, no exploration noise)."""

    name: str
    kind: str
    checkpoint: str = ""


@dataclass(frozen=True)
class TrialSpec:
    agent: AgentSpec
    world: str
    trial: int
    seed: int
    max_actions: int = AgentConfig.max_actions
    bag_dir: str = ""          # record the trial (RL and random agents) as BAG_DIR/AGENT_WORLD_trialNNN.bag
    bag_bz2: bool = False

    @property
    def key(self) -> str:
        return f"{self.agent.name}|{self.world}|{self.trial}"


def _goal(world, start, seed: int) -> tuple[tuple[float, float], bool]:
    from sinav_sim.reachability import ReachabilityMap

    rng = np.random.default_rng(seed)
    x, y, _ = world.goal.sample(rng)
    # The map must cover the whole goal region around the start.
    half = max(abs(world.goal.center[i] - start[i]) + world.goal.size[i] / 2 for i in (0, 1)) + 0.5
    return (x, y), ReachabilityMap(world, start[:2], half_width=half).reachable(start[:2], (x, y))


def _clearance(sim, trajectory: np.ndarray) -> np.ndarray:
    """Footprint-to-obstacle distance along the trajectory (t, x, y), moving obstacles where they were."""
    times = trajectory[:, 0]
    picks = np.unique(np.searchsorted(times, np.arange(times[0], times[-1] + 1e-9, CLEARANCE_PERIOD)))
    picks = picks[picks < len(times)]
    values = []
    for i in picks:
        sim.scene.set_time(times[i])
        values.append(float(sim.scene.clearance(trajectory[i:i + 1, 1:])[0][0]) - sim.config.robot.radius)
    sim.scene.set_time(sim.time)
    return np.maximum(np.array(values), 0.0)


def run_trial(spec: TrialSpec) -> TrialRecord:
    from sinav_core.ddpg.env import SubgoalEnv
    from sinav_core.ddpg.policy import load_agent
    from sinav_core.ddpg.rollout import RandomPolicy, run_episode
    from sinav_core.planner import LOCAL_NAV, NavParams
    from sinav_core.stack import NavStack
    from sinav_sim.simulator import Simulator

    seed = trial_seed(spec.seed, spec.world, spec.trial)
    if spec.agent.kind in PLANNER_KINDS:
        sim = Simulator(spec.world, seed=seed)
        start = sim.reset(seed=seed)
        goal, feasible = _goal(sim.world, start, seed)
        stack = NavStack(sim, nav_params=LOCAL_NAV if spec.agent.kind == "planner" else NavParams())
        outcome = stack.navigate((*goal, 0.0), timeout=PLANNER_TIMEOUT)
        trajectory = outcome.trajectory
        collided = bool(outcome.collisions)
    else:
        if spec.agent.kind == "ddpg":
            agent = load_agent(spec.agent.checkpoint, max_actions=spec.max_actions)
            config = agent.config
        elif spec.agent.kind == "random":
            config = AgentConfig(max_actions=spec.max_actions)
            agent = RandomPolicy(config, seed)
        else:
            raise ValueError(f"unknown agent kind {spec.agent.kind!r} ({', '.join(AGENT_KINDS)})")
        env = SubgoalEnv(config, world=spec.world, seed=seed)
        sim = env.sim
        start = sim.reset(seed=seed)
        goal, feasible = _goal(sim.world, start, seed)
        bags = EpisodeBags(Path(spec.bag_dir), spec.bag_bz2) if spec.bag_dir else None
        with maybe_recording(bags, env, spec.trial, trial_bag_name(spec.agent.name, spec.world, spec.trial)):
            _, info = run_episode(agent, env, seed, sim_seed=seed, goal=goal, episode=spec.trial)
        collided = info["collision"]        # a collision ends the episode
        trajectory = np.array(env.trajectory)
    end = trajectory[-1, 1:]
    # Every agent, the planner too, is judged by the training's goal criterion.
    reached = bool(np.hypot(end[0] - goal[0], end[1] - goal[1]) <= AgentConfig.goal_tolerance) and not collided
    return TrialRecord(spec.world, spec.trial, goal, feasible, reached, collided,
                       float(trajectory[-1, 0] - trajectory[0, 0]), trajectory[:, 1:], _clearance(sim, trajectory))


def _to_json(spec: TrialSpec, record: TrialRecord) -> str:
    return json.dumps({"key": spec.key, "agent": spec.agent.name, "world": record.world, "trial": record.trial,
                       "goal": list(record.goal), "feasible": record.feasible, "reached": record.reached,
                       "collided": record.collided, "duration": record.duration,
                       "trajectory": np.round(record.trajectory, 4).tolist(),
                       "clearance": np.round(record.clearance, 4).tolist()})


def _from_json(line: str) -> tuple[str, str, TrialRecord]:
    d = json.loads(line)
    return d["key"], d["agent"], TrialRecord(d["world"], d["trial"], tuple(d["goal"]), d["feasible"], d["reached"],
                                             d["collided"], d["duration"], np.array(d["trajectory"]).reshape(-1, 2),
                                             np.array(d["clearance"]))


def _run(spec: TrialSpec) -> tuple[TrialSpec, TrialRecord]:
    return spec, run_trial(spec)


def _store(handle, done: dict, spec: TrialSpec, record: TrialRecord) -> None:
    """Append the trial and keep what was written (so fresh and resumed results are the same values)."""
    line = _to_json(spec, record)
    handle.write(line + "\n")
    handle.flush()
    key, agent, stored = _from_json(line)
    done[key] = (agent, stored)


def _ray_results(todo: list[TrialSpec], address: str):
    """(spec, record) of each trial run as a Ray task, as they finish; a failed trial raises."""
    from sinav_core.raytasks import connect, imap_unordered

    with connect(address):
        for finished in imap_unordered(_run, todo):
            if finished.error:
                raise RuntimeError(f"trial {finished.item.key} failed on Ray: {finished.error}")
            yield finished.result


def run_trials(specs: list[TrialSpec], results: Path, workers: int = 1, progress: bool = True,
               ray_address: str | None = None) -> dict[str, list[tuple[str, TrialRecord]]]:
    """Run the trials not yet in ``results`` (JSON lines), append them, return all records by agent
    in (world, trial) order. The trials run here (``workers`` 1), in a pool of ``workers``
    processes, or with ``ray_address`` as Ray tasks of one CPU each (``raytasks.LOCAL``: an
    embedded local Ray; else a running cluster's address)."""
    done: dict[str, tuple[str, TrialRecord]] = {}
    if results.is_file():
        for line in results.read_text().splitlines():
            if line.strip():
                key, agent, record = _from_json(line)
                done[key] = (agent, record)
    todo = [s for s in specs if s.key not in done]
    results.parent.mkdir(parents=True, exist_ok=True)
    with results.open("a") as handle, tqdm(total=len(specs), initial=len(specs) - len(todo), desc="eval",
                                           unit="trial", disable=not progress) as bar:
        if ray_address is not None and todo:
            for spec, record in _ray_results(todo, ray_address):
                _store(handle, done, spec, record)
                bar.update()
        elif workers > 1 and len(todo) > 1:
            context = multiprocessing.get_context("spawn")
            with context.Pool(workers) as pool:
                for spec, record in pool.imap_unordered(_run, todo):
                    _store(handle, done, spec, record)
                    bar.update()
        else:
            for spec in todo:
                _store(handle, done, *_run(spec))
                bar.update()
    by_agent: dict[str, list[tuple[str, TrialRecord]]] = {}
    for spec in specs:
        agent, record = done[spec.key]
        by_agent.setdefault(agent, []).append((spec.world, record))
    return by_agent
