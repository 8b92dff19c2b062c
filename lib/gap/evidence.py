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
importance sampling (``tests/gap/test_evidence.py``, notebook 07): Laplace in
these coordinates underestimates each absolute log evidence by about 0.3-1
nats (the logistic tails of weakly determined parameters), while the log Bayes
factors agree to about 0.1; the absolute baseline evidence can be corrected by
importance sampling (:func:`lib.gap.reference.importance_log_z`) where it is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.special import expit, logit, logsumexp

from lib.gap import _kernels as K
from lib.gap.likelihood import Params, loglik_kernel_call
from lib.ranges import BASE, MAGNITUDES, PLAUSIBLE, START

N_NODES = 5
"""Magnitude nodes of the quadrature over the realistic range, before refinement."""
N_FINE = 401
"""Points of the fine grid on which the spline of log Z(m) is integrated."""
U_BOUND = 12.0
"""Largest |u| of the logit coordinates (a parameter within 6e-6 of its bound)."""
VALUE_NOISE = 1e-7
"""Changes of the log posterior smaller than this are the adaptive quadrature's noise. [nats]"""
REUSE_CURVATURE = 0.05
"""A curvature measured within this of the mode (logit units, each coordinate) serves at the mode."""
NEWTON_FLOOR = 0.05
"""Least curvature of the Newton matrix in logit coordinates (a damping where the posterior is flat)."""


@dataclass(frozen=True)
class Space:
    """The shared parameters integrated over (those the design informs and not held fixed).

    ``fixed``: parameters held at given values (the yardstick knows some); a
    surface without accidents leaves its median out (its prior integrates to 1).
    """

    names: tuple
    low: np.ndarray
    span: np.ndarray
    held: np.ndarray  # the kernel's parameter vector with the fixed values
    index: np.ndarray  # positions of ``names`` in the kernel's parameter vector
    outliers: object = None  # lib.gap.likelihood.Outliers: the robust likelihood, or None
    fraction: float | None = None  # the effect acts in this share of the accidents only (a mixture)

    @classmethod
    def of(cls, design, fixed=None, outliers=None):
        fixed = dict(fixed or {})
        present = set(design.surface.tolist())
        absent = {"mu_icy"} if 0 not in present else set()
        absent |= {"mu_snowy"} if 1 not in present else set()
        names = tuple(k for k in BASE if k not in fixed and k not in absent)
        held = Params(**{**START, **fixed}).kernel_vector()
        low = np.array([PLAUSIBLE[k][0] for k in names])
        span = np.array([PLAUSIBLE[k][1] - PLAUSIBLE[k][0] for k in names])
        return cls(names, low, span, held, np.array([BASE.index(k) for k in names], dtype=int), outliers)

    def to_u(self, params):
        values = np.array([getattr(params, k) for k in self.names])
        share = (values - self.low) / self.span
        # Not at a bound: there the logistic prior is flat and the posterior mode lies inside.
        return logit(np.clip(share, 0.02, 0.98))

    def params(self, u, effect, magnitude):
        th = self.held.copy()
        th[self.index] = self.low + self.span * expit(u)
        return Params(*th[:5], effect=effect, magnitude=float(magnitude) if effect != "none" else 0.0)


def _log_logistic_density(u):
    """log of s(1 - s) at s = expit(u): the uniform prior in logit coordinates (stable at any u)."""
    return -np.logaddexp(0.0, u) - np.logaddexp(0.0, -u)


def _value_grad(space, design, effect, magnitude, u, cache):
    """log p(data | theta(u), m) + log prior density of u, and its gradient in u."""
    s = expit(u)
    th = space.held.copy()
    th[space.index] = space.low + space.span * s
    th[K.P_MAGNITUDE] = magnitude if effect != "none" else 0.0
    mixed = space.fraction is not None and effect != "none"
    # A mixture keeps two mode caches, the effect's and the baseline's (rows of ``cache``).
    own = cache if cache.ndim == 1 else cache[0 if mixed else 1]
    out = loglik_kernel_call(K.EFFECT_CODES[effect], th, design, own, 1e-6, K.GRAD_SHARED)
    values, grads = out[:, K.G_VALUE], out[:, K.G_GRAD :]
    if mixed:
        values, grads = _mixture(space.fraction, th, design, values, grads, cache[1])
    if space.outliers is None:
        total, summed = values.sum(), grads.sum(axis=0)
    else:
        robust, summed, _ = space.outliers.combine(values, grads)
        total = robust.sum()
    value = float(total + np.sum(_log_logistic_density(u)))
    grad = summed[space.index] * space.span * s * (1 - s) + (1 - 2 * s)
    return value, grad


