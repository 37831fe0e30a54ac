"""DDPG (Lillicrap et al. 2016) for the subgoal policy, with TD3's refinements as options.

Critic: minimise (Q(s, a) - y)^2 with y = r + gamma * (1 - terminated) * Q'(s', mu'(s')).
Actor: maximise Q(s, mu(s)).  Targets: theta' <- tau theta + (1 - tau) theta'  (polyak).

TD3 (Fujimoto et al. 2018), each switched on by a config field: twin critics with
y = r + gamma (1 - terminated) min_i Q'_i(s', a'), target smoothing a' = clip(mu'(s') + clip(eps)),
and actor / target updates every ``policy_delay`` critic updates. They counter the overestimation
that made plain DDPG diverge here (docs/training.md). A penalty on the actor's pre-tanh output
keeps tanh out of saturation, where the actor's gradient vanishes and the policy freezes at the
action bounds.

TD3+BC (Fujimoto & Gu 2021, for offline training from a fixed dataset; ``bc_alpha`` > 0): the actor
loss is -lambda * mean Q(s, pi(s)) + MSE(pi(s) / a_max, a / a_max) with lambda = alpha / mean |Q|
(mean over the batch, not differentiated), so the policy improves on the dataset's actions but stays
near them, where the critic was trained; without the second term the actor chases the critic's
errors on actions the data never tried (extrapolation error). Actions enter the cloning term in
units of the bound (TD3+BC's actions lie in [-1, 1]). ``normalize_states``: the networks
standardise states with the dataset's mean and std (:meth:`DDPG.set_state_normalization`).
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
from sinav_core.preprocessing.state import L_MAX
from sinav_sim.seeding import noise_seed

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
        # Input scales: offsets by l_max (2 m), actions by their bound, when the config asks for it.
        state_scale, action_scale = (L_MAX, config.action_upper) if config.normalize_inputs else (1.0, 1.0)
        self.actor = Actor(dim, config.actor_hidden, config.action_upper, batch_norm=config.batch_norm,
                           state_scale=state_scale, goal_direction=config.goal_direction,
                           normalize_states=config.normalize_states)

        def critic() -> Critic:
            return Critic(dim, config.critic_hidden, batch_norm=config.batch_norm, state_scale=state_scale,
                          action_scale=action_scale, goal_direction=config.goal_direction,
                          normalize_states=config.normalize_states)

        self.critic = critic()
        self.critic_twin = critic() if config.twin_critics else None
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.critic_twin_target = copy.deepcopy(self.critic_twin)
        for target in (self.actor_target, self.critic_target, self.critic_twin_target):
            if target is not None:
                target.eval()
                target.requires_grad_(False)
        # The fused (single-kernel) Adam is the fastest on the CPU; same arithmetic as the default.
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        critics = [self.critic] if self.critic_twin is None else [self.critic, self.critic_twin]
        self._critic_parameters = [p for critic in critics for p in critic.parameters()]
        self.critic_optimizer = torch.optim.Adam(self._critic_parameters, lr=config.critic_lr, fused=True)
        if config.noise == "ou":
            self.noise = OrnsteinUhlenbeckNoise(2, config.noise_sigma, config.noise_theta, seed=noise_seed(seed))
        else:
            self.noise = GaussianNoise(2, config.noise_sigma, config.noise_decay, config.noise_min_sigma,
                                       seed=noise_seed(seed))
        self.updates = 0
        self._last_actor_loss = 0.0

    def networks(self) -> list[nn.Module]:
        return [n for n in (self.actor, self.critic, self.critic_twin, self.actor_target, self.critic_target,
                            self.critic_twin_target) if n is not None]

    def set_state_normalization(self, mean, std) -> None:
        """Standardise states in every network: (s - ``mean``) / ``std`` (TD3+BC: the dataset's mean and
        its std + 1e-3). Needs ``config.normalize_states``."""
        if not self.config.normalize_states:
            raise ValueError("set_state_normalization needs a config with normalize_states: true")
        mean = torch.as_tensor(np.asarray(mean), dtype=torch.float32)
        std = torch.as_tensor(np.asarray(std), dtype=torch.float32)
        if not bool((std > 0).all()):
            raise ValueError("state normalization: every std must be > 0")
        for network in self.networks():
            network.features.state_mean.copy_(mean)
            network.features.state_std.copy_(std)

    def _target_action(self, next_states: torch.Tensor) -> torch.Tensor:
        action = self.actor_target(next_states)
        config = self.config
        if config.target_noise > 0:
            noise = (torch.randn_like(action) * config.target_noise).clamp(-config.target_noise_clip,
                                                                          config.target_noise_clip)
            action = (action + noise).clamp(-config.action_upper, config.action_upper)
        return action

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
        """One critic step; the actor and the targets step every ``policy_delay`` calls (the
        reported actor loss is the latest one)."""
        config = self.config
        self.actor.train()
        self.critic.train()
        with torch.no_grad():
            next_action = self._target_action(batch.next_states)
            next_q = self.critic_target(batch.next_states, next_action)
            if self.critic_twin is not None:
                next_q = torch.minimum(next_q, self.critic_twin_target(batch.next_states, next_action))
            target = batch.rewards + config.discount * batch.not_terminated * next_q
        q = self.critic(batch.states, batch.actions)
        critic_loss = nn.functional.mse_loss(q, target)
        if self.critic_twin is not None:
            self.critic_twin.train()
            critic_loss = critic_loss + nn.functional.mse_loss(self.critic_twin(batch.states, batch.actions), target)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        if config.grad_clip > 0:
            nn.utils.clip_grad_norm_(self._critic_parameters, config.grad_clip)
        self.critic_optimizer.step()
        self.updates += 1

        if self.updates % config.policy_delay == 0:
            # The actor's gradient flows through the critic, but the critic's weights need none here.
            self.critic.requires_grad_(False)
            preactivation = self.actor.preactivation(batch.states)
            policy_action = self.actor.squash(preactivation)
            policy_q = self.critic(batch.states, policy_action)
            if config.bc_alpha > 0:
                # TD3+BC: lambda = alpha / mean |Q| keeps the two terms on the same scale.
                lam = config.bc_alpha / policy_q.abs().mean().detach().clamp(min=1e-6)
                cloning = nn.functional.mse_loss(policy_action / config.action_upper, batch.actions / config.action_upper)
                actor_loss = -lam * policy_q.mean() + cloning
            else:
                actor_loss = -policy_q.mean()
            if config.preactivation_penalty > 0:
                # Only beyond the free band (if set): pulling every output towards 0 can hold the
                # actor in the lower bound's dead zone (+-2 cm dithering) where the critic is flat.
                excess = (preactivation.abs() - config.preactivation_free).clamp(min=0.0)
                actor_loss = actor_loss + config.preactivation_penalty * excess.pow(2).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            if config.grad_clip > 0:
                nn.utils.clip_grad_norm_(self.actor.parameters(), config.grad_clip)
            self.actor_optimizer.step()
            self.critic.requires_grad_(True)
            self._last_actor_loss = actor_loss.item()

            polyak_update(self.actor, self.actor_target, config.tau)
            polyak_update(self.critic, self.critic_target, config.tau)
            if self.critic_twin is not None:
                polyak_update(self.critic_twin, self.critic_twin_target, config.tau)
        return UpdateInfo(critic_loss.item(), self._last_actor_loss, q.detach().mean().item())

    _STATEFUL = ("actor", "critic", "critic_twin", "actor_target", "critic_target", "critic_twin_target",
                 "actor_optimizer", "critic_optimizer", "noise")

    def state_dict(self) -> dict:
        return {name: getattr(self, name).state_dict() for name in self._STATEFUL if getattr(self, name) is not None} \
            | {"updates": self.updates, "last_actor_loss": self._last_actor_loss, "torch_rng": torch.get_rng_state()}

    def learner_state(self) -> dict:
        """What an update changes besides the weights: optimizer states, the update counter and the
        torch RNG (the training's learner process sends it for checkpoints)."""
        return {"actor_optimizer": self.actor_optimizer.state_dict(), "critic_optimizer": self.critic_optimizer.state_dict(),
                "updates": self.updates, "last_actor_loss": self._last_actor_loss, "torch_rng": torch.get_rng_state()}

    def load_learner_state(self, state: dict) -> None:
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.updates, self._last_actor_loss = state["updates"], state["last_actor_loss"]
        torch.set_rng_state(state["torch_rng"])

    def load_state_dict(self, state: dict) -> None:
        for name in self._STATEFUL:
            if getattr(self, name) is not None:
                getattr(self, name).load_state_dict(state[name])
        self.updates = state["updates"]
        self._last_actor_loss = state.get("last_actor_loss", 0.0)
        torch.set_rng_state(state["torch_rng"])
