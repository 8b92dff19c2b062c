"""One answer on a table: one posterior over effect x scope x error model.

The hypotheses are the baseline ``none`` and every menu effect, each with its scope (``all``: in
every accident; ``share``: in a share of the accidents, each independently, the share uniform over
0-1, for the effects where that is physical, :data:`lib.gap.checks.mixtures.PARTIAL`), under each
error model of the recorded distances (:mod:`lib.gap.error_models`: Gaussian; Student-t, its
degrees of freedom learned; Gaussian with an outlier component, its share learned).

Every hypothesis' marginal likelihood is computed the same way (Laplace over the shared parameters
in logit coordinates, quadrature over the magnitude, :mod:`lib.gap.inference.evidence`; trapezoid
over the effect's share; quadrature over the degrees of freedom or the outlier share), so their
posterior is one distribution. The prior: the effects' shares of
:func:`lib.gap.inference.posterior.prior_shares`, a partial effect's share split evenly between its
two scopes, and the error models equally likely (:data:`PRIOR_ERROR`). The headline answer is the
most probable (effect, scope), summed over the error models.

:func:`sampler_check` computes every hypothesis' evidence again by nested sampling
(:func:`lib.gap.inference.samplers.nested_log_z`); where any of the log Bayes factors against the
baseline with Gaussian errors differs by more than :data:`SAMPLER_TOLERANCE` between the two methods,
the sampler's evidences are used for every hypothesis, and the table says so.

"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.special import logsumexp

from lib.gap.checks.mixtures import FRACTIONS, PARTIAL
from lib.gap.error_models import (
    ERROR_MODELS,
    N_SHARE_NODES,
    OUTLIER_SHARE_PRIOR,
    PRIOR_ERROR,
    error_model_log_z,
    outlier_log_z,
    outlier_share_nodes,
    student_log_z,
)
from lib.gap.inference.evidence import N_DOF_NODES, T_DOF_PRIOR, DegreesOfFreedom
from lib.gap.inference.posterior import prior_shares
from lib.gap.inference.samplers import NESTED_LIVE, nested_log_z
from lib.gap.model import effects
from lib.gap.model.likelihood import Outliers
from lib.parallel import run_parallel

__all__ = [
    "REFERENCE",
    "SAMPLER_TOLERANCE",
    "SCOPES",
    "ModelSpace",
    "model_space",
    "sampler_check",
]

SCOPES = ("all", "share")
"""Where an effect acts: in every accident, or in a learned share of them."""
KEYS = ("effect", "scope", "probability")
SAMPLER_TOLERANCE = 0.3
"""Laplace's evidences are kept where every log Bayes factor is within this of the sampler's. [nats]"""
REFERENCE = ("gauss", "none", "all")
"""The hypothesis the log Bayes factors of the sampler check are taken against."""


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
    dof_prior : tuple
        The log-uniform prior range of the Student-t degrees of freedom.
    dof : DegreesOfFreedom or None
        What the table says of the degrees of freedom (None without the Student-t model).
    """

    log_z: dict
    menu: tuple
    prior_none: float | None
    prior_error: dict
    share_prior: tuple
    share_nodes: tuple
    dof_prior: tuple = T_DOF_PRIOR
    dof: DegreesOfFreedom | None = None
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
        if prior_error is not None:
            prior_error = _check_prior_error(prior_error)
            missing = sorted(e for e, w in prior_error.items() if w > 0.0 and e not in self.log_z)
            if missing:
                raise ValueError(f"error-model priors name models this space did not compute: {missing}")
        return replace(
            self,
            prior_none=self.prior_none if prior_none is None else prior_none,
            prior_error=self.prior_error if prior_error is None else prior_error,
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
        out = {
            "effect": effect,
            "scope": scope,
            "probability": probability,
            "error_model_probabilities": self.error_model_probabilities(),
            "by_error_model": alone,
        }
        if self.dof is not None:  # the Student-t degrees of freedom, as the baseline learns them
            out["dof"] = {"median": self.dof.median, "low": self.dof.low, "high": self.dof.high}
        return out

    def replaced(self, log_z, share_prior=None, share_nodes=None, dof_prior=None, dof=None):
        """The space with other evidences (a sensitivity's recomputed ones)."""
        return replace(
            self,
            log_z=log_z,
            sampled=None,
            evidence_from=None,
            share_prior=self.share_prior if share_prior is None else tuple(share_prior),
            share_nodes=self.share_nodes if share_nodes is None else tuple(share_nodes),
            dof_prior=self.dof_prior if dof_prior is None else tuple(dof_prior),
            dof=self.dof if dof is None else dof,
        )

    def table(self):
        """The hypotheses, most probable first, effects in words."""
        out = self.hypotheses.sort_values("probability", ascending=False, kind="stable").copy()
        out["effect"] = [effects.display_name(e) for e in out["effect"]]
        return out.reset_index(drop=True)


def _sample_one(task):
    design, error_model, effect, scope, share_prior, dof_prior, nlive, seed = task
    outliers = Outliers() if error_model == "outlier" else None
    dof = dof_prior if error_model == "student" else None
    return nested_log_z(design, effect, scope == "share", outliers, share_prior, nlive, seed, dof)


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
    tasks = [
        (design, e, eff, sc, space.share_prior, space.dof_prior, nlive, seed + k)
        for k, (e, eff, sc) in enumerate(keys)
    ]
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
    dof_prior=T_DOF_PRIOR,
    n_dof_nodes=N_DOF_NODES,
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
    dof_prior : tuple
        Log-uniform prior range of the Student-t degrees of freedom.
    n_dof_nodes : int
        Nodes of the quadrature over the degrees of freedom.

    Returns
    -------
    ModelSpace

    Raises
    ------
    ValueError
        Error-model priors that do not sum to 1 or name an unknown model; a Beta prior with a
        parameter not above 0; a degrees-of-freedom range not within (0, inf).
    """
    menu = tuple(effects.MENU if menu is None else menu)
    prior_error = _check_prior_error(PRIOR_ERROR if prior_error is None else prior_error)
    prior_shares(menu, prior_none)  # refuses a prior of none outside (0, 1) before any work
    nodes = outlier_share_nodes(share_prior, n_share_nodes)
    dof = None
    log_z = {}
    if prior_error.get("gauss", 0.0) > 0.0:
        log_z["gauss"] = error_model_log_z(design, start, menu, None, fractions, ranges)
    if prior_error.get("student", 0.0) > 0.0:
        log_z["student"], dof = student_log_z(design, start, menu, dof_prior, n_dof_nodes, fractions, ranges)
    if prior_error.get("outlier", 0.0) > 0.0:
        log_z["outlier"] = outlier_log_z(design, start, menu, nodes, fractions, ranges)
    return ModelSpace(log_z, menu, prior_none, prior_error, tuple(share_prior), nodes, tuple(dof_prior), dof)
