"""Exploration noise for the DDPG family, eq. (1): mu'(s) = mu(s) + N.

Each process owns its RNG, so it checkpoints.
"""
from __future__ import annotations

import numpy as np


class OrnsteinUhlenbeckNoise:
    """x_{k+1} = x_k + theta (0 - x_k) dt + sigma sqrt(dt) n_k, n_k ~ N(0, I):
    temporally correlated noise.

    Its stationary variance is sigma^2 dt / (1 - (1 - theta dt)^2), which tends to
    sigma^2 / (2 theta) as dt -> 0.
    """

    def __init__(self, dim: int, theta: float, sigma: float, dt: float, seed: int):
        self.theta, self.sigma, self.dt = theta, sigma, dt
        self.rng = np.random.default_rng(seed)
        self.x = np.zeros(dim)

    def reset(self) -> None:
        """Called at each episode start: the process restarts from its mean."""
        self.x = np.zeros_like(self.x)

    def __call__(self) -> np.ndarray:
        xi = self.rng.standard_normal(self.x.shape)
        self.x = (self.x - self.theta * self.x * self.dt
                  + self.sigma * np.sqrt(self.dt) * xi)
        return self.x

    def stationary_variance(self) -> float:
        return self.sigma ** 2 * self.dt / (1.0 - (1.0 - self.theta * self.dt) ** 2)

    def variance_after(self, k: int) -> float:
        """The variance of x_k for a process restarted at 0, as at an episode's start.

        v_{k+1} = (1 - theta dt)^2 v_k + sigma^2 dt from v_0 = 0 sums to
        v_k = v (1 - (1 - theta dt)^{2k}), v the stationary variance.
        """
        decay = 1.0 - self.theta * self.dt  # x's factor per step
        return self.stationary_variance() * (1.0 - decay ** (2 * k))

    def state_dict(self) -> dict:
        return {"x": self.x.copy(), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.x = np.array(state["x"])
        self.rng.bit_generator.state = state["rng"]


class GaussianNoise(OrnsteinUhlenbeckNoise):
    """Independent N(0, sigma^2) at each step: the OU process without memory
    (theta dt = 1, sigma sqrt(dt) = sigma).
    """

    def __init__(self, dim: int, sigma: float, seed: int):
        super().__init__(dim, theta=1.0, sigma=sigma, dt=1.0, seed=seed)


def make_noise(kind: str, dim: int, theta: float, sigma: float, dt: float,
               seed: int) -> OrnsteinUhlenbeckNoise:
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(dim, theta, sigma, dt, seed)
    if kind == "gaussian":
        return GaussianNoise(dim, sigma, seed)
    if kind == "none":
        return GaussianNoise(dim, 0.0, seed)  # a zero process keeps one code path
    raise ValueError(f"noise kind {kind!r} is unknown; choose 'ou', 'gaussian' or 'none'")
