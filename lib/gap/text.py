"""The diagnosis' answer in words, built from the run: the summary paragraph, the "What we found"
sentences of the report's index and the closing "Found" section of notebook 07.

Every number in the text is the run's own (a table run through the same code gets its own text);
every case list lists all the accidents that meet its rule.
"""

from __future__ import annotations

import re

import numpy as np

from lib.gap.checks.anomalies import ANOMALY_P
from lib.gap.checks.verdict import MISFIT_VERDICTS, VERDICT_WORDS
from lib.gap.inference.null_tables import ALPHA, critical_value
from lib.gap.model import effects
from lib.ranges import PLAUSIBLE, SHARED

__all__ = ["EDGE_TOLERANCE", "found_markdown", "found_sentences", "misfit_margin", "range_edges", "summary"]

EDGE_TOLERANCE = 0.01
"""A value within this share of its range's width from an end lies at that end."""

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
    unseen = chk.unseen()
    if unseen:
        text += (
            f" This design cannot see {', '.join(unseen)} (named less than half the time at the top "
            "of their realistic ranges): their posterior stays near their prior share."
        )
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


def _cases(cases):
    """``[2]`` -> "case 2", ``[2, 8, 13]`` -> "cases 2, 8 and 13"."""
    cases = [str(c) for c in cases]
    if len(cases) == 1:
        return f"case {cases[0]}"
    return f"cases {', '.join(cases[:-1])} and {cases[-1]}"


def _end(value, low, high, tol=EDGE_TOLERANCE):
    span = high - low
    return "top" if high - value <= tol * span else "bottom" if value - low <= tol * span else ""


def _unit(unit):
    return "" if unit in ("", "-") else f" {unit}"


def _source(source):
    """A published source as a short citation: its authors and its paper's number where it has one."""
    authors = re.split(r" \(|:", source)[0].strip()
    number = re.search(r"SAE [\w-]+", source)
    return f"{authors} ({number.group(0)})" if number and number.group(0) not in authors else authors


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
    present = set(np.asarray(diag.design.surface).tolist())
    keys = [
        k
        for k in SHARED
        if not ((k == "mu_icy" and 0 not in present) or (k == "mu_snowy" and 1 not in present))
    ]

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


