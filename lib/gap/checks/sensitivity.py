"""How the headline answer moves when an assumption moves: the prior of "none", the outlier
component's prior share, and each accident left out; the accidents whose removal changes it.

The headline answer is the most probable model of the plain posterior (the baseline ``none`` or a
menu effect, acting in every accident). Each change recomputes it:

* the prior of ``none``: the same log Bayes factors under another prior (no refit);
* the outlier share: the robust likelihood refitted and its posterior recomputed at that share;
* each accident left out: the posterior of the other accidents, as the nested cross-validation
  computed it (:class:`lib.gap.inference.crossval.NestedCrossValidation`).

The magnitude ranges and the range of ``sigma_d`` are not yet varied here (they need the evidence
recomputed over other ranges); the fits at a range's edge are said by :func:`lib.gap.text.range_edges`.
"""

from __future__ import annotations

import pandas as pd

from lib.gap.checks.location import EDGE_SHARE, range_end
from lib.gap.inference.fitting import fit, null_magnitude
from lib.gap.inference.posterior import model_posterior, posterior_from_log_bf, prior_shares
from lib.gap.model import effects
from lib.gap.model.likelihood import Outliers

__all__ = [
    "OUTLIER_SHARES",
    "PRIORS_NONE",
    "answer_sensitivity",
    "decisive_cases",
    "headline",
    "prior_limited",
]

PRIORS_NONE = (0.1, 0.5, 0.9)
"""Prior probabilities of "none" the answer is recomputed at."""
OUTLIER_SHARES = (1 / 39, 1 / 19, 1 / 9)
"""Prior shares of outlying accidents the robust answer is recomputed at (about 2.5, 5 and 10 %)."""


def headline(probabilities):
    """The most probable model and its probability.

    Parameters
    ----------
    probabilities : dict
        ``{model: probability}``.

    Returns
    -------
    tuple of (str, float)
    """
    model = max(probabilities, key=probabilities.get)
    return model, float(probabilities[model])


def decisive_cases(cases, fold_probabilities, answer):
    """The accidents without which the headline answer is another model.

    Parameters
    ----------
    cases : array of int
    fold_probabilities : list of dict
        Per accident, the posterior over the models on the other accidents.
    answer : str
        The headline answer on all of them.

    Returns
    -------
    list of int
    """
    return [
        int(c) for c, probs in zip(cases, fold_probabilities, strict=True) if headline(probs)[0] != answer
    ]


def answer_sensitivity(diag, priors_none=PRIORS_NONE, outlier_shares=OUTLIER_SHARES):
    """The headline answer and its probability under each change of an assumption.

    Parameters
    ----------
    diag : lib.gap.result.Diagnosis
    priors_none : sequence of float
    outlier_shares : sequence of float
        Empty: the robust likelihood is not refitted (the costly rows).

    Returns
    -------
    pandas.DataFrame
        ``change, effect, scope, probability`` (scope ``all``: the effect acts in every accident).
    """
    post, design = diag.posterior, diag.design
    rows = []

    def row(change, probabilities):
        effect, p = headline(probabilities)
        rows.append({"change": change, "effect": effect, "scope": "all", "probability": p})

    row("none (as fitted)", post.probabilities)
    menu = [k for k in post.probabilities if k != "none"]
    for q in priors_none:
        row(f"prior of none {q:g}", posterior_from_log_bf(post.log_bf, prior_shares(menu, q)))
    for share in outlier_shares:
        outliers = Outliers(share=share)
        robust = fit(design, start=diag.detection.base.params, outliers=outliers)
        robust_post = model_posterior(design, robust.params, prior_none=post.prior["none"], outliers=outliers)
        row(f"outlier component, prior share {share:.3f}", robust_post.probabilities)
    nested = diag.gap.nested
    if nested is not None:
        for case, probs in zip(design.case, nested.fold_probabilities, strict=True):
            row(f"without case {int(case)}", probs)
    return pd.DataFrame(rows, columns=["change", "effect", "scope", "probability"])


def prior_limited(posterior, level, menu=None, tol=EDGE_SHARE):
    """The effects whose magnitude interval reaches an end of its prior range away from its null.

    An interval whose far end sits on the range's end is set by the prior, not by the data: widen
    the range and the interval follows. The end at the effect's null (no effect) is not counted: an
    interval reaching it says only "perhaps none".

    Parameters
    ----------
    posterior : lib.gap.inference.posterior.ModelPosterior
    level : float
        The intervals' credible level.
    menu : sequence of str, optional
    tol : float

    Returns
    -------
    list of str
    """
    limited = []
    for eid in menu or effects.MENU:
        lo, hi = effects.get(eid).realistic
        low, _, high = posterior.interval(eid, level)
        # The end the interval reaches, unless it is the null's end ("perhaps none").
        null_end = range_end(null_magnitude(eid), lo, hi, tol)
        ends = {range_end(high, lo, hi, tol), range_end(low, lo, hi, tol)} - {"", null_end}
        if ends:
            limited.append(eid)
    return limited
