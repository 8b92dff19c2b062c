"""Notebook 07's closing "Found" section, built from the run: the verdict and its margin, every
anomalous accident with what would reconcile it, the sensitivity checks, the fits at a range's
edge, the partial effects, the check against published crash tests and what would settle it.

The sentences it shares with the report's index come from :mod:`lib.gap.text`.
"""

from __future__ import annotations

import re

import numpy as np

from lib.gap.checks.anomalies import ANOMALY_P
from lib.gap.inference.null_tables import ALPHA, critical_value
from lib.gap.text import (
    answer_sentence,
    misfit_margin,
    primary_answer,
    range_edges,
    robust_sentence,
    scoped,
    unseen_words,
    without_sentence,
)

__all__ = ["found_markdown", "sensitivity_words"]


def _source(source):
    """A published source as a short citation: its authors and its paper's number where it has one."""
    authors = re.split(r" \(|:", source)[0].strip()
    number = re.search(r"SAE [\w-]+", source)
    return f"{authors} ({number.group(0)})" if number and number.group(0) not in authors else authors


def sensitivity_words(table, decisive):
    """The answer's sensitivity in one sentence: the changes that move it, and the weakest that keep it.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`lib.gap.checks.sensitivity.answer_sensitivity` (first row: the answer by Laplace).
    decisive : list of int
        The accidents whose removal changes the answer.

    Returns
    -------
    str
    """
    first = table.iloc[0]
    rest = table.iloc[1:]
    same = (rest["effect"] == first["effect"]) & (rest["scope"] == first["scope"])
    moved, kept = rest[~same], rest[same]
    answer = f"{scoped(first['effect'], first['scope'])} ({first['probability']:.3f})"
    text = f"The answer by Laplace's evidences, {answer}, "
    if len(moved):
        text += "changes under " + "; ".join(
            f"{r.change} (to {scoped(r.effect, r.scope)}, {r.probability:.3f})" for r in moved.itertuples()
        )
    else:
        text += f"stays under all {len(rest)} changes"
    if len(kept):
        weakest = kept.sort_values("probability").iloc[0]
        others = f"; it stays under the other {len(kept)}" if len(moved) else ""
        text += (
            f"{others}, its probability falling at most to {weakest['probability']:.3f} ({weakest['change']})"
        )
    decisive_text = (
        f"the accidents whose removal changes it: {', '.join(map(str, decisive))}"
        if decisive
        else "no single accident's removal changes it"
    )
    return f"{text}; {decisive_text}."


def found_markdown(
    diag,
    without=None,
    partials=None,
    crash_tests=None,
    law=None,
    settled=None,
    importance_log_bf=None,
    sensitivity=None,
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
    sensitivity : pandas.DataFrame, optional
        :func:`lib.gap.checks.sensitivity.answer_sensitivity`'s table.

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
    bullets.append(f"**The one answer.** {answer_sentence(diag.answer_space)}")
    bullets.append(
        f"**Verdict: {chk.verdict}.** {primary_answer(diag)} The misfit statistic lies {beyond}. "
        f"The detection: log summed Bayes factor {cal.statistic:.1f}, p = {cal.p_value:.3f} "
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
    robust = robust_sentence(diag)
    if robust:
        bullets.append(f"**{robust}** Its credible set: {', '.join(chk.robust['credible_set'])}.")
    top, p_top = post.ranked()[0]
    check = ""
    if importance_log_bf and top in importance_log_bf:
        check = f"; importance sampling {importance_log_bf[top]:.2f}"
    bullets.append(
        f"**Graded answer** (plain likelihood): posterior {p_top:.3f} for {top}"
        + (f" (log Bayes factor {post.log_bf[top]:.2f}{check})" if top != "none" else "")
        + f"; the {100 * diag.credible_level:.0f} % credible set: {', '.join(diag.credible_set())}. "
        + (f"The design cannot see {unseen_words(chk)}. " if chk.unseen() else "")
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
        without_text = without_sentence(without)
        if without_text:
            text += " " + without_text
        bullets.append(text)
    if sensitivity is not None:
        bullets.append(
            f"**Sensitivity of the answer:** {sensitivity_words(sensitivity, diag.decisive_cases())}"
        )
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
