"""The evidence checked by sampling: importance sampling and nested sampling of the same integral.

:func:`importance_log_z` integrates the likelihood over the same priors as
:mod:`lib.gap.inference.evidence` by brute force (tens of thousands of likelihood calls, so it is
a check, not part of the diagnosis): ``tests/gap/inference/test_evidence.py`` and notebook 07 set
Laplace's Bayes factors and absolute log evidence beside it.

:func:`nested_log_z` integrates any hypothesis of the model space (:mod:`lib.gap.answer`: an
effect in every accident or in a share of them, with Gaussian or Student-t errors (its degrees of
freedom sampled) or the outlier component and its share) by nested sampling (dynesty, Speagle
2020), over the unit cube of all its uniform and Beta priors at once: the share's and the
magnitude's integrals are sampled, not interpolated, so a multimodal mixture is integrated as it
is. Random slice sampling within multiple ellipsoids: uniform sampling in the ellipsoids (three
times cheaper) warned on these posteriors that its bounds needed a very large enlargement, so the
slower, robust sampler is used.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.special import expit, logit, logsumexp
from scipy.stats import multivariate_t

from lib.gap.inference.laplace import Space, laplace_log_z, log_logistic_density, log_posterior_and_grad
from lib.gap.model import _kernels as K
from lib.gap.model import layout
from lib.gap.model.likelihood import speed_nodes
from lib.ranges import MAGNITUDES

__all__ = ["NESTED_DLOGZ", "NESTED_LIVE", "importance_log_z", "nested_log_z"]

NESTED_LIVE = 400
"""Live points of the nested sampler."""
NESTED_DLOGZ = 0.05
"""The nested sampler stops when the live points could add less than this to log Z. [nats]"""


def nested_log_z(
    design, effect, fraction=False, outliers=None, share_prior=None, nlive=NESTED_LIVE, seed=0, dof_prior=None
):
    """log evidence of one hypothesis by nested sampling (dynesty), with its own error estimate.

    Parameters
    ----------
    design : Design
    effect : str
        ``none`` or a menu effect.
    fraction : bool
        The effect acts in a share of the accidents, the share uniform over 0-1.
    outliers : lib.gap.model.likelihood.Outliers, optional
        The outlier component (its ``range_m``; the share comes from ``share_prior``).
    share_prior : tuple, optional
        Beta(a, b) prior of the outlier share (with ``outliers``).
    nlive : int
    seed : int
    dof_prior : tuple, optional
        Student-t errors, their degrees of freedom log-uniform over this range (sampled too).

    Returns
    -------
    log_z, error : float
        [nats]
    """
    import dynesty
    from scipy.stats import beta

    space = Space.of(design)
    k = len(space.names)
    free_magnitude = effect != "none"
    low, high = MAGNITUDES[effect].realistic if free_magnitude else (0.0, 0.0)
    mixed = free_magnitude and fraction
    student = dof_prior is not None
    ndim = k + int(free_magnitude) + int(mixed) + int(outliers is not None) + int(student)
    cache = np.full((2, design.n) if mixed else design.n, np.nan)
    tiny = 1e-12

    def loglike(x):
        x = np.clip(x, tiny, 1.0 - tiny)
        u = logit(x[:k])
        j = k
        magnitude = 0.0
        if free_magnitude:
            magnitude, j = low + (high - low) * x[j], j + 1
        f = None
        if mixed:
            f, j = x[j], j + 1
        robust = None
        if outliers is not None:
            robust, j = replace(outliers, share=float(beta.ppf(x[j], *share_prior))), j + 1
        errors = design
        if student:
            errors = design.with_t_errors(dof_prior[0] * (dof_prior[1] / dof_prior[0]) ** x[j])
        point = replace(space, outliers=robust, fraction=f)
        value = log_posterior_and_grad(point, errors, effect, magnitude, u, cache)[0]
        out = value - float(np.sum(log_logistic_density(u)))  # the likelihood alone
        return out if np.isfinite(out) else -1e300

    sampler = dynesty.NestedSampler(
        loglike,
        lambda x: x,
        ndim,
        nlive=nlive,
        bound="multi",
        sample="rslice",
        rstate=np.random.default_rng(seed),
    )
    sampler.run_nested(dlogz=NESTED_DLOGZ, print_progress=False)
    res = sampler.results
    return float(res["logz"][-1]), float(res["logzerr"][-1])


def importance_log_z(design, effect, start, magnitude=None, fixed=None, n=20000, seed=0):
    """log evidence by importance sampling, a reference for the Laplace approximation.

    Samples the shared parameters (and the magnitude, over its realistic range,
    unless ``magnitude`` fixes it) in logit coordinates from an even mixture of
    a multivariate t (3 degrees of freedom, 1.5 times the Laplace scale) and
    the prior itself, which keeps the weights' variance finite.

    Returns
    -------
    log_z, standard_error, effective_sample_size : float
    """
    space = Space.of(design, fixed)
    cache = np.full(design.n, np.nan)
    free_magnitude = effect != "none" and magnitude is None
    low, high = MAGNITUDES[effect].realistic if free_magnitude else (0.0, 1.0)
    d = len(space.names) + int(free_magnitude)
    m0 = magnitude if magnitude is not None else 0.5 * (low + high)
    u = laplace_log_z(space, design, effect, m0 if effect != "none" else 0.0, space.to_u(start), cache)[1]
    centre = np.append(u, 0.0) if free_magnitude else u
    scale = _sample_scale(space, design, effect, m0, u, cache, d, free_magnitude)
    rng = np.random.default_rng(seed)
    proposal = multivariate_t(loc=centre, shape=scale, df=3)
    half = n // 2
    draws = np.vstack(
        [proposal.rvs(size=half, random_state=rng).reshape(half, d), logit(rng.uniform(size=(n - half, d)))]
    )
    log_prior = np.sum(log_logistic_density(draws), axis=1)
    log_q = np.logaddexp(math.log(0.5) + proposal.logpdf(draws), math.log(0.5) + log_prior)
    ths = np.tile(space.held, (n, 1))
    ths[:, space.index] = space.low + space.span * expit(draws[:, : len(space.names)])
    if free_magnitude:
        ths[:, layout.P_MAGNITUDE] = low + (high - low) * expit(draws[:, -1])
    elif effect != "none":
        ths[:, layout.P_MAGNITUDE] = magnitude
    ll = np.empty(n)
    K.loglik_many_kernel(layout.EFFECT_CODES[effect], ths, design.rows(), speed_nodes(design), ll)
    log_w = np.where(np.isfinite(ll), ll + log_prior - log_q, -np.inf)
    log_z = float(logsumexp(log_w) - math.log(n))
    w = np.exp(log_w - log_w.max())
    return log_z, float(np.std(w) / math.sqrt(n) / np.mean(w)), float(w.sum() ** 2 / np.sum(w**2))


def _sample_scale(space, design, effect, magnitude, u, cache, d, free_magnitude, step=1e-4):
    """1.5^2 times the inverse curvature at the mode (the magnitude's logit with a unit scale)."""
    k = len(space.names)
    hess = np.eye(d)
    for j in range(k):
        e = np.zeros(k)
        e[j] = step
        hess[:k, j] = -(
            log_posterior_and_grad(space, design, effect, magnitude, u + e, cache)[1]
            - log_posterior_and_grad(space, design, effect, magnitude, u - e, cache)[1]
        ) / (2 * step)
    hess[:k, :k] = 0.5 * (hess[:k, :k] + hess[:k, :k].T)
    w, v = np.linalg.eigh(hess)
    w = np.maximum(w, 0.05)
    cov = v @ np.diag(1.0 / w) @ v.T
    if free_magnitude:
        cov[-1, :] = cov[:, -1] = 0.0
        cov[-1, -1] = 4.0  # a wide proposal for the magnitude's logit
    return 2.25 * cov
