"""How the one answer moves when an assumption moves, and the accidents whose removal changes it.

The answer is the most probable (effect, scope) of the model space (:mod:`lib.gap.answer`), summed
over the error models. Each change recomputes it:

* the prior of ``none`` and the prior of the error models (each alone): the same evidences
  reweighted (no refit);
* the outlier share's Beta prior: the outlier component's evidences at the new prior's nodes;
* the Student-t degrees of freedom's prior range (when that model is in the space): its evidences
  again;
* ``sigma_d``'s range at its physical bounds (:data:`lib.ranges.PHYSICAL`) in place of the
  plausible range: every evidence again;
* each effect's magnitude range halved and doubled (the end away from the null moved, within the
  effect's fit bounds; a range already at its bound is not doubled): that effect's evidences again;
* each accident left out: the whole space on the other accidents.
"""

from __future__ import annotations

import pandas as pd

from lib.gap.answer import model_space
from lib.gap.checks.location import EDGE_SHARE, range_end
from lib.gap.error_models import ERROR_MODEL_WORDS, outlier_log_z, outlier_share_nodes, student_log_z
from lib.gap.inference.evidence import N_DOF_NODES
from lib.gap.inference.fitting import null_magnitude
from lib.gap.model import effects
from lib.parallel import run_parallel
from lib.ranges import MAGNITUDES, PHYSICAL

__all__ = [
    "DOF_PRIORS",
    "dof_prior_rows",
    "PRIORS_NONE",
    "SHARE_PRIORS",
    "answer_sensitivity",
    "decisive_cases",
    "magnitude_ranges",
    "prior_limited",
]

PRIORS_NONE = (0.1, 0.5, 0.9)
"""Prior probabilities of "none" the answer is recomputed at."""
SHARE_PRIORS = ((1.0, 39.0), (1.0, 9.0))
"""Beta priors of the outlier share the answer is recomputed at (means 2.5 % and 10 %, beside the
stated 5 %)."""
DOF_PRIORS = ((0.5, 100.0), (2.0, 100.0))
"""Log-uniform priors of the Student-t degrees of freedom the answer is recomputed at (tails
heavier than Cauchy allowed; Cauchy-like tails excluded), beside the stated 1-100."""
COLUMNS = ["change", "effect", "scope", "probability"]


def magnitude_ranges(effect):
    """The halved and doubled prior ranges of ``effect``'s magnitude: ``[(label, (low, high)), ...]``.

    The end away from the null moves (its distance from the null halved or doubled); doubling stops
    at the effect's fit bound (so "doubled" may be less than twice), a range already there is not
    doubled, and a change that would leave no range is skipped.
    """
    spec = MAGNITUDES[effect]
    low, high = spec.realistic
    null = null_magnitude(effect)
    out = []
    far_high = abs(high - null) >= abs(low - null)  # which end is away from the null
    for label, factor in (("halved", 0.5), ("doubled", 2.0)):
        if far_high:
            candidate = (low, min(null + factor * (high - null), spec.upper))
        else:
            candidate = (max(null + factor * (low - null), spec.lower), high)
        if candidate != (low, high) and candidate[0] < candidate[1]:  # moved, and still a range
            out.append((label, candidate))
    return out


def _again(space, design, start, menu=None, ranges=None):
    """``space``'s model space (its priors and quadrature) computed again on ``design``."""
    return model_space(
        design,
        start,
        space.menu if menu is None else menu,
        space.prior_none,
        space.prior_error,
        space.share_prior,
        len(space.share_nodes),
        ranges=ranges,
        dof_prior=space.dof_prior,
        n_dof_nodes=N_DOF_NODES if space.dof is None else len(space.dof.nodes),
    )


def _leave_out(args):
    design, start, space, k = args
    return _again(space, design.take([i for i in range(design.n) if i != k]), start).headline()


