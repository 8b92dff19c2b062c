"""The diagnosis' answer in words, built from the run: the summary paragraph, the "What we found"
sentences of the report's index and the closing "Found" section of notebook 07.

Every number in the text is the run's own (a table run through the same code gets its own text);
every case list lists all the accidents that meet its rule.
"""

from __future__ import annotations

import math

import numpy as np

from lib.gap.answer import SAMPLER_TOLERANCE
from lib.gap.checks.location import EDGE_SHARE, present_parameters, range_end
from lib.gap.checks.verdict import MISFIT_VERDICTS, VERDICT_WORDS
from lib.gap.error_models import ERROR_MODEL_WORDS
from lib.gap.inference.null_tables import ALPHA
from lib.gap.model import effects
from lib.ranges import PLAUSIBLE, SHARED

__all__ = [
    "dof_sentence",
    "PARAMETER_WORDS",
    "answer_sentence",
    "cases_words",
    "found_sentences",
    "misfit_margin",
    "primary_answer",
    "range_edges",
    "robust_sentence",
    "scoped",
    "summary",
    "unseen_words",
    "without_sentence",
]

PARAMETER_WORDS = {
    "mu_icy": "the median friction on ice",
    "mu_snowy": "the median friction on packed snow",
    "tau": "the friction's spread between accidents tau",
    "e0": "the restitution e0",
    "sigma_d": "the distance noise sigma_d",
}
"""The shared parameters in words (the symbol kept where the notebook uses it)."""


def summary(diag):
    """The one-paragraph verdict of a :class:`lib.gap.result.Diagnosis` (notebook 07, the command
    line and the report's index print it)."""
    cal, nm, gap, chk = diag.calibration, diag.naming, diag.gap, diag.checks
    p = diag.probabilities
    first = diag.posterior.ranked()[0][0]
    text = (
        f"Sim-to-real diagnosis of the {diag.design.n} accidents: {VERDICT_WORDS[chk.verdict]} "
        f"(the baseline's misfit p = {chk.misfit_p:.3f}; detection p = {cal.p_value:.3f}; "
        f"out-of-sample rest-position gap {gap.before_m:.2f} m against the baseline's own noise "
        f"floor of {gap.baseline_floor_m:.2f} m). "
    )
    text += f"Most probable: {first} ({p[first]:.2f})"
    if nm.effect != "none":
        m = nm.magnitude
        text += (
            f"; named: {nm.effect}, {m['name']} {m['value']:.3g} {m['unit']} "
            f"[{m['low']:.3g}, {m['high']:.3g}] ({100 * diag.credible_level:.0f} % credible)"
        )
        if chk.effect_misfit_p is not None:
            text += f", whose own misfit p = {chk.effect_misfit_p:.3f}"
        if nm.indistinguishable_from:
            text += f", hardly distinguishable from {', '.join(nm.indistinguishable_from)}"
    text += f". {100 * diag.credible_level:.0f} % credible set: {', '.join(diag.credible_set())}."
    if chk.unseen():
        text += f" This design cannot see {unseen_words(chk)}."
    flagged = [a for a in chk.anomalies or () if a.anomalous]
    if flagged:
        outside = [a.case for a in flagged if not a.within_physical]
        text += (
            f" Accidents the fitted model does not reproduce (left-out predictive p < 0.01): "
            f"{', '.join(str(a.case) for a in flagged)}"
            + (f"; outside every physical parameter: {', '.join(map(str, outside))}" if outside else "")
            + "."
        )
    if chk.robust is not None:
        r = chk.robust
        text += (
            f" With an outlier component ({r['outlier_share']:.0%} prior per accident): "
            f"{VERDICT_WORDS[r['verdict']]}, named {r['effect']} (p = {r['p_value']:.3f})."
        )
    if np.isfinite(gap.nested_m):
        text += (
            f" Gap with the model chosen inside each fold {gap.nested_m:.2f} m "
            f"(model average {gap.averaged_m:.2f} m)"
        )
        if nm.effect != "none":
            text += f"; noise floor with {nm.effect} {gap.floor_m:.2f} m"
        text += "."
    if gap.rests_on:
        text += (
            f" The detection rests on case(s) {', '.join(map(str, gap.rests_on))}: without "
            f"{'it' if len(gap.rests_on) == 1 else 'any one of them'} the statistic falls to the "
            "critical value (not robust)."
        )
    return text


