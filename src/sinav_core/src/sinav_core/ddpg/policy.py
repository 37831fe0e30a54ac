"""Trained policies as small files: the actor's weights and the agent config, without the critic,
optimizers or replay buffer of a training checkpoint (what ships in models/)."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import torch

from sinav_core.ddpg.agent import DDPG
from sinav_core.ddpg.config import AgentConfig, ConfigError, load_config
from sinav_core.params import from_mapping, to_mapping

__all__ = ["SHIPPED_POLICY", "PolicyFileError", "agent_config", "export_policy", "atomic_save", "load_agent",
           "save_policy"]

#: The pretrained improved agent 4 (docs/training.md): sinav_core/models/sinav_agent4.pt.
SHIPPED_POLICY = Path(__file__).resolve().parents[3] / "models" / "sinav_agent4.pt"


def atomic_save(value: dict, path: str | Path) -> Path:
    """torch.save to a temporary file, then renamed over the old one: a crash never leaves half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save(value, tmp)
    os.replace(tmp, path)
    return path


def save_policy(path: str | Path, actor: dict, config: AgentConfig, episodes: int,
                stats: dict | None = None) -> Path:
    """Write a policy file atomically: actor weights, the config, the training episodes behind it
    and (if evaluated during training) its evaluation."""
    return atomic_save({"actor": actor, "episodes": episodes, "training_eval": stats, "config": to_mapping(config)},
                       path)


def export_policy(run_dir: str | Path, out: str | Path, best: bool = False, episode: int | None = None) -> Path:
    """Write ``out`` from a `sinav train` run directory: the last actor of checkpoint.pt, with
    ``best`` the best-evaluated one (best_actor.pt), with ``episode`` the one evaluated after that
    many episodes (actors/episode_NNNNN.pt)."""
    run_dir = Path(run_dir)
    config = load_config(run_dir / "config.yaml")
    if best or episode is not None:
        source = run_dir / "best_actor.pt" if best else run_dir / "actors" / f"episode_{episode:05d}.pt"
        if not source.is_file():
            raise FileNotFoundError(f"{source}: no such evaluated actor in {run_dir}")
        state = torch.load(source, weights_only=False)
        return save_policy(out, state["actor"], config, state["episodes"], state["training_eval"])
    state = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    return save_policy(out, state["agent"]["actor"], config, state["episode"])


class PolicyFileError(ValueError):
    """A policy or checkpoint file that cannot be loaded; names the file and the reason."""


def load_agent(path: str | Path, **overrides) -> DDPG:
    """A DDPG agent from a policy file or a training checkpoint (for inference)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such policy or checkpoint file")
    try:
        return _load_agent(path, overrides)
    except (RuntimeError, KeyError, TypeError, EOFError, pickle.UnpicklingError, ConfigError) as exc:
        raise PolicyFileError(f"{path}: not a usable policy or checkpoint file: {exc}") from exc


def agent_config(source: str | Path) -> AgentConfig:
    """The config of a policy or checkpoint file (``.pt``), or of a config name / YAML file."""
    return load_agent(source).config if str(source).endswith(".pt") else load_config(source)


def _check_shapes(expected: dict, stored: dict, config: AgentConfig) -> None:
    """The first weight whose shape differs, named with both shapes (its input width is the state
    size plus what the config adds, e.g. the goal direction)."""
    for name, tensor in expected.items():
        if name in stored and tuple(stored[name].shape) != tuple(tensor.shape):
            raise RuntimeError(f"actor weight '{name}' has shape {tuple(stored[name].shape)}, but the config "
                               f"(state_size {config.state_size}) needs {tuple(tensor.shape)}")


def _load_agent(path: Path, overrides: dict) -> DDPG:
    state = torch.load(path, weights_only=False)
    if not isinstance(state, dict):
        raise TypeError(f"expected a dict of tensors and config, got {type(state).__name__}")
    if "actor" in state:
        agent = DDPG(from_mapping(AgentConfig, state["config"], f"{path} [config]", error=ConfigError, **overrides))
        _check_shapes(agent.actor.state_dict(), state["actor"], agent.config)
        agent.actor.load_state_dict(state["actor"])
        return agent
    config = load_config(path.parent / "config.yaml", **overrides)
    agent = DDPG(config)
    agent.load_state_dict(state["agent"])
    return agent
