"""DDPG (Lillicrap et al. 2016) for the subgoal policy.

Critic: minimise (Q(s, a) - y)^2 with y = r + gamma * (1 - terminated) * Q'(s', mu'(s')).
Actor: maximise Q(s, mu(s)).  Targets: theta' <- tau theta + (1 - tau) theta'  (polyak).
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from sinav_core.ddpg.buffer import Batch
from sinav_core.ddpg.config import AgentConfig
from sinav_core.ddpg.networks import Actor, Critic, executed_action
from sinav_core.ddpg.noise import GaussianNoise, OrnsteinUhlenbeckNoise

__all__ = ["DDPG", "UpdateInfo", "polyak_update"]


class UpdateInfo(NamedTuple):
    critic_loss: float
    actor_loss: float
    mean_q: float


def polyak_update(source: nn.Module, target: nn.Module, tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, for parameters and BatchNorm running statistics
    (one fused lerp over all floating tensors; integer counters are copied)."""
    with torch.no_grad():
        pairs = list(zip(source.state_dict().values(), target.state_dict().values()))
        floats = [(s, t) for s, t in pairs if t.dtype.is_floating_point]
        torch._foreach_lerp_([t for _, t in floats], [s for s, _ in floats], tau)
        for s, t in pairs:
            if not t.dtype.is_floating_point:
                t.copy_(s)


class DDPG:
    def __init__(self, config: AgentConfig, seed: int = 0) -> None:
        self.config = config
        torch.manual_seed(seed)
        dim = config.state_size
        self.actor = Actor(dim, config.actor_hidden, config.action_upper, batch_norm=config.batch_norm)
        self.critic = Critic(dim, config.critic_hidden, batch_norm=config.batch_norm)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for target in (self.actor_target, self.critic_target):
            target.eval()
            target.requires_grad_(False)
        # The fused (single-kernel) Adam is the fastest on the CPU; same arithmetic as the default.
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr, fused=True)
        if config.noise == "ou":
            self.noise = OrnsteinUhlenbeckNoise(2, config.noise_sigma, config.noise_theta, seed=seed + 1)
        else:
            self.noise = GaussianNoise(2, config.noise_sigma, config.noise_decay, seed=seed + 1)
        self.updates = 0

    @torch.no_grad()
    def act(self, state: np.ndarray, explore: bool) -> np.ndarray:
        """The subgoal offset (dx, dy) to execute: actor output (+ noise), clipped to the upper
        bound and pushed to the lower bound."""
        self.actor.eval()
        action = self.actor(torch.as_tensor(state, dtype=torch.float32)[None])[0]
        if explore:
            action = action + torch.from_numpy(self.noise.sample())
        upper = self.config.action_upper
        return executed_action(action.clamp(-upper, upper), self.config.action_lower).numpy()

    @torch.no_grad()
    def q_value(self, state: np.ndarray, action: np.ndarray) -> float:
        self.critic.eval()
        return float(self.critic(torch.as_tensor(state, dtype=torch.float32)[None],
                                 torch.as_tensor(action, dtype=torch.float32)[None])[0])

    def update(self, batch: Batch) -> UpdateInfo:
        self.actor.train()
        self.critic.train()
        with torch.no_grad():
            next_q = self.critic_target(batch.next_states, self.actor_target(batch.next_states))
            target = batch.rewards + self.config.discount * batch.not_terminated * next_q
        q = self.critic(batch.states, batch.actions)
        critic_loss = nn.functional.mse_loss(q, target)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()

        # The actor's gradient flows through the critic, but the critic's weights need none here.
        self.critic.requires_grad_(False)
        actor_loss = -self.critic(batch.states, self.actor(batch.states)).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)

        polyak_update(self.actor, self.actor_target, self.config.tau)
        polyak_update(self.critic, self.critic_target, self.config.tau)
        self.updates += 1
        return UpdateInfo(critic_loss.item(), actor_loss.item(), q.detach().mean().item())

    def state_dict(self) -> dict:
        return {name: getattr(self, name).state_dict() for name in
                ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer", "noise")} \
            | {"updates": self.updates, "torch_rng": torch.get_rng_state()}

    def load_state_dict(self, state: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer",
                     "noise"):
            getattr(self, name).load_state_dict(state[name])
        self.updates = state["updates"]
        torch.set_rng_state(state["torch_rng"])
