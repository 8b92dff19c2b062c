"""Compiled kernels of the diagnosis, part two: the marginal likelihood of every accident.

Each accident's quadrature nodes (:func:`lib.gap.model._integrand.accident_nodes`) summed into
its log-likelihood and gradient (:func:`loglik_grad_kernel`), the speed's posterior on a grid,
the forward model at many points, and the total log-likelihood at many parameter vectors. Packed
arrays with named indices (:mod:`lib.gap.model.layout`, read here as ``L.*``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lib.gap.model import layout as L
from lib.gap.model._integrand import (
    LOG_SQRT_2PI,
    collision_probability,
    log_integrand,
    median_of,
    obs_logp_dse,
    point,
    sigma_eff,
    speed_weights,
)
from lib.gap.model._nodes import N_NODES, N_SLIDE, accident_nodes, store_node, unused_node

__all__ = [
    "forward_kernel",
    "keep_nodes",
    "loglik_grad_kept_kernel",
    "loglik_grad_kernel",
    "loglik_many_kernel",
    "node_kernel",
    "node_width",
    "reuse_nodes",
    "speed_kernel",
]


@numba.njit(cache=True)
def node_width(rows):
    """Columns of the quadrature workspace these accidents need: the Gauss-Hermite rule's, or the
    heavy-tail rule's where any has Student-t errors (a workspace wider than its use costs page
    faults on every call)."""
    for i in range(rows.shape[0]):
        if rows[i, L.A_T_DOF] > 0.0:
            return N_NODES
    return N_SLIDE


@numba.njit(cache=True)
def keep_nodes(work, record, used):
    """The nodes of ``work`` (z and the rule's log weight) into ``record`` (2, Q, G); returns ``used``."""
    for k in range(work.shape[1]):
        for j in range(used):
            record[0, k, j] = work[L.W_Z, k, j]
            record[1, k, j] = work[L.W_RULE, k, j]
    return used


@numba.njit(cache=True)
def reuse_nodes(code, th, row, speeds, record, used, work, pcoll):
    """:func:`lib.gap.model._nodes.accident_nodes` at the nodes ``record`` holds (z and the rule's
    log weight, (2, Q, G)), the integrand evaluated afresh at ``th``; returns ``used``."""
    log_median = math.log(median_of(th, row))
    for k in range(speeds.size):
        v = speeds[k]
        pcoll[k] = collision_probability(point(code, th, row, v, 0.0)[0], log_median, th[L.P_TAU])
        for j in range(used):
            if math.isfinite(record[1, k, j]):
                store_node(code, th, row, v, math.log(record[0, k, j]), record[1, k, j], work, k, j)
            else:
                unused_node(work, k, j)
    return used


@numba.njit(cache=True)
def node_kernel(code, th, rows, speeds, work, pcoll, mode_cache):
    """Every accident's quadrature nodes (see :func:`accident_nodes`); ``work`` is (n, L.N_WORK, Q, G).

    Returns the number of columns any accident used: beyond it, and beyond each accident's own
    up to it, the columns carry no weight.
    """
    widest = 0
    for i in range(speeds.shape[0]):
        t_mode, _, used = accident_nodes(code, th, rows[i], speeds[i], mode_cache[i], work[i], pcoll[i])
        mode_cache[i] = t_mode
        widest = max(widest, used)
        for k in range(speeds.shape[1]):
            for j in range(used, work.shape[3]):
                work[i, L.W_LOGW, k, j] = -math.inf
                work[i, L.W_D1, k, j] = 0.0
                work[i, L.W_D2, k, j] = 0.0
    return widest


@numba.njit(cache=True)
def _accident_terms(code, th, th_h, row, speeds, weights, work, pcoll, ng, h_magnitude, grad_mode, out):
    """One accident's log-likelihood and gradient into ``out`` (L.N_GRAD,), from its nodes in
    ``work`` (the first ``ng`` columns) and its collision probabilities ``pcoll``."""
    nq = speeds.size
    tau = th[L.P_TAU]
    se = sigma_eff(th[L.P_SIGMA])
    dse = th[L.P_SIGMA] / se
    with_grad = grad_mode != L.GRAD_NONE
    magnitude_grad = grad_mode == L.GRAD_ALL and code != L.EFFECT_NONE
    d1obs = row[L.A_D1]
    d2obs = row[L.A_D2]
    dof = row[L.A_T_DOF]
    lb = row[L.A_T_LOG_BETA]
    snowy = row[L.A_SURFACE] == 1.0
    median = median_of(th, row)
    log_median = math.log(median)
    logw = work[L.W_LOGW]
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
        v = speeds[k]
        # The collision probability and its derivatives.
        mu_c = point(code, th, row, v, 0.0)[0]
        if mu_c > 0.0:
            norm += weights[k] * pcoll[k]
        if mu_c > 0.0 and with_grad:
            a = (math.log(mu_c) - log_median) / tau
            phi = math.exp(-0.5 * a * a - LOG_SQRT_2PI)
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
            d1 = work[L.W_D1, k, j]
            d2 = work[L.W_D2, k, j]
            r = (math.log(work[L.W_MU, k, j]) - log_median) / tau
            g_med += w * r / (tau * median)
            g_tau += w * (r * r - 1.0) / tau
            noise = obs_logp_dse(d1obs, d1, se, dof, lb) + obs_logp_dse(d2obs, d2, se, dof, lb)
            g_sig += w * dse * noise
            g_e0 += w * work[L.W_DE0, k, j]
            if magnitude_grad:
                lw_h = log_integrand(code, th_h, row, v, math.log(work[L.W_Z, k, j]))[0]
                if math.isfinite(lw_h):
                    g_mag += w * (lw_h - work[L.W_LI, k, j]) / h_magnitude
    grad = out[L.G_GRAD :]
    if total > 0.0 and norm > 0.0:
        out[L.G_VALUE] = top + math.log(total) - math.log(norm)
        if not with_grad:
            return
        gm = g_med / total - n_med / norm
        grad[L.P_MU_ICY] = 0.0 if snowy else gm
        grad[L.P_MU_SNOWY] = gm if snowy else 0.0
        grad[L.P_TAU] = g_tau / total - n_tau / norm
        grad[L.P_E0] = g_e0 / total
        grad[L.P_SIGMA] = g_sig / total
        grad[L.P_MAGNITUDE] = g_mag / total - n_mag / norm
    else:
        out[L.G_VALUE] = -math.inf
        for c in range(L.N_PARAMS):
            grad[c] = 0.0


@numba.njit(cache=True)
def loglik_grad_kernel(code, th, rows, speeds, mode_cache, out, h_magnitude, grad_mode):
    """Per-accident log-likelihood and its gradient, in ``out`` (n, L.N_GRAD).

    ``out[:, L.G_VALUE]`` is the value, ``out[:, L.G_GRAD:]`` the gradient in the
    ``P_*`` order (mu_icy, mu_snowy, tau, e0, sigma_d, magnitude): none of it
    under ``L.GRAD_NONE``, the shared parameters' under ``L.GRAD_SHARED`` (the
    magnitude's left 0: half the cost), all of it under ``L.GRAD_ALL``.

    The quadrature nodes are held where the value puts them: the derivative
    of the quadrature with fixed nodes (the nodes only move the approximation
    of an integral that does not depend on them). Prior, noise and restitution
    terms are differentiated analytically; the magnitude by a forward
    difference of the log integrand at each node (``h_magnitude``).
    """
    nq = speeds.shape[1]
    weights = speed_weights(nq)
    work = np.empty((L.N_WORK, nq, node_width(rows)))
    pcoll = np.empty(nq)
    th_h = th.copy()  # the magnitude moved by h_magnitude
    th_h[L.P_MAGNITUDE] = th[L.P_MAGNITUDE] + h_magnitude
    for i in range(speeds.shape[0]):
        tc, _, ng = accident_nodes(code, th, rows[i], speeds[i], mode_cache[i], work, pcoll)
        mode_cache[i] = tc
        terms = (weights, work, pcoll, ng, h_magnitude, grad_mode, out[i])
        _accident_terms(code, th, th_h, rows[i], speeds[i], *terms)


@numba.njit(cache=True)
def loglik_grad_kept_kernel(code, th, rows, speeds, out, h_magnitude, grad_mode, record, used, reuse):
    """:func:`loglik_grad_kernel` with its nodes kept: placed where these parameters put them and
    written to ``record`` (n, 2, Q, G: z and the rule's log weight) with their number of columns in
    ``used`` (n,), or, with ``reuse``, those ``record`` holds (the integrand evaluated afresh)."""
    nq = speeds.shape[1]
    weights = speed_weights(nq)
    work = np.empty((L.N_WORK, nq, node_width(rows)))
    pcoll = np.empty(nq)
    th_h = th.copy()
    th_h[L.P_MAGNITUDE] = th[L.P_MAGNITUDE] + h_magnitude
    for i in range(speeds.shape[0]):
        if reuse:
            ng = reuse_nodes(code, th, rows[i], speeds[i], record[i], used[i], work, pcoll)
        else:
            ng = accident_nodes(code, th, rows[i], speeds[i], math.nan, work, pcoll)[2]
            used[i] = keep_nodes(work, record[i], ng)
        terms = (weights, work, pcoll, ng, h_magnitude, grad_mode, out[i])
        _accident_terms(code, th, th_h, rows[i], speeds[i], *terms)


@numba.njit(cache=True)
def speed_kernel(code, th, rows, grid, out):
    """log p(both distances | true speed), unnormalised, per accident and grid speed: ``out`` (n, grid)."""
    work = np.empty((L.N_WORK, 1, node_width(rows)))
    pcoll = np.empty(1)
    speed = np.empty(1)
    for i in range(rows.shape[0]):
        mode = math.nan
        for s in range(grid.size):
            speed[0] = grid[s]
            mode, _, ng = accident_nodes(code, th, rows[i], speed, mode, work, pcoll)
            top = -math.inf
            for j in range(ng):
                top = max(top, work[L.W_LOGW, 0, j])
            if not math.isfinite(top):
                out[i, s] = -math.inf
                mode = math.nan
                continue
            total = 0.0
            for j in range(ng):
                total += math.exp(work[L.W_LOGW, 0, j] - top)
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
    """Total log-likelihood of the design at many parameter vectors ``ths`` (m, L.N_PARAMS): ``out`` (m,).

    For integration over the parameters (brute-force references, quadrature in several
    dimensions); parallel over the parameter vectors.
    """
    n = rows.shape[0]
    for m in numba.prange(ths.shape[0]):
        cache = np.full(n, math.nan)
        one = np.zeros((n, L.N_GRAD))
        loglik_grad_kernel(code, ths[m], rows, speeds, cache, one, 1e-6, L.GRAD_NONE)
        total = 0.0
        for i in range(n):
            total += one[i, L.G_VALUE]
        out[m] = total