# --- "What we found" and the closing section ---------------------------------------------------


def cases_words(cases):
    """``[2]`` -> "case 2", ``[2, 8, 13]`` -> "cases 2, 8 and 13"."""
    cases = [str(c) for c in cases]
    if len(cases) == 1:
        return f"case {cases[0]}"
    return f"cases {', '.join(cases[:-1])} and {cases[-1]}"


def _end(value, low, high):
    return {"upper": "top", "lower": "bottom", "": ""}[range_end(value, low, high)]


def _unit(unit):
    return "" if unit in ("", "-") else f" {unit}"


def misfit_margin(diag):
    """How far out the baseline's misfit statistic lies: in null standard deviations, and the largest null.

    Returns
    -------
    dict
        ``{"margin_sd", "observed", "null_max", "null_mean", "null_sd", "n_null"}`` (the statistic is
        minus the baseline's maximised log-likelihood) [nats].
    """
    track = diag.calibration.bank.tracks["misfit"]
    values = np.asarray(track.values, dtype=float)
    sd = float(values.std(ddof=1)) if values.size > 1 else float("nan")
    return {
        "margin_sd": (float(track.observed) - float(values.mean())) / sd if sd > 0 else float("nan"),
        "observed": float(track.observed),
        "null_max": float(values.max()),
        "null_mean": float(values.mean()),
        "null_sd": sd,
        "n_null": int(values.size),
    }


def range_edges(diag, effect=None, compact=False):
    """The fits that lie at an end of their prior range: the effect's magnitude interval, its fit's
    shared parameters and the baseline's.

    Parameters
    ----------
    diag : lib.gap.result.Diagnosis
    effect : str, optional
        The effect whose magnitude and fit are read (default: the one named, else none).
    compact : bool
        Only the magnitude and the baseline's parameters, without the effect's own fit (the index).

    Returns
    -------
    list of str
        One phrase per fit at an edge (empty: none is).
    """
    effect = diag.naming.effect if effect is None else effect
    phrases = []
    keys = present_parameters(diag.design)

    def at_end(k, value, free=None):
        lo, hi = PLAUSIBLE[k]
        end = _end(value, lo, hi)
        if not end:
            return None
        lifted = "" if free is None else f" ({free:.2f} with its physical bounds)"
        unit = _unit(SHARED[k].unit)
        return f"{PARAMETER_WORDS[k]} = {value:.2f}{unit} at the {end} of {lo:g} to {hi:g}{unit}{lifted}"

    if effect != "none":
        spec = effects.get(effect)
        lo, hi = spec.realistic
        m = diag.naming.magnitude if effect == diag.naming.effect else None
        if m is not None:
            end = _end(m["high"], lo, hi) or _end(m["low"], lo, hi)
            if end:
                phrases.append(
                    f"the magnitude of {effect} ({m['name'].replace('_', ' ')} {m['value']:.3g}"
                    f"{_unit(m['unit'])} [{m['low']:.3g}, {m['high']:.3g}]) lies at the {end} of its range "
                    f"of {lo:g} to {hi:g}{_unit(spec.unit)}"
                )
        fitted = diag.fits.get(effect)
        at = [a for k in keys if fitted is not None and (a := at_end(k, getattr(fitted.params, k)))]
        if at and not compact:
            phrases.append(f"in the fit with {effect}, {', '.join(at)}")
    table = diag.checks.parameters
    if table is not None and "at_edge" in table:
        at = [
            a
            for row in table.itertuples()
            if row.at_edge and (a := at_end(row.parameter, row.value, row.unbounded_value))
        ]
        if at:
            phrases.append(f"in the baseline's fit, {', '.join(at)}")
    return phrases


