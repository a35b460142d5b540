"""Intervals over seeds: Student's t for a mean, Welch's for a difference of means,
Fieller's for a ratio.

With the handful of seeds an RL comparison can afford, the spread of the seeds is
itself uncertain. The t distribution accounts for that; a percentile bootstrap over 4 seeds
does not, and its "95%" intervals hold the true mean about 80% of the time. These
intervals assume that a seed's result is roughly normal around its algorithm's
mean.
"""
from __future__ import annotations

import functools
import math

import numpy as np

NO_INTERVAL = (float("nan"), float("nan"))


@functools.lru_cache(maxsize=1024)
def t_quantile(p: float, df: float) -> float:
    """The p-quantile (p > 0.5) of Student's t with df degrees of freedom; df may be
    fractional, as Welch's is.

    The CDF is 1/2 plus the integral of the density from 0 (Simpson's rule), inverted
    by bisection.
    """
    if not (0.5 < p < 1 and df > 0):
        raise ValueError(f"t_quantile(p={p}, df={df}): needs 0.5 < p < 1 and df > 0")
    log_norm = (math.lgamma((df + 1) / 2) - math.lgamma(df / 2)
                - 0.5 * math.log(df * math.pi))

    def cdf(t: float) -> float:
        x = np.linspace(0.0, t, 2001)
        f = np.exp(log_norm - (df + 1) / 2 * np.log1p(x ** 2 / df))
        simpson = f[0] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum() + f[-1]
        return 0.5 + (x[1] - x[0]) / 3 * simpson

    lo, hi = 0.0, 1.0
    while cdf(hi) < p:
        lo, hi = hi, 2 * hi
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return (lo + hi) / 2


def _mean_and_its_variance(x) -> tuple[float, float, int]:
    """The mean, the estimated variance of the mean and the count; a single value
    counts as a known constant (variance 0)."""
    x = np.asarray(x, dtype=float)
    variance = float(x.var(ddof=1)) / len(x) if len(x) > 1 else 0.0
    return float(x.mean()), variance, len(x)


def _welch_df(terms: list[tuple[float, int]]) -> float:
    """Welch-Satterthwaite degrees of freedom of a sum of variances of means, given as
    (variance, count) pairs."""
    total = sum(v for v, _ in terms)
    return total ** 2 / sum(v ** 2 / (n - 1) for v, n in terms if n > 1 and v > 0)


def mean_ci(samples, level: float = 0.95):
    """Mean over axis 0 and its t interval, per column of samples (seeds, points).

    NaNs (points a run has not logged) are left out of their column; a column with
    fewer than 2 values has no interval (NaN).
    """
    samples = np.asarray(samples, dtype=float)
    n = np.sum(~np.isnan(samples), axis=0)
    mean, lo, hi = (np.full(samples.shape[1:], np.nan) for _ in range(3))
    for count in np.unique(n[n > 0]):
        cols = n == count
        mean[cols] = np.nanmean(samples[:, cols], axis=0)
        if count > 1:
            se = np.nanstd(samples[:, cols], axis=0, ddof=1) / math.sqrt(count)
            half = t_quantile((1 + level) / 2, count - 1) * se
            lo[cols], hi[cols] = mean[cols] - half, mean[cols] + half
    return mean, lo, hi


def difference_ci(a, b, level: float = 0.95) -> tuple[float, float, float]:
    """mean(b) - mean(a) and its Welch t interval, which does not assume that the two
    sets spread alike.

    A single value counts as a known constant: against it, this is the one-sample t
    interval of the other set. Two single values give no interval (NaN); sets without
    any spread, one of width 0.
    """
    (ma, va, na), (mb, vb, nb) = _mean_and_its_variance(a), _mean_and_its_variance(b)
    diff = mb - ma
    if va + vb == 0:
        return (diff, diff, diff) if max(na, nb) > 1 else (diff, *NO_INTERVAL)
    q = t_quantile((1 + level) / 2, _welch_df([(va, na), (vb, nb)]))
    half = q * math.sqrt(va + vb)
    return diff, diff - half, diff + half


def ratio_ci(a, b, level: float = 0.95) -> tuple[float, float, float]:
    """mean(b) / mean(a) and its Fieller interval: the rho for which mean(b) - rho
    mean(a) is within its t interval of 0 (Welch's degrees of freedom at rho = the
    ratio itself).

    Where mean(a) is not clearly away from 0, that set is unbounded: (-inf, inf).
    NaN if mean(a) <= 0; single values and no spread as in difference_ci.
    """
    (ma, va, na), (mb, vb, nb) = _mean_and_its_variance(a), _mean_and_its_variance(b)
    if ma <= 0:
        return (float("nan"), *NO_INTERVAL)
    ratio = mb / ma
    if va + vb == 0:
        return (ratio, ratio, ratio) if max(na, nb) > 1 else (ratio, *NO_INTERVAL)
    q2 = t_quantile((1 + level) / 2, _welch_df([(vb, nb), (ratio ** 2 * va, na)])) ** 2
    # (mb - rho ma)^2 <= q2 (vb + rho^2 va), i.e. A rho^2 - 2 ma mb rho + C <= 0
    A, C = ma ** 2 - q2 * va, mb ** 2 - q2 * vb
    if A <= 0:
        return ratio, -math.inf, math.inf
    root = math.sqrt(max((ma * mb) ** 2 - A * C, 0.0))
    return ratio, (ma * mb - root) / A, (ma * mb + root) / A
