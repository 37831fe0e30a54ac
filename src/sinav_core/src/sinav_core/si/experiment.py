"""The shared-intelligence experiment in fast mode (thesis §5.4, Table 5.9).

A simulated user takes the robot through the world's targets in order; the shared intelligence
(with or without an RL policy) chooses every subgoal, the planner drives. A *leg* is the way to one
target. A leg fails on a collision or when it needs more than ``max_decisions`` decisions; the robot
then restarts at that target's position (facing the next target, so the run goes on with the next
leg), and the target counts as a failure.

Everything the shared intelligence sees comes from the sensors (costmap, odometry); the user and
the metrics use the simulator's ground truth, as a person watching the robot would.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sinav_core.costgrid import CostGrid
from sinav_core.costmap import CostmapParams
from sinav_core.params import param
from sinav_core.paths import WORKSPACE_ROOT
from sinav_core.planner import LOCAL_NAV, NavStatus
from sinav_core.si.params import SIParams, UserParams
from sinav_core.si.system import Command, RLProposal, SharedIntelligence, SIDecision, SubgoalHandover
from sinav_core.si.user import SimulatedUser
from sinav_core.stack import NavStack
from sinav_sim.robot import Pose2D
from sinav_sim.se2 import path_length
from sinav_sim.simulator import Simulator

if TYPE_CHECKING:
    from sinav_core.bags.recorder import BagRecorder

__all__ = ["ExperimentParams", "LegResult", "RunResult", "Snapshot", "run_config", "run_si"]


@dataclass(frozen=True)
class ExperimentParams:
    world: str = param("si_experiment", "world with a target list (shipped name or YAML path)")
    targets: int = param(0, "visit only the world's first N targets (0: all; short runs, e.g. reference bags)")
    max_decisions: int = param(600, "decisions allowed per target before the leg fails (600 at 5 Hz: 120 s)")
    restart_clearance: float = param(0.1, "free margin around the footprint when restarting at a target [m]")
    inscribed_radius: float = param(CostmapParams().inscribed_radius,
                                    "the costmap's inscribed radius [m] (robot radius + footprint padding)")
    give_way: bool = param(False, "the planner gives way to tracked moving obstacles (its moving-obstacle guard, "
                                  "planner.moving); false: the thesis' planner")

    def __post_init__(self) -> None:
        if self.targets < 0:
            raise ValueError(f"parameter 'targets' must be >= 0, got {self.targets}")
        if self.max_decisions < 1:
            raise ValueError(f"parameter 'max_decisions' must be >= 1, got {self.max_decisions}")


@dataclass(frozen=True)
class LegResult:
    target: int                 # 1-based target number
    reached: bool
    collided: bool
    reason: str                 # "reached", "collision with NAME" or "too many decisions"
    duration: float             # [s] simulated
    decisions: int
    inputs: int                 # user inputs during the leg (delivered, wrong or lost)


@dataclass(frozen=True)
class Snapshot:
    """One decision kept for a picture (thesis Fig. 4.2)."""

    time: float
    pose: tuple[float, float, float]          # odom frame, like the grids
    grid: CostGrid
    decision: SIDecision


@dataclass
class RunResult:
    system: str
    seed: int
    legs: list[LegResult]
    trajectory: np.ndarray                    # (N, 3) ground truth t, x, y (map frame); a NaN row at each restart
    clearance: np.ndarray                     # (M,) footprint-to-obstacle distance [m], sampled at 10 Hz
    commands: list[tuple[float, int]]         # (time, command) delivered
    snapshots: list[Snapshot] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return float(sum(leg.duration for leg in self.legs))

    @property
    def path_length(self) -> float:
        """Driven length: the NaN rows that separate a restart's jump are not part of the path."""
        return path_length(self.trajectory[:, 1:])

    @property
    def inputs(self) -> int:
        return sum(leg.inputs for leg in self.legs)


def _restart_pose(sim: Simulator, at: tuple[float, float], towards: tuple[float, float] | None,
                  margin: float) -> Pose2D:
    """A free pose as close as possible to ``at`` (a moving table may stand on the target)."""
    yaw = math.atan2(towards[1] - at[1], towards[0] - at[0]) if towards else sim.pose.yaw
    need = sim.config.robot.radius + margin
    for radius in np.arange(0.0, 2.0, 0.1):
        angles = np.linspace(0, 2 * math.pi, max(1, int(radius * 20)), endpoint=False)
        points = np.stack([at[0] + radius * np.cos(angles), at[1] + radius * np.sin(angles)], axis=1)
        free = np.flatnonzero(sim.scene.clearance(points)[0] >= need)
        if free.size:
            x, y = points[free[0]]
            return Pose2D(float(x), float(y), yaw)
    raise RuntimeError(f"no free pose within 2 m of target {at} in '{sim.world.name}'")


def run_config(system: str, seed: int, rl: RLProposal | None, si_params: SIParams, user_params: UserParams,
               params: ExperimentParams, costmap: CostmapParams, dt: float) -> dict:
    """What a replay needs to recompute a run's outputs (recorded as /sinav/run_config): every
    parameter set, the simulator's tick ``dt`` [s], and the RL policy file relative to the
    workspace when it lies inside it."""
    policy = None
    if rl is not None and rl.source is not None:
        path = Path(rl.source).resolve()
        policy = {"path": str(path.relative_to(WORKSPACE_ROOT) if path.is_relative_to(WORKSPACE_ROOT) else path),
                  "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    return {"system": system, "seed": seed, "dt": dt, "si": asdict(si_params), "user": asdict(user_params),
            "experiment": asdict(params), "costmap": asdict(costmap),
            "clusters": asdict(rl.clusters) if rl is not None else None, "rl_policy": policy}