def _primary(diag):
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
        text = (
            f"{effect} is detected (p = {cal.p_value:.3f}) but the baseline's misfit is not rejected "
            f"(p = {chk.misfit_p:.3f}): the primary answer is that these data cannot tell"
        )
    elif chk.verdict == "explained":
        text = (
            f"The baseline does not fit the {n} accidents (its misfit p = {chk.misfit_p:.3f}), and {effect} "
            f"explains it (its own misfit p = {chk.effect_misfit_p:.3f}, detection p = {cal.p_value:.3f}): "
            f"the primary answer is {effect}"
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
        text += f", and the detection rests on {_cases(diag.gap.rests_on)}"
    return text + "."


def _robust_sentence(diag):
    r = diag.checks.robust
    if r is None:
        return None
    out = sorted(c for c, p in r["outlier_probability"].items() if p > 0.5)
    who = (
        f"{_cases(out)} come{'s' if len(out) == 1 else ''} out as outliers"
        if out
        else "no accident comes out as an outlier"
    )
    named = f", named {r['effect']}" if r["effect"] != "none" else ""
    return (
        f"Sensitivity check, with an allowance for outlying accidents ({r['outlier_share']:.0%} prior each): "
        f"{who}, and then {MISFIT_VERDICTS[r['verdict']]}{named} (misfit p = {r['misfit']['p_value']:.3f}, "
        f"detection p = {r['p_value']:.3f})."
    )


def _without_sentence(without):
    if not without:
        return None
    parts = []
    for drop, other in without.items():
        named = f"{other.effect} is named" if other.effect != "none" else "nothing is named"
        parts.append(f"without {_cases(drop)}, {named} (detection p = {other.calibration.p_value:.3f})")
    return "Sensitivity check, " + "; ".join(parts) + "."


def found_sentences(diag, without=None):
    """The "What we found" sentences of the report's index: the primary answer and what it rests on,
    the sensitivity checks with their answers, and any fit at its range's edge.

    Parameters
    ----------
    diag : lib.gap.result.Diagnosis
    without : dict, optional
        ``{tuple of cases: Diagnosis}``, the same diagnosis with those accidents left out.

    Returns
    -------
    list of str
        At most four sentences, effect identifiers as they are (the page writes them in words).
    """
    sentences = [_primary(diag), _robust_sentence(diag), _without_sentence(without)]
    edges = range_edges(diag, compact=True)
    if edges:
        sentences.append(f"At a range's edge: {'; '.join(edges)}.")
    return [s for s in sentences if s]


def found_markdown(
    diag,
    without=None,
    partials=None,
    crash_tests=None,
    law=None,
    settled=None,
    importance_log_bf=None,
):
    """Notebook 07's closing section: what this run found, as Markdown bullets.

    Parameters
    ----------
    diag : lib.gap.result.Diagnosis
    without : dict, optional
        ``{tuple of cases: Diagnosis}`` (leave-out sensitivity checks).
    partials : dict, optional
        ``{effect: lib.gap.checks.mixtures partial-effect result}``.
    crash_tests : pandas.DataFrame, optional
        :func:`lib.gap.checks.crash_tests.consistency`'s table; ``law`` the fitted law's parameters.
    law : lib.gap.model.likelihood.Params, optional
    settled : pandas.DataFrame, optional
        :func:`lib.gap.checks.next_measurement.settle`'s table.
    importance_log_bf : dict, optional
        ``{effect: log Bayes factor by importance sampling}``.

    Returns
    -------
    str
        Markdown, effect identifiers as they are (:func:`lib.workbook.words.plain` writes them in
        words for a page).
    """
    chk, cal, gap, post = diag.checks, diag.calibration, diag.gap, diag.posterior
    margin = misfit_margin(diag)
    bullets = []
    beyond = (
        f"beyond all {margin['n_null']} null tables (largest {margin['null_max']:.1f} nats against its "
        f"{margin['observed']:.1f}; {margin['margin_sd']:.1f} null standard deviations above their mean)"
        if margin["observed"] > margin["null_max"]
        else f"{margin['margin_sd']:.1f} null standard deviations above the mean of "
        f"{margin['n_null']} null tables"
    )
    bullets.append(
        f"**Verdict: {chk.verdict}.** {_primary(diag)} The misfit statistic lies {beyond}. The detection: "
        f"log summed Bayes factor {cal.statistic:.1f}, p = {cal.p_value:.3f} "
        f"({cal.null_statistics.size} null "
        f"tables, a test at {ALPHA:.0%})."
    )
    flagged = [a for a in chk.anomalies or () if a.anomalous]
    if flagged:
        parts = []
        for a in flagged:
            bounds = "within" if a.within_physical else "outside"
            fixes = "; or ".join(a.reconciled_by) if a.reconciled_by else "no single change found"
            parts.append(f"Case {a.case} (p = {a.p_value:.3f}, {bounds} the physical bounds): {fixes}")
        bullets.append(
            f"**Anomalous accidents** (left-out predictive p < {ANOMALY_P:g}): {len(flagged)} of "
            f"{diag.design.n}. " + ". ".join(parts) + "."
        )
    else:
        bullets.append(f"**Anomalous accidents** (left-out predictive p < {ANOMALY_P:g}): none.")
    robust = _robust_sentence(diag)
    if robust:
        bullets.append(f"**{robust}** Its credible set: {', '.join(chk.robust['credible_set'])}.")
    top, p_top = post.ranked()[0]
    check = ""
    if importance_log_bf and top in importance_log_bf:
        check = f"; importance sampling {importance_log_bf[top]:.2f}"
    unseen = chk.unseen()
    bullets.append(
        f"**Graded answer** (plain likelihood): posterior {p_top:.3f} for {top}"
        + (f" (log Bayes factor {post.log_bf[top]:.2f}{check})" if top != "none" else "")
        + f"; the {100 * diag.credible_level:.0f} % credible set: {', '.join(diag.credible_set())}. "
        + (
            f"The design cannot see {', '.join(unseen)} (named in less than half the tables at the top of "
            "their ranges). "
            if unseen
            else ""
        )
        + f"The gap is {gap.before_m:.2f} m out of sample against a noise floor of "
        f"{gap.baseline_floor_m:.2f} m"
        + (
            f"; the model chosen inside each fold leaves {gap.nested_m:.2f} m ({gap.removed:.0%} removed)."
            if np.isfinite(gap.nested_m)
            else "."
        )
    )
    if gap.rests_on and gap.nested is not None:
        critical = critical_value(cal.null_statistics)
        fold = dict(zip(np.asarray(diag.design.case).tolist(), gap.nested.fold_statistics, strict=True))
        falls = ", ".join(f"{fold[c]:.1f} without case {c}" for c in gap.rests_on)
        text = (
            f"**What it rests on:** the detection's statistic falls to {falls}, against a critical value of "
            f"{critical:.2f}."
        )
        without_text = _without_sentence(without)
        if without_text:
            text += " " + without_text
        bullets.append(text)
    edges = range_edges(diag)
    if edges:
        bullets.append(f"**At a range's edge:** {'; '.join(edges)}.")
    for eid, part in (partials or {}).items():
        low, high = part.fraction_interval
        acted = {c: p for c, p in part.acted.items() if p > 0.5}
        where = (
            "acting in " + ", ".join(f"case {c} ({p:.2f})" for c, p in sorted(acted.items()))
            if acted
            else "acting in no accident with probability above 0.5"
        )
        flat = abs(part.log_bf) < 1.0  # within a nat of the baseline: no accident is singled out
        where = "the data cannot tell it from the baseline" if flat else where
        bullets.append(
            f"**In some accidents only, {eid}:** log Bayes factor {part.log_bf:.2f} against the baseline "
            f"(in every accident: {part.log_bf_full:.2f}), in a share {part.fraction_mean:.2f} "
            f"[{low:.1f}, {high:.1f}] of the accidents; {where}. Reported beside the menu: its own misfit "
            "is not tested."
        )
    if crash_tests is not None and law is not None and len(crash_tests):
        parts = []
        for row in crash_tests.itertuples():
            parts.append(
                f"{_source(row.source)} measured {row.e_lo:.1f}-{row.e_hi:.1f} at velocity changes of "
                f"{row.struck_delta_v_lo_kmh:.1f}-{row.struck_delta_v_hi_kmh:.1f} km/h, where the law gives "
                f"{row.law_e_lo:.2f}-{row.law_e_hi:.2f} "
                f"({'within' if row.law_within else 'outside'} the band); "
                f"{len(row.accidents)} accidents lie in that range, {len(row.accidents_agreeing)} of them "
                "with their own restitution in the band"
            )
        bullets.append(
            f"**From outside:** the restitution_speed law at its fit (e0 = {law.e0:.2f}, "
            f"k = {law.magnitude:.3f} "
            "s/m): " + "; ".join(parts) + "."
        )
    if settled is not None and len(settled):
        parts = []
        for truth, rows in settled.groupby("truth", sort=False):
            base = rows[rows["measurement"] == "as recorded"]
            best = rows[rows["measurement"] != "as recorded"].sort_values("gain", ascending=False).iloc[0]
            parts.append(
                f"simulated from {truth} ({int(best['n_tables'])} tables), {best['measurement']} raises the "
                f"posterior of the truth from {float(base['posterior_truth'].iloc[0]):.3f} to "
                f"{best['posterior_truth']:.3f} (paired gain {best['gain']:+.3f} [{best['gain_lo']:.3f}, "
                f"{best['gain_hi']:.3f}])"
            )
        bullets.append(
            "**What would settle it** (the measurement that helps most): " + "; ".join(parts) + "."
        )
    return "\n".join(f"* {b}" for b in bullets)
