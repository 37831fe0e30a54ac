"""Agent configuration: one typed dataclass read by the typed loader (:mod:`sinav_core.params`) from
YAML (the 13 thesis agents ship as files in sinav_core/config/agents/) and from policy files. Each
field's help says what it means and what it may be; the defaults are the thesis' plain DDPG."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from sinav_core.params import ParamsError, from_yaml, param, to_mapping
from sinav_core.preprocessing.state import StateParams, check_state_size

__all__ = ["AgentConfig", "ConfigError", "config_path", "load_config", "save_config", "CONFIG_DIR"]

CONFIG_DIR = Path(__file__).resolve().parents[3] / "config" / "agents"


class ConfigError(ParamsError):
    """A configuration file that cannot be used; names the file and the field."""


@dataclass(frozen=True)
class AgentConfig:
    name: str = param("agent", "the config's name (run directories and policy files carry it)")
    state_size: int = param(StateParams.state_size, "8: goal offset + 6 distances; 14: goal offset + 6 (dx, dy); "
                                                    "sector state: 2 + sectors")
    sectors: int = param(StateParams.sectors, "> 0: the sector state (free distance per angular sector) instead of "
                                              "clusters", at_least=0)
    movers: int = param(StateParams.movers, "> 0: the state also holds the N nearest tracked moving obstacles' "
                                            "(dx, dy, vx, vy) (the tracker runs; state_size + 4 N)", at_least=0)
    give_way: bool = param(False, "the planner executing the subgoals gives way to tracked moving obstacles (its "
                                  "moving-obstacle guard; the thesis: no)")
    batch_norm: bool = param(False, "BatchNorm1d after each hidden Linear")
    actor_hidden: tuple[int, ...] = param((400, 400, 400), "the actor's hidden layer sizes", above=0, min_items=1)
    critic_hidden: tuple[int, ...] = param((400, 400, 400), "the critic's hidden layer sizes", above=0, min_items=1)
    collision_reward: float = param(-200.0, "terminal reward on collision (or subgoal in inscribed/lethal cost)")
    goal_reward: float = param(10.0, "terminal reward when the goal is within goal_tolerance")
    goal_tolerance: float = param(0.2, "[m]", above=0)
    step_reward: float = param(0.0, "added to every action's reward (< 0: a time cost; the thesis: 0)")
    attraction: float = param(100.0, "alpha: attractive gain of the APF reward (eq. 4.14)")
    repulsion: float = param(4.0, "delta (\"gamma\" in the thesis tables): repulsive gain (eq. 4.16)")
    repulsion_k: float = param(0.8, "k in 1 / (k + l_i)", above=0)
    action_upper: float = param(0.25, "[m] per axis", above=0)
    action_lower: float = param(0.02, "[m] per axis, magnitude", at_least=0)
    batch_size: int = param(64, "transitions per update", at_least=1)
    buffer_size: int = param(50_000, "replay buffer capacity [transitions]", at_least=1)
    discount: float = param(0.99, "gamma", at_least=0, at_most=1)
    tau: float = param(0.001, "polyak factor of the target networks", above=0, at_most=1)
    actor_lr: float = param(1e-3, "Adam learning rate of the actor", above=0)
    critic_lr: float = param(1e-3, "Adam learning rate of the critic(s)", above=0)
    noise: str = param("ou", "ou (Ornstein-Uhlenbeck) or gaussian (decaying)", choices=("ou", "gaussian"))
    noise_sigma: float = param(0.008, "exploration noise std [m]", at_least=0)
    noise_theta: float = param(0.15, "ou only: mean reversion", at_least=0)
    noise_decay: float = param(0.998, "gaussian only: sigma factor per episode", above=0, at_most=1)
    noise_min_sigma: float = param(0.005, "gaussian only: the decay stops here", at_least=0)
    # TD3 (Fujimoto et al. 2018) refinements; the defaults give the thesis' plain DDPG.
    twin_critics: bool = param(False, "two critics, the target takes their minimum (less overestimation)")
    policy_delay: int = param(1, "actor and target-network updates every N critic updates", at_least=1)
    target_noise: float = param(0.0, "[m] std of the Gaussian added to the target action (smoothing)", at_least=0)
    target_noise_clip: float = param(0.0, "[m] bound of that noise", at_least=0)
    grad_clip: float = param(0.0, "max global gradient norm of each network (0: no clipping)", at_least=0)
    normalize_inputs: bool = param(False, "divide network inputs: offsets by l_max (2 m), actions by action_upper")
    goal_direction: bool = param(False, "also feed the networks the goal offset's unit vector (says where the goal "
                                        "is even right next to it)")
    preactivation_penalty: float = param(0.0, "actor loss + this x mean(max(|pre-tanh| - free, 0)^2): keeps tanh "
                                              "unsaturated", at_least=0)
    preactivation_free: float = param(0.0, "pre-tanh magnitude the penalty leaves alone (2: tanh up to 0.96)",
                                      at_least=0)
    max_actions: int = param(70, "per episode; reaching it truncates (bootstraps)", at_least=1)
    episodes: int = param(1250, "training episodes", at_least=1)
    warmup_steps: int = param(64, "transitions before the first update", at_least=0)
    updates_per_step: int = param(1, "gradient updates per environment step (the thesis: 1)", at_least=1)
    world: str = param("office", "training world")
    unchecked_goals: float = param(0.0, "share of episodes whose goal skips the reachability check, like a test "
                                        "goal (may lie on or behind an obstacle; the thesis: 0)", at_least=0, at_most=1)
    # Offline training (TD3+BC, Fujimoto & Gu 2021); the defaults leave online training as it was.
    bc_alpha: float = param(0.0, "> 0: actor loss -alpha/mean|Q| * Q(s, pi(s)) + MSE(pi(s)/a_max, a/a_max)",
                            at_least=0)
    normalize_states: bool = param(False, "states (s - mean) / std with the dataset's statistics, stored in the "
                                          "networks (so every user of the policy file applies them)")

    def __post_init__(self) -> None:
        check_state_size(self.state_size, self.sectors, self.movers)


def config_path(name_or_path: str | Path) -> Path:
    """A shipped config's file for a bare name (``sinav_agent4``), else the path itself."""
    path = Path(name_or_path)
    if not path.is_file() and (CONFIG_DIR / f"{path}.yaml").is_file():
        return CONFIG_DIR / f"{path}.yaml"
    if not path.is_file():
        shipped = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
        raise ConfigError(f"{path}: no such agent config file or shipped config; shipped: {shipped}")
    return path


def load_config(name_or_path: str | Path, **overrides) -> AgentConfig:
    """A YAML file's fields (or a shipped config's) over the defaults, then the non-None ``overrides``;
    every field is checked (:mod:`sinav_core.params`)."""
    return from_yaml(AgentConfig, config_path(name_or_path), error=ConfigError, **overrides)


def save_config(config: AgentConfig, path: str | Path) -> Path:
    """Write ``config`` as the YAML file :func:`load_config` reads (a run directory's config.yaml)."""
    path = Path(path)
    path.write_text(yaml.safe_dump(to_mapping(config)))
    return path
