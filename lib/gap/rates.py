"""Rates and their intervals: Wilson intervals (from :mod:`lib.case.validate`), detection curves,
paired comparisons.

Shared by the design's power (:mod:`lib.gap.power`), the campaign
(:mod:`lib.gap.campaign`) and the yardstick (:mod:`lib.gap.yardstick`).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from lib.case.validate import wilson  # noqa: F401  (re-exported: the one Wilson interval)


def share(mask):
    """Share, count, size and Wilson interval of a boolean selection: ``(p, k, n, (low, high))``."""
    mask = np.asarray(mask, bool)
    k, n = int(mask.sum()), int(mask.size)
    return (k / n if n else float("nan")), k, n, wilson(k, n)


def logistic_fit(x, y):
    """Coefficients ``(a, b)`` of ``P(y = 1) = 1 / (1 + exp(-(a + b x)))`` (lightly ridged), or None."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if len(x) < 4 or y.min() == y.max():
        return None

    def nll(theta):
        a, b = theta
        z = a + b * x
        return np.sum(np.logaddexp(0, z) - y * z) + 1e-4 * (a * a + b * b)

    return minimize(nll, [0.0, 1.0 / (np.ptp(x) + 1e-9)], method="Nelder-Mead").x


def logistic_points(x, y, levels=(0.5, 0.9)):
    """Where a logistic fit of y (0/1) on x reaches each level, within the range of x (else NaN)."""
    x = np.asarray(x, float)
    coef = logistic_fit(x, y)
    if coef is None:
        return [np.nan] * len(levels)
    a, b = coef
    out = []
    for level in levels:
        m = (np.log(level / (1 - level)) - a) / b if b > 0 else np.nan
        out.append(float(m) if np.isfinite(m) and x.min() <= m <= x.max() else np.nan)
    return out


def paired_ratio(ours, reference, n_boot=2000, seed=0, level=0.95):
    """Ratio of two success rates on the same runs, with a paired bootstrap interval.

    Parameters
    ----------
    ours, reference : array of bool
        Per run, whether each method was right.

    Returns
    -------
    dict
        ``ratio`` (NaN when the reference is never right), ``low``, ``high``,
        ``runs``, and the discordant pairs ``ours_only`` / ``reference_only``
        (McNemar's counts).
    """
    ours = np.asarray(ours, bool)
    reference = np.asarray(reference, bool)
    n = ours.size
    out = {
        "runs": int(n),
        "ours_only": int(np.sum(ours & ~reference)),
        "reference_only": int(np.sum(~ours & reference)),
    }
    if n == 0 or not reference.any():
        return {**out, "ratio": float("nan"), "low": float("nan"), "high": float("nan")}
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, (n_boot, n))
    num = ours[idx].mean(axis=1)
    den = reference[idx].mean(axis=1)
    ratios = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    tail = 0.5 * (1 - level)
    low, high = np.nanquantile(ratios, [tail, 1 - tail])
    return {**out, "ratio": float(ours.mean() / reference.mean()), "low": float(low), "high": float(high)}


def mean_interval(values, level=0.95, n_boot=2000, seed=0):
    """Mean of ``values`` with a bootstrap percentile interval: ``(mean, low, high)``."""
    values = np.asarray(values, float)
    if values.size == 0:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, (n_boot, values.size))].mean(axis=1)
    tail = 0.5 * (1 - level)
    low, high = np.quantile(means, [tail, 1 - tail])
    return float(values.mean()), float(low), float(high)
