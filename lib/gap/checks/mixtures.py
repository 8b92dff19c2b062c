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
    log_bf = []
    evidences = {}
    for f in fractions:
        if f == 0.0:
            log_bf.append(0.0)
            continue
        ev = effect_evidence(design, effect, base.params, fraction=None if f == 1.0 else f)
        evidences[f] = ev
        log_bf.append(ev.log_bf)
    log_bf = np.array(log_bf)
    grid = np.asarray(fractions)
    w = np.gradient(grid)  # trapezoid-like weights on the nodes
    w[[0, -1]] = 0.5 * np.diff(grid)[[0, -1]]
    top = log_bf.max()
    mass = np.exp(log_bf - top) * w
    total = top + math.log(mass.sum())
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
