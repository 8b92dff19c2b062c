"""The reduced forward model and the marginal likelihood of each accident.

The readable API around the compiled kernels of :mod:`lib.gap.model._kernels`:
:class:`Params` (the shared parameters and one effect's magnitude), the
forward model, the per-accident log-likelihood with its gradient, and the
predictions (each post-impact distance from the other car's, the speed from
both distances).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.special import logsumexp

from lib.data import DISTANCE_STEP_M
from lib.gap.model import _integrand as I
from lib.gap.model import _kernels as K
from lib.gap.model import effects, layout
from lib.gap.model._nodes import N_NODES, N_SLIDE
from lib.ranges import BASE
from lib.units import kmh_to_mps, mps_to_kmh

__all__ = [
    "OUTLIER_RANGE_M",
    "OUTLIER_SHARE",
    "NodeRecord",
    "Outliers",
    "Params",
    "forward",
    "loglik",
    "loglik_and_grad",
    "loglik_kernel_call",
    "magnitude_step",
    "mixture_terms",
    "node_terms",
    "predict",
    "speed_nodes",
    "speed_posterior",
]


@dataclass(frozen=True)
class Params:
    """Shared parameters and one effect's magnitude.

    Attributes
    ----------
    mu_icy, mu_snowy : float
        Median friction of the accidents on each surface. [-]
    tau : float
        Log-sd of one accident's friction about its median. [-]
    e0 : float
        Restitution (at zero closing speed). [-]
    sigma_d : float
        sd of a recorded post-impact distance. [m]
    effect : str
        The effect acting (``none`` or an id of :data:`lib.gap.model.effects.MENU` or ``PROBES``).
    magnitude : float
        Its magnitude, in the effect's unit (:data:`lib.ranges.MAGNITUDES`).
    """

    mu_icy: float
    mu_snowy: float
    tau: float
    e0: float
    sigma_d: float
    effect: str = "none"
    magnitude: float = 0.0

    def vector(self):
        """The fitted vector: shared parameters, then the magnitude (when an effect acts)."""
        base = [getattr(self, k) for k in BASE]
        return np.array(base + ([self.magnitude] if self.effect != "none" else []))

    @classmethod
    def from_vector(cls, x, effect):
        return cls(*x[:5], effect=effect, magnitude=float(x[5]) if effect != "none" else 0.0)

    def kernel_vector(self):
        """The compiled kernels' parameter vector (``P_*`` indices)."""
        th = np.empty(layout.N_PARAMS)
        th[layout.P_MU_ICY] = self.mu_icy
        th[layout.P_MU_SNOWY] = self.mu_snowy
        th[layout.P_TAU] = self.tau
        th[layout.P_E0] = self.e0
        th[layout.P_SIGMA] = self.sigma_d
        th[layout.P_MAGNITUDE] = float(self.magnitude)
        return th

    @property
    def code(self):
        """The effect's code in the compiled model."""
        return layout.EFFECT_CODES[self.effect]


OUTLIER_SHARE = 0.05
"""Prior probability that an accident is an outlier (recorded or behaving outside the model)."""
OUTLIER_RANGE_M = 30.0
"""An outlier's recorded distances are anything from 0 to this, each, at the table's 0.1 m step. [m]"""


@dataclass(frozen=True)
class Outliers:
    """A robust likelihood: each accident follows the model, or with prior ``share`` is an outlier.

    An outlier's two recorded distances are spread evenly over 0 to ``range_m`` at
    the recording step, so its log-likelihood is ``2 log(step / range_m)`` whatever
    the parameters (-11.41 nats at the defaults): an accident the model would give
    less than that no longer pulls the shared parameters, and the posterior
    probability that it is an outlier says so.
    """

    share: float = OUTLIER_SHARE
    range_m: float = OUTLIER_RANGE_M

    @property
    def log_density(self):
        return 2.0 * np.log(DISTANCE_STEP_M / self.range_m)

    def contaminate(self, design, rng):
        """``design`` with each accident made an outlier with probability ``share`` (distances redrawn)."""
        hit = rng.uniform(size=design.n) < self.share
        if not hit.any():
            return design
        d1, d2 = (
            np.round(rng.uniform(0.0, self.range_m, design.n) / DISTANCE_STEP_M) * DISTANCE_STEP_M
            for _ in range(2)
        )
        return replace(design, d1=np.where(hit, d1, design.d1), d2=np.where(hit, d2, design.d2))

    def combine(self, values, grads=None):
        """Per-accident robust log-likelihoods, and the gradient summed with the in-model weights.

        Parameters
        ----------
        values : array (n,)
            Each accident's log-likelihood under the model. [nats]
        grads : array (n, k), optional
            Their gradients.

        Returns
        -------
        values : array (n,)
        grad : array (k,) or None
        inlier : array (n,)
            Each accident's probability of following the model, at these parameters.
        """
        a = np.log1p(-self.share) + np.asarray(values, float)
        b = np.log(self.share) + self.log_density
        total = np.logaddexp(a, b)
        inlier = np.exp(a - total)
        grad = None if grads is None else (inlier[:, None] * grads).sum(axis=0)
        return total, grad, inlier


