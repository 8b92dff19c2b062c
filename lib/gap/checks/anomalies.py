"""Accidents the model does not reproduce, and the smallest change that would reconcile each.

Per accident, a **posterior predictive check** left out of the fit: the baseline
is fitted on the other accidents, the accident's two recorded distances are
predicted from its reported speed and braking distance, and the p-value is the
predictive probability of a recorded pair at most as likely as the one found
(Monte Carlo over the predictive: the quadrature's nodes, noise and rounding).

Where an accident is anomalous (p below :data:`ANOMALY_P`), the changes that
would reconcile it, in the data's own terms and in the in-line limit with one
friction for both cars (the baseline's road patch): the restitution the
accident itself needs (from the ratio of its two distances: momentum), whether
that lies within the physical bounds 0-1 ("outside the model at every
parameter within physical bounds" if not), the struck car's mass that would
reconcile it at the fitted restitution, the striking car's recorded distance
that the fitted restitution gives, and where the friction it needs lies in the
fitted friction distribution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import norm

from lib.data import DISTANCE_STEP_M
from lib.gap.inference.fitting import fit
from lib.gap.model._integrand import sigma_eff, speed_weights
from lib.gap.model.likelihood import loglik, node_terms
from lib.units import G

__all__ = [
    "ANOMALY_P",
    "E_PHYSICAL",
    "N_DRAWS",
    "Anomaly",
    "anomalies",
    "as_json",
    "friction_percentile",
    "leave_one_out_p_values",
    "own_restitution",
    "predictive_p_values",
    "reconcile",
    "restitution_for_ratio",
    "split_ratio",
]

ANOMALY_P = 0.01
"""An accident whose predictive p-value is below this is anomalous (about one in 100 by chance)."""
N_DRAWS = 1000
"""Recorded pairs drawn from each accident's predictive distribution (p resolution 0.001)."""
E_PHYSICAL = (0.0, 1.0)


@dataclass(frozen=True)
class Anomaly:
    """One accident's predictive check and, if anomalous, what would reconcile it."""

    case: int
    p_value: float
    anomalous: bool
    own_restitution: tuple  # (low, high) the accident's own restitution needs [-]
    within_physical: bool
    reconciled_by: tuple  # one line per change, in the data's terms


def predictive_p_values(design, params, seed=0, draws=N_DRAWS):
    """Each accident's predictive p-value under ``params`` (the accident's own data not used).

    Returns
    -------
    array (n,)
    """
    rng = np.random.default_rng(seed)
    se = sigma_eff(params.sigma_d)
    sd = math.sqrt(se * se - DISTANCE_STEP_M**2 / 12.0)  # the noise before rounding
    out = np.empty(design.n)
    for i in range(design.n):
        one = design.take([i])
        logw, d1, d2 = node_terms(params, one, use1=False, use2=False)
        w = np.exp(logw[0] + np.log(speed_weights(logw.shape[1]))[:, None])
        w = np.nan_to_num(w).ravel()
        w /= w.sum()
        pick = rng.choice(w.size, size=draws, p=w)
        rec1 = _recorded(d1[0].ravel()[pick] + sd * rng.standard_normal(draws))
        rec2 = _recorded(d2[0].ravel()[pick] + sd * rng.standard_normal(draws))
        many = replace(one.take(np.zeros(draws, int)), d1=rec1, d2=rec2)
        simulated = loglik(params, many)
        observed = loglik(params, one)[0]
        out[i] = (1.0 + np.sum(simulated <= observed + 1e-12)) / (draws + 1.0)
    return out


def _recorded(distance):
    """Distances as recorded: 0.1 m steps, a car that did not move forward at 0 m."""
    return np.maximum(np.round(distance / DISTANCE_STEP_M) * DISTANCE_STEP_M, 0.0)


