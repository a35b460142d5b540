"""Why a greedy actor overestimates, and what the minimum of two critics does about it: a Monte Carlo experiment.

K actions whose true values are all 0 are estimated with independent N(0, s^2) errors. Each estimate is unbiased,
but the estimate of the action that maximizes them is not (Thrun and Schwartz 1993; Fujimoto et al. 2018).
"""
from __future__ import annotations

import numpy as np


def selection_bias(n_actions: int, noise_std: float = 1.0, trials: int = 100_000,
                   seed: int = 0) -> tuple[float, float]:
    """(E[max_k Q1_k], E[min(Q1, Q2) at argmax_k Q1_k]), both with true value 0: the bias of one critic's estimate
    of its own greedy choice, and the bias of the clipped double-Q estimate of that choice, with a second critic
    whose errors are independent of the first's."""
    rng = np.random.default_rng(seed)
    q1 = rng.normal(0.0, noise_std, (trials, n_actions))  # one critic's estimates of the K actions
    q2 = rng.normal(0.0, noise_std, (trials, n_actions))  # a second critic, with independent errors
    chosen = np.arange(trials), q1.argmax(axis=1)          # the action a greedy actor picks, by Q1
    return float(q1[chosen].mean()), float(np.minimum(q1[chosen], q2[chosen]).mean())
