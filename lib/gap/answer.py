"""One answer on a table: one posterior over effect x scope x error model.

The hypotheses are the baseline ``none`` and every menu effect, each with its scope (``all``: in
every accident; ``share``: in a share of the accidents, each independently, the share uniform over
0-1, for the effects where that is physical, :data:`lib.gap.checks.mixtures.PARTIAL`), under each
error model of the recorded distances:

* ``gauss``: Gaussian with ``sigma_d`` uniform over its plausible range (:mod:`lib.ranges`);
* ``outlier``: the same, plus an outlier component per accident
  (:class:`lib.gap.model.likelihood.Outliers`) whose share is learned under a Beta prior
  (:data:`OUTLIER_SHARE_PRIOR`), integrated by equal-mass quadrature over that prior.

Every hypothesis' marginal likelihood is computed the same way (Laplace over the shared parameters
in logit coordinates, quadrature over the magnitude, :mod:`lib.gap.inference.evidence`; trapezoid
over the effect's share; quadrature over the outlier share), so their posterior is one
distribution. The prior: the effects' shares of :func:`lib.gap.inference.posterior.prior_shares`, a
partial effect's share split evenly between its two scopes, and the error models equally likely
(:data:`PRIOR_ERROR`). The headline answer is the most probable (effect, scope), summed over the
error models.

:func:`sampler_check` computes every hypothesis' evidence again by nested sampling
(:func:`lib.gap.inference.samplers.nested_log_z`); where any of the log Bayes factors against the
baseline with Gaussian errors differs by more than :data:`SAMPLER_TOLERANCE` between the two methods,
the sampler's evidences are used for every hypothesis, and the table says so.

Not yet in the space: a Student-t error model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.special import logsumexp
from scipy.stats import beta

from lib.gap.checks.mixtures import FRACTIONS, PARTIAL, share_evidence
from lib.gap.inference.evidence import menu_evidence
from lib.gap.inference.fitting import fit
from lib.gap.inference.posterior import prior_shares
from lib.gap.inference.samplers import NESTED_LIVE, nested_log_z
from lib.gap.model import effects
from lib.gap.model.likelihood import Outliers
from lib.parallel import run_parallel

__all__ = [
    "ERROR_MODELS",
    "ERROR_MODEL_WORDS",
    "N_SHARE_NODES",
    "OUTLIER_SHARE_PRIOR",
    "PRIOR_ERROR",
    "REFERENCE",
    "SAMPLER_TOLERANCE",
    "SCOPES",
    "ModelSpace",
    "error_model_log_z",
    "model_space",
    "outlier_log_z",
    "outlier_share_nodes",
    "sampler_check",
]

ERROR_MODELS = ("gauss", "outlier")
"""The error models of the recorded distances."""
ERROR_MODEL_WORDS = {"gauss": "Gaussian errors", "outlier": "an outlier component"}
"""Each error model in words."""
SCOPES = ("all", "share")
"""Where an effect acts: in every accident, or in a learned share of them."""
PRIOR_ERROR = {"gauss": 0.5, "outlier": 0.5}
"""Prior probability of each error model (assumption: no reason to favour either)."""
OUTLIER_SHARE_PRIOR = (1.0, 19.0)
"""Beta(a, b) prior of the share of outlying accidents: mean 5 % (the fixed share it replaces), 90 %
of its mass below 11.4 % (assumption: a gross recording error in about one accident of twenty)."""
N_SHARE_NODES = 5
"""Equal-mass nodes of the quadrature over the outlier share's prior."""
KEYS = ("effect", "scope", "probability")
SAMPLER_TOLERANCE = 0.3
"""Laplace's evidences are kept where every log Bayes factor is within this of the sampler's. [nats]"""
REFERENCE = ("gauss", "none", "all")
"""The hypothesis the log Bayes factors of the sampler check are taken against."""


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


def _hypothesis_table(log_z, menu, prior_none, prior_error):
    """One row per hypothesis with its prior and posterior probability."""
    effect_prior = prior_shares(menu, prior_none)
    rows = []
    for error_model, by_key in log_z.items():
        weight = prior_error.get(error_model, 0.0)
        if weight <= 0.0:
            continue
        for (effect, scope), value in by_key.items():
            split = 0.5 if effect in PARTIAL else 1.0
            rows.append((effect, scope, error_model, value, effect_prior[effect] * split * weight))
    table = pd.DataFrame(rows, columns=["effect", "scope", "error_model", "log_evidence", "prior"])
    log_post = table["log_evidence"].to_numpy() + np.log(table["prior"].to_numpy())
    table["probability"] = np.exp(log_post - logsumexp(log_post))
    return table


def _check_prior_error(prior_error):
    if set(prior_error) - set(ERROR_MODELS) or not math.isclose(sum(prior_error.values()), 1.0):
        raise ValueError(f"error-model priors must be over {ERROR_MODELS} and sum to 1, not {prior_error}")
    return dict(prior_error)