def leave_one_out_p_values(design, base, seed=0, draws=N_DRAWS, fold_params=(), which=None):
    """:func:`predictive_p_values` with the baseline refitted without each accident in turn.

    ``fold_params`` (:attr:`lib.gap.inference.crossval.CrossValidation.fold_params` of the baseline) gives
    those refits when cross-validation already made them (leave-one-out folds from the same
    start): they are not repeated. ``which`` (indices) limits the checks to those accidents; the
    others are NaN.
    """
    known = {int(test[0]): params for test, params in fold_params if len(test) == 1}
    out = np.full(design.n, np.nan)
    for i in range(design.n) if which is None else which:
        params = known.get(i)
        if params is None:
            rest = design.take(np.setdiff1d(np.arange(design.n), [i]))
            params = fit(rest, start=base.params).params
        out[i] = predictive_p_values(design.take([i]), params, seed=seed + i, draws=draws)[0]
    return out


def split_ratio(e, m1, m2):
    """sqrt(d1 / d2) in line, one friction for both cars, the struck car at rest.

    ``(m1 - e m2) / (m1 (1 + e))``: momentum and restitution split the impact speed.
    """
    return (m1 - e * m2) / (m1 * (1.0 + e))


def restitution_for_ratio(r, m1, m2):
    """The restitution that gives ``sqrt(d1 / d2) = r`` (inverse of :func:`split_ratio`)."""
    return m1 * (1.0 - r) / (m2 + r * m1)


def own_restitution(d1, d2, m1, m2, sigma):
    """The range of restitution the accident's own two distances allow (2 sd of recording noise).

    A striking car recorded at 0 m moved less than half a step (and may have moved back).
    """
    if not d2 > 0:
        return (float("nan"), float("nan"))
    hi1 = max(d1, 0.0) + 2 * sigma if d1 > 0 else 0.5 * DISTANCE_STEP_M
    lo1 = max(d1 - 2 * sigma, 0.0) if d1 > 0 else -np.inf
    lo2, hi2 = max(d2 - 2 * sigma, 1e-6), d2 + 2 * sigma
    r_hi = math.sqrt(hi1 / lo2)
    r_lo = math.copysign(math.sqrt(abs(lo1) / hi2), lo1) if np.isfinite(lo1) else -np.inf
    e_low = restitution_for_ratio(min(r_hi, 1.0), m1, m2)  # e falls as the ratio rises
    e_high = restitution_for_ratio(r_lo, m1, m2) if np.isfinite(r_lo) else float("inf")
    return (float(e_low), float(e_high))


def reconcile(case, d1, d2, m1, m2, params, median, sigma):
    """Lines naming the changes that would reconcile one accident with ``params`` (in line).

    Parameters
    ----------
    case : int
    d1, d2 : float
        Recorded distances. [m]
    m1, m2 : float
        Masses. [kg]
    params : Params
        The fitted baseline (its ``e0``, ``tau``).
    median : float
        The fitted friction median of the accident's surface. [-]
    sigma : float
        The recording noise used for the ranges. [m]
    """
    e0 = params.e0
    lines = []
    e_low, e_high = own_restitution(d1, d2, m1, m2, sigma)
    if np.isfinite(e_low):
        shown = f"{e_low:.2f} or more" if not np.isfinite(e_high) else f"{e_low:.2f}-{e_high:.2f}"
        where = "within" if e_low <= E_PHYSICAL[1] and e_high >= E_PHYSICAL[0] else "outside"
        dead = ""
        if d1 <= 0 and d2 > 0:  # recorded at 0 m: moved less than half a step; stopped dead needs m1 / m2
            dead = f"; {restitution_for_ratio(0.0, m1, m2):.2f} if it stopped exactly at the impact point"
        lines.append(
            f"its own restitution {shown} (the fitted one is {e0:.2f}; {where} the physical bounds 0-1{dead})"
        )
    r0 = split_ratio(e0, m1, m2)
    if d2 > 0:
        lines.append(
            f"the striking car's distance {max(r0, 0.0) ** 2 * d2:.2f} m instead of {d1:.2f} m at the fitted "
            "restitution (struck car's distance kept)"
        )
    if d2 > 0 and e0 > 0:
        r = math.sqrt(max(d1, 0.0) / d2) if d1 > 0 else math.sqrt(0.5 * DISTANCE_STEP_M / d2)
        m2_needed = m1 * (1.0 - r * (1.0 + e0)) / e0
        if m2_needed > 0:
            lines.append(
                f"the struck car {m2_needed - m2:+.0f} kg ({m2_needed / m2 - 1:+.0%}) of its assumed "
                f"{m2:.0f} kg at the fitted restitution"
            )
    return tuple(lines)


