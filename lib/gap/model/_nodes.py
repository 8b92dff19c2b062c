"""Compiled kernels of the diagnosis, part one and a half: the quadrature nodes over an accident's
integrand in t = log z (:func:`lib.gap.model._integrand.log_integrand`).

* Gaussian errors: adaptive Gauss-Hermite nodes centred on the integrand's mode and scaled by its
  curvature (:func:`accident_nodes`).
* Student-t errors: the integrand can be a peak narrower than the mode search's grid on broad
  shoulders, or several peaks (one where each recorded distance is met, one where they
  compromise). Each peak is found (:func:`_heavy_peaks`) and integrated over its basin, up to the
  valleys between peaks, by the trapezoid in u of t = centre + scale sinh(u) (:func:`_sinh_rule`):
  spaced like the peak at its centre, growing outwards, exponentially accurate for smooth
  integrands and continuous in the centre and the scale.

Each accident's nodes fill ``work`` (``W_*`` planes of shape (speed nodes, t nodes)); the
likelihood kernels that sum them are :mod:`lib.gap.model._kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.special import roots_hermite

from lib.gap.model import layout as L
from lib.gap.model._integrand import collision_probability, log_integrand, median_of, point

__all__ = [
    "HERMITE_WXE",
    "HERMITE_X",
    "N_GRID",
    "N_NODES",
    "N_SLIDE",
    "T_MAX",
    "T_MIN",
    "accident_nodes",
    "store_node",
    "unused_node",
]

N_SLIDE = 16  # Gauss-Hermite nodes over t = log z
N_GRID = 40  # grid points in the search for the integrand's mode
T_MIN, T_MAX = math.log(1e-3), math.log(300.0)  # z from 1 mm to 300 m
# Student-t errors (see the module text):
SINH_STEP = 0.2  # step of that trapezoid in u
SINH_MIN_SCALE = 1e-3  # least scale in t it is built on
SINH_LOW, SINH_HIGH = T_MIN - 1.0, T_MAX + 1.0  # the range it covers in t
SINH_DROP = 25.0  # it stops where the integrand lies this far below its best (e^-25 of it) [nats]
MAX_PEAKS = 4  # the grid's best point, where each recorded distance is met, another local maximum
REFINE_POINTS = 17  # points of each grid about a peak
REFINE_LEVELS = 6  # its narrowings (each by (REFINE_POINTS - 1) / 2: to 1e-6 in t)
N_RULE = int(math.ceil(2.0 * math.asinh((SINH_HIGH - SINH_LOW) / SINH_MIN_SCALE) / SINH_STEP)) + 3
N_NODES = max(N_SLIDE, MAX_PEAKS * N_RULE)  # nodes over t per speed node (the workspace's last axis)
HERMITE_X, _HERMITE_W = roots_hermite(N_SLIDE)
HERMITE_WXE = _HERMITE_W * np.exp(HERMITE_X**2)  # for an integrand that is not divided by exp(-x^2)

_SQRT2 = math.sqrt(2.0)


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
def store_node(code, th, row, v, t, log_rule_weight, work, k, j):
    """One node's integrand terms into ``work[:, k, j]``; ``log_rule_weight``: the rule's weight
    per unit of integrand (its log weight is the log integrand plus this)."""
    lw, d1, d2, vi, mu, de0 = log_integrand(code, th, row, v, t)
    work[L.W_LI, k, j] = lw
    work[L.W_MU, k, j] = mu
    work[L.W_DE0, k, j] = de0
    work[L.W_Z, k, j] = math.exp(t)
    work[L.W_LOGW, k, j] = lw + log_rule_weight if math.isfinite(lw) else -math.inf
    work[L.W_RULE, k, j] = log_rule_weight
    work[L.W_D1, k, j] = d1
    work[L.W_D2, k, j] = d2
    work[L.W_VI, k, j] = vi


@numba.njit(cache=True)
def unused_node(work, k, j):
    """A node that carries no weight (the workspace is as wide as the widest rule); its distances
    are 0 so that weighted sums over the nodes stay finite."""
    work[L.W_LI, k, j] = -math.inf
    work[L.W_LOGW, k, j] = -math.inf
    work[L.W_RULE, k, j] = -math.inf
    work[L.W_D1, k, j] = 0.0
    work[L.W_D2, k, j] = 0.0


@numba.njit(cache=True)
def _add_peak(centres, scales, count, t, scale):
    """``(t, scale)`` appended to the first ``count`` peaks unless one of them is the same maximum."""
    for i in range(count):
        if abs(centres[i] - t) < 0.5 * min(scales[i], scale) + 1e-6:
            return count
    if count < centres.size:
        centres[count] = t
        scales[count] = scale
        count += 1
    return count


@numba.njit(cache=True)
def _refined_peak(code, th, row, speed, t0, half_width):
    """A peak near ``t0``: Newton from ``t0``, else from the best point of a grid over
    ``t0 +- half_width``, the grid narrowed about its best point until Newton finds the maximum (a
    heavy-tailed peak's concave core can be narrower than a grid step, with convex shoulders where
    Newton fails).

    Returns ``(t, scale, found)``; not found: the last grid's best point, scaled by its step.
    """
    t, curv, ok = _newton(code, th, row, speed, t0)
    if ok:
        return t, _curvature_scale(curv), True
    best_t, best_v = t0, log_integrand(code, th, row, speed, t0)[0]
    width = half_width
    for _ in range(REFINE_LEVELS):
        centre = best_t
        for k in range(REFINE_POINTS):
            tg = centre - width + 2.0 * width * k / (REFINE_POINTS - 1)
            v = log_integrand(code, th, row, speed, tg)[0]
            if v > best_v:
                best_t, best_v = tg, v
        t, curv, ok = _newton(code, th, row, speed, best_t)
        if ok:
            return t, _curvature_scale(curv), True
        width = 2.0 * width / (REFINE_POINTS - 1)
    return best_t, max(width, SINH_MIN_SCALE), False


@numba.njit(cache=True)
def _heavy_peaks(code, th, row, speed, centres, scales):
    """The peaks of the integrand in t under Student-t errors: their number, centres and scales.

    Candidates, each refined by :func:`_refined_peak`: the grid's best point (kept even where no
    maximum is found), each point where a used, non-zero recorded distance is met by the predicted
    one (interpolated on the grid: heavy tails give a narrow peak there), and the grid's other local
    maxima, best first (broad peaks), up to :data:`MAX_PEAKS`.
    """
    step = (T_MAX - T_MIN) / (N_GRID - 1)
    values = np.empty(N_GRID)
    met = np.full(2, math.nan)
    prev = np.full(2, math.nan)
    for k in range(N_GRID):
        tg = T_MIN + step * k
        lw, d1, d2, _, _, _ = log_integrand(code, th, row, speed, tg)
        values[k] = lw
        for c in range(2):
            used = row[L.A_USE1] > 0.5 if c == 0 else row[L.A_USE2] > 0.5
            observed = row[L.A_D1] if c == 0 else row[L.A_D2]
            r = (d1 if c == 0 else d2) - observed
            if used and observed > 0.0 and math.isfinite(r) and math.isnan(met[c]):
                if math.isfinite(prev[c]) and (r > 0.0) != (prev[c] > 0.0):
                    met[c] = tg - step * r / (r - prev[c])
                prev[c] = r
    order = np.argsort(-values)
    if not math.isfinite(values[order[0]]):
        return 0
    t, scale, _ = _refined_peak(code, th, row, speed, T_MIN + step * order[0], step)
    count = _add_peak(centres, scales, 0, t, scale)
    for c in range(2):
        if math.isfinite(met[c]):
            t, scale, found = _refined_peak(code, th, row, speed, met[c], 0.5 * step)
            if found:
                count = _add_peak(centres, scales, count, t, scale)
    for r in range(1, N_GRID):
        k = order[r]
        if count >= MAX_PEAKS or not math.isfinite(values[k]):
            break
        left = values[k - 1] if k > 0 else -math.inf
        right = values[k + 1] if k + 1 < N_GRID else -math.inf
        if values[k] > left and values[k] >= right:  # a local maximum of the grid
            t, scale, found = _refined_peak(code, th, row, speed, T_MIN + step * k, step)
            if found:
                count = _add_peak(centres, scales, count, t, scale)
    return count


@numba.njit(cache=True)
def _sinh_rule(code, th, row, v, centre, scale, low, high, work, k, j, us):
    """The trapezoid in u of t = centre + scale sinh(u) over ``low..high`` in t, from column ``j`` of
    ``work[:, k]`` on; returns the next free column (``us``: scratch for the nodes' u).

    Marched outwards from the centre on the grid u = m SINH_STEP, each way up to the end of
    ``low..high`` (a node too) or until two nodes in a row lie :data:`SINH_DROP` below the best so
    far (the rest of that tail is negligible); then each node's weight is half the span between its
    neighbours in u (a truncated tail's last node as if the grid went on), times dt/du.
    """
    centre = min(max(centre, low), high)
    u_low = math.asinh((low - centre) / scale)
    u_high = math.asinh((high - centre) / scale)
    start = j
    best = -math.inf
    n_up = 0
    ends = np.zeros(2, dtype=np.bool_)  # whether each way reached the end of its range
    for w in range(2):
        way = 1.0 if w == 0 else -1.0
        u_end = u_high if w == 0 else u_low
        m = 0 if w == 0 else 1
        quiet = 0
        while quiet < 2:
            u = way * SINH_STEP * m
            at_end = way * (u - u_end) >= 0.0
            if at_end:
                u = u_end
            store_node(code, th, row, v, centre + scale * math.sinh(u), 0.0, work, k, j)
            us[j - start] = u
            lw = work[L.W_LI, k, j]
            j += 1
            if at_end:
                ends[w] = True
                break
            best = max(best, lw)
            quiet = quiet + 1 if not lw > best - SINH_DROP else 0
            m += 1
        if w == 0:
            n_up = j - start
    # Sorted in u: the downward nodes (stored after the upward ones) reversed, then the upward ones.
    n = j - start
    n_down = n - n_up
    order = np.empty(n, dtype=np.int64)
    for r in range(n):
        order[r] = n_up + (n_down - 1 - r) if r < n_down else r - n_down
    for r in range(n):
        u = us[order[r]]
        left = 0.5 * (u - us[order[r - 1]]) if r > 0 else (0.0 if ends[1] else 0.5 * SINH_STEP)
        right = 0.5 * (us[order[r + 1]] - u) if r < n - 1 else (0.0 if ends[0] else 0.5 * SINH_STEP)
        col = start + order[r]
        lw = work[L.W_LI, k, col]
        width = left + right
        finite = math.isfinite(lw) and width > 0.0
        rule = math.log(width * scale * math.cosh(u)) if width > 0.0 else -math.inf
        work[L.W_RULE, k, col] = rule
        work[L.W_LOGW, k, col] = lw + rule if finite else -math.inf
    return j


@numba.njit(cache=True)
def _valley(code, th, row, speed, a, b):
    """Where the integrand is least between two of its peaks at ``a < b`` (golden-section search to
    1 % of their distance): the two peaks' rules meet there."""
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    x1 = b - ratio * (b - a)
    x2 = a + ratio * (b - a)
    f1 = log_integrand(code, th, row, speed, x1)[0]
    f2 = log_integrand(code, th, row, speed, x2)[0]
    tol = 1e-2 * (b - a)
    while b - a > tol:
        if f1 < f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - ratio * (b - a)
            f1 = log_integrand(code, th, row, speed, x1)[0]
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + ratio * (b - a)
            f2 = log_integrand(code, th, row, speed, x2)[0]
    return 0.5 * (a + b)


@numba.njit(cache=True)
def _heavy_nodes(code, th, row, speeds, work, pcoll):
    """:func:`accident_nodes` under Student-t errors: the peaks at the middle speed
    (:func:`_heavy_peaks`), followed by Newton to each speed node, each with its sinh rule over its
    basin (up to the valleys between peaks); returns the main peak's centre and scale at the middle
    speed, and the number of columns used (beyond each speed node's own nodes up to that, the columns
    carry no weight)."""
    nq = speeds.size
    vmid = 0.0
    for k in range(nq):
        vmid += speeds[k] / nq
    centres = np.empty(MAX_PEAKS)
    scales = np.empty(MAX_PEAKS)
    count = _heavy_peaks(code, th, row, vmid, centres, scales)
    here_c = np.empty(MAX_PEAKS)
    here_s = np.empty(MAX_PEAKS)
    us = np.empty(N_RULE)
    log_median = math.log(median_of(th, row))
    used = 0
    for k in range(nq):
        v = speeds[k]
        mu_c = point(code, th, row, v, 0.0)[0]
        pcoll[k] = collision_probability(mu_c, log_median, th[L.P_TAU])
        # The peaks move with the speed across the step: Newton from each, at this speed.
        n_here = 0
        for i in range(count):
            t, curv, ok = _newton(code, th, row, v, centres[i])
            t, sc = (t, _curvature_scale(curv)) if ok else (centres[i], scales[i])
            n_here = _add_peak(here_c, here_s, n_here, t, sc)
        order = np.argsort(here_c[:n_here])
        j = 0
        low = SINH_LOW
        for r in range(n_here):
            c, sc = here_c[order[r]], max(here_s[order[r]], SINH_MIN_SCALE)
            high = SINH_HIGH if r + 1 == n_here else _valley(code, th, row, v, c, here_c[order[r + 1]])
            j = _sinh_rule(code, th, row, v, c, sc, low, high, work, k, j, us)
            low = high
        used = max(used, j)
        for jj in range(j, work.shape[2]):
            unused_node(work, k, jj)
    if count == 0:
        return 0.0, 1.0, used
    return centres[0], scales[0], used


@numba.njit(cache=True)
def accident_nodes(code, th, row, speeds, t_start, work, pcoll):
    """One accident's quadrature nodes in ``work`` (``W_*``, with the log integrand and the friction
    the gradient reuses; the rule's own weight under Student-t errors) and ``pcoll``; returns their
    centre and scale in t, and the number of columns used (the callers read no further).

    Adaptive Gauss-Hermite quadrature in t = log z: nodes centred on the mode of the integrand at
    the middle speed of the step and scaled by its curvature, so that accidents the model fits
    badly (their mass far in the tails) are integrated as accurately as the rest. Under Student-t
    errors (``row[L.A_T_DOF] > 0``) the rule is :func:`_heavy_nodes`'.
    """
    if row[L.A_T_DOF] > 0.0:
        return _heavy_nodes(code, th, row, speeds, work, pcoll)
    nq = speeds.size
    vmid = 0.0
    for k in range(nq):
        vmid += speeds[k] / nq
    tc, st = _mode(code, th, row, vmid, t_start)
    log_median = math.log(median_of(th, row))
    # A measured friction pins z at each speed: the integrand is a narrow ridge across the speed
    # step, and each speed node gets its own mode and scale (else one centre serves them all).
    ridge = row[L.A_MU_LOG_SD] > 0.0
    for k in range(nq):
        v = speeds[k]
        tk, sk = _mode(code, th, row, v, tc) if ridge else (tc, st)
        mu_c = point(code, th, row, v, 0.0)[0]
        pcoll[k] = collision_probability(mu_c, log_median, th[L.P_TAU])
        for j in range(HERMITE_X.size):
            t = tk + _SQRT2 * sk * HERMITE_X[j]
            lw, d1, d2, vi, mu, de0 = log_integrand(code, th, row, v, t)
            work[L.W_LI, k, j] = lw
            work[L.W_MU, k, j] = mu
            work[L.W_DE0, k, j] = de0
            work[L.W_Z, k, j] = math.exp(t)
            work[L.W_LOGW, k, j] = (
                lw + math.log(_SQRT2 * sk * HERMITE_WXE[j]) if math.isfinite(lw) else -math.inf
            )
            work[L.W_D1, k, j] = d1
            work[L.W_D2, k, j] = d2
            work[L.W_VI, k, j] = vi
    return tc, st, HERMITE_X.size
