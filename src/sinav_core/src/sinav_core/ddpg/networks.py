"""Actor and critic networks (thesis §4.2.3, docs/design.md "DDPG").

Hidden layers: Linear (He-normal init, zero bias) -> optional BatchNorm1d -> ReLU. The output layers
start small (uniform ±3e-3, as in Lillicrap et al. 2016) so that the initial policy and Q are near
zero. The actor ends in tanh scaled to the action's upper bound; the lower bound (|a| >= 0.02 m per
axis, so the robot always moves) is applied to the executed action by :func:`executed_action`,
outside the network, because it is not differentiable.

``state_scale`` and ``action_scale`` divide the inputs (1: raw metres, as in the thesis). Offsets
of up to 2 m next to actions of at most 0.25 m leave the critic's first layer nearly blind to the
action, so the improved config scales both to about [-1, 1].
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["Actor", "Critic", "StateFeatures", "executed_action"]


def _mlp(sizes: Sequence[int], batch_norm: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for fan_in, fan_out in zip(sizes, sizes[1:]):
        linear = nn.Linear(fan_in, fan_out)
        nn.init.kaiming_normal_(linear.weight, nonlinearity="relu")
        nn.init.zeros_(linear.bias)
        layers.append(linear)
        if batch_norm:
            layers.append(nn.BatchNorm1d(fan_out))
        layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def _output(fan_in: int, fan_out: int) -> nn.Linear:
    layer = nn.Linear(fan_in, fan_out)
    nn.init.uniform_(layer.weight, -3e-3, 3e-3)
    nn.init.uniform_(layer.bias, -3e-3, 3e-3)
    return layer


class StateFeatures(nn.Module):
    """The networks' view of a state: divided by ``scale``, and with ``goal_direction`` the goal
    offset's unit vector appended. Near the goal the offset (the state's first two values) is
    almost zero, so a network reading only the offset outputs almost the same action for every
    direction and dithers there; the unit vector says where the goal is at any distance.

    With ``normalize`` the state is standardised instead, (s - mean) / std, with the buffers
    ``state_mean`` and ``state_std`` (TD3+BC's dataset statistics; identity until set): they are part
    of the module's state dict, so a policy file carries them to every user."""

    def __init__(self, state_dim: int, scale: float = 1.0, goal_direction: bool = False,
                 normalize: bool = False) -> None:
        super().__init__()
        self.scale, self.goal_direction, self.normalize = scale, goal_direction, normalize
        self.size = state_dim + 2 * goal_direction
        if normalize:
            self.register_buffer("state_mean", torch.zeros(state_dim))
            self.register_buffer("state_std", torch.ones(state_dim))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        features = (state - self.state_mean) / self.state_std if self.normalize else state / self.scale
        if not self.goal_direction:
            return features
        offset = state[..., :2]
        return torch.cat([features, offset / offset.norm(dim=-1, keepdim=True).clamp(min=1e-6)], dim=-1)


class Actor(nn.Module):
    def __init__(self, state_dim: int, hidden: Sequence[int], upper_bound: float, action_dim: int = 2,
                 batch_norm: bool = False, state_scale: float = 1.0, goal_direction: bool = False,
                 normalize_states: bool = False) -> None:
        super().__init__()
        self.features = StateFeatures(state_dim, state_scale, goal_direction, normalize_states)
        self.body = _mlp([self.features.size, *hidden], batch_norm)
        self.head = _output(hidden[-1], action_dim)
        self.upper_bound = upper_bound

    def preactivation(self, state: torch.Tensor) -> torch.Tensor:
        """The head's output before tanh (penalised during training to keep tanh out of saturation)."""
        return self.head(self.body(self.features(state)))

    def squash(self, preactivation: torch.Tensor) -> torch.Tensor:
        """tanh scaled to the action's upper bound."""
        return self.upper_bound * torch.tanh(preactivation)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.squash(self.preactivation(state))


class Critic(nn.Module):
    def __init__(self, state_dim: int, hidden: Sequence[int], action_dim: int = 2, batch_norm: bool = False,
                 state_scale: float = 1.0, action_scale: float = 1.0, goal_direction: bool = False,
                 normalize_states: bool = False) -> None:
        super().__init__()
        self.features = StateFeatures(state_dim, state_scale, goal_direction, normalize_states)
        self.body = _mlp([self.features.size + action_dim, *hidden], batch_norm)
        self.head = _output(hidden[-1], 1)
        self.action_scale = action_scale

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        inputs = torch.cat([self.features(state), action / self.action_scale], dim=-1)
        return self.head(self.body(inputs)).squeeze(-1)


def executed_action(action: torch.Tensor, lower_bound: float) -> torch.Tensor:
    """Push each component to at least ``lower_bound`` in magnitude, keeping its sign (0 -> +)."""
    sign = torch.where(action < 0, -1.0, 1.0)
    return sign * torch.clamp(action.abs(), min=lower_bound)
