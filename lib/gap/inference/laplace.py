"""Laplace's method over the shared parameters at a fixed magnitude, in logit coordinates.

``u = logit((theta - low) / (high - low))`` maps each shared parameter's uniform prior over its
plausible range (:mod:`lib.ranges`) to a smooth logistic density over the whole line, so that
parameters piled at a bound are integrated, not cut. :class:`Space` says which parameters are
integrated (and which held known), and with which likelihood (plain, robust with an outlier
component, or a mixture of the effect and the baseline); :func:`laplace_log_z` finds the mode by
Newton's method and returns the log evidence at that magnitude. The quadrature over the
magnitude is :mod:`lib.gap.inference.evidence`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import expit, logit, logsumexp, ndtr
from scipy.stats import multivariate_t

from lib.gap.model import _kernels as K
from lib.gap.model import layout
from lib.gap.model.likelihood import NodeRecord, Params, loglik_kernel_call
from lib.gap.model.likelihood import mixture_terms as combine_mixture
from lib.ranges import BASE, PLAUSIBLE, START

__all__ = [
    "NEWTON_FLOOR",
    "REUSE_CURVATURE",
    "U_BOUND",
    "VALUE_NOISE",
    "IMPORTANCE_DRAWS",
    "IMPORTANCE_MIN",
    "IMPORTANCE_NEGLIGIBLE",
    "SharedPosterior",
    "Space",
    "acted_probability",
    "minus_hessian",
    "node_records",
    "laplace_log_z",
    "log_logistic_density",
    "log_posterior_many",
    "log_posterior_and_grad",
    "mixture_terms",
    "positive_definite",
]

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
    outliers: object = None  # lib.gap.model.likelihood.Outliers: the robust likelihood, or None
    fraction: float | None = None  # the effect acts in this share of the accidents only (a mixture)

    @classmethod
    def of(cls, design, fixed=None, outliers=None, ranges=None):
        """``ranges``: ``{parameter: (low, high)}`` in place of its plausible range (a sensitivity)."""
        fixed = dict(fixed or {})
        bounds = {**PLAUSIBLE, **{k: v for k, v in (ranges or {}).items() if k in PLAUSIBLE}}
        present = set(design.surface.tolist())
        absent = {"mu_icy"} if 0 not in present else set()
        absent |= {"mu_snowy"} if 1 not in present else set()
        names = tuple(k for k in BASE if k not in fixed and k not in absent)
        held = Params(**{**START, **fixed}).kernel_vector()
        low = np.array([bounds[k][0] for k in names])
        span = np.array([bounds[k][1] - bounds[k][0] for k in names])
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


def log_logistic_density(u):
    """log of s(1 - s) at s = expit(u): the uniform prior in logit coordinates (stable at any u)."""
    return -np.logaddexp(0.0, u) - np.logaddexp(0.0, -u)


def log_posterior_and_grad(space, design, effect, magnitude, u, cache, records=None):
    """log p(data | theta(u), m) + log prior density of u, and its gradient in u.

    ``records``: the quadrature nodes to keep and reuse (:func:`node_records`; a mixture's two
    likelihoods have one each).
    """
    s = expit(u)
    th = space.held.copy()
    th[space.index] = space.low + space.span * s
    th[layout.P_MAGNITUDE] = magnitude if effect != "none" else 0.0
    mixed = space.fraction is not None and effect != "none"
    # A mixture keeps two mode caches, the effect's and the baseline's (rows of ``cache``).
    own = cache if cache.ndim == 1 else cache[0 if mixed else 1]
    own_record, base_record = (None, None) if records is None else records
    out = loglik_kernel_call(
        layout.EFFECT_CODES[effect], th, design, own, 1e-6, layout.GRAD_SHARED, own_record
    )
    values, grads = out[:, layout.G_VALUE], out[:, layout.G_GRAD :]
    if mixed:
        values, grads = mixture_terms(space.fraction, th, design, values, grads, cache[1], base_record)
    if space.outliers is None:
        total, summed = values.sum(), grads.sum(axis=0)
    else:
        robust, summed, _ = space.outliers.combine(values, grads)
        total = robust.sum()
    value = float(total + np.sum(log_logistic_density(u)))
    grad = summed[space.index] * space.span * s * (1 - s) + (1 - 2 * s)
    return value, grad


def mixture_terms(fraction, th, design, values, grads, cache, record=None):
    """Per accident, the effect with probability ``fraction`` and the baseline otherwise
    (:func:`lib.gap.model.likelihood.mixture_terms`; the baseline's mode cache is its own)."""
    base_th = th.copy()
    base_th[layout.P_MAGNITUDE] = 0.0
    out0 = loglik_kernel_call(layout.EFFECT_NONE, base_th, design, cache, 1e-6, layout.GRAD_SHARED, record)
    total, grad, _ = combine_mixture(
        fraction, out0[:, layout.G_VALUE], out0[:, layout.G_GRAD :], values, grads
    )
    return total, grad


def acted_probability(fraction, params, design):
    """Per accident, the posterior probability that a partial effect acted there, at ``params``."""
    th = params.kernel_vector()
    values = loglik_kernel_call(params.code, th, design, None, 1e-6, layout.GRAD_NONE)[:, layout.G_VALUE]
    base_th = th.copy()
    base_th[layout.P_MAGNITUDE] = 0.0
    base = loglik_kernel_call(layout.EFFECT_NONE, base_th, design, None, 1e-6, layout.GRAD_NONE)[
        :, layout.G_VALUE
    ]
    b = np.log(fraction) + values
    return np.exp(b - np.logaddexp(np.log1p(-fraction) + base, b))


def node_records(space, design):
    """Records of the quadrature nodes for one point's Hessian, where they need holding: under
    Student-t errors (their nodes move in jumps with the parameters), else None."""
    if design.t_dof <= 0.0:
        return None
    return NodeRecord(design), NodeRecord(design) if space.fraction is not None else None


def minus_hessian(space, design, effect, magnitude, u, cache, grad=None, step=1e-5):
    """Minus the Hessian of :func:`log_posterior_and_grad` in u, by differences of its gradient.

    Forward differences from ``grad`` (the gradient at ``u``) when given, else central. Where the
    quadrature's nodes move in jumps with the parameters (Student-t errors), they are held where
    ``u`` puts them (:func:`node_records`), and the gradient at ``u`` is taken again with them.
    """
    d = len(u)
    hess = np.empty((d, d))
    records = node_records(space, design)
    if records is not None:
        grad = log_posterior_and_grad(space, design, effect, magnitude, u, cache, records)[1]
    for j in range(d):
        e = np.zeros(d)
        e[j] = step
        up = log_posterior_and_grad(space, design, effect, magnitude, u + e, cache, records)[1]
        if grad is not None:
            hess[:, j] = (up - grad) / step
        else:
            down = log_posterior_and_grad(space, design, effect, magnitude, u - e, cache, records)[1]
            hess[:, j] = (up - down) / (2 * step)
    return -0.5 * (hess + hess.T)


def positive_definite(a, floor=1e-8):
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
        value = log_posterior_and_grad(space, design, effect, magnitude, np.zeros(0), cache)[0]
        return value, np.zeros(0), np.zeros((0, 0)), 0.0
    u = np.clip(np.asarray(u0, float), -U_BOUND, U_BOUND)
    value, grad = log_posterior_and_grad(space, design, effect, magnitude, u, cache)
    fresh = curvature is None
    measured_at = None  # where the curvature was last measured (None: carried from elsewhere)
    if fresh:
        curvature = minus_hessian(space, design, effect, magnitude, u, cache, grad)
        measured_at = u.copy()
    measured = curvature
    newton = positive_definite(curvature, NEWTON_FLOOR)[0]
    for _ in range(max_iter):
        step = np.linalg.solve(newton, grad)
        if grad @ step < 1e-6:  # Newton decrement: log Z cannot rise by more than this
            break
        step *= min(1.0, 1.5 / np.max(np.abs(step)))  # at most 1.5 logit units a step
        t = 1.0
        while t > 1e-3:
            trial = np.clip(u + t * step, -U_BOUND, U_BOUND)
            v_trial, g_trial = log_posterior_and_grad(space, design, effect, magnitude, trial, cache)
            if v_trial >= value - VALUE_NOISE:
                break
            t *= 0.5
        else:  # no ascent along the step
            if fresh:
                break  # even with a fresh curvature: at the mode to the quadrature's precision
            measured = minus_hessian(space, design, effect, magnitude, u, cache, grad)
            measured_at, fresh = u.copy(), True
            newton = positive_definite(measured, NEWTON_FLOOR)[0]
            continue
        u, value, grad = trial, v_trial, g_trial
        if t < 1.0:  # a halved step says the carried curvature is stale: measure it afresh
            measured = minus_hessian(space, design, effect, magnitude, u, cache, grad)
            measured_at, fresh = u.copy(), True
            newton = positive_definite(measured, NEWTON_FLOOR)[0]
        else:
            fresh = False
    if log_det is None:
        # The curvature's determinant is measured at the mode, unless it was measured close to it.
        if measured_at is None or np.max(np.abs(u - measured_at)) > REUSE_CURVATURE:
            measured = minus_hessian(space, design, effect, magnitude, u, cache, grad)
        log_det = float(np.sum(np.log(positive_definite(measured)[1])))
    curvature = measured
    return value + 0.5 * d * math.log(2 * math.pi) - 0.5 * log_det, u, curvature, log_det


IMPORTANCE_DRAWS = 2000
"""Draws of the reweighted shared posterior (:class:`SharedPosterior`), over all its nodes."""
IMPORTANCE_MIN = 100
"""Least draws at a magnitude node; a node with less than IMPORTANCE_NEGLIGIBLE of the mass has none."""
IMPORTANCE_NEGLIGIBLE = 1e-4


@dataclass(frozen=True)
class SharedPosterior:
    """The shared parameters' posterior: Laplace's normals in logit coordinates, reweighted.

    ``theta = low + span * expit(u)``. At magnitude node ``k`` Laplace gives a normal in ``u``
    (``modes[k]``, ``covariances[k]``, see :func:`_covariance`); ``weights[k]`` is the node's share of
    the magnitude's posterior from Laplace's log Z (1 node for the baseline). The normals are biased
    where the posterior is skewed in ``u`` (SBC at commit 74eac4b: ``tau``'s truth above their 90 %
    quantile in 23 of 60 runs), so :meth:`cdf` reweights within each node: Student-t draws (4 dof,
    1.5 times Laplace's scale) weighted by the exact posterior over the proposal, self-normalised,
    made once with seed 0; the nodes keep Laplace's weights. :meth:`laplace_cdf`: the normals'.
    """

    names: tuple
    low: np.ndarray
    span: np.ndarray
    modes: np.ndarray
    covariances: np.ndarray
    weights: np.ndarray
    space: Space = field(repr=False, compare=False, default=None)
    design: object = field(repr=False, compare=False, default=None)
    effect: str = "none"
    magnitudes: np.ndarray = field(default_factory=lambda: np.zeros(1))
    _draws: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def of(cls, space, design, effect, magnitudes, modes, curvatures, log_weights):
        """From Laplace at each magnitude node (``modes``, ``curvatures``) and the nodes' log
        weights; None when no shared parameter is integrated."""
        if not space.names:
            return None
        covariances = np.array([_covariance(c) for c in curvatures])
        w = np.exp(np.asarray(log_weights, float) - np.max(log_weights))
        laplace = (space.names, space.low, space.span, np.array(modes), covariances, w / w.sum())
        return cls(*laplace, space, design, effect, np.asarray(magnitudes, float))

    @property
    def scales(self):
        """Laplace's marginal sds in logit coordinates, one row per node."""
        return np.sqrt(np.diagonal(self.covariances, axis1=1, axis2=2))

    def laplace_cdf(self, name, value):
        """The normals' posterior probability that ``name`` is at most ``value`` (in its unit)."""
        if name not in self.names:
            return math.nan
        j = self.names.index(name)
        share = (value - self.low[j]) / self.span[j]
        if share <= 0.0 or share >= 1.0:
            return float(share >= 1.0)
        z = (math.log(share / (1.0 - share)) - self.modes[:, j]) / self.scales[:, j]
        return float(np.sum(self.weights * ndtr(z)))

    def cdf(self, name, value):
        """Posterior probability that ``name`` is at most ``value`` (in its unit), reweighted."""
        if name not in self.names:
            return math.nan
        j = self.names.index(name)
        if not self.low[j] < value < self.low[j] + self.span[j]:
            return float(value >= self.low[j] + self.span[j])
        theta, w = self.reweighted()
        return float(np.sum(w[theta[:, j] <= value]))

    def effective_size(self, n=IMPORTANCE_DRAWS, seed=0):
        """Kish's effective sample size of the reweighted draws (pooled over the nodes)."""
        return float(1.0 / np.sum(self.reweighted(n, seed)[1] ** 2))

    def reweighted(self, n=IMPORTANCE_DRAWS, seed=0):
        """The draws ``theta`` (m, parameters) [their units] and their normalised weights (m,)."""
        if self.design is None:
            raise ValueError("this SharedPosterior has no design to reweight on: use laplace_cdf")
        if (n, seed) not in self._draws:
            self._draws[(n, seed)] = self._reweight(n, seed)
        return self._draws[(n, seed)]

    def _reweight(self, n, seed):
        rng = np.random.default_rng(seed)
        keep = np.flatnonzero(self.weights >= IMPORTANCE_NEGLIGIBLE)
        mass = self.weights[keep] / self.weights[keep].sum()
        thetas, weights = [], []
        for k, share in zip(keep, mass, strict=True):
            size = max(IMPORTANCE_MIN, int(math.ceil(n * share)))
            proposal = multivariate_t(loc=self.modes[k], shape=1.5**2 * self.covariances[k], df=4)
            u = proposal.rvs(size=size, random_state=rng).reshape(size, len(self.names))
            log_w = log_posterior_many(self.space, self.design, self.effect, self.magnitudes[k], u)
            log_w = np.where(np.isfinite(log_w), log_w - proposal.logpdf(u), -np.inf)
            thetas.append(self.low + self.span * expit(u))
            weights.append(share * np.exp(log_w - logsumexp(log_w)))
        w = np.concatenate(weights)
        return np.vstack(thetas), w / w.sum()


def _covariance(curvature):
    """The inverse curvature, capped at the logistic prior's variance pi^2 / 3 along any direction
    curving less than 3 / pi^2 (weakly, flat or downward): a proper proposal for the reweighting."""
    w, v = np.linalg.eigh(0.5 * (curvature + curvature.T))
    cov = (v / np.maximum(w, 3.0 / math.pi**2)) @ v.T
    return 0.5 * (cov + cov.T)


def log_posterior_many(space, design, effect, magnitude, u):
    """:func:`log_posterior_and_grad`'s value at many points ``u`` (m, parameters), without the
    gradient: one parallel kernel call for the plain likelihood, point by point otherwise."""
    if space.outliers is not None or (space.fraction is not None and effect != "none"):
        cache = np.full(design.n if space.fraction is None else (2, design.n), np.nan)
        return np.array([log_posterior_and_grad(space, design, effect, magnitude, x, cache)[0] for x in u])
    ths = np.tile(space.held, (u.shape[0], 1))
    ths[:, space.index] = space.low + space.span * expit(u)
    ths[:, layout.P_MAGNITUDE] = magnitude if effect != "none" else 0.0
    out = np.empty(u.shape[0])
    K.loglik_many_kernel(layout.EFFECT_CODES[effect], ths, design.rows(), design.speed_nodes, out)
    return out + np.sum(log_logistic_density(u), axis=1)
