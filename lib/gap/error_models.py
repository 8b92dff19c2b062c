"""The error models of the recorded distances, and each one's evidences over the menu.

* ``gauss``: Gaussian with ``sigma_d`` uniform over its plausible range (:mod:`lib.ranges`);
* ``student``: Student-t of scale ``sigma_d`` (the same prior), its degrees of freedom learned under
  a log-uniform prior (:data:`lib.gap.inference.evidence.T_DOF_PRIOR`;
  :meth:`lib.gap.model.design.Design.with_t_errors`);
* ``outlier``: Gaussian, plus an outlier component per accident
  (:class:`lib.gap.model.likelihood.Outliers`) whose share is learned under a Beta prior
  (:data:`OUTLIER_SHARE_PRIOR`), integrated by equal-mass quadrature over that prior.

Each function gives ``{(effect, scope): log evidence}`` under one error model (scope ``share`` for
the effects of :data:`lib.gap.checks.mixtures.PARTIAL`); :mod:`lib.gap.answer` puts them in one
model space.
"""

from __future__ import annotations

import math

from scipy.special import logsumexp
from scipy.stats import beta

from lib.gap.checks.mixtures import FRACTIONS, PARTIAL, share_evidence
from lib.gap.inference.evidence import N_DOF_NODES, T_DOF_PRIOR, dof_posterior, menu_evidence
from lib.gap.inference.fitting import fit
from lib.gap.model.likelihood import Outliers

__all__ = [
    "ERROR_MODELS",
    "ERROR_MODEL_WORDS",
    "N_SHARE_NODES",
    "OUTLIER_SHARE_PRIOR",
    "PRIOR_ERROR",
    "PRIOR_ERROR_ALL",
    "error_model_log_z",
    "outlier_log_z",
    "outlier_share_nodes",
    "student_log_z",
]

ERROR_MODELS = ("gauss", "student", "outlier")
"""The error models of the recorded distances."""
ERROR_MODEL_WORDS = {
    "gauss": "Gaussian errors",
    "student": "Student-t errors",
    "outlier": "an outlier component",
}
"""Each error model in words."""
PRIOR_ERROR = {"gauss": 0.5, "outlier": 0.5}
"""Prior probability of each error model in the default space (assumption: no reason to favour
either). The Student-t model is not in it yet: its likelihood is 8-10 times costlier per call (its
quadrature over each accident's friction, :func:`lib.gap.model._integrand.accident_nodes`), which
puts its nested-sampling check beyond the workbook's time budget; :data:`PRIOR_ERROR_ALL` asks
for it."""
PRIOR_ERROR_ALL = {"gauss": 1 / 3, "student": 1 / 3, "outlier": 1 / 3}
"""Every error model, equally likely (assumption: no reason to favour any)."""
OUTLIER_SHARE_PRIOR = (1.0, 19.0)
"""Beta(a, b) prior of the share of outlying accidents: mean 5 % (the fixed share it replaces), 90 %
of its mass below 11.4 % (assumption: a gross recording error in about one accident of twenty)."""
N_SHARE_NODES = 5
"""Equal-mass nodes of the quadrature over the outlier share's prior."""


def outlier_share_nodes(prior=OUTLIER_SHARE_PRIOR, n=N_SHARE_NODES):
    """The outlier shares the evidence is measured at: the prior's quantiles at (k + 1/2) / n.

    Each node carries 1/n of the prior mass, so the evidence over the prior is the mean of the
    evidences at the nodes.
    """
    a, b = prior
    if not (a > 0 and b > 0):
        raise ValueError(f"Beta prior of the outlier share needs a, b > 0, not {prior}")
    return tuple(float(beta.ppf((k + 0.5) / n, a, b)) for k in range(n))


def error_model_log_z(design, start, menu, outliers=None, fractions=FRACTIONS, ranges=None):
    """log evidence of every (effect, scope) under one likelihood: ``{(effect, scope): log Z}``.

    ``start``: where the fit of the baseline under this likelihood starts. [nats]
    """
    base = fit(design, start=start, outliers=outliers)
    evidences = menu_evidence(design, base.params, menu, outliers=outliers, ranges=ranges)
    out = {(eid, "all"): ev.log_z for eid, ev in evidences.items()}
    log_z0 = evidences["none"].log_z
    for eid in menu:
        if eid in PARTIAL:
            log_bf, _, _ = share_evidence(design, base.params, eid, fractions, outliers, ranges)
            out[(eid, "share")] = log_z0 + log_bf
    return out


def student_log_z(
    design, start, menu, prior=T_DOF_PRIOR, n_nodes=N_DOF_NODES, fractions=FRACTIONS, ranges=None
):
    """log evidence of every (effect, scope) with Student-t errors, the degrees of freedom learned.

    The baseline's evidence is integrated over the degrees of freedom on a fine grid
    (:func:`dof_posterior`); each hypothesis' log Bayes factor against the baseline, which moves
    slowly with the degrees of freedom, is averaged over ``n_nodes`` equal-mass nodes of the
    baseline's posterior of them (an importance quadrature: the evidence itself varies by tens of
    nats over the prior's range, so equal-mass nodes of the prior would miss where it lies).

    Returns
    -------
    log_z : dict
        ``{(effect, scope): log evidence}``. [nats]
    DegreesOfFreedom
    """
    log_z0, dof = dof_posterior(design, start, prior, n_nodes, ranges)
    at_nodes = [
        error_model_log_z(design.with_t_errors(nu), start, menu, None, fractions, ranges) for nu in dof.nodes
    ]
    base = ("none", "all")
    out = {
        key: log_z0 + float(logsumexp([z[key] - z[base] for z in at_nodes]) - math.log(len(at_nodes)))
        for key in at_nodes[0]
    }
    return out, dof


def outlier_log_z(design, start, menu, nodes, fractions=FRACTIONS, ranges=None):
    """log evidence of every (effect, scope) with the outlier component, its share over ``nodes``.

    The mean over the equal-mass nodes of the evidence at each share. [nats]
    """
    at_nodes = [error_model_log_z(design, start, menu, Outliers(share=s), fractions, ranges) for s in nodes]
    return {key: float(logsumexp([z[key] for z in at_nodes]) - math.log(len(nodes))) for key in at_nodes[0]}
