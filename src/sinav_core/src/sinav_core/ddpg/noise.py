"""Exploration noise: Ornstein-Uhlenbeck (the thesis' choice) and decaying Gaussian. Both carry
their random state, so a resumed training continues the same noise stream."""

from __future__ import annotations

import numpy as np

__all__ = ["OrnsteinUhlenbeckNoise", "GaussianNoise"]


class OrnsteinUhlenbeckNoise:
    """x <- x + theta (mu - x) dt + sigma sqrt(dt) N(0, 1)  (temporally correlated)."""

    def __init__(self, size: int, sigma: float = 0.008, theta: float = 0.15, mu: float = 0.0, dt: float = 1.0,
                 seed: int = 0) -> None:
        self.size, self.sigma, self.theta, self.mu, self.dt = size, sigma, theta, mu, dt
        self.rng = np.random.default_rng(seed)
        self.reset()

    def reset(self) -> None:
        self.x = np.full(self.size, self.mu, dtype=np.float64)

    def sample(self) -> np.ndarray:
        self.x = (self.x + self.theta * (self.mu - self.x) * self.dt
                  + self.sigma * np.sqrt(self.dt) * self.rng.standard_normal(self.size))
        return self.x.astype(np.float32)

    def end_episode(self) -> None:
        self.reset()

    def state_dict(self) -> dict:
        return {"x": self.x.copy(), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.x = np.asarray(state["x"], dtype=np.float64)
        self.rng.bit_generator.state = state["rng"]


class GaussianNoise:
    """Independent N(0, sigma) per step; sigma decays by ``decay`` per episode down to ``min_sigma``."""

    def __init__(self, size: int, sigma: float = 0.05, decay: float = 0.998, min_sigma: float = 0.005,
                 seed: int = 0) -> None:
        self.size, self.sigma, self.decay, self.min_sigma = size, sigma, decay, min_sigma
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        pass

    def sample(self) -> np.ndarray:
        return (self.sigma * self.rng.standard_normal(self.size)).astype(np.float32)

    def end_episode(self) -> None:
        self.sigma = max(self.min_sigma, self.sigma * self.decay)

    def state_dict(self) -> dict:
        return {"sigma": self.sigma, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.sigma = state["sigma"]
        self.rng.bit_generator.state = state["rng"]
