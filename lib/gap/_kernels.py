"""Compiled kernels of the diagnosis: the reduced in-line model and its marginal likelihood.

Plain floats and packed arrays with named indices (as :mod:`lib.vehicle` does with ``V_*``):

* ``th``, the model's parameters (``P_*``): the shared parameters and the effect's magnitude;
* ``row``, one accident as the likelihood sees it (``A_*``; :meth:`lib.gap.design.Design.rows`);
* ``work``, one accident's quadrature nodes (``W_*`` planes of shape (speed nodes, t nodes)).

The effect acting is an integer code (``EFFECT_*``, :data:`EFFECT_CODES`). The readable API
around these kernels is :mod:`lib.gap.likelihood`; the model is described in :mod:`lib.gap`.
The indices and codes are defined in :mod:`lib.gap._layout` and re-exported here.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.special import roots_hermite, roots_legendre

from lib.data import DISTANCE_STEP_M
from lib.gap._layout import *  # the named indices and effect codes (re-exported: K.A_SURFACE, ...)
from lib.inline import lockup_friction_kernel, skid_distance_kernel, stop_friction_kernel
from lib.units import G

FRICTION_DROP_SPEED_MPS = 10.0
"""``speed_friction``'s magnitude is the relative fall of friction at this sliding speed. [m/s]"""

N_SPEED = 4  # Gauss-Legendre nodes over the speed step
N_SLIDE = 16  # Gauss-Hermite nodes over t = log z
N_GRID = 40  # grid points in the search for the integrand's mode
T_MIN, T_MAX = math.log(1e-3), math.log(300.0)  # z from 1 mm to 300 m
LEGENDRE_U, LEGENDRE_W = roots_legendre(N_SPEED)
LEGENDRE_W = LEGENDRE_W / 2.0  # weights of a mean over the step
# A measured friction makes p(distances | speed) sharp across the step: more speed nodes then.
N_SPEED_MEASURED = 16
LEGENDRE_U_MEASURED, LEGENDRE_W_MEASURED = roots_legendre(N_SPEED_MEASURED)
LEGENDRE_W_MEASURED = LEGENDRE_W_MEASURED / 2.0
HERMITE_X, _HERMITE_W = roots_hermite(N_SLIDE)
HERMITE_WXE = _HERMITE_W * np.exp(HERMITE_X**2)  # for an integrand that is not divided by exp(-x^2)

