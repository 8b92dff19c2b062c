"""Marginal likelihood (evidence) of the baseline and of each candidate effect, and Bayes factors.

Priors (stated, :mod:`lib.ranges`): each shared parameter uniform over its
plausible range, each effect's magnitude uniform over its realistic range.

The evidence of an effect is an integral over its magnitude ``m`` of the
evidence at fixed ``m``, ``Z(m) = int p(data | theta, m) p(theta) dtheta``:

* ``Z(m)`` by Laplace's method over the shared parameters in logit
  coordinates, ``u = logit((theta - low) / (high - low))``, where the uniform
  prior becomes a smooth logistic density and the integral runs over the whole
  space (no boundary: parameters piled at a bound are integrated, not cut);
* the integral over ``m`` by quadrature: ``log Z(m)`` at nodes across the
  realistic range, halved where it changes by more than a nat between nodes
  or beside its largest node, a shape-preserving cubic through them (no
  overshoot beside a cliff), and ``exp`` of it summed on a fine grid.

The Bayes factor against the baseline is the mean over the prior of
``Z(m) / Z(0)``: every effect vanishes at ``m = 0``, so ``Z(0)`` is the
baseline's evidence, and the ratio of two Laplace approximations taken in the
same coordinates cancels most of their common error. Measured against
importance sampling (``tests/gap/inference/test_evidence.py``, notebook 07): Laplace in
these coordinates underestimates each absolute log evidence by about 0.3-1
nats (the logistic tails of weakly determined parameters), while the log Bayes
factors agree to about 0.1; the absolute baseline evidence can be corrected by
importance sampling (:func:`lib.gap.inference.samplers.importance_log_z`) where it is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.special import logsumexp

from lib.gap.inference.laplace import SharedPosterior, Space, laplace_log_z
from lib.ranges import MAGNITUDES

__all__ = [
    "N_DOF_GRID",
    "N_DOF_NODES",
    "T_DOF_PRIOR",
    "DegreesOfFreedom",
    "dof_posterior",
    "FALL_CHECK",
    "MAX_REFINE",
    "NEGLIGIBLE",
    "N_FINE",
    "N_NODES",
    "REFINE_TOLERANCE",
    "Evidence",
    "effect_evidence",
    "menu_evidence",
]

N_NODES = 5
"""Magnitude nodes of the quadrature over the realistic range, before refinement."""
N_FINE = 401
"""Points of the fine grid on which the spline of log Z(m) is integrated."""


@dataclass(frozen=True)
class Evidence:
    """One model's evidence and, for an effect, the posterior of its magnitude.

    Attributes
    ----------
    effect : str
    log_z : float
        log marginal likelihood (Laplace over the shared parameters). [nats]
    log_bf : float
        log Bayes factor against the baseline (0 for ``none``). [nats]
    grid : array
        Magnitudes of the fine grid over the realistic range (empty for ``none``).
    density : array
        Posterior density of the magnitude on ``grid`` (integrates to 1). [1/unit]
    nodes, node_log_z : array
        The quadrature's nodes and ``log Z(m)`` there.
    shared : SharedPosterior, optional
        The posterior of the shared parameters (Laplace's normals in logit coordinates at the
        magnitude's nodes, importance-reweighted on first use).
    """

    effect: str
    log_z: float
    log_bf: float
    grid: np.ndarray
    density: np.ndarray
    nodes: np.ndarray
    node_log_z: np.ndarray
    shared: object = None

    def shared_cdf(self, name, value):
        """Posterior probability that the shared parameter ``name`` is at most ``value`` (NaN if not
        integrated over: held fixed, or a surface without accidents)."""
        return math.nan if self.shared is None else self.shared.cdf(name, value)

    def cdf(self, magnitude):
        """Posterior probability that the magnitude is at most ``magnitude``."""
        c = self._cumulative()
        return float(np.interp(magnitude, self.grid, c))

    def quantile(self, q):
        """Posterior quantile of the magnitude (in its unit)."""
        c = self._cumulative()
        return float(np.interp(q, c, self.grid))

    def _cumulative(self):
        steps = 0.5 * (self.density[1:] + self.density[:-1]) * np.diff(self.grid)
        c = np.concatenate([[0.0], np.cumsum(steps)])
        return c / c[-1]


FALL_CHECK = 3.0
"""A fall of log Z(m) by more than this from the neighbouring node is checked by a walk. [nats]"""
NEGLIGIBLE = 12.0
"""A node this far below the largest of a falling log Z(m) ends the walk along the range. [nats]"""
REFINE_TOLERANCE = 0.01
"""Refine the magnitude's nodes until two interpolations' integrals agree to this share."""
MAX_REFINE = 12
"""Most nodes the refinement adds."""


def _interval_integrals(xs, ys):
    """Per interval, the integral of exp(log Z) under the cubic (PCHIP) and under linear log Z."""
    top = ys.max()
    cubic = PchipInterpolator(xs, ys - top)
    t = np.linspace(0.0, 1.0, 17)
    h = np.diff(xs)
    pts = xs[:-1, None] + h[:, None] * t[None, :]
    cubic_int = np.trapezoid(np.exp(cubic(pts)), pts, axis=1)
    a, b = ys[:-1] - top, ys[1:] - top
    diff = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        linear_int = np.where(np.abs(diff) > 1e-9, h * (np.exp(b) - np.exp(a)) / diff, h * np.exp(a))
    return cubic_int, linear_int


def effect_evidence(
    design,
    effect,
    start,
    fixed=None,
    n_nodes=N_NODES,
    baseline=None,
    outliers=None,
    fraction=None,
    tolerance=REFINE_TOLERANCE,
    ranges=None,
):
    """The evidence of ``effect`` (or of the baseline, ``none``) on ``design``.

    Parameters
    ----------
    design : Design
    effect : str
    start : Params
        Where the first Laplace step starts (the fitted baseline).
    fixed : dict, optional
        Shared parameters held at known values (the yardstick).
    n_nodes : int
        Magnitude nodes across the realistic range before refinement.
    baseline : tuple, optional
        What :func:`laplace_log_z` returned for the baseline on this design.
    outliers : lib.gap.model.likelihood.Outliers, optional
        The robust likelihood (an outlier component per accident).
    fraction : float, optional
        The effect acts in this share of the accidents (each independently), the
        baseline in the rest.
    tolerance : float
        Refinement stops once the interpolation's uncertainty is below this share of the
        integral (``inf``: the nodes only, the tests' cheaper statistic).
    ranges : dict, optional
        ``{shared parameter or effect: (low, high)}`` in place of its prior range (a sensitivity).

    Returns
    -------
    Evidence
    """
    ranges = dict(ranges or {})
    space = replace(Space.of(design, fixed, outliers, ranges), fraction=fraction)
    cache = np.full(design.n if fraction is None else (2, design.n), np.nan)
    if baseline is None:
        baseline = laplace_log_z(space, design, "none", 0.0, space.to_u(start), cache)
    log_z0, u0, curv0, _ = baseline
    empty = np.zeros(0)
    if effect == "none":
        shared = SharedPosterior.of(space, design, "none", [0.0], [u0], [curv0], [0.0])
        return Evidence("none", log_z0, 0.0, empty, empty, empty, empty, shared)
    low, high = ranges.get(effect, MAGNITUDES[effect].realistic)
    known = {}  # magnitude -> (log Z, mode, curvature, log det)

    def measure(m, start, curvature, near, expected=None):
        """Laplace at ``m`` from ``start``; an unexpected fall from the node ``near`` is checked.

        The mode can move fast along the magnitude (a parameter running to its bound), and a
        Newton search started where the trend of the last modes points can stop on the wrong
        side: where log Z falls more than FALL_CHECK below ``expected`` (the trend of the
        nodes before, else the neighbour's value) while the mass is not negligible, ``m`` is
        measured again from the neighbour's own mode and the larger log Z (the better mode)
        is kept.
        """
        if m == 0.0:  # every effect vanishes at 0: the baseline itself
            known[m] = baseline
            return
        out = laplace_log_z(space, design, effect, m, start, cache, curvature)
        if near is not None:
            top = max(v[0] for v in known.values())
            reference = known[near][0] if expected is None else expected
            if reference - out[0] > FALL_CHECK and known[near][0] > top - NEGLIGIBLE:
                again = laplace_log_z(space, design, effect, m, known[near][1], cache, known[near][2])
                out = max(out, again, key=lambda r: r[0])
        known[m] = out

    # The nodes across the range, each Newton search started where the last two modes point.
    nodes = np.linspace(low, high, n_nodes)
    measure(nodes[0], u0, curv0, None)
    for k in range(1, n_nodes):
        prev = known[nodes[k - 1]]
        if k >= 2:
            before = known[nodes[k - 2]]
            top = max(v[0] for v in known.values())
            if prev[0] < before[0] and prev[0] < top - NEGLIGIBLE:
                # Falling and already negligible: the rest of the range carries no mass; continue the
                # fall in a straight line (an upper bound of what a steepening fall would give).
                slope = prev[0] - before[0]
                for j in range(k, n_nodes):
                    known[nodes[j]] = (prev[0] + slope * (j - k + 1), prev[1], prev[2], prev[3])
                break
            start = prev[1] + (prev[1] - before[1])  # equal spacing: linear extrapolation of the mode
            expected = prev[0] + (prev[0] - before[0])
        else:
            start, expected = prev[1], None
        measure(nodes[k], start, prev[2], nodes[k - 1], expected)
    # Refine where the interpolation is uncertain: the interval whose integral differs most
    # between the shape-preserving cubic and a straight line in log Z is halved, until the
    # differences add up to less than REFINE_TOLERANCE of the whole.
    for _ in range(MAX_REFINE):
        xs = np.array(sorted(known))
        ys = np.array([known[x][0] for x in xs]) - log_z0
        cubic, linear = _interval_integrals(xs, ys)
        spread = np.abs(cubic - linear)
        if spread.sum() <= tolerance * cubic.sum():
            break
        k = int(np.argmax(spread))
        near = xs[k] if known[xs[k]][0] >= known[xs[k + 1]][0] else xs[k + 1]  # from the better side
        measure(0.5 * (xs[k] + xs[k + 1]), known[near][1], known[near][2], near)
    xs = np.array(sorted(known))
    values = np.array([known[x][0] for x in xs])
    grid = np.linspace(low, high, N_FINE)
    # Shape-preserving cubic through the nodes: no overshoot beside a cliff.
    log_on_grid = PchipInterpolator(xs, values - log_z0)(grid)
    weights = np.full(N_FINE, 1.0 / (N_FINE - 1))
    weights[[0, -1]] *= 0.5  # trapezoid for the prior mean over the range
    log_bf = float(logsumexp(log_on_grid, b=weights))
    density = np.exp(log_on_grid - log_bf) / (high - low)
    # Each node's share of the magnitude's posterior: log Z there times its trapezoid width.
    widths = np.diff(xs, prepend=xs[0]) / 2 + np.diff(xs, append=xs[-1]) / 2
    with np.errstate(divide="ignore"):
        log_weights = values + np.log(widths)
    modes, curvatures = [known[x][1] for x in xs], [known[x][2] for x in xs]
    shared = SharedPosterior.of(space, design, effect, xs, modes, curvatures, log_weights)
    return Evidence(effect, log_z0 + log_bf, log_bf, grid, density, xs, values, shared)


def menu_evidence(
    design, start, menu, fixed=None, n_nodes=N_NODES, outliers=None, tolerance=REFINE_TOLERANCE, ranges=None
):
    """The evidence of the baseline and of every effect of ``menu``: ``{id: Evidence}``."""
    space = Space.of(design, fixed, outliers, ranges)
    cache = np.full(design.n, np.nan)
    baseline = laplace_log_z(space, design, "none", 0.0, space.to_u(start), cache)
    out = {"none": effect_evidence(design, "none", start, fixed, baseline=baseline, outliers=outliers)}
    for eid in menu:
        out[eid] = effect_evidence(
            design,
            eid,
            start,
            fixed,
            n_nodes,
            baseline=baseline,
            outliers=outliers,
            tolerance=tolerance,
            ranges=ranges,
        )
    return out


T_DOF_PRIOR = (1.0, 100.0)
"""The Student-t degrees of freedom's prior: log-uniform over this range (assumption: from Cauchy
tails, where a gross recording error costs little, to errors all but Gaussian; scale-free because
nothing fixes a scale for it)."""
N_DOF_NODES = 3
"""Equal-mass nodes of the baseline's posterior of the degrees of freedom where every hypothesis'
Bayes factor is measured (each node a full set of evidences: the costliest error model)."""
N_DOF_GRID = 17
"""Degrees of freedom, evenly in their log over the prior's range, where the baseline's evidence is
measured (:func:`dof_posterior`)."""


@dataclass(frozen=True)
class DegreesOfFreedom:
    """What a table says of the Student-t degrees of freedom, under the baseline.

    Attributes
    ----------
    grid, log_z : array
        Degrees of freedom of the fine grid, and the baseline's log evidence at each. [-], [nats]
    posterior : array
        Their posterior (trapezoid in log dof, summing to 1).
    nodes : tuple
        The equal-mass nodes of that posterior the hypotheses' Bayes factors are averaged at.
    median, low, high : float
        The posterior's median and its 90 % interval.
    """

    grid: np.ndarray
    log_z: np.ndarray
    posterior: np.ndarray
    nodes: tuple
    median: float
    low: float
    high: float


def dof_posterior(design, start, prior=T_DOF_PRIOR, n_nodes=N_DOF_NODES, ranges=None, n_grid=N_DOF_GRID):
    """The baseline's posterior of the Student-t degrees of freedom on a fine grid in log dof.

    The baseline's evidence is cheap (no magnitude), so it is measured at ``n_grid`` degrees of
    freedom evenly in log dof (:data:`N_DOF_GRID`); the prior is log-uniform over ``prior``.

    Returns
    -------
    log_z : float
        The baseline's log evidence with the degrees of freedom integrated (trapezoid). [nats]
    DegreesOfFreedom
    """
    low, high = prior
    if not (0.0 < low < high and math.isfinite(high)):
        raise ValueError(f"log-uniform prior of the degrees of freedom needs 0 < low < high, not {prior}")
    s = np.linspace(math.log(low), math.log(high), n_grid)
    log_z = np.array(
        [menu_evidence(design.with_t_errors(math.exp(x)), start, (), ranges=ranges)["none"].log_z for x in s]
    )
    weights = np.full(s.size, s[1] - s[0])
    weights[[0, -1]] *= 0.5
    log_mass = log_z + np.log(weights)
    total = float(logsumexp(log_mass) - math.log(s[-1] - s[0]))  # the prior density is 1 / span in s
    posterior = np.exp(log_mass - logsumexp(log_mass))
    cdf = np.concatenate(
        [
            [0.0],
            np.cumsum(0.5 * (posterior[1:] + posterior[:-1]) / (1.0 - 0.5 * (posterior[0] + posterior[-1]))),
        ]
    )
    cdf = cdf / cdf[-1]

    def quantile(q):
        return float(math.exp(np.interp(q, cdf, s)))

    nodes = tuple(quantile((k + 0.5) / n_nodes) for k in range(n_nodes))
    grid = np.exp(s)
    return total, DegreesOfFreedom(
        grid, log_z, posterior, nodes, quantile(0.5), quantile(0.05), quantile(0.95)
    )
