"""The withheld-effect campaign: the diagnosis run blind on synthetic tables.

Each run draws a truth (base parameters from their plausible ranges, one
effect or none, a magnitude from the effect's realistic range, sometimes 1.5
times the assumed noise, sometimes an effect outside the menu), generates a
table through the recording process (:mod:`lib.gap.synth`), and diagnoses it
(:mod:`lib.gap`) without being told anything but the campaign's own share of
null runs as the prior of ``none`` (the posterior's calibration is measured
against the campaign's mixture, so the prior must be the mixture's). The same
table goes to the semi-oracle (:mod:`lib.gap.yardstick`). The summary scores
both against the withheld truth: false alarms, right effects, the credible
set's coverage and size, the posterior's calibration (reliability, expected
calibration error), the magnitude intervals' coverage and width, the
simulation-based calibration of the true effect's magnitude (ranks of the
truth in its posterior), and the diagnosis' accuracy over the semi-oracle's.

Runs are independent and carry their own seeds (spawned from one
``SeedSequence``): results are identical for a given seed whatever the
number of workers or the backend (local cores through joblib, or a Dask
cluster when a scheduler address is given).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.stats import chi2

from lib.gap import effects, yardstick
from lib.gap.crossval import cross_validate
from lib.gap.detect import ALPHA
from lib.gap.diagnosis import diagnose
from lib.gap.fitting import fit_nested
from lib.gap.posterior import expected_calibration_error
from lib.gap.rates import logistic_points, paired_ratio, share, wilson
from lib.gap.synth import Truth, table_from_truth
from lib.parallel import run_parallel
from lib.ranges import CAMPAIGN_DRAWS
from lib.targets import of_scope

NULL_SHARE = 1 / 3
OUTSIDE_SHARE = 0.08
HIGH_NOISE_SHARE = 0.2
BASE_RANGES = CAMPAIGN_DRAWS
"""Ranges the campaign draws each run's base truth from (within the plausible ranges; lib.ranges)."""


@dataclass(frozen=True)
class RunSpec:
    """One blind run: its withheld truth, the design size and its seed."""

    run: int
    n: int
    truth: Truth
    seed: int

    @property
    def effect(self):
        return self.truth.effect

    @property
    def magnitude(self):
        return self.truth.magnitude

    @property
    def noise_scale(self):
        return self.truth.noise_scale


def plan(n_runs=200, seed=0, n=18):
    """The runs of a campaign: about a third null, the rest spread over the menu, a few outside it."""
    rng = np.random.default_rng(seed)
    n_null = round(n_runs * NULL_SHARE)
    n_out = max(1, round(n_runs * OUTSIDE_SHARE)) if n_runs >= 12 else 0
    n_menu = n_runs - n_null - n_out
    menu = list(effects.MENU)
    outside = list(effects.OUTSIDE_MENU)
    labels = ["none"] * n_null
    labels += [menu[i % len(menu)] for i in range(n_menu)]
    labels += [outside[i % len(outside)] for i in range(n_out)]
    seeds = np.random.SeedSequence(seed).generate_state(n_runs)
    specs = []
    counts = {}
    for run, effect in enumerate(labels):
        spec = effects.get(effect)
        k = counts.get(effect, 0)
        counts[effect] = k + 1
        if spec is None:
            magnitude = 0.0
        else:
            total = labels.count(effect)
            low, high = spec.realistic
            # Stratified over the realistic range, so that every magnitude is represented.
            magnitude = float(low + (high - low) * (k + rng.uniform()) / total)
        noise = 1.5 if rng.uniform() < HIGH_NOISE_SHARE else 1.0
        base = {name: float(rng.uniform(*bounds)) for name, bounds in BASE_RANGES.items()}
        truth = Truth(**base, effect=effect, magnitude=magnitude, noise_scale=noise)
        specs.append(RunSpec(run, n, truth, int(seeds[run])))
    return specs