_SQRT2 = math.sqrt(2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


@numba.njit(cache=True)
def friction_drop_a2(magnitude):
    """``a2`` of ``mu (1 - a2 v^2)`` for ``speed_friction``'s relative drop at 10 m/s. [s^2/m^2]"""
    return magnitude / (FRICTION_DROP_SPEED_MPS * FRICTION_DROP_SPEED_MPS)


@numba.njit(cache=True)
def _skid(code, th, row, speed, z):
    """The skid of the reduced model: friction, |dmu/dz|, impact speed and the friction's fall ``a2``."""
    magnitude = th[P_MAGNITUDE]
    braking = row[A_BRAKING]
    if code == EFFECT_SPEED_BIAS:
        speed = speed * (1.0 + magnitude)
    a2 = friction_drop_a2(magnitude) if code == EFFECT_SPEED_FRICTION else 0.0
    if code == EFFECT_LOCKUP_DELAY:
        mu, dmu = lockup_friction_kernel(speed, braking + z, magnitude)
        jac = -dmu
    else:
        total = (math.exp(magnitude) if code == EFFECT_PRE_FRICTION_FACTOR else 1.0) * braking + z
        mu = stop_friction_kernel(speed, total, a2)
        jac = mu / total
    if not mu > 0.0:
        return math.nan, math.nan, math.nan, a2
    if a2 > 0.0:
        vi2 = (1.0 - math.exp(-2.0 * a2 * G * mu * z)) / a2
    else:
        vi2 = 2.0 * G * mu * z
    vi = math.sqrt(vi2) if vi2 > 0.0 else 0.0
    return mu, jac, vi, a2


@numba.njit(cache=True)
def _split(code, th, row, mu, vi, a2):
    """The impact and both slides to rest: distances, and their slopes in the restitution ``e0``.

    Returns ``(d1, d2, dd1_de0, dd2_de0)`` [m, m, m, m]; the slopes are analytic (the
    likelihood's gradient in ``e0`` uses them).
    """
    magnitude = th[P_MAGNITUDE]
    m1 = row[A_M1]
    falls = math.exp(-magnitude * vi) if code == EFFECT_RESTITUTION_SPEED else 1.0
    e = th[P_E0] * falls
    mass2 = row[A_M2] * math.exp(magnitude) if code == EFFECT_MASS_RATIO_FACTOR else row[A_M2]
    total = m1 + mass2
    v1p = (m1 - e * mass2) * vi / total
    v2p = m1 * (1.0 + e) * vi / total
    mu1 = mu * math.exp(magnitude) if code == EFFECT_STRIKING_POST_FACTOR else mu
    if code == EFFECT_STRUCK_ROLLING:
        mu2 = mu * (1.0 - magnitude)
    elif code == EFFECT_STRUCK_POST_FACTOR:
        mu2 = mu * math.exp(magnitude)
    else:
        mu2 = mu
    d1 = math.copysign(skid_distance_kernel(abs(v1p), 0.0, mu1, a2), v1p)
    d2 = skid_distance_kernel(abs(v2p), 0.0, mu2, a2)
    # d(stop distance)/d|v| = |v| / (g mu (1 - a2 v^2)); d1 keeps its sign, so its slope in v1p is that.
    slope1 = abs(v1p) / (G * mu1 * (1.0 - a2 * v1p * v1p))
    slope2 = v2p / (G * mu2 * (1.0 - a2 * v2p * v2p))
    return d1, d2, -slope1 * falls * mass2 * vi / total, slope2 * falls * m1 * vi / total


@numba.njit(cache=True)
def point(code, th, row, speed, z):
    """The reduced model at one (speed, z): friction, |dmu/dz|, distances, impact speed.

    ``speed`` is the speed the reported value measures, as in :func:`lib.gap.effects.acting`:
    the true speed at the onset of braking, except under ``speed_bias``, which scales it here.
    ``z`` is the distance the striking car would have slid past the impact point. [m/s], [m]
    """
    mu, jac, vi, a2 = _skid(code, th, row, speed, z)
    if not mu > 0.0:
        return math.nan, math.nan, math.nan, math.nan, math.nan
    d1, d2, _, _ = _split(code, th, row, mu, vi, a2)
    return mu, jac, d1, d2, vi


@numba.njit(cache=True)
def speed_weights(nq):
    """Gauss-Legendre weights of a mean over the speed step for ``nq`` nodes (N_SPEED or N_SPEED_MEASURED)."""
    return LEGENDRE_W if nq == N_SPEED else LEGENDRE_W_MEASURED


@numba.njit(cache=True)
def sigma_eff(sigma):
    """Noise sd of a recorded distance: measurement noise and the 0.1 m rounding step. [m]"""
    return math.sqrt(sigma * sigma + DISTANCE_STEP_M * DISTANCE_STEP_M / 12.0)


@numba.njit(cache=True)
def collision_probability(mu_c, log_median, tau):
    """P(road friction < mu_c): the accident happens only then (log-normal friction)."""
    if not mu_c > 0.0:
        return 0.0
    return 0.5 * math.erfc(-(math.log(mu_c) - log_median) / (tau * _SQRT2))


@numba.njit(cache=True)
def _log_ndtr(x):
    """log of the standard normal CDF, accurate in the far tail."""
    if x > -5.0:
        return math.log(0.5 * math.erfc(-x / _SQRT2))
    x2 = x * x
    return -0.5 * x2 - math.log(-x) - _LOG_SQRT_2PI + math.log(1.0 - 1.0 / x2 + 3.0 / (x2 * x2))


@numba.njit(cache=True)
def obs_logp(observed, predicted, sigma_eff):
    """Log-probability of a recorded distance given the true one (0 m recorded: censored)."""
    if observed <= 0.0:
        # Recorded at 0 m: the measured distance (true plus noise) stayed below half a step.
        sigma = math.sqrt(sigma_eff * sigma_eff - DISTANCE_STEP_M * DISTANCE_STEP_M / 12.0)
        return _log_ndtr((0.5 * DISTANCE_STEP_M - predicted) / sigma)
    r = (observed - predicted) / sigma_eff
    return math.log(DISTANCE_STEP_M) - 0.5 * r * r - math.log(sigma_eff) - _LOG_SQRT_2PI


@numba.njit(cache=True)
def _obs_logp_dse(observed, predicted, sigma_eff):
    """d/d(sigma_eff) of :func:`obs_logp`."""
    if observed <= 0.0:
        sigma = math.sqrt(sigma_eff * sigma_eff - DISTANCE_STEP_M * DISTANCE_STEP_M / 12.0)
        x = (0.5 * DISTANCE_STEP_M - predicted) / sigma
        # d log Phi(x) / dx = phi(x) / Phi(x), computed in logs for the far tail; d sigma / d sigma_eff
        ratio = math.exp(-0.5 * x * x - _LOG_SQRT_2PI - _log_ndtr(x))
        return ratio * (-x / sigma) * (sigma_eff / sigma)
    r = (observed - predicted) / sigma_eff
    return (r * r - 1.0) / sigma_eff


@numba.njit(cache=True)
def median_of(th, row):
    """The friction median of the accident's surface. [-]"""
    return th[P_MU_SNOWY] if row[A_SURFACE] == 1.0 else th[P_MU_ICY]


@numba.njit(cache=True)
def log_integrand(code, th, row, speed, t):
    """log of prior x likelihood at t = log z (including dz/dt = z).

    Returns ``(log integrand, d1, d2, impact speed, friction, its slope in e0)``; the last is
    the derivative of the used observations' log-likelihood in the restitution ``e0`` at fixed
    ``z`` (analytic, :func:`_split`).
    """
    z = math.exp(t)
    mu, jac, vi, a2 = _skid(code, th, row, speed, z)
    if not mu > 0.0:
        return -math.inf, math.nan, math.nan, math.nan, mu, 0.0
    d1, d2, dd1, dd2 = _split(code, th, row, mu, vi, a2)
    if not (math.isfinite(d1) and math.isfinite(d2) and jac != 0.0):
        return -math.inf, d1, d2, vi, mu, 0.0
    tau = th[P_TAU]
    se = sigma_eff(th[P_SIGMA])
    r = (math.log(mu) - math.log(median_of(th, row))) / tau
    lw = -0.5 * r * r - math.log(mu * tau) - _LOG_SQRT_2PI + math.log(abs(jac)) + t
    de0 = 0.0
    if row[A_USE1] > 0.5:
        lw += obs_logp(row[A_D1], d1, se)
        de0 += _obs_slope(row[A_D1], d1, se) * dd1
    if row[A_USE2] > 0.5:
        lw += obs_logp(row[A_D2], d2, se)
        de0 += _obs_slope(row[A_D2], d2, se) * dd2
    if row[A_MU_LOG_SD] > 0.0:
        # A test skid's friction: log-normal about the road's (independent of e0, median and tau).
        rm = (math.log(row[A_MU_MEASURED]) - math.log(mu)) / row[A_MU_LOG_SD]
        lw += -0.5 * rm * rm - math.log(row[A_MU_LOG_SD]) - _LOG_SQRT_2PI
    return lw, d1, d2, vi, mu, de0


@numba.njit(cache=True)
def _obs_slope(observed, predicted, sigma_eff):
    """d/d(predicted) of :func:`obs_logp`."""
    if observed <= 0.0:
        sigma = math.sqrt(sigma_eff * sigma_eff - DISTANCE_STEP_M * DISTANCE_STEP_M / 12.0)
        x = (0.5 * DISTANCE_STEP_M - predicted) / sigma
        return -math.exp(-0.5 * x * x - _LOG_SQRT_2PI - _log_ndtr(x)) / sigma
    return (observed - predicted) / (sigma_eff * sigma_eff)


@numba.njit(cache=True)
def _newton(code, th, row, speed, t):
    """Newton steps on the integrand in t from ``t``: (t, curvature, converged to a maximum)."""
    h = 1e-3
    curv = 0.0
    for _ in range(10):
        f0 = log_integrand(code, th, row, speed, t)[0]
        fp = log_integrand(code, th, row, speed, t + h)[0]
        fm = log_integrand(code, th, row, speed, t - h)[0]
        if not (math.isfinite(f0) and math.isfinite(fp) and math.isfinite(fm)):
            return t, curv, False
        grad = (fp - fm) / (2 * h)
        curv = (fp - 2 * f0 + fm) / (h * h)
        if curv >= -1e-6:
            return t, curv, False
        step = max(-1.0, min(1.0, -grad / curv))
        t += step
        if abs(step) < 1e-7:
            return t, curv, True
    return t, curv, False


@numba.njit(cache=True)
def _curvature_scale(curv):
    """Width in t of the Gaussian that matches curvature ``curv`` (1 where there is none), at most 3."""
    scale = 1.0 / math.sqrt(-curv) if curv < -1e-6 else 1.0
    return min(scale, 3.0)


@numba.njit(cache=True)
def _mode(code, th, row, speed, t_start):
    """Mode and curvature scale of the integrand in t = log z.

    Newton from ``t_start`` (the mode found at nearby parameters) when given,
    else from the best point of a grid search; the grid is the fallback
    whenever Newton does not find a maximum.
    """
    if math.isfinite(t_start):
        t, curv, ok = _newton(code, th, row, speed, t_start)
        if ok:
            return t, _curvature_scale(curv)
    best_v = -math.inf
    t = 0.0
    for k in range(N_GRID):
        tg = T_MIN + (T_MAX - T_MIN) * k / (N_GRID - 1)
        v = log_integrand(code, th, row, speed, tg)[0]
        if v > best_v:
            t, best_v = tg, v
    if not math.isfinite(best_v):
        return t, 1.0
    t, curv, _ = _newton(code, th, row, speed, t)
    return t, _curvature_scale(curv)


@numba.njit(cache=True)
def accident_nodes(code, th, row, speeds, t_start, work, pcoll):
    """One accident's quadrature nodes in ``work`` (``W_*``) and ``pcoll``; returns their centre, scale in t.

    Beside the log weights it keeps, per node, the log integrand itself
    (``W_LI``) and the friction (``W_MU``), which the gradient reuses.

    Adaptive Gauss-Hermite quadrature in t = log z: nodes centred on the mode
    of the integrand at the middle speed of the step and scaled by its
    curvature, so that accidents the model fits badly (their mass far in the
    tails) are integrated as accurately as the rest.
    """
    nq = speeds.size
    vmid = 0.0
    for k in range(nq):
        vmid += speeds[k] / nq
    tc, st = _mode(code, th, row, vmid, t_start)
    log_median = math.log(median_of(th, row))
    # A measured friction pins z at each speed: the integrand is a narrow ridge across the speed
    # step, and each speed node gets its own mode and scale (else one centre serves them all).
    ridge = row[A_MU_LOG_SD] > 0.0
    for k in range(nq):
        v = speeds[k]
        tk, sk = _mode(code, th, row, v, tc) if ridge else (tc, st)
        mu_c = point(code, th, row, v, 0.0)[0]
        pcoll[k] = collision_probability(mu_c, log_median, th[P_TAU])
        for j in range(HERMITE_X.size):
            t = tk + _SQRT2 * sk * HERMITE_X[j]
            lw, d1, d2, vi, mu, de0 = log_integrand(code, th, row, v, t)
            work[W_LI, k, j] = lw
            work[W_MU, k, j] = mu
            work[W_DE0, k, j] = de0
            work[W_Z, k, j] = math.exp(t)
            work[W_LOGW, k, j] = (
                lw + math.log(_SQRT2 * sk * HERMITE_WXE[j]) if math.isfinite(lw) else -math.inf
            )
            work[W_D1, k, j] = d1
            work[W_D2, k, j] = d2
            work[W_VI, k, j] = vi
    return tc, st


@numba.njit(cache=True)
def node_kernel(code, th, rows, speeds, work, pcoll, mode_cache):
    """Every accident's quadrature nodes (see :func:`accident_nodes`); ``work`` is (n, N_WORK, Q, G)."""
    for i in range(speeds.shape[0]):
        mode_cache[i] = accident_nodes(code, th, rows[i], speeds[i], mode_cache[i], work[i], pcoll[i])[0]


@numba.njit(cache=True)
def loglik_grad_kernel(code, th, rows, speeds, mode_cache, out, h_magnitude, grad_mode):
    """Per-accident log-likelihood and its gradient, in ``out`` (n, N_GRAD).

    ``out[:, G_VALUE]`` is the value, ``out[:, G_GRAD:]`` the gradient in the
    ``P_*`` order (mu_icy, mu_snowy, tau, e0, sigma_d, magnitude): none of it
    under ``GRAD_NONE``, the shared parameters' under ``GRAD_SHARED`` (the
    magnitude's left 0: half the cost), all of it under ``GRAD_ALL``.

    The quadrature nodes are held where the value puts them: the derivative
    of the quadrature with fixed nodes (the nodes only move the approximation
    of an integral that does not depend on them). Prior, noise and restitution
    terms are differentiated analytically; the magnitude by a forward
    difference of the log integrand at each node (``h_magnitude``).
    """
    nq = speeds.shape[1]
    ng = HERMITE_X.size
    weights = speed_weights(nq)
    work = np.empty((N_WORK, nq, ng))
    pcoll = np.empty(nq)
    tau = th[P_TAU]
    se = sigma_eff(th[P_SIGMA])
    dse = th[P_SIGMA] / se
    th_h = th.copy()  # the magnitude moved by h_magnitude
    th_h[P_MAGNITUDE] = th[P_MAGNITUDE] + h_magnitude
    with_grad = grad_mode != GRAD_NONE
    magnitude_grad = grad_mode == GRAD_ALL and code != EFFECT_NONE
    for i in range(speeds.shape[0]):
        row = rows[i]
        d1obs = row[A_D1]
        d2obs = row[A_D2]
        snowy = row[A_SURFACE] == 1.0
        median = median_of(th, row)
        log_median = math.log(median)
        tc, st = accident_nodes(code, th, row, speeds[i], mode_cache[i], work, pcoll)
        mode_cache[i] = tc
        logw = work[W_LOGW]
        top = -math.inf
        for k in range(nq):
            for j in range(ng):
                top = max(top, logw[k, j])
        g_med = 0.0
        g_tau = 0.0
        g_e0 = 0.0
        g_sig = 0.0
        g_mag = 0.0
        total = 0.0
        norm = 0.0
        n_med = 0.0
        n_tau = 0.0
        n_mag = 0.0
        for k in range(nq):
            v = speeds[i, k]
            # The collision probability and its derivatives.
            mu_c = point(code, th, row, v, 0.0)[0]
            if mu_c > 0.0:
                norm += weights[k] * pcoll[k]
            if mu_c > 0.0 and with_grad:
                a = (math.log(mu_c) - log_median) / tau
                phi = math.exp(-0.5 * a * a - _LOG_SQRT_2PI)
                n_med += weights[k] * (-phi / (tau * median))
                n_tau += weights[k] * (-phi * a / tau)
                if magnitude_grad:
                    mu_ch = point(code, th_h, row, v, 0.0)[0]
                    if mu_ch > 0.0:
                        p_h = collision_probability(mu_ch, log_median, tau)
                        n_mag += weights[k] * (p_h - pcoll[k]) / h_magnitude
            if not math.isfinite(top):
                continue
            for j in range(ng):
                lw = logw[k, j]
                if not math.isfinite(lw):
                    continue
                w = weights[k] * math.exp(lw - top)
                total += w
                if not with_grad:
                    continue
                d1 = work[W_D1, k, j]
                d2 = work[W_D2, k, j]
                r = (math.log(work[W_MU, k, j]) - log_median) / tau
                g_med += w * r / (tau * median)
                g_tau += w * (r * r - 1.0) / tau
                g_sig += w * dse * (_obs_logp_dse(d1obs, d1, se) + _obs_logp_dse(d2obs, d2, se))
                g_e0 += w * work[W_DE0, k, j]
                if magnitude_grad:
                    lw_h = log_integrand(code, th_h, row, v, math.log(work[W_Z, k, j]))[0]
                    if math.isfinite(lw_h):
                        g_mag += w * (lw_h - work[W_LI, k, j]) / h_magnitude
        grad = out[i, G_GRAD:]
        if total > 0.0 and norm > 0.0:
            out[i, G_VALUE] = top + math.log(total) - math.log(norm)
            if not with_grad:
                continue
            gm = g_med / total - n_med / norm
            grad[P_MU_ICY] = 0.0 if snowy else gm
            grad[P_MU_SNOWY] = gm if snowy else 0.0
            grad[P_TAU] = g_tau / total - n_tau / norm
            grad[P_E0] = g_e0 / total
            grad[P_SIGMA] = g_sig / total
            grad[P_MAGNITUDE] = g_mag / total - n_mag / norm
        else:
            out[i, G_VALUE] = -math.inf
            for c in range(N_PARAMS):
                grad[c] = 0.0


@numba.njit(cache=True)
def speed_kernel(code, th, rows, grid, out):
    """log p(both distances | true speed), unnormalised, per accident and grid speed: ``out`` (n, grid)."""
    ng = HERMITE_X.size
    work = np.empty((N_WORK, 1, ng))
    pcoll = np.empty(1)
    speed = np.empty(1)
    for i in range(rows.shape[0]):
        mode = math.nan
        for s in range(grid.size):
            speed[0] = grid[s]
            mode = accident_nodes(code, th, rows[i], speed, mode, work, pcoll)[0]
            top = -math.inf
            for j in range(ng):
                top = max(top, work[W_LOGW, 0, j])
            if not math.isfinite(top):
                out[i, s] = -math.inf
                mode = math.nan
                continue
            total = 0.0
            for j in range(ng):
                total += math.exp(work[W_LOGW, 0, j] - top)
            out[i, s] = top + math.log(total)


@numba.njit(cache=True)
def forward_kernel(code, th, rows, speed, z, out):
    """:func:`point` at many (speed, z), one accident row each; ``out`` is (5, n)."""
    for i in range(speed.size):
        r = point(code, th, rows[i], speed[i], z[i])
        for k in range(5):
            out[k, i] = r[k]


@numba.njit(cache=True, parallel=True)
def loglik_many_kernel(code, ths, rows, speeds, out):
    """Total log-likelihood of the design at many parameter vectors ``ths`` (m, N_PARAMS): ``out`` (m,).

    For integration over the parameters (brute-force references, quadrature in several
    dimensions); parallel over the parameter vectors.
    """
    n = rows.shape[0]
    for m in numba.prange(ths.shape[0]):
        cache = np.full(n, math.nan)
        one = np.zeros((n, N_GRAD))
        loglik_grad_kernel(code, ths[m], rows, speeds, cache, one, 1e-6, GRAD_NONE)
        total = 0.0
        for i in range(n):
            total += one[i, G_VALUE]
        out[m] = total
