"""Why a greedy actor overestimates, and what the minimum of two critics does about it:
a Monte Carlo experiment.

K actions whose true values are all 0 are estimated with independent N(0, s^2) errors.
Each estimate is unbiased, but the estimate of the action that maximizes them is not
(Thrun and Schwartz 1993; Fujimoto et al. 2018).
"""
from __future__ import annotations

import numpy as np


def selection_bias(n_actions: int, noise_std: float = 1.0, trials: int = 100_000,
                   seed: int = 0) -> tuple[float, float]:
    """Both biases, for K = n_actions actions whose true values are 0:

    E[max_k Q1_k], one critic's estimate of its own greedy choice, and
    E[min(Q1, Q2) at argmax_k Q1_k], the clipped double-Q estimate of the same
    choice, with a second critic whose errors are independent of the first's.
    """
    rng = np.random.default_rng(seed)
    # each row is one trial: the two critics' estimates of the K actions
    q1 = rng.normal(0.0, noise_std, (trials, n_actions))
    q2 = rng.normal(0.0, noise_std, (trials, n_actions))
    chosen = np.arange(trials), q1.argmax(axis=1)  # the greedy choice by Q1
    single = q1[chosen].mean()
    clipped = np.minimum(q1[chosen], q2[chosen]).mean()
    return float(single), float(clipped)
