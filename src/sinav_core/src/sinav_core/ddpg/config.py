"""Agent configuration: one typed dataclass, loadable from YAML (the 13 thesis agents ship as files
in sinav_core/config/agents/). Field comments document the meaning; the defaults are the thesis'
plain DDPG."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import yaml

__all__ = ["AgentConfig", "ConfigError", "load_config", "CONFIG_DIR"]

CONFIG_DIR = Path(__file__).resolve().parents[3] / "config" / "agents"


class ConfigError(ValueError):
    """A configuration file that cannot be used; names the file and the field."""


@dataclass(frozen=True)
class AgentConfig:
    name: str = "agent"
    state_size: int = 14                    # 8: goal offset + 6 distances; 14: goal offset + 6 (dx, dy);
                                            # sector state: 2 + sectors
    sectors: int = 0                        # > 0: the sector state (free distance per angular sector) instead of clusters
    batch_norm: bool = False                # BatchNorm1d after each hidden Linear
    actor_hidden: tuple[int, ...] = (400, 400, 400)
    critic_hidden: tuple[int, ...] = (400, 400, 400)
    collision_reward: float = -200.0        # terminal reward on collision (or subgoal in inscribed/lethal cost)
    goal_reward: float = 10.0               # terminal reward when the goal is within goal_tolerance
    goal_tolerance: float = 0.2             # [m]
    step_reward: float = 0.0                # added to every action's reward (< 0: a time cost; the thesis: 0)
    attraction: float = 100.0               # alpha: attractive gain of the APF reward (eq. 4.14)
    repulsion: float = 4.0                  # delta ("gamma" in the thesis tables): repulsive gain (eq. 4.16)
    repulsion_k: float = 0.8                # k in 1 / (k + l_i)
    action_upper: float = 0.25              # [m] per axis
    action_lower: float = 0.02              # [m] per axis, magnitude
    batch_size: int = 64
    buffer_size: int = 50_000
    discount: float = 0.99
    tau: float = 0.001                      # polyak factor of the target networks
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    noise: str = "ou"                       # "ou" (Ornstein-Uhlenbeck) or "gaussian" (decaying)
    noise_sigma: float = 0.008
    noise_theta: float = 0.15
    noise_decay: float = 0.998              # gaussian only: sigma factor per episode
    noise_min_sigma: float = 0.005          # gaussian only: the decay stops here
    # TD3 (Fujimoto et al. 2018) refinements; the defaults give the thesis' plain DDPG.
    twin_critics: bool = False              # two critics, the target takes their minimum (less overestimation)
    policy_delay: int = 1                   # actor and target-network updates every N critic updates
    target_noise: float = 0.0               # [m] std of the Gaussian added to the target action (smoothing)
    target_noise_clip: float = 0.0          # [m] bound of that noise
    grad_clip: float = 0.0                  # max global gradient norm of each network (0: no clipping)
    normalize_inputs: bool = False          # divide network inputs: offsets by l_max (2 m), actions by action_upper
    goal_direction: bool = False            # also feed the networks the goal offset's unit vector
                                            # (says where the goal is even right next to it)
    preactivation_penalty: float = 0.0      # actor loss + this x mean(max(|pre-tanh| - free, 0)^2): keeps tanh unsaturated
    preactivation_free: float = 0.0         # pre-tanh magnitude the penalty leaves alone (2: tanh up to 0.96)
    max_actions: int = 70                   # per episode; reaching it truncates (bootstraps)
    episodes: int = 1250
    warmup_steps: int = 64                  # transitions before the first update
    updates_per_step: int = 1               # gradient updates per environment step (the thesis: 1)
    world: str = "office"                   # training world
    unchecked_goals: float = 0.0            # share of episodes whose goal skips the reachability check, like a
                                            # test goal (may lie on or behind an obstacle; the thesis: 0)
    # Offline training (TD3+BC, Fujimoto & Gu 2021); the defaults leave online training as it was.
    bc_alpha: float = 0.0                   # > 0: actor loss -alpha/mean|Q| * Q(s, pi(s)) + MSE(pi(s)/a_max, a/a_max)
    normalize_states: bool = False          # states (s - mean) / std with the dataset's statistics, stored in the
                                            # networks (so every user of the policy file applies them)


def load_config(path: str | Path, **overrides) -> AgentConfig:
    """A YAML file's fields over the defaults (unknown fields are an error), then ``overrides``."""
    path = Path(path)
    if not path.is_file() and (CONFIG_DIR / f"{path}.yaml").is_file():
        path = CONFIG_DIR / f"{path}.yaml"
    elif not path.is_file():
        shipped = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
        raise ConfigError(f"{path}: no such agent config file or shipped config; shipped: {shipped}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read config: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of fields, got {type(data).__name__}")
    known = {f.name: f for f in dataclasses.fields(AgentConfig)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{path}: unknown field(s) {unknown}")
    values = {**data, **{k: v for k, v in overrides.items() if v is not None}}
    for key in ("actor_hidden", "critic_hidden"):
        if key in values:
            if not (isinstance(values[key], (list, tuple)) and values[key] and all(isinstance(n, int) and n > 0
                                                                                  for n in values[key])):
                raise ConfigError(f"{path}, field '{key}': expected a list of positive layer sizes, got {values[key]!r}")
            values[key] = tuple(values[key])
    sectors = values.get("sectors", 0)
    if not (isinstance(sectors, int) and sectors >= 0):
        raise ConfigError(f"{path}, field 'sectors': must be an integer >= 0, got {sectors!r}")
    allowed = (2 + sectors,) if sectors else (8, 14)
    if values.get("state_size", 14) not in allowed:
        raise ConfigError(f"{path}, field 'state_size': must be {' or '.join(map(str, allowed))}"
                          f"{' (2 + sectors)' if sectors else ''}, got {values.get('state_size', 14)!r}")
    if not 0.0 <= values.get("unchecked_goals", 0.0) <= 1.0:
        raise ConfigError(f"{path}, field 'unchecked_goals': must be a share in [0, 1], "
                          f"got {values['unchecked_goals']!r}")
    if values.get("noise", "ou") not in ("ou", "gaussian"):
        raise ConfigError(f"{path}, field 'noise': must be 'ou' or 'gaussian', got {values['noise']!r}")
    if values.get("bc_alpha", 0.0) < 0:
        raise ConfigError(f"{path}, field 'bc_alpha': must be >= 0, got {values['bc_alpha']!r}")
    for key in ("policy_delay", "updates_per_step"):
        if not (isinstance(values.get(key, 1), int) and values.get(key, 1) >= 1):
            raise ConfigError(f"{path}, field '{key}': must be an integer >= 1, got {values[key]!r}")
    return AgentConfig(**values)