def mixture_terms(fraction, base_values, base_grads, values, grads):
    """Per accident, the effect with probability ``fraction`` and the baseline otherwise.

    ``log((1 - f) p_i(0) + f p_i(m))``, and its gradient with each part's weighted by its share of
    the accident's likelihood (the baseline's gradient has no magnitude column: it is padded with 0).

    Returns
    -------
    values : array (n,)
    grads : array (n, k)
    acted : array (n,)
        Each accident's probability that the effect acted there, at these parameters.
    """
    a = np.log1p(-fraction) + base_values if fraction < 1.0 else np.full(len(values), -np.inf)
    b = np.log(fraction) + values if fraction > 0.0 else np.full(len(values), -np.inf)
    total = np.logaddexp(a, b)
    acted = np.exp(b - total)
    base_grads = np.pad(base_grads, ((0, 0), (0, grads.shape[1] - base_grads.shape[1])))
    return total, (1.0 - acted)[:, None] * base_grads + acted[:, None] * grads, acted


def forward(p, design, speed, z):
    """The reduced model: friction, |dmu/dz|, both post-impact distances and the impact speed.

    Parameters
    ----------
    p : Params
    design : Design
    speed : array
        Speed at the onset of braking (see :func:`lib.gap.model._integrand.point`). [m/s]
    z : array
        Distance the striking car would have slid past the impact point. [m]
        Both broadcast against the design's accidents along the first axis.

    Returns
    -------
    mu, jac, d1, d2, impact_speed : arrays
        Friction [-], |dmu/dz| [1/m], post-impact distances [m], impact speed [m/s].
    """
    shape = np.broadcast_shapes(
        np.shape(speed), np.shape(z), (design.n,) + (1,) * (max(np.ndim(speed), np.ndim(z)) - 1)
    )
    arrs = [np.broadcast_to(np.asarray(a, float), shape).ravel() for a in (speed, z)]
    lead = (design.n,) + (1,) * (len(shape) - 1) + (layout.N_ROW,)
    per = np.broadcast_to(design.rows().reshape(lead), shape + (layout.N_ROW,))
    out = np.empty((5, arrs[0].size))
    K.forward_kernel(
        p.code, p.kernel_vector(), np.ascontiguousarray(per.reshape(-1, layout.N_ROW)), *arrs, out
    )
    return tuple(o.reshape(shape) for o in out)


def speed_nodes(design):
    """Speeds at the Gauss-Legendre nodes of each rounding step, shape (n, Q). [m/s]"""
    return design.speed_nodes


def node_terms(p, design, use1=True, use2=True):
    """Per accident and node: log weight (prior x used likelihoods) and both distances, each (n, Q, G)."""
    speeds = speed_nodes(design)
    n, nq = speeds.shape
    work = np.empty((n, layout.N_WORK, nq, N_NODES if design.t_dof > 0.0 else N_SLIDE))
    pcoll = np.empty((n, nq))
    rows = design.rows(use1, use2)
    used = K.node_kernel(p.code, p.kernel_vector(), rows, speeds, work, pcoll, np.full(n, np.nan))
    work = work[..., :used]  # beyond: columns no rule used
    return work[:, layout.W_LOGW], work[:, layout.W_D1], work[:, layout.W_D2]


def loglik(p, design):
    """Log-likelihood of each accident's two recorded post-impact distances.

    Parameters
    ----------
    p : Params
    design : Design

    Returns
    -------
    array, shape (n,)
        Per accident, log p(d1, d2 | reported speed, braking distance, collision). [nats]
    """
    return _loglik(p, design, None, layout.GRAD_NONE)[:, layout.G_VALUE]


def loglik_and_grad(p, design, cache=None, magnitude=True):
    """Per-accident log-likelihood (n,) and its gradient (n, 6): shared parameters, then magnitude.

    ``cache`` (n,) carries each accident's integrand mode from one call to the
    next (NaN: search afresh); a fit passes one so that successive parameter
    sets start from the last modes. Under ``none`` the gradient has 5 columns.
    ``magnitude=False`` leaves the magnitude's column at 0 (half the cost, for
    integrals over the shared parameters at a fixed magnitude).
    """
    out = _loglik(p, design, cache, layout.GRAD_ALL if magnitude else layout.GRAD_SHARED)
    grad = out[:, layout.G_GRAD :]
    return out[:, layout.G_VALUE], (grad if p.effect != "none" else grad[:, :5])


def magnitude_step(effect, magnitude):
    """The finite-difference step of the gradient in the magnitude (inside the effect's bounds)."""
    h = 1e-6
    if effect != "none":
        spec = effects.get(effect)
        h = 1e-6 * (spec.upper - spec.lower)
        if magnitude + h > spec.upper:
            h = -h
    return h


def _loglik(p, design, cache, grad_mode):
    return loglik_kernel_call(
        p.code, p.kernel_vector(), design, cache, magnitude_step(p.effect, p.magnitude), grad_mode
    )