def answer_sensitivity(design, start, space, leave_out=True, n_jobs=1):
    """The answer and its probability under each change of an assumption (see the module text).

    Parameters
    ----------
    design : Design
    start : Params
        The fitted baseline (where the fits start).
    space : lib.gap.answer.ModelSpace
        The model space as computed on ``design``.
    leave_out : bool
        Also each accident left out (the costly rows).
    n_jobs : int
        Local workers for the leave-out rows.

    Returns
    -------
    pandas.DataFrame
        ``change, effect, scope, probability``.
    """
    rows = []

    def row(change, other):
        effect, scope, p = other.headline()
        rows.append({"change": change, "effect": effect, "scope": scope, "probability": p})

    row("none (Laplace's evidences)", space)
    for q in PRIORS_NONE:
        row(f"prior of none {q:g}", space.reweighted(prior_none=q))
    for error_model in space.log_z:
        row(f"{ERROR_MODEL_WORDS[error_model]} only", space.reweighted(prior_error={error_model: 1.0}))
    if "outlier" in space.log_z:
        for prior in SHARE_PRIORS:
            nodes = outlier_share_nodes(prior, len(space.share_nodes))
            log_z = {**space.log_z, "outlier": outlier_log_z(design, start, space.menu, nodes)}
            row(f"outlier share prior Beta({prior[0]:g}, {prior[1]:g})", space.replaced(log_z, prior, nodes))
    if "student" in space.log_z:
        rows.extend(dof_prior_rows(design, start, space))
    physical = {"sigma_d": PHYSICAL["sigma_d"]}
    row(
        f"sigma_d over {physical['sigma_d'][0]:g}-{physical['sigma_d'][1]:g} m (physical)",
        _again(space, design, start, ranges=physical),
    )
    for eid in space.menu:
        for label, bounds in magnitude_ranges(eid):
            moved = _again(space, design, start, (eid,), {eid: bounds})
            log_z = {
                e: {**by_key, **{k: v for k, v in moved.log_z[e].items() if k[0] == eid}}
                for e, by_key in space.log_z.items()
            }
            row(
                f"{effects.display_name(eid)}: range {label} ({bounds[0]:g}-{bounds[1]:g})",
                space.replaced(log_z),
            )
    if leave_out:
        heads = run_parallel(_leave_out, [(design, start, space, k) for k in range(design.n)], n_jobs=n_jobs)
        for case, (effect, scope, p) in zip(design.case, heads, strict=True):
            rows.append(
                {"change": f"without case {int(case)}", "effect": effect, "scope": scope, "probability": p}
            )
    return pd.DataFrame(rows, columns=COLUMNS)


def dof_prior_rows(design, start, space, priors=DOF_PRIORS):
    """The answer with the Student-t degrees of freedom's prior over each range of ``priors`` (the
    Student-t evidences again, the others as they are): rows ``change, effect, scope, probability``
    and the degrees of freedom's posterior median and 90 % interval (``dof``, ``dof_low``,
    ``dof_high``)."""
    out = []
    for prior in priors:
        again, dof = student_log_z(design, start, space.menu, prior, len(space.dof.nodes))
        effect, scope, p = space.replaced(
            {**space.log_z, "student": again}, dof_prior=prior, dof=dof
        ).headline()
        change = f"Student-t degrees of freedom over {prior[0]:g}-{prior[1]:g}"
        out.append(
            {"change": change, "effect": effect, "scope": scope, "probability": p, "dof": dof.median}
            | {"dof_low": dof.low, "dof_high": dof.high}
        )
    return out


def decisive_cases(table):
    """The accidents without which the answer is another (effect, scope).

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`answer_sensitivity`'s table (its first row: the answer by Laplace's evidences).

    Returns
    -------
    list of int
    """
    first = table.iloc[0]
    out = []
    for r in table.itertuples():
        if r.change.startswith("without case ") and (r.effect, r.scope) != (first["effect"], first["scope"]):
            out.append(int(r.change.removeprefix("without case ")))
    return out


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