def _mixture(fraction, th, design, values, grads, cache):
    """Per accident, the effect with probability ``fraction`` and the baseline otherwise.

    ``log((1 - f) p_i(0) + f p_i(m))`` and its gradient, weighting each part's by its
    share of the accident's likelihood (the baseline's mode cache is its own).
    """
    base_th = th.copy()
    base_th[K.P_MAGNITUDE] = 0.0
    out0 = loglik_kernel_call(K.EFFECT_NONE, base_th, design, cache, 1e-6, K.GRAD_SHARED)
    a = np.log1p(-fraction) + out0[:, K.G_VALUE] if fraction < 1.0 else np.full(design.n, -np.inf)
    b = np.log(fraction) + values if fraction > 0.0 else np.full(design.n, -np.inf)
    total = np.logaddexp(a, b)
    acted = np.exp(b - total)
    return total, (1.0 - acted)[:, None] * out0[:, K.G_GRAD :] + acted[:, None] * grads


def acted_probability(fraction, params, design):
    """Per accident, the posterior probability that a partial effect acted there, at ``params``."""
    th = params.kernel_vector()
    values = loglik_kernel_call(params.code, th, design, None, 1e-6, K.GRAD_NONE)[:, K.G_VALUE]
    base_th = th.copy()
    base_th[K.P_MAGNITUDE] = 0.0
    base = loglik_kernel_call(K.EFFECT_NONE, base_th, design, None, 1e-6, K.GRAD_NONE)[:, K.G_VALUE]
    b = np.log(fraction) + values
    return np.exp(b - np.logaddexp(np.log1p(-fraction) + base, b))


def _curvature(space, design, effect, magnitude, u, cache, grad=None, step=1e-5):
    """Minus the Hessian of :func:`_value_grad` in u, by differences of its gradient.

    Forward differences from ``grad`` (the gradient at ``u``) when given, else central.
    """
    d = len(u)
    hess = np.empty((d, d))
    for j in range(d):
        e = np.zeros(d)
        e[j] = step
        up = _value_grad(space, design, effect, magnitude, u + e, cache)[1]
        if grad is not None:
            hess[:, j] = (up - grad) / step
        else:
            down = _value_grad(space, design, effect, magnitude, u - e, cache)[1]
            hess[:, j] = (up - down) / (2 * step)
    return -0.5 * (hess + hess.T)


def _positive(a, floor=1e-8):
    """``a`` with its eigenvalues floored, and the floored eigenvalues.

    For the determinant the floor is round-off (the logistic prior alone curves
    by s(1 - s) >= 6e-6 at |u| <= 12); for a Newton matrix it is a damping
    (:data:`NEWTON_FLOOR`) that keeps steps short where the posterior is flat or
    not log-concave.
    """
    w, v = np.linalg.eigh(a)
    w = np.maximum(w, floor)
    return v @ np.diag(w) @ v.T, w


