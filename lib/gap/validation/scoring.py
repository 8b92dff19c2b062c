"""The campaign scored against its withheld truths: the measured table beside the targets.

From the runs of :func:`lib.gap.validation.campaign.run_campaign` (one row per run, truth beside
the diagnosis and the semi-oracle): false alarms, right effects, the credible set's coverage and
size, the posterior's calibration (reliability, expected calibration error), the magnitude
intervals' coverage and width, the ranks of the truth in its posterior, and the diagnosis'
accuracy over the semi-oracle's; the targets are :data:`lib.targets.TARGETS`'s campaign scope.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lib.gap.inference.posterior import prior_shares
from lib.gap.model import effects
from lib.gap.validation.campaign import MODELS
from lib.gap.validation.contaminated import contaminated_sentence
from lib.gap.validation.sbc import sbc_sentence
from lib.gap.validation.skill import equal_alarm_yardstick, skill, skill_sentence, yardstick_sentence
from lib.stats import expected_calibration_error, logistic_points, paired_ratio, rank_histogram, share, wilson
from lib.targets import TARGETS as ALL_TARGETS
from lib.targets import of_scope

__all__ = ["PIT_BINS", "TARGETS", "found_markdown", "summarize"]

PIT_BINS = 10
"""Bins of the rank histograms."""


def summarize(results):
    """The campaign's measured table: the targets beside what was reached.

    Parameters
    ----------
    results : pandas.DataFrame
        From :func:`run_campaign`.

    Returns
    -------
    dict
        ``metrics`` (rates [-] with Wilson intervals), ``confusion`` (truth x outcome
        counts), ``per_effect`` (per menu effect: right rates, the credible set, the
        magnitudes' intervals, the ranks, the semi-oracle), ``reliability`` (the
        binned posterior against the truth), ``pit`` (rank histograms per effect),
        ``log_skill`` and ``brier_skill`` (against the prior's, :func:`lib.gap.validation.skill.skill`),
        ``yardstick`` (the semi-oracle at the workbook's false-alarm rate,
        :func:`lib.gap.validation.skill.equal_alarm_yardstick`) and ``results`` (the runs with outcomes).
    """
    r = results.copy()
    r["outcome"] = r["diagnosed"]  # the point answer: none or an effect
    menu = list(effects.MENU)
    labels = ["none", *menu]
    truths = ["none", *menu, *effects.OUTSIDE_MENU]
    confusion = pd.crosstab(r["true_effect"], r["outcome"]).reindex(
        index=truths, columns=labels, fill_value=0
    )
    null = r[r["true_effect"] == "none"]
    null_normal = null[null["noise_scale"] == 1.0]
    null_high = null[null["noise_scale"] > 1.0]
    r["right"] = r["outcome"] == r["true_effect"]
    r["oracle_right"] = r["oracle_diagnosed"] == r["true_effect"]
    r["detected_any"] = r["diagnosed"] != "none"
    eff = r[r["true_effect"].isin(menu)]
    in_menu = r[r["in_menu"].astype(bool)]
    # Reliability: every model's posterior against whether it was the truth, over runs in the menu.
    probs = np.concatenate([in_menu[f"posterior_{k}"].to_numpy() for k in MODELS])
    hits = np.concatenate([(in_menu["true_effect"] == k).to_numpy() for k in MODELS])
    ece, reliability = expected_calibration_error(probs, hits)
    # The prior's own calibration error on the same runs: what ignoring every table would score. The
    # prior told to the diagnosis is the runs' share of null truths (campaign.prior_none_of).
    prior_none = results.attrs.get("prior_none", float((in_menu["true_effect"] == "none").mean()))
    shares = prior_shares(menu, prior_none)
    ece_prior, _ = expected_calibration_error(
        np.concatenate([np.full(len(in_menu), shares[k]) for k in MODELS]), hits
    )
    strong_rows, effect_rows, pits = [], [], {}
    for eid in menu:
        part = eff[eff["true_effect"] == eid]
        lo, hi = effects.get(eid).realistic
        strong_rows.append(part[part["true_magnitude"] >= lo + (hi - lo) * 2 / 3])
        m50, m90 = logistic_points(part["true_magnitude"], part["detected_any"])
        r50, r90 = logistic_points(part["true_magnitude"], part["right"])
        covered = (part["true_low"] <= part["true_magnitude"]) & (part["true_magnitude"] <= part["true_high"])
        counts, p_uniform = rank_histogram(part["true_pit"], PIT_BINS)
        pits[eid] = counts
        ratio = paired_ratio(part["right"], part["oracle_right"], seed=len(effect_rows))
        right = part[part["right"]]
        effect_rows.append(
            {
                "effect": eid,
                "runs": int(len(part)),
                "right": float(part["right"].mean()) if len(part) else np.nan,
                "detected": float(part["detected_any"].mean()) if len(part) else np.nan,
                "set_coverage": float(part["truth_in_set"].mean()) if len(part) else np.nan,
                "set_size": float(part["set_size"].mean()) if len(part) else np.nan,
                "interval_coverage": float(covered.mean()) if len(part) else np.nan,
                "interval_width": float((part["true_high"] - part["true_low"]).mean())
                if len(part)
                else np.nan,
                "pit_uniform_p": p_uniform,
                "magnitude_bias": float((right["magnitude"] - right["true_magnitude"]).mean()),
                "detect_m50": m50,
                "detect_m90": m90,
                "right_m50": r50,
                "right_m90": r90,
                "oracle_right": float(part["oracle_right"].mean()) if len(part) else np.nan,
                "ratio_to_oracle": ratio["ratio"],
                "ratio_low": ratio["low"],
                "ratio_high": ratio["high"],
                "ours_only": ratio["ours_only"],
                "oracle_only": ratio["reference_only"],
            }
        )
    strong = pd.concat(strong_rows)
    alarms = int((null_normal["diagnosed"] != "none").sum())
    localised = eff[eff["diagnosed"] != "none"]
    named_right = eff[eff["right"]]
    gap_ratio = (eff["gap_true_effect_m"] / eff["floor_true_effect_m"]).median()
    null_gap_ratio = (null_normal["gap_before_m"] / null_normal["baseline_floor_m"]).median()
    coverage, _, _, coverage_interval = share(in_menu["truth_in_set"])
    covered_all = (eff["true_low"] <= eff["true_magnitude"]) & (eff["true_magnitude"] <= eff["true_high"])
    null_size = null["set_size"].mean() if len(null) else np.nan
    metrics = {
        "runs": int(len(r)),
        "null_runs": int(len(null)),
        "prior_none": prior_none,
        "oracle_threshold": results.attrs.get("oracle_threshold", np.nan),
        "false_alarm_rate_null": float((null_normal["diagnosed"] != "none").mean())
        if len(null_normal)
        else np.nan,
        "false_alarm_interval_95": wilson(alarms, len(null_normal)),
        "false_alarm_rate_null_high_noise": float((null_high["diagnosed"] != "none").mean())
        if len(null_high)
        else np.nan,
        "false_alarm_rate_all_null": float((null["diagnosed"] != "none").mean()) if len(null) else np.nan,
        "oracle_false_alarm_rate_null": float((null_normal["oracle_diagnosed"] != "none").mean())
        if len(null_normal)
        else np.nan,
        "right_effect_strong": float(strong["outcome"].eq(strong["true_effect"]).mean())
        if len(strong)
        else np.nan,
        "right_effect_realistic": float(eff["right"].mean()) if len(eff) else np.nan,
        "oracle_right_effect_realistic": float(eff["oracle_right"].mean()) if len(eff) else np.nan,
        "phase_localisation": float((localised["phase"] == localised["true_phase"]).mean())
        if len(localised)
        else np.nan,
        "credible_set_coverage": coverage,
        "credible_set_coverage_interval_95": coverage_interval,
        "credible_set_runs": int(len(in_menu)),
        "credible_set_size_null": float(null_size),
        # A calibrated posterior covers as often as its sets' own mass says: the discrete set of six
        # models overshoots the level, and this is by how much.
        "credible_set_mass_mean": float(in_menu["set_mass"].mean()) if "set_mass" in in_menu else np.nan,
        "expected_calibration_error": ece,
        "expected_calibration_error_prior": ece_prior,
        "interval_coverage_90_all_effect_runs": float(covered_all.mean()) if len(covered_all) else np.nan,
        "interval_coverage_all_interval_95": wilson(int(covered_all.sum()), len(covered_all)),
        "magnitude_bias_relative": float(
            (
                (named_right["magnitude"] - named_right["true_magnitude"]) / named_right["true_magnitude"]
            ).median()
        )
        if len(named_right)
        else np.nan,
        "gap_after_true_over_floor": float(gap_ratio),
        "null_gap_over_floor": float(null_gap_ratio),
    }
    per_effect = pd.DataFrame(effect_rows)
    yardstick = equal_alarm_yardstick(r)
    scores = skill(results, prior_none)
    for eid in ("struck_rolling", "restitution_speed"):
        metrics[f"ratio_to_oracle_{eid}"] = float(per_effect.set_index("effect").loc[eid, "ratio_to_oracle"])
        metrics[f"equal_alarm_ratio_{eid}"] = yardstick["per_effect"].get(eid, {}).get("ratio", np.nan)
    metrics["log_skill"] = scores["log_skill"]["overall"]
    metrics["brier_skill"] = scores["brier_skill"]["overall"]
    return {
        "metrics": metrics,
        **scores,
        "yardstick": yardstick,
        "confusion": confusion,
        "per_effect": per_effect,
        "reliability": pd.DataFrame(reliability),
        "pit": pd.DataFrame(
            pits, index=[f"{k / PIT_BINS:.1f}-{(k + 1) / PIT_BINS:.1f}" for k in range(PIT_BINS)]
        ),
        "results": r,
    }


TARGETS = {key: target.text for key, target in of_scope("campaign").items()}
"""The campaign's targets as the report prints them (:data:`lib.targets.TARGETS`)."""


def _judged(key, value, inside=True):
    """``value`` against its target, in words (``met``/``not met``), or nothing where none is judged.

    ``inside``: the words continue a parenthesis (``; target ...``), else they open one.
    """
    target = ALL_TARGETS.get(key)
    reached = None if target is None or value is None or not np.isfinite(value) else target.reached(value)
    if reached is None:
        return ""
    words = f"target {target.text}: {'met' if reached else '**not met**'}"
    return f"; {words}" if inside else f" ({words})"


def _judged_apart(key, value):
    """:func:`_judged` in a parenthesis of its own."""
    return _judged(key, value, inside=False)


def _range(values, fmt=".0%"):
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return "-"
    low, high = min(values), max(values)
    return f"{low:{fmt}}" if low == high else f"{low:{fmt}}-{high:{fmt}}"


def found_markdown(
    summary, wrong_table=None, large=None, seed=None, n_accidents=None, contaminated=None, sbc=None
):
    """Notebook 08's closing section: what this campaign found, as Markdown bullets.

    Every number is this run's; a target is judged on the point estimate, with the interval beside it.

    Parameters
    ----------
    summary : dict
        :func:`summarize`'s result.
    wrong_table : pandas.DataFrame, optional
        :func:`lib.gap.validation.wrong_models.summarize_misspecified`'s table.
    large : dict, optional
        :func:`summarize` of the runs on a larger design.
    contaminated : dict, optional
        :func:`lib.gap.validation.contaminated.summarize_contaminated`'s result.
    sbc : tuple, optional
        ``(summary, runs)``: :func:`lib.gap.validation.sbc.summarize_sbc`'s result and its run count.
    seed : int, optional
    n_accidents : int, optional
        Accidents in the design the runs copy.

    Returns
    -------
    str
        Markdown, effect identifiers as they are (:func:`lib.workbook.words.plain` writes them in words).
    """
    m, r, per = summary["metrics"], summary["results"], summary["per_effect"]
    null_normal = r[(r["true_effect"] == "none") & (r["noise_scale"] == 1.0)]
    null_high = r[(r["true_effect"] == "none") & (r["noise_scale"] != 1.0)]
    alarms = int((null_normal["diagnosed"] != "none").sum())
    alarms_high = int((null_high["diagnosed"] != "none").sum())
    low, high = m["false_alarm_interval_95"]
    design = f" of {n_accidents} accidents" if n_accidents else ""
    bullets = [
        f"**This run:** {m['runs']} blind runs on the table's design{design}"
        + (f", seed {seed}" if seed is not None else "")
        + f"; {m['null_runs']} of them null tables. Intervals are 95 % Wilson or bootstrap intervals.",
        f"**False alarms:** {alarms} of {len(null_normal)} null tables at the assumed noise named an effect "
        f"({m['false_alarm_rate_null']:.1%}, interval {low:.0%}-{high:.0%}"
        f"{_judged('false_alarm_rate_null', m['false_alarm_rate_null'])}); {alarms_high} of {len(null_high)} "
        f"at 1.5 times the noise; the semi-oracle alarmed on {m['oracle_false_alarm_rate_null']:.1%} of the "
        f"same null tables. The gap left on null tables is {m['null_gap_over_floor']:.2f} times the model's "
        "own noise floor.",
    ]
    clow, chigh = m["credible_set_coverage_interval_95"]
    coverage, ece = m["credible_set_coverage"], m["expected_calibration_error"]
    bullets.append(skill_sentence(summary, _judged_apart))
    bullets.append(
        f"**Calibration:** the 90 % credible set held the truth in {coverage:.1%} of "
        f"{m['credible_set_runs']} runs (interval {clow:.1%}-{chigh:.1%}"
        f"{_judged('credible_set_coverage', coverage)}), against its mean posterior mass of "
        f"{m['credible_set_mass_mean']:.3f}; expected calibration error {ece:.3f}"
        f"{_judged('expected_calibration_error', ece, inside=False)}. Mean set size on null "
        f"tables: {m['credible_set_size_null']:.2f} models."
    )
    seen, unseen = [], []
    for row in per.itertuples():
        if row.runs == 0:
            continue
        ours = int(round(row.right * row.runs))
        oracle = int(round(row.oracle_right * row.runs))
        if ours == 0 and oracle == 0:
            unseen.append(row.effect)
            continue
        ratio = (
            f", ratio {row.ratio_to_oracle:.2f} [{row.ratio_low:.2f}, {row.ratio_high:.2f}]"
            if np.isfinite(row.ratio_to_oracle)
            else ""
        )
        seen.append(f"{row.effect} right in {ours} of {row.runs} runs (semi-oracle {oracle}{ratio})")
    text = "**Against the yardstick:** " + (
        "; ".join(seen) if seen else "no effect was named right by either"
    )
    if unseen:
        text += f"; named right by neither: {', '.join(unseen)}"
    strong, realistic = m["right_effect_strong"], m["right_effect_realistic"]
    text += (
        f". Overall the right effect in {strong:.1%} of strong runs"
        f"{_judged('right_effect_strong', strong, False)} and {realistic:.1%} over realistic magnitudes"
        f"{_judged('right_effect_realistic', realistic, False)}; the "
        f"semi-oracle {m['oracle_right_effect_realistic']:.1%}. The phase is right in "
        f"{m['phase_localisation']:.0%} of the runs that name an effect."
    )
    bullets.append(text)
    bullets.append(yardstick_sentence(summary["yardstick"], _judged_apart))
    ilow, ihigh = m["interval_coverage_all_interval_95"]
    pit = per["pit_uniform_p"].dropna()
    bullets.append(
        f"**Magnitudes:** the true effect's 90 % intervals covered it in "
        f"{m['interval_coverage_90_all_effect_runs']:.1%} of the effect runs (interval {ilow:.0%}-{ihigh:.0%}"
        f"{_judged('interval_coverage_90_all_effect_runs', m['interval_coverage_90_all_effect_runs'])}); "
        f"median relative bias {m['magnitude_bias_relative']:+.1%} where the right effect was named; the gap "
        f"with the true effect added is {m['gap_after_true_over_floor']:.2f} times its noise floor"
        + (f"; the smallest uniformity p of the ranks {pit.min():.2f}" if len(pit) else "")
        + "."
    )
    if wrong_table is not None and len(wrong_table):
        wrong = wrong_table[wrong_table["misspecify"] != "none"]
        control = wrong_table[wrong_table["misspecify"] == "none"]
        parts = [
            f"{row.misspecify} {row.false_alarms_k} of {row.null_runs} ({row.false_alarms_lo:.0%}-"
            f"{row.false_alarms_hi:.0%})"
            for row in wrong.itertuples()
        ]
        met = int(wrong["target_met"].sum())
        text = (
            "**Under wrong nuisance models**, the point answer's false alarms: " + "; ".join(parts) + ". "
            f"The target is met under {met} of {len(wrong)} models"
        )
        if len(control):
            c = control.iloc[0]
            text += f"; the control (the assumed model) {c['false_alarms_k']} of {c['null_runs']}"
        text += (
            f". The misfit alarm fired in {_range(wrong['misfit_alarm'])} of the runs, and flagged "
            f"{int(wrong['alarms_flagged'].sum())} of {int(wrong['false_alarms_k'].sum())} false alarms; the "
            f"credible set covered the truth in {_range(wrong['coverage'])} of the runs."
        )
        bullets.append(text)
    if sbc is not None:
        bullets.append(sbc_sentence(*sbc, judged=_judged_apart))
    if contaminated is not None:
        bullets.append(contaminated_sentence(contaminated, _judged))
    outside = r[r["true_effect"].isin(list(effects.OUTSIDE_MENU))]
    if len(outside):
        parts = []
        for eid, part in outside.groupby("true_effect"):
            counts = part["outcome"].value_counts()
            called = ", ".join(f"{k} {v}" for k, v in counts.items())
            parts.append(f"{eid} ({len(part)} runs): {called}")
        bullets.append("**Outside the menu**, the point answers: " + "; ".join(parts) + ".")
    if large is not None:
        big = large["metrics"]
        bullets.append(
            f"**More accidents** ({big['runs']} runs on a larger design): false alarms "
            f"{big['false_alarm_rate_null']:.1%}, the credible set covering in "
            f"{big['credible_set_coverage']:.1%}, the right effect in {big['right_effect_realistic']:.1%} "
            f"over realistic magnitudes (this design: {realistic:.1%})."
        )
    return "\n".join(f"* {b}" for b in bullets)