def prior_none_of(specs):
    """The prior of ``none`` a campaign implies: its share of null runs among the runs in the menu."""
    in_menu = [s for s in specs if s.effect == "none" or s.effect in effects.MENU]
    return sum(s.effect == "none" for s in in_menu) / len(in_menu)


MODELS = ("none", *effects.MENU)
PIT_BINS = 10


def run_one(args):
    """Generate one table from its withheld truth, diagnose it blind, and ask the semi-oracle.

    ``args``: the run's spec, the tables, the null tables allowed, the prior of ``none``, the
    semi-oracle's threshold (None: no semi-oracle) and whether to add the robust answer.
    """
    spec, accidents, vehicles, n_boot, prior_none, oracle_threshold, robust = args
    table, _ = table_from_truth(accidents, vehicles, spec.truth, n=spec.n, seed=spec.seed)
    diag = diagnose(
        table,
        vehicles,
        n_boot=n_boot,
        seed=spec.seed + 1,
        full_ranking=False,
        prior_none=prior_none,
        power=False,
        robust=robust,
        check_cases=False,
    )
    post = diag.posterior
    true_spec = effects.MENU.get(spec.effect)
    in_menu = spec.effect == "none" or true_spec is not None
    credible = diag.credible_set()
    row = {
        "run": spec.run,
        "n": spec.n,
        "true_effect": spec.effect,
        "true_magnitude": spec.magnitude,
        "noise_scale": spec.noise_scale,
        "true_phase": effects.get(spec.effect).phase if spec.effect != "none" else None,
        "in_menu": in_menu,
        "diagnosed": diag.effect,
        "indistinguishable_from": ",".join(diag.indistinguishable_from),
        "rests_on": ",".join(str(c) for c in diag.rests_on),
        "phase": diag.phase,
        "detected": diag.detected,
        "p_value": diag.p_value,
        "statistic": diag.statistic,
        "null_tables": int(diag.null_statistics.size),
        **{f"posterior_{k}": post.probabilities[k] for k in MODELS},
        "credible_set": ",".join(credible),
        "set_size": len(credible),
        "set_mass": sum(post.probabilities[k] for k in credible),
        "truth_in_set": (spec.effect in credible) if in_menu else np.nan,
        "gap_before_m": diag.gap_before_m,
        "gap_after_m": diag.gap_after_m,
        "gap_nested_m": diag.gap_after_nested_m,
        "noise_floor_m": diag.noise_floor_m,
        "baseline_floor_m": diag.baseline_floor_m,
        "magnitude": diag.magnitude["value"] if diag.magnitude else np.nan,
        "low": diag.magnitude["low"] if diag.magnitude else np.nan,
        "high": diag.magnitude["high"] if diag.magnitude else np.nan,
        **{f"truth_{k}": v for k, v in asdict(spec.truth).items() if k in BASE_RANGES},
        "misspecify": spec.truth.misspecify,
        "misfit_p": diag.misfit_p,
        "misfit_rejected": bool(diag.misfit_p <= ALPHA),
        "verdict": diag.verdict,
    }
    if diag.robust is not None:
        row.update(
            {
                "robust_diagnosed": diag.robust["effect"],
                "robust_misfit_p": diag.robust["misfit"]["p_value"],
                "robust_truth_in_set": (spec.effect in diag.robust["credible_set"]) if in_menu else np.nan,
            }
        )
    if true_spec is not None:
        # Scoring only (the diagnosis was blind): the true effect's posterior magnitude, whether or not
        # it was named, and its out-of-sample gap when fitted.
        low, median, high = post.interval(spec.effect)
        true_fit = diag.fits[spec.effect]
        if true_fit.gated:
            true_fit = fit_nested(diag.design, diag.fits["none"], spec.effect)
        true_cv = diag.cv[spec.effect] if spec.effect in diag.cv else cross_validate(diag.design, true_fit)
        row.update(
            {
                "true_low": low,
                "true_median": median,
                "true_high": high,
                "true_upper": post.upper_limit(spec.effect),
                "true_pit": post.evidences[spec.effect].cdf(spec.magnitude),
                "gap_true_effect_m": true_cv.gap_m(),
                "floor_true_effect_m": true_cv.floor_m(),
            }
        )
    if oracle_threshold is None:
        return row
    oracle = yardstick.semi_oracle(table, vehicles, spec.truth, prior_none=prior_none)
    row["oracle_diagnosed"] = yardstick.oracle_decision(oracle, oracle_threshold)
    row["oracle_statistic"] = oracle.statistic
    row["oracle_posterior_true"] = oracle.probabilities.get(spec.effect, np.nan)
    return row


