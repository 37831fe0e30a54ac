"""The shared-intelligence decision: the user's intent, the RL proposal, the five policy grids, their
fusion into a subgoal, and the hand-over of subgoals to the planner (thesis §4.1-4.2).

Nobody knows the destination. A LEFT / RIGHT command turns the intended direction by
``user_angle`` (45 deg); the intent point u_i lies ``user_distance`` ahead of the robot along it
until the command ages out after ``command_lifetime`` (:class:`UserIntent`). Without a live
command u_i is straight ahead at ``user_distance`` and the user grid is uniform. The
RL agent's goal is u_i (with ``rl_intent_memory``: along the last command's direction even after
it aged out); its action, a subgoal offset, becomes an attractor grid ``rl_reach`` metres along
the action's direction (0: at robot + action, as in the thesis).

Frames: everything here is in the costmap's (odom) frame; poses are (x, y, yaw).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from sinav_core.costgrid import CostGrid
from sinav_core.planner.moving import MovingObstacles, occupied_by_movers
from sinav_core.preprocessing import ClusterParams, find_clusters, rl_state
from sinav_core.si.params import SIParams
from sinav_core.si.policies import (Window, attractor_policy, direction_policy, distance_policy, fuse,
                                    obstacle_policy)
from sinav_core.tracking import Tracks, reported_movers
from sinav_sim.se2 import wrap_angle

__all__ = ["Command", "POLICY_NAMES", "RLProposal", "SharedIntelligence", "SIDecision", "SubgoalHandover",
           "UserIntent", "fuse_policies"]

#: [s] the obstacle policy's predictions of moving obstacles lie this far apart in time
PREDICTION_STEP = 0.25

#: Grid names in PolicyGrids messages and pictures, in fusion order (then "fused").
POLICY_NAMES = ("obstacle", "distance", "direction", "user", "rl")


class Command(enum.IntEnum):
    """sinav_msgs/UserCommand values."""

    NONE = 0
    LEFT = 1
    RIGHT = 2


class UserIntent:
    """The direction the user asked for with LEFT / RIGHT, until it ages out.

    A command turns the intended direction by ``user_angle``: from the robot's heading, or from the
    still-live previous command's direction (two quick LEFTs ask for 90 deg). The intent point u_i
    stays ``user_distance`` ahead of the robot along that world direction, so the robot turns and
    then keeps going that way instead of circling a fixed point it has passed."""

    def __init__(self, params: SIParams) -> None:
        self.params = params
        self.direction: float | None = None
        self.command = Command.NONE
        self.time = -math.inf

    def on_command(self, command: int, now: float, robot: tuple[float, float, float]) -> None:
        """Record a command given at time ``now`` with the robot at ``robot``; NONE changes nothing
        (a keyboard or decoder may repeat it as a heartbeat). Raises ValueError for unknown values."""
        valid = isinstance(command, (int, np.integer)) and not isinstance(command, bool) and command in iter(Command)
        if not valid:
            raise ValueError(f"unknown user command {command!r}; valid: 0 (NONE), 1 (LEFT), 2 (RIGHT)")
        command = Command(int(command))
        if command is Command.NONE:
            return
        side = 1.0 if command is Command.LEFT else -1.0
        base = self.direction if self.active(now) else robot[2]
        self.direction = wrap_angle(base + side * self.params.user_angle)
        self.command, self.time = command, now

    def active(self, now: float) -> bool:
        return self.direction is not None and now - self.time <= self.params.command_lifetime

    def goal(self, now: float, robot: tuple[float, float, float], remember: bool = False) -> tuple[float, float]:
        """u_i: ``user_distance`` ahead along the live command's direction, else along the heading
        (with ``remember``: along the last command's direction, live or not, once there was one)."""
        direction = self.direction if self.active(now) or (remember and self.direction is not None) else robot[2]
        d = self.params.user_distance
        return robot[0] + d * math.cos(direction), robot[1] + d * math.sin(direction)

    def reset(self) -> None:
        self.direction, self.command, self.time = None, Command.NONE, -math.inf


class RLProposal:
    """A trained DDPG actor proposing a subgoal offset towards u_i from the pre-processing state."""

    def __init__(self, agent, clusters: ClusterParams | None = None, name: str = "rl",
                 source: str | None = None) -> None:
        self.agent = agent
        self.config = agent.config
        self.clusters = clusters or ClusterParams()
        self.name = name
        self.source = source        # the policy file, when known (recorded with a run for its replay)

    def propose(self, grid: CostGrid, robot: tuple[float, float], goal: tuple[float, float],
                tracks: Tracks | None = None, now: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(state, action): the state the config asks for (sector or cluster state, with its mover
        features from ``tracks`` at ``now``) and the actor's deterministic action (dx, dy) [m],
        world-aligned."""
        clusters = [] if self.config.sectors else find_clusters(grid, robot, self.clusters)
        state = rl_state(grid, robot, goal, clusters, self.config.state_size, self.config.sectors,
                         self.config.movers, tracks, now)
        return state, self.agent.act(state, explore=False)


@dataclass(frozen=True)
class SIDecision:
    subgoal: tuple[float, float, float] | None   # odom frame; yaw along robot -> subgoal; None: no free cell
    grids: dict[str, np.ndarray]                 # every policy's grid and "fused"
    active: tuple[str, ...]                      # policies that shaped this decision
    fused_max: float                             # the normalised fused grid's maximum
    intent: tuple[float, float]                  # u_i, the user's intent point
    command: Command                             # the live command (NONE when aged out)
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))   # RL state (empty without RL)
    action: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))  # RL action


class SharedIntelligence:
    """Decides subgoals from the costmap window, the robot pose, the user's intent and (optionally)
    an RL proposal. Pure computation: the caller supplies time, pose and grid."""

    def __init__(self, params: SIParams | None = None, rl: RLProposal | None = None) -> None:
        self.params = params or SIParams()
        self.rl = rl
        self.intent = UserIntent(self.params)

    def command(self, command: int, now: float, robot: tuple[float, float, float]) -> None:
        self.intent.on_command(command, now, robot)

    def reset(self) -> None:
        self.intent.reset()

    def uses_tracks(self) -> bool:
        """Whether decisions read tracked obstacles: the predicted occupancy (``moving_horizon``) or
        an RL state with mover features."""
        return self.params.moving_horizon > 0 or (self.rl is not None and self.rl.config.movers > 0)

    def decide(self, grid: CostGrid, robot: tuple[float, float, float], now: float,
               tracks: Tracks | None = None) -> SIDecision:
        """The decision at ``now`` on ``grid`` from ``robot``; ``tracks``: the tracker's last report
        (its scan's time, the tracks, as /sinav/tracks carries them), whose moving obstacles' predicted
        occupancy the obstacle policy avoids (``moving_horizon``) and an RL state may hold."""
        goal = self.intent.goal(now, robot)
        user_active = self.intent.active(now)
        state = action = np.zeros(0, np.float32)
        rl_point = None
        movers = reported_movers(*tracks) if tracks is not None and self.params.moving_horizon > 0 else None
        if self.rl is not None:
            rl_goal = self.intent.goal(now, robot, remember=True) if self.params.rl_intent_memory else goal
            state, action = self.rl.propose(grid, robot[:2], rl_goal, tracks, now)
            dx, dy = float(action[0]), float(action[1])
            if self.params.rl_reach > 0:
                scale = self.params.rl_reach / max(math.hypot(dx, dy), 1e-9)
                dx, dy = dx * scale, dy * scale
            rl_point = (robot[0] + dx, robot[1] + dy)
        grids, subgoal, fused_max = fuse_policies(self.params, grid, robot, goal if user_active else None, rl_point,
                                                  movers=movers, now=now)
        active = ["obstacle", "distance", "direction"] + (["user"] if user_active else []) + (["rl"] if rl_point else [])
        return SIDecision(subgoal, grids, tuple(active), fused_max, goal,
                          self.intent.command if user_active else Command.NONE, state, action)


def fuse_policies(params: SIParams, grid: CostGrid, robot: tuple[float, float, float],
                  user_point: tuple[float, float] | None, rl_point: tuple[float, float] | None, *,
                  movers: MovingObstacles | None = None, now: float | None = None
                  ) -> tuple[dict[str, np.ndarray], tuple[float, float, float] | None, float]:
    """Every policy grid (user and RL uniform without their point) and "fused", the subgoal (odom
    frame, yaw along robot -> subgoal; None when every cell scores 0) and the fused maximum.
    ``movers``: the moving obstacles the obstacle policy avoids over ``moving_horizon`` (when they
    are current at ``now``: a stopped tracker's last word is not used)."""
    p = params
    if movers is not None and now is None:
        raise ValueError("fuse_policies: moving obstacles need the time 'now' to be predicted from")
    window = Window.around(grid, robot[:2])
    predicted = None
    if movers is not None and len(movers) and p.moving_horizon > 0 and movers.current_at(now):
        ahead = tuple(np.arange(0.0, p.moving_horizon + 1e-9, PREDICTION_STEP))
        predicted = occupied_by_movers(grid, movers, now, 0.0, ahead)
    grids = {
        "obstacle": obstacle_policy(window, p.obstacle_lambda, p.safety_radius, p.reachable_only, predicted),
        "distance": distance_policy(window, p.d_min, p.d_max),
        "direction": direction_policy(window, robot[2], p.sigma_direction),
        "user": attractor_policy(window, user_point, p.sigma_user),
        "rl": attractor_policy(window, rl_point, p.sigma_rl),
    }
    fused = fuse(window, [grids[name] for name in POLICY_NAMES])
    grids["fused"] = fused.grid
    subgoal = None
    if fused.cell is not None:
        x, y = window.point_of(*fused.cell)
        subgoal = (x, y, math.atan2(y - robot[1], x - robot[0]))
    return grids, subgoal, fused.maximum


class SubgoalHandover:
    """When to hand a new subgoal to the planner: when there is none, when the previous one ended
    (reached or given up), or when the new one moved at least ``min_change`` metres. Re-sending a
    nearly equal subgoal every cycle would reset the planner's progress clock for nothing; the
    planner replaces a goal without stopping, so a real change costs no pause."""

    def __init__(self, min_change: float) -> None:
        self.min_change = min_change
        self.current: tuple[float, float, float] | None = None

    def offer(self, subgoal: tuple[float, float, float] | None, executing: bool) -> bool:
        """Whether to send ``subgoal``; ``executing``: the planner still works on the current one."""
        if subgoal is None:
            return False
        if (self.current is None or not executing
                or math.hypot(subgoal[0] - self.current[0], subgoal[1] - self.current[1]) >= self.min_change):
            self.current = subgoal
            return True
        return False

    def reset(self) -> None:
        self.current = None