@dataclass(frozen=True)
class ModelSpace:
    """The posterior over effect x scope x error model on one table.

    Attributes
    ----------
    log_z : dict
        ``{error model: {(effect, scope): log evidence}}``. [nats]
    menu : tuple
        The candidate effects.
    prior_none : float or None
        Prior probability of the baseline (None: an equal share with each effect).
    prior_error : dict
        ``{error model: prior probability}``.
    share_prior : tuple
        The Beta prior of the outlier share.
    share_nodes : tuple
        The outlier shares the evidence was measured at.
    """

    log_z: dict
    menu: tuple
    prior_none: float | None
    prior_error: dict
    share_prior: tuple
    share_nodes: tuple
    sampled: dict | None = None  # {(error model, effect, scope): (Laplace log Z, sampler log Z, its error)}
    evidence_from: str | None = None  # once checked: "laplace" or "sampler", for every hypothesis

    @property
    def hypotheses(self):
        """One row per hypothesis: ``effect``, ``scope``, ``error_model``, ``log_evidence`` [nats],
        ``prior``, ``probability`` (summing to 1); ``log_evidence_laplace``, ``log_evidence_sampler``,
        ``sampler_error`` [nats] and ``evidence_from`` (``laplace`` or ``sampler``) once checked
        (:func:`sampler_check`; None before)."""
        table = _hypothesis_table(self.log_z, self.menu, self.prior_none, self.prior_error)
        keys = list(zip(table["error_model"], table["effect"], table["scope"], strict=True))
        checked = self.sampled or {}
        table["log_evidence_laplace"] = [
            checked[k][0] if k in checked else v for k, v in zip(keys, table["log_evidence"], strict=True)
        ]
        table["log_evidence_sampler"] = [checked[k][1] if k in checked else None for k in keys]
        table["sampler_error"] = [checked[k][2] if k in checked else None for k in keys]
        table["evidence_from"] = [self.evidence_from if k in checked else None for k in keys]
        return table

    def reweighted(self, prior_none=None, prior_error=None):
        """The same evidences under another prior of ``none`` or of the error models (no refit)."""
        return replace(
            self,
            prior_none=self.prior_none if prior_none is None else prior_none,
            prior_error=self.prior_error if prior_error is None else _check_prior_error(prior_error),
        )

    def answers(self):
        """``(effect, scope)`` with their probability summed over the error models, most probable first."""
        summed = self.hypotheses.groupby(["effect", "scope"], sort=False)["probability"].sum()
        return summed.sort_values(ascending=False, kind="stable")

    def headline(self):
        """The most probable ``(effect, scope)`` and its probability."""
        answers = self.answers()
        (effect, scope), probability = answers.index[0], float(answers.iloc[0])
        return effect, scope, probability

    def error_model_probabilities(self):
        """``{error model: posterior probability}``."""
        summed = self.hypotheses.groupby("error_model", sort=False)["probability"].sum()
        return {k: float(v) for k, v in summed.items()}

    def answer(self):
        """The headline answer, the error models' probabilities and the answer under each alone."""
        effect, scope, probability = self.headline()
        alone = {
            e: dict(zip(KEYS, self.reweighted(prior_error={e: 1.0}).headline(), strict=True))
            for e in self.log_z
        }
        return {
            "effect": effect,
            "scope": scope,
            "probability": probability,
            "error_model_probabilities": self.error_model_probabilities(),
            "by_error_model": alone,
        }

    def replaced(self, log_z, share_prior=None, share_nodes=None):
        """The space with other evidences (a sensitivity's recomputed ones)."""
        return replace(
            self,
            log_z=log_z,
            sampled=None,
            evidence_from=None,
            share_prior=self.share_prior if share_prior is None else tuple(share_prior),
            share_nodes=self.share_nodes if share_nodes is None else tuple(share_nodes),
        )

    def table(self):
        """The hypotheses, most probable first, effects in words."""
        out = self.hypotheses.sort_values("probability", ascending=False, kind="stable").copy()
        out["effect"] = [effects.display_name(e) for e in out["effect"]]
        return out.reset_index(drop=True)


def _sample_one(task):
    design, error_model, effect, scope, share_prior, nlive, seed = task
    outliers = Outliers() if error_model == "outlier" else None
    return nested_log_z(design, effect, scope == "share", outliers, share_prior, nlive, seed)