def run_campaign(
    accidents,
    vehicles,
    n_runs=200,
    seed=0,
    n_boot=19,
    n=18,
    n_jobs=1,
    scheduler=None,
    progress=True,
    oracle_tables=100,
):
    """Run a campaign; returns one row per run (truth beside diagnosis and semi-oracle).

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
        The design's source table and the vehicle table.
    n_runs : int
        Blind runs (:func:`plan`).
    seed : int
        Seed of the plan; each run carries its own spawned seed.
    n_boot : int
        Null tables each run's detection may draw.
    n : int
        Accidents per table (a multiple of the source's keeps its design).
    n_jobs : int
        Local workers (-1: all cores).
    scheduler : str, optional
        Dask scheduler address.
    progress : bool
    oracle_tables : int
        Null tables the semi-oracle's threshold is set on (seeded apart from the runs).

    Returns
    -------
    pandas.DataFrame
        One row per run; ``attrs`` holds the prior of ``none`` told to the diagnosis and
        the semi-oracle's threshold.
    """
    specs = plan(n_runs, seed, n)
    prior_none = prior_none_of(specs)
    threshold, _ = yardstick.calibrate(accidents, vehicles, oracle_tables, seed=seed, n=n, n_jobs=n_jobs)
    items = [(s, accidents, vehicles, n_boot, prior_none, threshold, False) for s in specs]
    rows = run_parallel(
        run_one, items, n_jobs=n_jobs, scheduler=scheduler, progress="campaign" if progress else None
    )
    out = pd.DataFrame(rows)
    out.attrs["prior_none"] = prior_none
    out.attrs["oracle_threshold"] = threshold
    return out


def pit_histogram(pit, bins=PIT_BINS):
    """Counts of the truth's posterior ranks (PIT) in equal bins, and a chi-square p of uniformity."""
    pit = np.asarray(pit, float)
    pit = pit[np.isfinite(pit)]
    counts = np.histogram(np.clip(pit, 0.0, 1.0), bins=bins, range=(0.0, 1.0))[0]
    if pit.size == 0:
        return counts, np.nan
    expected = pit.size / bins
    return counts, float(chi2.sf(np.sum((counts - expected) ** 2 / expected), bins - 1))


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
        binned posterior against the truth), ``pit`` (rank histograms per effect) and
        ``results`` (the runs with outcomes).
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
    strong_rows, effect_rows, pits = [], [], {}
    for eid in menu:
        part = eff[eff["true_effect"] == eid]
        lo, hi = effects.get(eid).realistic
        strong_rows.append(part[part["true_magnitude"] >= lo + (hi - lo) * 2 / 3])
        m50, m90 = logistic_points(part["true_magnitude"], part["detected_any"])
        r50, r90 = logistic_points(part["true_magnitude"], part["right"])
        covered = (part["true_low"] <= part["true_magnitude"]) & (part["true_magnitude"] <= part["true_high"])
        counts, p_uniform = pit_histogram(part["true_pit"])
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
        "prior_none": results.attrs.get("prior_none", np.nan),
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
    for eid in ("struck_rolling", "restitution_speed"):
        metrics[f"ratio_to_oracle_{eid}"] = float(per_effect.set_index("effect").loc[eid, "ratio_to_oracle"])
    return {
        "metrics": metrics,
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