class NodeRecord:
    """The quadrature nodes of one likelihood call, kept to be reused
    (:func:`lib.gap.model._kernels.loglik_grad_kept_kernel`).

    Empty until the first call that is given it fills it; the calls after it reuse its nodes. A
    Hessian by differences of gradients through one record differentiates one quadrature: under
    Student-t errors the nodes move in jumps with the parameters (peaks found or lost), and a
    jump of 1e-3 in a gradient over a step of 1e-5 is a curvature of 100.
    """

    def __init__(self, design):
        self.record = np.zeros((design.n, 2, design.speed_nodes.shape[1], N_NODES))
        self.used = np.zeros(design.n, dtype=np.int64)
        self.filled = False


def loglik_kernel_call(code, th, design, cache, h_magnitude, grad_mode, record=None):
    """The likelihood kernel on a design's packed rows and speed nodes: ``(n, N_GRAD)``.

    ``record`` (:class:`NodeRecord`): the nodes are kept there on the first call, reused after
    (``cache`` is then not used).
    """
    out = np.zeros((design.n, layout.N_GRAD))
    if record is None:
        cache = np.full(design.n, np.nan) if cache is None else cache
        K.loglik_grad_kernel(code, th, design.packed, design.speed_nodes, cache, out, h_magnitude, grad_mode)
        return out
    K.loglik_grad_kept_kernel(
        code,
        th,
        design.packed,
        design.speed_nodes,
        out,
        h_magnitude,
        grad_mode,
        record.record,
        record.used,
        record.filled,
    )
    record.filled = True
    return out


def _posterior(p, design, use1, use2):
    """Normalised node weights (n, Q, G) given the chosen observations, and both distances at the nodes."""
    logw, d1, d2 = node_terms(p, design, use1, use2)
    # p(v0 | reported, collision) p(z | v0, collision) = w_q p_z(z | v0) / P(collision): the
    # per-node collision probabilities cancel, leaving the unnormalised z prior.
    logw = logw + np.log(I.speed_weights(logw.shape[1]))[None, :, None]
    total = logsumexp(logw.reshape(design.n, -1), axis=1)
    with np.errstate(invalid="ignore"):
        w = np.exp(logw - total[:, None, None])
    return np.nan_to_num(w), d1, d2


def predict(p, design):
    """Out-of-sample style predictions for each accident of ``design`` under ``p``.

    Each post-impact distance is predicted from the other car's distance and
    the reported speed; the reported speed from both distances (flat prior
    over 5-90 km/h).

    Returns
    -------
    pandas.DataFrame
        Per case: ``d1_pred, d1_sd, d1_err, d2_pred, d2_sd, d2_err`` [m] and
        ``speed_pred_kmh, speed_sd_kmh, speed_err_kmh`` [km/h]; errors are
        observed minus predicted, sds include the recording noise.
    """
    se = I.sigma_eff(p.sigma_d)
    out = {"case": design.case}
    for target, use1, use2, observed in (("d1", False, True, design.d1), ("d2", True, False, design.d2)):
        w, d1, d2 = _posterior(p, design, use1, use2)
        d = d1 if target == "d1" else d2
        d = np.nan_to_num(np.maximum(d, 0.0))  # a car moving backwards is recorded at 0 m
        mean = np.sum(w * d, axis=(1, 2))
        var = np.sum(w * (d - mean[:, None, None]) ** 2, axis=(1, 2))
        out[f"{target}_pred"] = mean
        out[f"{target}_sd"] = np.sqrt(var + se**2)
        out[f"{target}_err"] = observed - mean
    speeds_kmh, post = speed_posterior(p, design)
    mean_kmh = np.sum(post * speeds_kmh[None, :], axis=1)
    var_kmh2 = np.sum(post * (speeds_kmh[None, :] - mean_kmh[:, None]) ** 2, axis=1)
    step_kmh = mps_to_kmh(design.speed_hi - design.speed_lo)  # each accident's reporting step (0: measured)
    sd_kmh = np.sqrt(var_kmh2 + step_kmh**2 / 12.0)
    out["speed_pred_kmh"] = mean_kmh
    out["speed_sd_kmh"] = sd_kmh
    out["speed_err_kmh"] = design.reported_kmh - mean_kmh
    return pd.DataFrame(out)


def speed_posterior(p, design, grid_kmh=None):
    """Posterior of the speed given both distances, per accident, on a grid.

    The speed is on the reported scale (see :func:`lib.gap.model._integrand.point`);
    flat prior over ``grid_kmh`` (default 5-89 km/h in 2 km/h steps).

    Returns
    -------
    grid_kmh : array
        [km/h]
    posterior : array, shape (n, grid)
        Probabilities over the grid, each row summing to 1.
    """
    grid_kmh = np.arange(5.0, 91.0, 2.0) if grid_kmh is None else grid_kmh
    logs = np.empty((design.n, grid_kmh.size))
    K.speed_kernel(p.code, p.kernel_vector(), design.rows(), kmh_to_mps(grid_kmh), logs)
    top = logs.max(axis=1, keepdims=True)
    post = np.exp(logs - np.where(np.isfinite(top), top, 0.0))
    return grid_kmh, post / np.maximum(post.sum(axis=1, keepdims=True), 1e-300)