def sampler_check(space, design, nlive=NESTED_LIVE, seed=0, n_jobs=1, tolerance=SAMPLER_TOLERANCE):
    """The space with every hypothesis' evidence checked by nested sampling (see the module text).

    Each log Bayes factor against :data:`REFERENCE` is compared. Where all of Laplace's are within
    ``tolerance`` of the sampler's, Laplace's evidences are kept; where any is not, the sampler's are
    used for every hypothesis (as the reference's Laplace value plus the sampler's log Bayes factor:
    one method throughout, since the two methods' offsets in absolute log evidence differ by
    hypothesis).

    Parameters
    ----------
    space : ModelSpace
    design : Design
    nlive : int
        Live points of each nested run.
    seed : int
        Seed of the first run (each hypothesis its own: ``seed + k``).
    n_jobs : int
        Local workers, one hypothesis each.
    tolerance : float
        [nats]

    Returns
    -------
    ModelSpace
    """
    keys = [(e, eff, sc) for e, by_key in space.log_z.items() for (eff, sc) in by_key]
    if REFERENCE not in keys:
        raise ValueError(f"the sampler check needs the reference hypothesis {REFERENCE} in the space")
    tasks = [(design, e, eff, sc, space.share_prior, nlive, seed + k) for k, (e, eff, sc) in enumerate(keys)]
    results = dict(zip(keys, run_parallel(_sample_one, tasks, n_jobs=n_jobs), strict=True))
    ref_laplace = space.log_z[REFERENCE[0]][REFERENCE[1:]]
    ref_sampler = results[REFERENCE][0]
    # Each hypothesis' sampler evidence on Laplace's scale: the reference's Laplace value plus the
    # sampler's log Bayes factor (a common shift, which leaves the posterior as it is).
    from_sampler = {k: ref_laplace + (z - ref_sampler) for k, (z, _) in results.items()}
    agree = all(
        abs(from_sampler[(e, eff, sc)] - space.log_z[e][(eff, sc)]) <= tolerance for e, eff, sc in keys
    )
    # One method for every hypothesis: mixing them would mix their offsets (Laplace's shortfall in
    # absolute log evidence varies by hypothesis).
    log_z = {e: dict(by_key) for e, by_key in space.log_z.items()}
    if not agree:
        for e, eff, sc in keys:
            log_z[e][(eff, sc)] = from_sampler[(e, eff, sc)]
    sampled = {(e, eff, sc): (space.log_z[e][(eff, sc)], *results[(e, eff, sc)]) for e, eff, sc in keys}
    return replace(space, log_z=log_z, sampled=sampled, evidence_from="laplace" if agree else "sampler")


def outlier_log_z(design, start, menu, nodes, fractions=FRACTIONS, ranges=None):
    """log evidence of every (effect, scope) with the outlier component, its share over ``nodes``.

    The mean over the equal-mass nodes of the evidence at each share. [nats]
    """
    at_nodes = [error_model_log_z(design, start, menu, Outliers(share=s), fractions, ranges) for s in nodes]
    return {key: float(logsumexp([z[key] for z in at_nodes]) - math.log(len(nodes))) for key in at_nodes[0]}


def model_space(
    design,
    start,
    menu=None,
    prior_none=None,
    prior_error=None,
    share_prior=OUTLIER_SHARE_PRIOR,
    n_share_nodes=N_SHARE_NODES,
    fractions=FRACTIONS,
    ranges=None,
):
    """The posterior over effect x scope x error model (see the module text).

    Parameters
    ----------
    design : Design
    start : Params
        Where the fits start (the fitted baseline).
    menu : sequence of str, optional
        The candidate effects (default the whole menu).
    prior_none : float, optional
        Prior probability of the baseline (default an equal share with each effect).
    prior_error : dict, optional
        ``{error model: prior probability}`` (default :data:`PRIOR_ERROR`); a model with prior 0
        is not computed.
    share_prior : tuple
        Beta(a, b) prior of the outlier share.
    n_share_nodes : int
        Nodes of the quadrature over the outlier share.
    fractions : sequence of float
        Nodes of the trapezoid over a partial effect's share.
    ranges : dict, optional
        ``{shared parameter or effect: (low, high)}`` in place of its prior range.

    Returns
    -------
    ModelSpace

    Raises
    ------
    ValueError
        Error-model priors that do not sum to 1 or name an unknown model; a Beta prior with a
        parameter not above 0.
    """
    menu = tuple(effects.MENU if menu is None else menu)
    prior_error = _check_prior_error(PRIOR_ERROR if prior_error is None else prior_error)
    prior_shares(menu, prior_none)  # refuses a prior of none outside (0, 1) before any work
    nodes = outlier_share_nodes(share_prior, n_share_nodes)
    log_z = {}
    if prior_error.get("gauss", 0.0) > 0.0:
        log_z["gauss"] = error_model_log_z(design, start, menu, None, fractions, ranges)
    if prior_error.get("outlier", 0.0) > 0.0:
        log_z["outlier"] = outlier_log_z(design, start, menu, nodes, fractions, ranges)
    return ModelSpace(log_z, menu, prior_none, prior_error, tuple(share_prior), nodes)
