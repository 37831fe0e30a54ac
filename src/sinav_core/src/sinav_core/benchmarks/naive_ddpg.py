"""The yardstick of ``sinav bench ddpg``: a DDPG / TD3 update as one writes it from the papers with
plain PyTorch, at an agent config's network sizes and batch, with none of sinav's speed measures.

Plain means: ``nn.Sequential`` MLPs, ``torch.optim.Adam`` with its defaults (one kernel per
parameter on the CPU), the actor's loss backpropagated through a critic whose weights still
collect gradients, and the target networks blended parameter by parameter in a Python loop. The
algorithm is the config's: twin critics, policy delay and target smoothing when it asks for them.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from sinav_core.ddpg.buffer import Batch
from sinav_core.ddpg.config import AgentConfig

__all__ = ["NaiveDDPG"]


def _mlp(sizes: list[int], batch_norm: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for fan_in, fan_out in zip(sizes, sizes[1:-1]):
        layers += [nn.Linear(fan_in, fan_out), *([nn.BatchNorm1d(fan_out)] if batch_norm else []), nn.ReLU()]
    layers.append(nn.Linear(sizes[-2], sizes[-1]))
    return nn.Sequential(*layers)


class NaiveDDPG:
    def __init__(self, config: AgentConfig, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.config = config
        inputs = config.state_size + 2 * config.goal_direction
        self.actor = _mlp([inputs, *config.actor_hidden, 2], config.batch_norm)
        self.critics = [_mlp([inputs + 2, *config.critic_hidden, 1], config.batch_norm)
                        for _ in range(2 if config.twin_critics else 1)]
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_targets = [copy.deepcopy(c) for c in self.critics]
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optimizers = [torch.optim.Adam(c.parameters(), lr=config.critic_lr) for c in self.critics]
        self.updates = 0

    def _inputs(self, states: torch.Tensor) -> torch.Tensor:
        if not self.config.goal_direction:
            return states
        offset = states[:, :2]
        return torch.cat([states, offset / offset.norm(dim=1, keepdim=True).clamp(min=1e-6)], dim=1)

    def _act(self, network: nn.Module, states: torch.Tensor) -> torch.Tensor:
        return self.config.action_upper * torch.tanh(network(states))

    def update(self, batch: Batch) -> None:
        config = self.config
        states, next_states = self._inputs(batch.states), self._inputs(batch.next_states)
        with torch.no_grad():
            next_actions = self._act(self.actor_target, next_states)
            if config.target_noise > 0:
                noise = (torch.randn_like(next_actions) * config.target_noise).clamp(
                    -config.target_noise_clip, config.target_noise_clip)
                next_actions = (next_actions + noise).clamp(-config.action_upper, config.action_upper)
            next_q = torch.min(torch.stack([t(torch.cat([next_states, next_actions], 1)).squeeze(1)
                                            for t in self.critic_targets]), dim=0).values
            target = batch.rewards + config.discount * batch.not_terminated * next_q
        for critic, optimizer in zip(self.critics, self.critic_optimizers):
            loss = nn.functional.mse_loss(critic(torch.cat([states, batch.actions], 1)).squeeze(1), target)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        self.updates += 1
        if self.updates % config.policy_delay:
            return
        actor_loss = -self.critics[0](torch.cat([states, self._act(self.actor, states)], 1)).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        with torch.no_grad():
            for network, target in [(self.actor, self.actor_target), *zip(self.critics, self.critic_targets)]:
                for p, p_target in zip(network.parameters(), target.parameters()):
                    p_target.copy_(config.tau * p + (1 - config.tau) * p_target)
