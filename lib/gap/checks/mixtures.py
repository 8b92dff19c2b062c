"""Effects that act in some accidents only: the share of accidents, and which ones.

One struck driver keeps the brake pressed, another lets go; one driver's brakes
lock at once, another's build up. For the effects where that is physical
(:data:`PARTIAL`), a mixture version: each accident independently has the effect
(with probability ``f``, the share) or the baseline. Its evidence integrates the
magnitude over its realistic range and the share over 0-1 (uniform priors;
trapezoid over :data:`FRACTIONS`, each with the magnitude's quadrature of
:mod:`lib.gap.inference.evidence`); at ``f = 1`` it is the effect in every accident, at
``f = 0`` the baseline. Reported beside the menu, not in it: the point answer
and the campaign use the menu as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lib.gap.inference.evidence import effect_evidence
from lib.gap.inference.fitting import fit
from lib.gap.inference.laplace import acted_probability

__all__ = [
    "FRACTIONS",
    "PARTIAL",
    "Partial",
    "partial_effect",
    "share_evidence",
]

PARTIAL = ("struck_rolling", "lockup_delay")
"""Effects that may act in some accidents and not in others."""
FRACTIONS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
"""Nodes of the share of accidents an effect acts in."""


@dataclass(frozen=True)
class Partial:
    """A partial effect's evidence and what it says of each accident."""

    effect: str
    log_bf: float  # against the baseline [nats]
    log_bf_full: float  # of the effect in every accident against the baseline [nats]
    fraction_mean: float  # posterior mean of the share of accidents [-]
    fraction_interval: tuple  # (low, high), 90 % [-]
    acted: dict  # case -> posterior probability that the effect acted there


def share_evidence(design, start, effect, fractions=FRACTIONS, outliers=None, ranges=None):
    """The evidence of ``effect`` acting in a share of the accidents, the share uniform over 0-1.

    Parameters
    ----------
    design : Design
    start : Params
        Where each Laplace search starts (the baseline fitted with the same likelihood).
    effect : str
        One of :data:`PARTIAL`.
    fractions : sequence of float
        Nodes of the share, from 0 to 1 (trapezoid weights).
    outliers : lib.gap.model.likelihood.Outliers, optional
        The robust likelihood.
    ranges : dict, optional
        Prior ranges in place of the stated ones (:func:`lib.gap.inference.evidence.effect_evidence`).

    Returns
    -------
    log_bf : float
        Against the baseline under the same likelihood. [nats]
    node_log_bf : array
        At each node (0 at ``f = 0``; at ``f = 1`` the effect in every accident). [nats]
    evidences : dict
        ``{f: Evidence}`` at the nodes above 0.
    """
    node_log_bf, evidences = [], {}
    for f in fractions:
        if f == 0.0:
            node_log_bf.append(0.0)
            continue
        ev = effect_evidence(
            design, effect, start, outliers=outliers, fraction=None if f == 1.0 else f, ranges=ranges
        )
        evidences[f] = ev
        node_log_bf.append(ev.log_bf)
    node_log_bf = np.array(node_log_bf)
    top = node_log_bf.max()
    mass = np.exp(node_log_bf - top) * _trapezoid_weights(np.asarray(fractions, float))
    return float(top + math.log(mass.sum())), node_log_bf, evidences


def _trapezoid_weights(grid):
    w = np.gradient(grid)
    w[[0, -1]] = 0.5 * np.diff(grid)[[0, -1]]
    return w


def partial_effect(design, base, effect, fractions=FRACTIONS):
    """The mixture version of ``effect`` on ``design`` (see the module text).

    Parameters
    ----------
    design : Design
    base : Fit
        The fitted baseline.
    effect : str
        One of :data:`PARTIAL`.

    Returns
    -------
    Partial
    """
    total, log_bf, evidences = share_evidence(design, base.params, effect, fractions)
    grid = np.asarray(fractions, float)
    mass = np.exp(log_bf - log_bf.max()) * _trapezoid_weights(grid)
    p = mass / mass.sum()
    mean = float(np.sum(p * grid))
    cdf = np.cumsum(p)
    low = float(grid[np.searchsorted(cdf, 0.05)])
    high = float(grid[min(np.searchsorted(cdf, 0.95), grid.size - 1)])
    # Per accident: the probability that the effect acted there, averaged over the share's posterior
    # (each node at its magnitude's posterior median, the shared parameters refitted there under the
    # mixture's own likelihood at that share, not with the effect in every accident).
    acted = np.zeros(design.n)
    for f, weight in zip(grid, p, strict=True):
        if f == 0.0 or weight < 1e-6:
            continue
        magnitude = evidences[f].quantile(0.5)
        params = fit(
            design,
            effect,
            start=replace(base.params, effect=effect, magnitude=magnitude),
            fixed_magnitude=magnitude,
            fraction=None if f >= 1.0 else f,
        ).params
        acted += weight * acted_probability(min(f, 1.0 - 1e-9), params, design)
    return Partial(
        effect,
        float(total),
        float(log_bf[-1]),
        mean,
        (low, high),
        {int(c): float(a) for c, a in zip(design.case, acted, strict=True)},
    )
