"""Posterior probabilities of the candidate effects: which effect, which phase, which car.

From the evidence of the baseline and of each menu effect (:mod:`lib.gap.inference.evidence`)
and a prior over the models (the baseline ``none`` and the menu equally likely by
default), the posterior probability of every model; summed by phase and by car,
"where it lies" as probabilities; the **credible set**, the fewest models whose
probabilities add up to the credible level. An effect the data cannot tell from
the baseline keeps about its prior share and so stays in the set: that is the
honest answer (``speed_bias`` is exactly a rescaling of the friction medians,
and a lock-up of half a second moves the skid speed by less than the speed
rounding does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lib.gap.inference.evidence import menu_evidence
from lib.gap.model import effects

__all__ = [
    "CREDIBLE_LEVEL",
    "ModelPosterior",
    "indistinguishable",
    "log_posterior_from_log_bf",
    "model_posterior",
    "pick",
    "posterior_from_log_bf",
    "prior_shares",
]

CREDIBLE_LEVEL = 0.90
"""Default level of the credible set and of the magnitudes' limits and intervals."""


def prior_shares(menu, prior_none=None):
    """Prior probability of each model: ``none`` gets ``prior_none`` (default: an equal share).

    Raises
    ------
    ValueError
        ``prior_none`` outside (0, 1).
    """
    menu = list(menu)
    if prior_none is None:
        prior_none = 1.0 / (len(menu) + 1)
    if not 0.0 < prior_none < 1.0:
        raise ValueError(f"prior of 'none' must lie strictly between 0 and 1, not {prior_none}")
    return {"none": float(prior_none), **{eid: (1.0 - prior_none) / len(menu) for eid in menu}}


@dataclass(frozen=True)
class ModelPosterior:
    """The posterior over the baseline and the menu on one table.

    Attributes
    ----------
    probabilities : dict
        ``{model: P(model | data)}``, summing to 1; ``none`` first.
    prior : dict
        ``{model: prior probability}``.
    evidences : dict
        ``{model: Evidence}``.
    """

    probabilities: dict
    prior: dict
    evidences: dict

    @property
    def log_bf(self):
        """log Bayes factor of each model against the baseline. [nats]"""
        return {k: e.log_bf for k, e in self.evidences.items()}

    @property
    def statistic(self):
        """log of the summed Bayes factors of the menu against the baseline, the detection's statistic.

        ``log sum_k BF_k``: the posterior odds against ``none`` divided by the
        prior odds (with equal shares within the menu), so that the detection
        does not depend on the prior of ``none``. [nats]
        """
        values = [e.log_bf for k, e in self.evidences.items() if k != "none"]
        top = max(values)
        return float(top + math.log(sum(math.exp(v - top) for v in values)))

    @property
    def log_probabilities(self):
        """``{model: log P(model | data)}`` [nats], finite where a probability underflows to 0."""
        return log_posterior_from_log_bf(self.log_bf, self.prior)

    def ranked(self):
        """Models from the most probable down: ``[(model, probability), ...]``."""
        return sorted(self.probabilities.items(), key=lambda kv: -kv[1])

    def best_effect(self):
        """The most probable menu effect (never ``none``)."""
        return max((k for k in self.probabilities if k != "none"), key=self.probabilities.get)

    def credible_set(self, level=CREDIBLE_LEVEL):
        """The fewest models, most probable first, whose probabilities add up to ``level``."""
        chosen, total = [], 0.0
        for model, p in self.ranked():
            chosen.append(model)
            total += p
            if total >= level - 1e-12:
                break
        return chosen

    def by(self, attribute):
        """Posterior summed by an attribute of the effects (``phase`` or ``vehicle``), ``none`` apart."""
        out = {"none": self.probabilities["none"]}
        for model, p in self.probabilities.items():
            if model == "none":
                continue
            key = getattr(effects.get(model), attribute)
            out[key] = out.get(key, 0.0) + p
        return out

    def phase_posterior(self):
        """``{pre_impact, impact, post_impact, none: probability}``."""
        out = self.by("phase")
        return {k: out.get(k, 0.0) for k in ("pre_impact", "impact", "post_impact", "none")}

    def vehicle_posterior(self):
        """``{striking, struck, both, none: probability}``."""
        out = self.by("vehicle")
        return {k: out.get(k, 0.0) for k in ("striking", "struck", "both", "none")}

    def upper_limit(self, effect, level=CREDIBLE_LEVEL):
        """The magnitude the effect stays below with posterior probability ``level`` (if it acts)."""
        return self.evidences[effect].quantile(level)

    def interval(self, effect, level=CREDIBLE_LEVEL):
        """Equal-tailed credible interval and median of the magnitude, if the effect acts."""
        e = self.evidences[effect]
        tail = 0.5 * (1.0 - level)
        return e.quantile(tail), e.quantile(0.5), e.quantile(1.0 - tail)


def model_posterior(design, start, menu=None, prior_none=None, fixed=None, outliers=None, tolerance=None):
    """Evidence of every model and the posterior over them.

    Parameters
    ----------
    design : Design
    start : Params
        The fitted baseline (where the integration starts).
    menu : list of str, optional
        Default :data:`lib.gap.model.effects.MENU`.
    prior_none : float, optional
        Prior probability of the baseline (default an equal share with each effect).
    fixed : dict, optional
        Shared parameters held known (the yardstick).
    outliers : lib.gap.model.likelihood.Outliers, optional
        The robust likelihood (an outlier component per accident).
    tolerance : float, optional
        The magnitude quadrature's refinement tolerance (default
        :data:`lib.gap.inference.evidence.REFINE_TOLERANCE`).

    Returns
    -------
    ModelPosterior
    """
    menu = list(effects.MENU) if menu is None else list(menu)
    prior = prior_shares(menu, prior_none)
    extra = {} if tolerance is None else {"tolerance": tolerance}
    ev = menu_evidence(design, start, menu, fixed, outliers=outliers, **extra)
    return ModelPosterior(posterior_from_log_bf({k: ev[k].log_bf for k in prior}, prior), prior, ev)


def log_posterior_from_log_bf(log_bf, prior):
    """log model probabilities from log Bayes factors against ``none`` and prior shares. [nats]"""
    log_post = {k: math.log(prior[k]) + log_bf[k] for k in prior}
    top = max(log_post.values())
    log_total = top + math.log(sum(math.exp(v - top) for v in log_post.values()))
    return {k: v - log_total for k, v in log_post.items()}


def posterior_from_log_bf(log_bf, prior):
    """Model probabilities from log Bayes factors against ``none`` and prior shares."""
    log_post = {k: math.log(prior[k]) + log_bf[k] for k in prior}
    top = max(log_post.values())
    w = {k: math.exp(v - top) for k, v in log_post.items()}
    total = sum(w.values())
    return {k: v / total for k, v in w.items()}


def pick(probabilities):
    """The decision rule's choice once the detection fired: the most probable menu effect, if it is
    at least as probable as ``none``, else ``none``."""
    best = max((k for k in probabilities if k != "none"), key=probabilities.get)
    return best if probabilities[best] >= probabilities["none"] else "none"


def indistinguishable(probabilities, named, ratio=3.0):
    """Other effects within a Bayes factor of ``ratio`` of the named one (Jeffreys' bare mention)."""
    if named == "none":
        return ()
    p = probabilities[named]
    return tuple(
        k
        for k, v in sorted(probabilities.items(), key=lambda kv: -kv[1])
        if k not in (named, "none") and v * ratio >= p
    )