def primary_answer(diag):
    """The primary answer in one sentence (without its end)."""
    chk, cal, n = diag.checks, diag.calibration, diag.design.n
    effect = diag.naming.effect
    top = max((k for k in diag.probabilities if k != "none"), key=diag.probabilities.get)
    if chk.verdict == "fits":
        text = (
            f"The baseline fits the {n} accidents (its misfit p = {chk.misfit_p:.3f}) and no effect is "
            f"detected (p = {cal.p_value:.3f}): the primary answer is that no unmodelled effect is needed"
        )
    elif chk.verdict == "undecided":
        own = "not measured" if chk.effect_misfit_p is None else f"rejected, p = {chk.effect_misfit_p:.3f}"
        text = (
            f"{effect} is detected (p = {cal.p_value:.3f}) but its own fit is {own}, while the baseline's "
            f"misfit is not rejected (p = {chk.misfit_p:.3f}): the primary answer is that these data "
            "cannot tell"
        )
    elif chk.verdict == "explained":
        baseline = "does not fit" if chk.misfit_p <= ALPHA else "is not rejected by the omnibus misfit test"
        text = (
            f"{effect} is detected (p = {cal.p_value:.3f}) and its own fit is not rejected (its misfit "
            f"p = {chk.effect_misfit_p:.3f}; the baseline {baseline}, p = {chk.misfit_p:.3f}): it explains "
            f"the {n} accidents, and the primary answer is {effect}"
        )
    elif effect != "none":
        text = (
            f"The baseline does not fit the {n} accidents (its misfit p = {chk.misfit_p:.3f}), and the most "
            f"probable explanation, {effect}, does not repair it (its own misfit p = "
            f"{chk.effect_misfit_p:.3f}): the primary answer is that the misfit is unexplained"
        )
    else:
        text = (
            f"The baseline does not fit the {n} accidents (its misfit p = {chk.misfit_p:.3f}), and no "
            f"effect is detected (p = {cal.p_value:.3f}; the most probable, {top}, "
            f"{diag.probabilities[top]:.2f}): the primary answer is that the misfit is unexplained"
        )
    if diag.gap.rests_on:
        text += f", and the detection rests on {cases_words(diag.gap.rests_on)}"
    return text + "."


def robust_sentence(diag):
    r = diag.checks.robust
    if r is None:
        return None
    out = sorted(c for c, p in r["outlier_probability"].items() if p > 0.5)
    who = (
        f"{cases_words(out)} come{'s' if len(out) == 1 else ''} out as outliers"
        if out
        else "no accident comes out as an outlier"
    )
    named = f", named {r['effect']}" if r["effect"] != "none" else ""
    return (
        f"Sensitivity check, with an allowance for outlying accidents ({r['outlier_share']:.0%} prior each): "
        f"{who}, and then {MISFIT_VERDICTS[r['verdict']]}{named} (misfit p = {r['misfit']['p_value']:.3f}, "
        f"detection p = {r['p_value']:.3f})."
    )


def without_sentence(without):
    if not without:
        return None
    parts = []
    for drop, other in without.items():
        named = f"{other.effect} is named" if other.effect != "none" else "nothing is named"
        parts.append(f"without {cases_words(drop)}, {named} (detection p = {other.calibration.p_value:.3f})")
    return "Sensitivity check, " + "; ".join(parts) + "."


def _probability(p):
    return f"{p:.3f}" if p >= 0.0005 else "< 0.001"


def dof_sentence(space):
    """What the table says of the Student-t errors' degrees of freedom, in one sentence ("" without
    that error model); an interval reaching an end of the log-uniform prior says so."""
    dof = space.dof
    if dof is None:
        return ""
    low, high = space.dof_prior
    span = math.log(high / low)
    ends = []
    if math.log(dof.low / low) <= EDGE_SHARE * span:
        ends.append("lower")
    if math.log(high / dof.high) <= EDGE_SHARE * span:
        ends.append("upper")
    limited = (
        f"; the interval reaches the prior's {' and '.join(ends)} end, so there the prior, not the data, "
        "bounds it"
        if ends
        else ""
    )
    return (
        f"With Student-t errors the baseline learns their degrees of freedom: median {dof.median:.3g} "
        f"(90 % {dof.low:.3g}-{dof.high:.3g}) under a log-uniform prior over {low:g}-{high:g}{limited}."
    )


