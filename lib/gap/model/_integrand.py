"""Compiled kernels of the diagnosis, part one: the reduced model and each accident's integrand.

Plain floats and packed arrays with named indices (as :mod:`lib.vehicle` does with ``V_*``):

* ``th``, the model's parameters (``P_*``): the shared parameters and the effect's magnitude;
* ``row``, one accident as the likelihood sees it (``A_*``; :meth:`lib.gap.model.design.Design.rows`);
* ``work``, one accident's quadrature nodes (``W_*`` planes of shape (speed nodes, t nodes)).

The effect acting is an integer code (``EFFECT_*``, :data:`lib.gap.model.layout.EFFECT_CODES`).
Here: the in-line model at one (speed, z) (:func:`point`), the measurement model of a recorded
distance (:func:`obs_logp`: Gaussian or Student-t errors, a 0 m record censored) and the log
integrand of an accident's marginal likelihood (:func:`log_integrand`). The quadrature nodes over
it are :mod:`lib.gap.model._nodes`; the likelihood kernels that sum them are
:mod:`lib.gap.model._kernels`; the readable API around all three is
:mod:`lib.gap.model.likelihood`; the model is described in :mod:`lib.gap`.
"""

from __future__ import annotations

import math

import numba
from scipy.special import roots_legendre

from lib.data import DISTANCE_STEP_M
from lib.gap.model.layout import (
    A_BRAKING,
    A_D1,
    A_D2,
    A_M1,
    A_M2,
    A_MU_LOG_SD,
    A_MU_MEASURED,
    A_SURFACE,
    A_T_DOF,
    A_T_LOG_BETA,
    A_USE1,
    A_USE2,
    EFFECT_LOCKUP_DELAY,
    EFFECT_MASS_RATIO_FACTOR,
    EFFECT_PRE_FRICTION_FACTOR,
    EFFECT_RESTITUTION_SPEED,
    EFFECT_SPEED_BIAS,
    EFFECT_SPEED_FRICTION,
    EFFECT_STRIKING_POST_FACTOR,
    EFFECT_STRUCK_POST_FACTOR,
    EFFECT_STRUCK_ROLLING,
    P_E0,
    P_MAGNITUDE,
    P_MU_ICY,
    P_MU_SNOWY,
    P_SIGMA,
    P_TAU,
)
from lib.inline import lockup_friction_kernel, skid_distance_kernel, stop_friction_kernel
from lib.units import G

__all__ = [
    "LOG_SQRT_2PI",
    "FRICTION_DROP_SPEED_MPS",
    "N_SPEED",
    "LEGENDRE_U",
    "LEGENDRE_W",
    "N_SPEED_MEASURED",
    "LEGENDRE_U_MEASURED",
    "LEGENDRE_W_MEASURED",
    "friction_drop_a2",
    "point",
    "speed_weights",
    "sigma_eff",
    "collision_probability",
    "obs_logp",
    "obs_logp_dse",
    "median_of",
    "log_integrand",
    "obs_slope",
    "t_log_beta",
]

FRICTION_DROP_SPEED_MPS = 10.0
"""``speed_friction``'s magnitude is the relative fall of friction at this sliding speed. [m/s]"""

N_SPEED = 4  # Gauss-Legendre nodes over the speed step
LEGENDRE_U, LEGENDRE_W = roots_legendre(N_SPEED)
LEGENDRE_W = LEGENDRE_W / 2.0  # weights of a mean over the step
# A measured friction makes p(distances | speed) sharp across the step: more speed nodes then.
N_SPEED_MEASURED = 16
LEGENDRE_U_MEASURED, LEGENDRE_W_MEASURED = roots_legendre(N_SPEED_MEASURED)
LEGENDRE_W_MEASURED = LEGENDRE_W_MEASURED / 2.0

_SQRT2 = math.sqrt(2.0)
LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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

    ``speed`` is the speed the reported value measures, as in :func:`lib.gap.model.effects.acting`:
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
    return -0.5 * x2 - math.log(-x) - LOG_SQRT_2PI + math.log(1.0 - 1.0 / x2 + 3.0 / (x2 * x2))


@numba.njit(cache=True)
def t_log_beta(dof):
    """log B(dof / 2, 1 / 2): the Student-t's normalising constant, computed once per table (0 for
    Gaussian errors, ``dof`` 0)."""
    if dof <= 0.0:
        return 0.0
    return math.lgamma(0.5 * dof) + math.lgamma(0.5) - math.lgamma(0.5 * (dof + 1.0))


@numba.njit(cache=True)
def _log_betainc(a, b, x, log_beta):
    """log of the regularized incomplete beta function I_x(a, b), accurate for small x.

    By its continued fraction (modified Lentz), on the side of (a + 1) / (a + b + 2) where it
    converges fast; the other side through I_x(a, b) = 1 - I_{1-x}(b, a).
    """
    if x <= 0.0:
        return -math.inf
    if x >= 1.0:
        return 0.0
    if x > (a + 1.0) / (a + b + 2.0):
        return math.log1p(-math.exp(_log_betainc(b, a, 1.0 - x, log_beta)))
    tiny = 1e-300
    c = 1.0
    d = 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        for even in (True, False):
            if even:
                coef = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m))
            else:
                coef = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0))
            d = 1.0 + coef * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + coef / c
            c = c if abs(c) > tiny else tiny
            h *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    log_front = a * math.log(x) + b * math.log1p(-x) - log_beta  # log_beta: log B(a, b)
    return log_front + math.log(h) - math.log(a)


