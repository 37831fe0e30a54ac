"""Uniform replay buffer with typed batches (Stable-Baselines3 style).

``terminated`` marks true terminal transitions (goal, collision): their targets do not bootstrap.
Truncations (the 70-action limit) are stored as non-terminal, so they bootstrap from the next state.
"""

from __future__ import annotations

import mmap
from typing import NamedTuple

import numpy as np
import torch

__all__ = ["Batch", "ReplayBuffer"]


class Batch(NamedTuple):
    states: torch.Tensor        # (B, S)
    actions: torch.Tensor       # (B, A)
    rewards: torch.Tensor       # (B,)
    next_states: torch.Tensor   # (B, S)
    not_terminated: torch.Tensor  # (B,) 1.0 where the target bootstraps


class ReplayBuffer:
    _ARRAYS = ("states", "actions", "rewards", "next_states", "terminated")

    def __init__(self, capacity: int, state_dim: int, action_dim: int, seed: int = 0) -> None:
        self.capacity = capacity
        self.states = np.zeros((capacity, state_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, action_dim), dtype=np.float32)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.next_states = np.zeros((capacity, state_dim), dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.position = 0
        self.size = 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, state, action, reward: float, next_state, terminated: bool) -> None:
        i = self.position
        self.states[i], self.actions[i], self.rewards[i] = state, action, reward
        self.next_states[i], self.terminated[i] = next_state, float(terminated)
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        index = self.rng.integers(0, self.size, size=batch_size)
        return Batch(torch.from_numpy(self.states[index]), torch.from_numpy(self.actions[index]),
                     torch.from_numpy(self.rewards[index]), torch.from_numpy(self.next_states[index]),
                     torch.from_numpy(1.0 - self.terminated[index]))

    def share_memory(self) -> None:
        """Move the arrays into shared memory: a process forked afterwards (the training's learner)
        reads every transition stored from then on. Anonymous shared mappings, so untouched
        capacity costs no memory."""
        for name in self._ARRAYS:
            array = getattr(self, name)
            shared = np.frombuffer(mmap.mmap(-1, max(array.nbytes, 1)), dtype=array.dtype,
                                   count=array.size).reshape(array.shape)
            shared[:self.size] = array[:self.size]
            setattr(self, name, shared)

    def state_dict(self) -> dict:
        n = self.size
        arrays = {name: getattr(self, name)[:n].copy() for name in self._ARRAYS}
        return {**arrays, "position": self.position, "size": n, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        n = state["size"]
        for name in self._ARRAYS:
            getattr(self, name)[:n] = state[name]
        self.position, self.size = state["position"], n
        self.rng.bit_generator.state = state["rng"]