def scoped(effect, scope):
    """An (effect, scope) in words: the scope said only where the effect acts in a share."""
    return f"{effect} (in a share of the accidents)" if scope == "share" else effect


def answer_sentence(space, compact=False):
    """The one answer over effect x scope x error model, in one sentence.

    Parameters
    ----------
    space : lib.gap.answer.ModelSpace
    compact : bool
        Only the answer and the most probable error model (the report's first screen).

    Returns
    -------
    str
    """
    answer = space.answer()
    if compact:
        error, p_error = max(answer["error_model_probabilities"].items(), key=lambda kv: kv[1])
        return (
            f"The one answer: {scoped(answer['effect'], answer['scope'])}, probability "
            f"{_probability(answer['probability'])}, with {ERROR_MODEL_WORDS[error]} "
            f"({_probability(p_error)}) over {len(answer['by_error_model'])} error models."
        )
    errors = ", ".join(
        f"{ERROR_MODEL_WORDS[e]} {_probability(p)}"
        for e, p in sorted(answer["error_model_probabilities"].items(), key=lambda kv: -kv[1])
    )
    alone = "; ".join(
        f"with {ERROR_MODEL_WORDS[e]} alone, {scoped(a['effect'], a['scope'])} "
        f"({_probability(a['probability'])})"
        for e, a in answer["by_error_model"].items()
    )
    checked = ""
    if space.sampled:
        n = len(space.sampled)
        checked = (
            f" Every evidence was checked by nested sampling: all {n} log Bayes factors within "
            f"{SAMPLER_TOLERANCE:g} nats of Laplace's, which are kept."
            if space.evidence_from == "laplace"
            else f" Every evidence was checked by nested sampling: some of the {n} log Bayes factors differ "
            f"from Laplace's by more than {SAMPLER_TOLERANCE:g} nats, so the sampler's are used for all."
        )
    return (
        f"The one answer, over every effect, its scope and {len(answer['by_error_model'])} error models: "
        f"{scoped(answer['effect'], answer['scope'])}, probability {_probability(answer['probability'])} "
        f"(the error models: {errors}); {alone}.{checked}"
    )


def found_sentences(diag, without=None):
    """The "What we found" sentences of the report's index: the one answer, the primary answer and
    what it rests on, the sensitivity checks with their answers, and any fit at its range's edge.

    Parameters
    ----------
    diag : lib.gap.result.Diagnosis
    without : dict, optional
        ``{tuple of cases: Diagnosis}``, the same diagnosis with those accidents left out.

    Returns
    -------
    list of str
        At most five sentences, effect identifiers as they are (the page writes them in words).
    """
    sentences = [
        answer_sentence(diag.answer_space, compact=True),
        primary_answer(diag),
        robust_sentence(diag),
        without_sentence(without),
    ]
    edges = range_edges(diag, compact=True)
    if edges:
        sentences.append(f"At a range's edge: {'; '.join(edges)}.")
    return [s for s in sentences if s]


def unseen_words(chk):
    """The effects the design cannot see, each with the tables at the top of its range that named it
    and that share's interval (:meth:`lib.gap.result.Checks.unseen`); empty when there are none."""
    parts = []
    for k in chk.unseen():
        p = chk.power[k]
        low, high = p["at_top_interval"]
        named = round(p["at_top"] * p["tables_at_top"])
        parts.append(f"{k} ({named} of {p['tables_at_top']}, 95 % interval {low:.0%}-{high:.0%})")
    if not parts:
        return ""
    return (
        f"{', '.join(parts)}: the synthetic tables at the top of each range that named it, the whole "
        "interval below one half"
    )