def run_si(system: str, seed: int, rl: RLProposal | None = None, si_params: SIParams | None = None,
           user_params: UserParams | None = None, params: ExperimentParams | None = None,
           snapshot_times: tuple[float, ...] = (), progress=None,
           recorder: BagRecorder | None = None) -> RunResult:
    """One run of the experiment: every target of the world once, in order.

    ``recorder`` (an open :class:`BagRecorder`) records what the ROS graph would publish, where it
    would: sensors at their ticks, each costmap update, each decision and delivered command,
    collisions, reached targets and restarts. It only reads; the results are the same without it."""
    si_params, user_params, params = si_params or SIParams(), user_params or UserParams(), params or ExperimentParams()
    sim = Simulator(params.world, seed=seed)
    targets = [tuple(t) for t in sim.world.targets][:params.targets or None]
    if not targets:
        raise ValueError(f"world '{sim.world.name}' has no targets (the experiment needs a 'targets' list)")
    sim.reset(seed=seed)
    costmap_params = CostmapParams(inscribed_radius=params.inscribed_radius)
    nav_params = dataclasses.replace(LOCAL_NAV, moving_obstacles=params.give_way)
    si = SharedIntelligence(si_params, rl)
    stack = NavStack(sim, costmap_params, nav_params, track=params.give_way or si.uses_tracks())
    navigator = stack.navigator
    handover = SubgoalHandover(si_params.subgoal_min_change)
    user = SimulatedUser(targets, user_params, seed=seed)
    dt = sim.config.dt
    decide_every = max(1, round(1.0 / (si_params.decision_rate * dt)))
    user_every = max(1, round(1.0 / (user_params.rate * dt)))
    clearance_every = max(1, round(0.1 / dt))
    pending_snapshots = sorted(snapshot_times)
    trajectory, clearance, commands, legs, snapshots = [(sim.time, *sim.pose[:2])], [], [], [], []
    ticks = 0
    if recorder is not None:
        recorder.run_config(sim.time, run_config(system, seed, rl, si_params, user_params, params, costmap_params,
                                                  sim.config.dt))
        recorder.tf_static(sim.time)
        recorder.stack_step(stack)
    while not user.done:
        start_time, decisions, inputs_before = sim.time, 0, user.inputs
        outcome: tuple[bool, bool, str] | None = None
        while outcome is None:
            tick = stack.step()
            ticks += 1
            if recorder is not None:
                recorder.stack_step(stack, tick)
            pose = sim.pose
            trajectory.append((sim.time, pose.x, pose.y))
            if ticks % clearance_every == 0:
                clearance.append(float(sim.scene.clearance(np.array([pose[:2]]))[0][0]) - sim.config.robot.radius)
            if tick.collisions:
                outcome = (False, True, f"collision with {tick.collisions[0].obstacle}")
                break
            if user.reached(pose):
                if recorder is not None:
                    recorder.event(sim.time, "GOAL_REACHED", pose, f"target {user.index + 1} of {len(targets)}")
                outcome = (True, False, "reached")
                break
            if ticks % user_every == 0:
                command = user.observe(pose, sim.time)
                if command is not Command.NONE:
                    si.command(command, sim.time, sim.odom_pose)
                    commands.append((sim.time, int(command)))
                    if recorder is not None:
                        recorder.user_command(sim.time, command)
            if ticks % decide_every == 0:
                if decisions == params.max_decisions:
                    outcome = (False, False, "too many decisions")
                    break
                decisions += 1
                grid, odom = stack.grid, sim.odom_pose
                # The tracks as the shared-intelligence node gets them (/sinav/tracks, what a
                # recording holds), so that a replay recomputes the same decisions.
                decision = si.decide(grid, odom, sim.time, stack.track_reports())
                if recorder is not None:
                    recorder.policy_grids(sim.time, decision, grid)
                    recorder.decision(sim.time, decision)
                if pending_snapshots and sim.time >= pending_snapshots[0]:
                    pending_snapshots.pop(0)
                    snapshots.append(Snapshot(sim.time, tuple(odom), grid, decision))
                if handover.offer(decision.subgoal, navigator.status is NavStatus.ACTIVE):
                    navigator.set_goal(*decision.subgoal, now=sim.time)
                    stack.replan()
        reached, collided, reason = outcome
        legs.append(LegResult(user.index + 1, reached, collided, reason, sim.time - start_time, decisions,
                              user.inputs - inputs_before))
        if progress is not None:
            progress.update(1)
        if not reached:
            following = targets[user.index + 1] if user.index + 1 < len(targets) else None
            sim.teleport(_restart_pose(sim, targets[user.index], following, params.restart_clearance))
            stack.reset_perception()
            if recorder is not None:
                recorder.event(sim.time, "RESET", sim.pose, "teleport")
                recorder.stack_step(stack)
            si.reset()
            handover.reset()
            ticks = 0
            trajectory.append((sim.time, math.nan, math.nan))   # a jump, not a path: breaks the line
            trajectory.append((sim.time, *sim.pose[:2]))
        user.next_target()
    sim.set_command(0.0, 0.0)
    return RunResult(system, seed, legs, np.array(trajectory), np.array(clearance), commands, snapshots)

