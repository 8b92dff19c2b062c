"""Calibration of the shared parameters: maximum likelihood within stated ranges, and intervals.

(The module is ``fitting`` rather than ``fit`` so that :func:`fit`, which ``lib.gap``
exports, does not shadow it in the package namespace.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq, minimize
from scipy.stats import chi2

from lib.gap.model import effects
from lib.gap.model.likelihood import Params, loglik_and_grad, mixture_terms
from lib.ranges import BASE, PHYSICAL, PLAUSIBLE, START

__all__ = [
    "INTERVAL_LEVEL",
    "Fit",
    "bounds",
    "fit",
    "fit_box",
    "fit_nested",
    "null_magnitude",
    "profile_interval",
]

INTERVAL_LEVEL = 0.90
"""Level of the magnitude's profile-likelihood interval."""


@dataclass(frozen=True)
class Fit:
    """A calibration: parameters, log-likelihood, convergence.

    ``gated``: not fitted, left at the baseline because its score pointed out
    of its range (see :func:`lib.gap.inference.scores.fit_menu`).
    """

    params: Params
    loglik: float
    converged: bool
    n_evals: int
    gated: bool = False


def null_magnitude(effect):
    """The magnitude at which an effect vanishes (the baseline)."""
    spec = effects.get(effect)
    return 0.0 if spec is None else min(max(0.0, spec.lower), spec.upper)


def bounds(effect, kind="plausible"):
    """Bounds of the parameter vector: shared parameters, then the effect's magnitude.

    ``kind``: ``plausible`` (the published ranges, :data:`lib.ranges.PLAUSIBLE`) or
    ``physical`` (wide bounds, :data:`lib.ranges.PHYSICAL`).
    """
    ranges = PLAUSIBLE if kind == "plausible" else PHYSICAL
    out = [ranges[k] for k in BASE]
    if effect != "none":
        spec = effects.get(effect)
        out.append((spec.lower, spec.upper))
    return out


def fit_box(design, effect, x, kind="plausible", fixed_magnitude=None):
    """Bounds for a fit on ``design``: a surface without accidents keeps its start value."""
    box = bounds(effect, kind)
    present = set(design.surface.tolist())
    for k, surface in ((0, 0), (1, 1)):
        if surface not in present:
            box[k] = (x[k], x[k])
    if fixed_magnitude is not None:
        box[5] = (fixed_magnitude, fixed_magnitude)
    return box


def fit(
    design, effect="none", start=None, kind="plausible", fixed_magnitude=None, outliers=None, fraction=None
):
    """Maximum-likelihood calibration of the shared parameters (and the effect's magnitude).

    Parameters
    ----------
    design : Design
    effect : str
        ``none`` or an effect of the menu or the probes.
    start : Params, optional
        Where to start; an effect fit started from the baseline's optimum
        (magnitude at its null) is nested in it and never ends below it.
        Default :data:`lib.ranges.START`.
    kind : str
        ``plausible`` or ``physical`` bounds (see :func:`bounds`).
    fixed_magnitude : float, optional
        Hold the magnitude (profile likelihood).
    outliers : lib.gap.model.likelihood.Outliers, optional
        Fit the robust likelihood (an outlier component per accident).
    fraction : float, optional
        Fit the mixture: each accident has ``effect`` with this probability (0 < fraction < 1), the
        baseline otherwise (:mod:`lib.gap.checks.mixtures`).

    Returns
    -------
    Fit
    """
    start = Params(**START) if start is None else start
    box = bounds(effect, kind)
    x0 = np.array([np.clip(getattr(start, k), *box[j]) for j, k in enumerate(BASE)])
    if effect != "none":
        m0 = (
            fixed_magnitude
            if fixed_magnitude is not None
            else (start.magnitude if start.effect == effect else null_magnitude(effect))
        )
        x0 = np.append(x0, m0)
    box = fit_box(design, effect, x0, kind, fixed_magnitude)
    evals = 0
    cache = np.full(design.n, np.nan)
    base_cache = np.full(design.n, np.nan)
    mixed = fraction is not None and effect != "none"

    def objective(x):
        nonlocal evals
        evals += 1
        ll, g = loglik_and_grad(Params.from_vector(x, effect), design, cache)
        if mixed:
            ll0, g0 = loglik_and_grad(Params.from_vector(x, "none"), design, base_cache)
            ll, g, _ = mixture_terms(fraction, ll0, g0, ll, g)
        if outliers is None:
            value, grad = -np.sum(ll), -g.sum(axis=0)
        else:
            robust, summed, _ = outliers.combine(ll, g)
            value, grad = -np.sum(robust), -summed
        if not np.isfinite(value):
            return 1e12, np.zeros_like(x)
        return value, grad

    res = minimize(
        objective, x0, jac=True, method="L-BFGS-B", bounds=box, options={"maxiter": 400, "ftol": 1e-10}
    )
    return Fit(Params.from_vector(res.x, effect), float(-res.fun), bool(res.success), evals)


def fit_nested(design, base, effect, kind="plausible", outliers=None):
    """``effect`` fitted from the baseline ``base`` (at its null); never worse than the baseline.

    ``kind``: the parameter ranges, as in :func:`fit` (``base`` fitted within the same);
    ``outliers``: the robust likelihood, as in :func:`fit` (``base`` fitted with the same).

    Returns
    -------
    Fit
    """
    start = replace(base.params, effect=effect, magnitude=null_magnitude(effect))
    f = fit(design, effect, start=start, kind=kind, outliers=outliers)
    return f if f.loglik >= base.loglik else Fit(start, base.loglik, f.converged, f.n_evals)


def profile_interval(design, effect, best, level=INTERVAL_LEVEL):
    """Profile-likelihood interval of an effect's magnitude, within its bounds.

    Returns
    -------
    low, high : float
        In the effect's unit; an end at a bound means the interval reaches it.
    """
    spec = effects.get(effect)
    drop = 0.5 * chi2.ppf(level, 1)
    target = best.loglik - drop

    def excess(magnitude):
        start = replace(best.params, magnitude=magnitude)
        return fit(design, effect, start=start, fixed_magnitude=magnitude).loglik - target

    value = best.params.magnitude
    ends = []
    for edge in (spec.lower, spec.upper):
        if abs(edge - value) < 1e-9 or excess(edge) >= 0:
            ends.append(edge)
        else:
            ends.append(brentq(excess, edge, value, xtol=1e-3 * (spec.upper - spec.lower)))
    return min(ends), max(ends)
