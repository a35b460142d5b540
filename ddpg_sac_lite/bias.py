"""Why a greedy actor overestimates, and what the minimum of two critics does about it:
a Monte Carlo experiment.

K actions whose true values are all 0 are estimated with independent N(0, s^2) errors.
Each estimate is unbiased, but the estimate of the action that maximizes them is not
(Thrun and Schwartz 1993; Fujimoto et al. 2018).
"""
from __future__ import annotations

import numpy as np


def selection_bias(n_actions: int, noise_std: float = 1.0, trials: int = 100_000,
                   seed: int = 0) -> tuple[float, float, float]:
    """Three biases, for K = n_actions actions whose true values are 0, and a second
    critic whose errors are independent of the first's:

    E[max_k Q1_k]: one critic's estimate of its own greedy choice (DDPG);
    E[min(Q1, Q2) at argmax_k Q1_k]: the clipped estimate of Q1's choice (TD3's actor,
    actor_q="q1");
    E[max_k min(Q1_k, Q2_k)]: the clipped estimate of the choice that maximizes it
    (the paper's twin DDPG as its code trains the actor: actor_q="min").
    """
    rng = np.random.default_rng(seed)
    # each row is one trial: the two critics' estimates of the K actions
    q1 = rng.normal(0.0, noise_std, (trials, n_actions))
    q2 = rng.normal(0.0, noise_std, (trials, n_actions))
    clipped = np.minimum(q1, q2)
    chosen = np.arange(trials), q1.argmax(axis=1)  # the greedy choice by Q1
    single = q1[chosen].mean()
    clipped_at_q1_choice = clipped[chosen].mean()
    clipped_at_own_choice = clipped.max(axis=1).mean()
    return float(single), float(clipped_at_q1_choice), float(clipped_at_own_choice)