def friction_percentile(mu, median, tau):
    """Where a friction lies in the fitted log-normal of its surface (0-1)."""
    return float(norm.cdf((math.log(mu) - math.log(median)) / tau)) if mu > 0 else float("nan")


def anomalies(design, base, seed=0, draws=N_DRAWS, level=ANOMALY_P, fold_params=()):
    """Every accident's left-out predictive check; what would reconcile the anomalous ones.

    Parameters
    ----------
    design : Design
    base : Fit
        The fitted baseline on the whole design.
    fold_params : tuple, optional
        The baseline's leave-one-out refits, when cross-validation made them from ``base``
        (:attr:`lib.gap.inference.crossval.CrossValidation.fold_params`).

    Returns
    -------
    list of Anomaly
    """
    p_values = leave_one_out_p_values(design, base, seed, draws, fold_params)
    p = base.params
    sigma = max(p.sigma_d, DISTANCE_STEP_M)
    out = []
    for i, case in enumerate(design.case):
        d1, d2, m1, m2 = (float(getattr(design, k)[i]) for k in ("d1", "d2", "m1", "m2"))
        median = p.mu_snowy if design.surface[i] == 1 else p.mu_icy
        e_range = own_restitution(d1, d2, m1, m2, sigma)
        within = (
            bool(e_range[0] <= E_PHYSICAL[1] and e_range[1] >= E_PHYSICAL[0])
            if np.isfinite(e_range[0])
            else True
        )
        flagged = bool(p_values[i] < level)
        lines = reconcile(int(case), d1, d2, m1, m2, p, median, sigma) if flagged else ()
        if flagged:
            mu_needed = _friction_needed(design, i, p.e0)
            if np.isfinite(mu_needed):
                lines += (
                    f"a friction of {mu_needed:.3f} for both cars (at the fitted restitution), the "
                    f"{_percent(friction_percentile(mu_needed, median, p.tau))} percentile of the fitted "
                    "distribution of its surface",
                )
        out.append(Anomaly(int(case), float(p_values[i]), flagged, e_range, within, lines))
    return out


def _percent(share):
    """A percentile as text, two significant figures below 1 % (``0.0017`` -> ``0.17th``)."""
    value = 100 * share
    return f"{value:.2g}th" if value < 1 else f"{value:.1f}th"


def _friction_needed(design, i, e0):
    """The one friction (both cars, both phases) that stops the struck car at its recorded distance (in line).

    From the reported speed, the braking distance and the fitted restitution: the
    struck car's slide ``d2 = (m1 (1 + e) / (m1 + m2))^2 vi^2 / (2 g mu)`` with
    ``vi^2 = v0^2 - 2 g mu l``.
    """
    v0 = 0.5 * (design.speed_lo[i] + design.speed_hi[i])
    m1, m2, braking, d2 = design.m1[i], design.m2[i], design.braking[i], design.d2[i]
    k = (m1 * (1.0 + e0) / (m1 + m2)) ** 2
    if not d2 > 0:
        return float("nan")
    # d2 = k (v0^2 - 2 g mu l) / (2 g mu)  =>  mu = k v0^2 / (2 g (d2 + k l))
    return float(k * v0 * v0 / (2.0 * G * (d2 + k * braking)))


def as_json(items):
    """The JSON form of :func:`anomalies`' anomalous accidents: ``[{case, p_value, reconciled_by}]``."""
    return [
        {
            "case": a.case,
            "p_value": a.p_value,
            "within_physical_bounds": a.within_physical,
            "own_restitution": list(a.own_restitution),
            "reconciled_by": list(a.reconciled_by),
        }
        for a in items
        if a.anomalous
    ]