def laplace_log_z(space, design, effect, magnitude, u0, cache, curvature=None, max_iter=30, log_det=None):
    """Laplace's method over the shared parameters at a fixed magnitude.

    The mode is found by Newton's method in logit coordinates, with the
    curvature carried from the previous magnitude node (the posterior's shape
    changes slowly along the magnitude) and a step-halving safeguard; the
    curvature is then measured at the mode.

    ``log_det`` given: the log determinant of the curvature is taken from it
    (interpolated between measured neighbours) instead of measured at the mode.

    Returns
    -------
    log_z : float
        log of ``int p(data | theta, m) p(theta) dtheta``. [nats]
    u : array
        The mode in logit coordinates (the next node's start).
    curvature : array
        Minus the Hessian at the mode (the next node's Newton matrix).
    log_det : float
        log determinant of the curvature used.
    """
    d = len(space.names)
    if d == 0:
        value = _value_grad(space, design, effect, magnitude, np.zeros(0), cache)[0]
        return value, np.zeros(0), np.zeros((0, 0)), 0.0
    u = np.clip(np.asarray(u0, float), -U_BOUND, U_BOUND)
    value, grad = _value_grad(space, design, effect, magnitude, u, cache)
    fresh = curvature is None
    measured_at = None  # where the curvature was last measured (None: carried from elsewhere)
    if fresh:
        curvature = _curvature(space, design, effect, magnitude, u, cache, grad)
        measured_at = u.copy()
    measured = curvature
    newton = _positive(curvature, NEWTON_FLOOR)[0]
    for _ in range(max_iter):
        step = np.linalg.solve(newton, grad)
        if grad @ step < 1e-6:  # Newton decrement: log Z cannot rise by more than this
            break
        step *= min(1.0, 1.5 / np.max(np.abs(step)))  # at most 1.5 logit units a step
        t = 1.0
        while t > 1e-3:
            trial = np.clip(u + t * step, -U_BOUND, U_BOUND)
            v_trial, g_trial = _value_grad(space, design, effect, magnitude, trial, cache)
            if v_trial >= value - VALUE_NOISE:
                break
            t *= 0.5
        else:  # no ascent along the step
            if fresh:
                break  # even with a fresh curvature: at the mode to the quadrature's precision
            measured = _curvature(space, design, effect, magnitude, u, cache, grad)
            measured_at, fresh = u.copy(), True
            newton = _positive(measured, NEWTON_FLOOR)[0]
            continue
        u, value, grad = trial, v_trial, g_trial
        if t < 1.0:  # a halved step says the carried curvature is stale: measure it afresh
            measured = _curvature(space, design, effect, magnitude, u, cache, grad)
            measured_at, fresh = u.copy(), True
            newton = _positive(measured, NEWTON_FLOOR)[0]
        else:
            fresh = False
    if log_det is None:
        # The curvature's determinant is measured at the mode, unless it was measured close to it.
        if measured_at is None or np.max(np.abs(u - measured_at)) > REUSE_CURVATURE:
            measured = _curvature(space, design, effect, magnitude, u, cache, grad)
        log_det = float(np.sum(np.log(_positive(measured)[1])))
    curvature = measured
    return value + 0.5 * d * math.log(2 * math.pi) - 0.5 * log_det, u, curvature, log_det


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
    """

    effect: str
    log_z: float
    log_bf: float
    grid: np.ndarray
    density: np.ndarray
    nodes: np.ndarray
    node_log_z: np.ndarray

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
    outliers : lib.gap.likelihood.Outliers, optional
        The robust likelihood (an outlier component per accident).
    fraction : float, optional
        The effect acts in this share of the accidents (each independently), the
        baseline in the rest.
    tolerance : float
        Refinement stops once the interpolation's uncertainty is below this share of the
        integral (``inf``: the nodes only, the tests' cheaper statistic).

    Returns
    -------
    Evidence
    """
    space = replace(Space.of(design, fixed, outliers), fraction=fraction)
    cache = np.full(design.n if fraction is None else (2, design.n), np.nan)
    if baseline is None:
        baseline = laplace_log_z(space, design, "none", 0.0, space.to_u(start), cache)
    log_z0, u0, curv0, _ = baseline
    empty = np.zeros(0)
    if effect == "none":
        return Evidence("none", log_z0, 0.0, empty, empty, empty, empty)
    low, high = MAGNITUDES[effect].realistic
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
    return Evidence(effect, log_z0 + log_bf, log_bf, grid, density, xs, values)


def menu_evidence(
    design, start, menu, fixed=None, n_nodes=N_NODES, outliers=None, tolerance=REFINE_TOLERANCE
):
    """The evidence of the baseline and of every effect of ``menu``: ``{id: Evidence}``."""
    space = Space.of(design, fixed, outliers)
    cache = np.full(design.n, np.nan)
    baseline = laplace_log_z(space, design, "none", 0.0, space.to_u(start), cache)
    out = {"none": effect_evidence(design, "none", start, fixed, baseline=baseline, outliers=outliers)}
    for eid in menu:
        out[eid] = effect_evidence(
            design, eid, start, fixed, n_nodes, baseline=baseline, outliers=outliers, tolerance=tolerance
        )
    return out
