"""The log-likelihood of SAC's squashed Gaussian policy, eq. (14)-(17), as small pure
functions on tensors: a = tanh(u), u ~ N(mean, sigma^2), per action dimension."""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

LOG_2 = math.log(2.0)
LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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
    """log pi(a|s) for a = tanh(u), u ~ N(mean, diag(exp(log_std))^2): eq. (17)'s first line
    (the book's 17a) in its stable form.

    A sampler that drew u = mean + sigma eps passes its eps, which it need not recompute.
    """
    if eps is None:
        eps = (u - mean) * torch.exp(-log_std)
    return gaussian_log_prob(eps, log_std) - tanh_log_det_jacobian(u)
