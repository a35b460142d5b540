"""Intervals over seeds: Student's t for a mean, Welch's for a difference of means,
Fieller's for a ratio.

With the handful of seeds an RL comparison can afford, the spread of the seeds is
itself uncertain. The t distribution accounts for that; a percentile bootstrap over
4 seeds does not, and its "95%" intervals hold the true mean about 80% of the time.
These intervals assume that a seed's result is roughly normal around its algorithm's
mean.
"""
from __future__ import annotations

import functools
import math

import numpy as np

NO_INTERVAL = (float("nan"), float("nan"))


@functools.lru_cache(maxsize=1024)
def t_quantile(p: float, df: float) -> float:
    """The p-quantile (p > 0.5) of Student's t with df >= 1 degrees of freedom; df may
    be fractional, as Welch's is.

    The CDF is 1/2 plus the integral of the density from 0 (Simpson's rule), inverted
    by bisection. Substituting x = sqrt(df) tan(theta) turns the density's long tail
    into the smooth c cos(theta)^(df - 1) on a finite interval.
    """
    if not (0.5 < p < 1 and df >= 1):
        raise ValueError(f"t_quantile(p={p}, df={df}): needs 0.5 < p < 1 and df >= 1")
    # beyond 1e7, t is the normal to 7 digits, and lgamma's difference would lose them
    df = min(df, 1e7)
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(math.pi)

    def cdf(t: float) -> float:
        theta = np.linspace(0.0, math.atan(t / math.sqrt(df)), 2001)
        f = np.exp(log_c + (df - 1) * np.log(np.cos(theta)))
        simpson = f[0] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum() + f[-1]
        return 0.5 + (theta[1] - theta[0]) / 3 * simpson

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


def _without_spread(value: float, na: int, nb: int) -> tuple[float, float, float]:
    """The interval where neither set varies: width 0 if some set has several values,
    none (NaN) for two single values."""
    return (value, value, value) if max(na, nb) > 1 else (value, *NO_INTERVAL)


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
    if not math.isfinite(va + vb + diff):  # a NaN or infinite result among the seeds
        return (diff, *NO_INTERVAL)
    if va + vb == 0:
        return _without_spread(diff, na, nb)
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
    if not math.isfinite(ma + mb + va + vb) or ma <= 0:
        return (float("nan") if not ma > 0 else mb / ma, *NO_INTERVAL)
    ratio = mb / ma
    if va + vb == 0:
        return _without_spread(ratio, na, nb)
    terms = [(vb, nb), (ratio ** 2 * va, na)]
    if not any(v > 0 for v, _ in terms):  # ratio 0 and no spread in b: a's alone
        terms = [(va, na)]
    q2 = t_quantile((1 + level) / 2, _welch_df(terms)) ** 2
    # (mb - rho ma)^2 <= q2 (vb + rho^2 va), i.e. A rho^2 - 2 ma mb rho + C <= 0
    A, C = ma ** 2 - q2 * va, mb ** 2 - q2 * vb
    if A <= 0:
        return ratio, -math.inf, math.inf
    root = math.sqrt(max((ma * mb) ** 2 - A * C, 0.0))
    return ratio, (ma * mb - root) / A, (ma * mb + root) / A
