"""The paper's equations as small pure functions on tensors, one per equation.

Shapes: a batch of N transitions gives vectors of shape (N,); the estimates of n
critics come stacked as (n, N).
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

LOG_2 = math.log(2.0)
LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def td_target(reward: torch.Tensor, terminated: torch.Tensor, next_value: torch.Tensor,
              gamma: float) -> torch.Tensor:
    """y = r + gamma (1 - d) V(s'): the target inside eq. (2) and eq. (10).

    d is 1 only where the episode *terminated*; a time-limit truncation keeps d = 0 and
    bootstraps.
    """
    return reward + gamma * (1.0 - terminated) * next_value


def bellman_loss(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Eq. (2): (1/N) sum_t [y_t - Q_theta_i(s_t, a_t)]^2, summed over critics i."""
    return (q - y).pow(2).mean(dim=-1).sum()


def dpg_actor_loss(q_of_policy_action: torch.Tensor) -> torch.Tensor:
    """-(1/N) sum_t Q(s_t, mu_phi(s_t)); its gradient in phi is minus eq. (4)'s."""
    return -q_of_policy_action.mean()


def soft_value(min_next_q: torch.Tensor, next_log_prob: torch.Tensor,
               alpha) -> torch.Tensor:
    """Eq. (8) with one sample a' ~ pi(.|s'):

    V(s') = min_j Q_bar_j(s', a') - alpha log pi(a'|s').
    """
    return min_next_q - alpha * next_log_prob


def sac_policy_loss(log_prob: torch.Tensor, min_q: torch.Tensor,
                    alpha) -> torch.Tensor:
    """(1/N) sum_t [alpha log pi(f(eps; s)|s) - min_i Q_theta_i(s, f(eps; s))]:
    eq. (13)."""
    return (alpha * log_prob - min_q).mean()


def temperature_loss(log_alpha: torch.Tensor, log_prob: torch.Tensor,
                     target_entropy: float) -> torch.Tensor:
    """J(alpha) = E[-alpha (log pi(a|s) + H_target)], Haarnoja et al. 2018b, eq. 18."""
    return -(log_alpha.exp() * (log_prob.detach() + target_entropy)).mean()


@torch.no_grad()
def soft_update(target: torch.nn.Module, online: torch.nn.Module, tau: float) -> None:
    """theta_bar <- tau theta + (1 - tau) theta_bar for every parameter, eq. (5).

    lerp computes theta_bar + tau (theta - theta_bar), algebraically this form."""
    torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), tau)


def gaussian_log_prob(eps: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi'(u|s) of a diagonal Gaussian at u = mu + sigma eps, summed over action
    dimensions (eq. 14-15).

    log N(u; mu, sigma) = -(u - mu)^2 / (2 sigma^2) - log sigma - log sqrt(2 pi),
    and (u - mu) / sigma = eps.
    """
    return (-0.5 * eps.pow(2) - log_std - LOG_SQRT_2PI).sum(dim=-1)


def tanh_log_det_jacobian(u: torch.Tensor) -> torch.Tensor:
    """sum_i log(1 - tanh(u_i)^2) in the numerically stable form of eq. (17),
    corrected:

    log(1 - tanh^2 u) = 2 (log 2 - u - softplus(-2u))
                      = 2 (log 2 + u - log(1 + e^{2u})).
    The paper prints "+ log(1 + e^{2u})"; the sign of that term must be minus.
    """
    return (2.0 * (LOG_2 - u - F.softplus(-2.0 * u))).sum(dim=-1)


def squashed_gaussian_log_prob(u: torch.Tensor, mean: torch.Tensor,
                               log_std: torch.Tensor,
                               eps: torch.Tensor | None = None) -> torch.Tensor:
    """log pi(a|s) for a = tanh(u), u ~ N(mean, exp(log_std)): eq. (17)'s first line
    (the book's 17a) in its stable form.

    A sampler that drew u = mean + sigma eps passes its eps, which it need not recompute.
    """
    if eps is None:
        eps = (u - mean) * torch.exp(-log_std)
    return gaussian_log_prob(eps, log_std) - tanh_log_det_jacobian(u)