@numba.njit(cache=True)
def _log_t_pdf(x, dof, log_beta):
    """log density of the standard Student-t distribution with ``dof`` degrees of freedom
    (``log_beta``: :func:`t_log_beta` of ``dof``)."""
    return -log_beta - 0.5 * math.log(dof) - 0.5 * (dof + 1.0) * math.log1p(x * x / dof)


@numba.njit(cache=True)
def _log_t_cdf(x, dof, log_beta):
    """log of the standard Student-t CDF, accurate in the far lower tail."""
    # P(T < -|x|) = I_{dof / (dof + x^2)}(dof / 2, 1 / 2) / 2
    log_tail = math.log(0.5) + _log_betainc(0.5 * dof, 0.5, dof / (dof + x * x), log_beta)
    return log_tail if x < 0.0 else math.log1p(-math.exp(log_tail))


@numba.njit(cache=True)
def _log_cdf(x, dof, log_beta):
    """log CDF of the standardised error: normal (``dof`` 0) or Student-t."""
    return _log_ndtr(x) if dof <= 0.0 else _log_t_cdf(x, dof, log_beta)


@numba.njit(cache=True)
def _log_pdf(x, dof, log_beta):
    """log density of the standardised error: normal (``dof`` 0) or Student-t."""
    return -0.5 * x * x - LOG_SQRT_2PI if dof <= 0.0 else _log_t_pdf(x, dof, log_beta)


@numba.njit(cache=True)
def _censored_scale(sigma_eff):
    """The error's scale without the rounding step: a 0 m record is censored, not rounded. [m]"""
    return math.sqrt(sigma_eff * sigma_eff - DISTANCE_STEP_M * DISTANCE_STEP_M / 12.0)


@numba.njit(cache=True)
def obs_logp(observed, predicted, sigma_eff, dof, log_beta):
    """Log-probability of a recorded distance given the true one (0 m recorded: censored).

    The error is Gaussian of sd ``sigma_eff`` (``dof`` 0) or Student-t of scale ``sigma_eff``
    with ``dof`` degrees of freedom (heavy tails: a gross recording error costs a power of its
    size, not its square).
    """
    if observed <= 0.0:
        # Recorded at 0 m: the measured distance (true plus noise) stayed below half a step.
        return _log_cdf((0.5 * DISTANCE_STEP_M - predicted) / _censored_scale(sigma_eff), dof, log_beta)
    r = (observed - predicted) / sigma_eff
    if dof <= 0.0:
        return math.log(DISTANCE_STEP_M) - 0.5 * r * r - math.log(sigma_eff) - LOG_SQRT_2PI
    return math.log(DISTANCE_STEP_M) + _log_t_pdf(r, dof, log_beta) - math.log(sigma_eff)


@numba.njit(cache=True)
def _censored_ratio(x, dof, log_beta):
    """d log F(x) / dx = f(x) / F(x) of the standardised error, in logs for the far tail."""
    return math.exp(_log_pdf(x, dof, log_beta) - _log_cdf(x, dof, log_beta))


@numba.njit(cache=True)
def _residual_weight(r, dof):
    """-d log f(r) / dr divided by r: 1 for Gaussian errors, (dof + 1) / (dof + r^2) for Student-t."""
    return 1.0 if dof <= 0.0 else (dof + 1.0) / (dof + r * r)


@numba.njit(cache=True)
def obs_logp_dse(observed, predicted, sigma_eff, dof, log_beta):
    """d/d(sigma_eff) of :func:`obs_logp`."""
    if observed <= 0.0:
        sigma = _censored_scale(sigma_eff)
        x = (0.5 * DISTANCE_STEP_M - predicted) / sigma
        # d log F(x) / dx times dx / d sigma times d sigma / d sigma_eff
        return _censored_ratio(x, dof, log_beta) * (-x / sigma) * (sigma_eff / sigma)
    r = (observed - predicted) / sigma_eff
    return (_residual_weight(r, dof) * r * r - 1.0) / sigma_eff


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
    lw = -0.5 * r * r - math.log(mu * tau) - LOG_SQRT_2PI + math.log(abs(jac)) + t
    de0 = 0.0
    if row[A_USE1] > 0.5:
        lw += obs_logp(row[A_D1], d1, se, row[A_T_DOF], row[A_T_LOG_BETA])
        de0 += obs_slope(row[A_D1], d1, se, row[A_T_DOF], row[A_T_LOG_BETA]) * dd1
    if row[A_USE2] > 0.5:
        lw += obs_logp(row[A_D2], d2, se, row[A_T_DOF], row[A_T_LOG_BETA])
        de0 += obs_slope(row[A_D2], d2, se, row[A_T_DOF], row[A_T_LOG_BETA]) * dd2
    if row[A_MU_LOG_SD] > 0.0:
        # A test skid's friction: log-normal about the road's (independent of e0, median and tau).
        rm = (math.log(row[A_MU_MEASURED]) - math.log(mu)) / row[A_MU_LOG_SD]
        lw += -0.5 * rm * rm - math.log(row[A_MU_LOG_SD]) - LOG_SQRT_2PI
    return lw, d1, d2, vi, mu, de0


@numba.njit(cache=True)
def obs_slope(observed, predicted, sigma_eff, dof, log_beta):
    """d/d(predicted) of :func:`obs_logp`."""
    if observed <= 0.0:
        sigma = _censored_scale(sigma_eff)
        return -_censored_ratio((0.5 * DISTANCE_STEP_M - predicted) / sigma, dof, log_beta) / sigma
    if dof <= 0.0:
        return (observed - predicted) / (sigma_eff * sigma_eff)
    r = (observed - predicted) / sigma_eff
    return _residual_weight(r, dof) * r / sigma_eff
