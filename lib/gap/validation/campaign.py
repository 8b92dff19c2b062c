"""The withheld-effect campaign: the diagnosis run blind on synthetic tables.

Each run draws a truth (base parameters from their plausible ranges, one
effect or none, a magnitude from the effect's realistic range, sometimes 1.5
times the assumed noise, sometimes an effect outside the menu), generates a
table through the recording process (:mod:`lib.gap.model.synth`), and diagnoses it
(:mod:`lib.gap`) without being told anything but the campaign's own share of
null runs as the prior of ``none`` (the posterior's calibration is measured
against the campaign's mixture, so the prior must be the mixture's). The same
table goes to the semi-oracle (:mod:`lib.gap.validation.semi_oracle`);
:mod:`lib.gap.validation.scoring` scores both against the withheld truth.

Runs are independent and carry their own seeds (spawned from one
``SeedSequence``): results are identical for a given seed whatever the
number of workers or the backend (local cores through joblib, or a Dask
cluster when a scheduler address is given).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from lib.gap.diagnosis import check_options, diagnose
from lib.gap.inference.crossval import cross_validate
from lib.gap.inference.fitting import fit_nested
from lib.gap.inference.null_tables import ALPHA
from lib.gap.model import effects
from lib.gap.model.synth import Truth, table_from_truth
from lib.gap.validation import semi_oracle
from lib.parallel import run_parallel
from lib.ranges import BASE, CAMPAIGN_DRAWS

__all__ = [
    "BASE_RANGES",
    "MODELS",
    "RunSpec",
    "diagnose_row",
    "plan",
    "prior_none_of",
    "run_campaign",
    "run_one",
    "run_rows",
    "stratified_truths",
]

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


def stratified_truths(labels, rng, then=None, **fields):
    """A truth per label: base parameters uniform over :data:`BASE_RANGES`, each effect's magnitudes
    stratified over its realistic range (so that every magnitude is represented).

    ``then(truth)``, if given, is applied to each truth as it is drawn (it may draw from ``rng``);
    ``fields`` go to every :class:`lib.gap.model.synth.Truth`.
    """
    counts, truths = {}, []
    for effect in labels:
        k = counts.get(effect, 0)
        counts[effect] = k + 1
        magnitude = 0.0
        if effect != "none":
            low, high = effects.get(effect).realistic
            magnitude = float(low + (high - low) * (k + rng.uniform()) / labels.count(effect))
        base = {name: float(rng.uniform(*bounds)) for name, bounds in BASE_RANGES.items()}
        truth = Truth(**base, effect=effect, magnitude=magnitude, **fields)
        truths.append(truth if then is None else then(truth))
    return truths


def run_rows(function, items, prior_none, n_jobs=1, scheduler=None, progress=None):
    """``function`` over ``items`` (local cores or a Dask cluster), as one frame whose ``attrs`` hold
    the prior of ``none`` told to the diagnosis."""
    rows = run_parallel(function, items, n_jobs=n_jobs, scheduler=scheduler, progress=progress)
    out = pd.DataFrame(rows)
    out.attrs["prior_none"] = prior_none
    return out


def prior_none_of(specs):
    """The prior of ``none`` a campaign implies: its share of null runs among the runs in the menu."""
    in_menu = [s for s in specs if s.effect == "none" or s.effect in effects.MENU]
    return sum(s.effect == "none" for s in in_menu) / len(in_menu)


MODELS = ("none", *effects.MENU)


def run_one(args):
    """Generate one table from its withheld truth, diagnose it blind, and ask the semi-oracle.

    ``args``: the run's spec, the tables, the null tables allowed, the prior of ``none``, the
    semi-oracle's threshold (None: no semi-oracle) and whether to add the robust answer.
    """
    spec, accidents, vehicles, n_boot, prior_none, oracle_threshold, robust = args
    table, _ = table_from_truth(accidents, vehicles, spec.truth, n=spec.n, seed=spec.seed)
    return diagnose_row(spec, table, vehicles, n_boot, prior_none, oracle_threshold, robust)[0]


def diagnose_row(spec, table, vehicles, n_boot, prior_none, oracle_threshold=None, robust=False):
    """Diagnose ``table`` blind and score it against ``spec``'s withheld truth.

    Returns
    -------
    row : dict
        The run's row (:func:`run_campaign`'s columns).
    diag : lib.gap.result.Diagnosis
    """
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
        "indistinguishable_from": ",".join(diag.naming.indistinguishable_from),
        "rests_on": ",".join(str(c) for c in diag.gap.rests_on),
        "phase": diag.naming.phase,
        "detected": diag.calibration.detected,
        "p_value": diag.calibration.p_value,
        "statistic": diag.calibration.statistic,
        "null_tables": int(diag.calibration.null_statistics.size),
        **{f"posterior_{k}": post.probabilities[k] for k in MODELS},
        **{f"log_posterior_{k}": v for k, v in post.log_probabilities.items()},
        "credible_set": ",".join(credible),
        "set_size": len(credible),
        "set_mass": sum(post.probabilities[k] for k in credible),
        "truth_in_set": (spec.effect in credible) if in_menu else np.nan,
        "gap_before_m": diag.gap.before_m,
        "gap_after_m": diag.gap.after_m,
        "gap_nested_m": diag.gap.nested_m,
        "noise_floor_m": diag.gap.floor_m,
        "baseline_floor_m": diag.gap.baseline_floor_m,
        "magnitude": diag.naming.magnitude["value"] if diag.naming.magnitude else np.nan,
        "low": diag.naming.magnitude["low"] if diag.naming.magnitude else np.nan,
        "high": diag.naming.magnitude["high"] if diag.naming.magnitude else np.nan,
        **{f"truth_{k}": v for k, v in asdict(spec.truth).items() if k in BASE_RANGES},
        "misspecify": spec.truth.misspecify,
        "misfit_p": diag.checks.misfit_p,
        "misfit_rejected": bool(diag.checks.misfit_p <= ALPHA),
        "verdict": diag.checks.verdict,
    }
    robust_answer = diag.checks.robust
    if robust_answer is not None:
        row.update(
            {
                "robust_diagnosed": robust_answer["effect"],
                "robust_misfit_p": robust_answer["misfit"]["p_value"],
                "robust_truth_in_set": (spec.effect in robust_answer["credible_set"]) if in_menu else np.nan,
            }
        )
    if in_menu:
        # Scoring only: the truth's posterior rank of each shared parameter under the true hypothesis
        # (simulation-based calibration, lib.gap.validation.sbc).
        true_evidence = post.evidences[spec.effect]
        truth = {**asdict(spec.truth), "sigma_d": spec.truth.sigma_d * spec.truth.noise_scale}
        row.update({f"pit_{k}": true_evidence.shared_cdf(k, truth[k]) for k in BASE})
    if true_spec is not None:
        # Scoring only (the diagnosis was blind): the true effect's posterior magnitude, whether or not
        # it was named, and its out-of-sample gap when fitted.
        low, median, high = post.interval(spec.effect)
        true_fit = diag.fits[spec.effect]
        if true_fit.gated:
            true_fit = fit_nested(diag.design, diag.fits["none"], spec.effect)
        cv = diag.gap.cv
        true_cv = cv[spec.effect] if spec.effect in cv else cross_validate(diag.design, true_fit)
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
        return row, diag
    oracle = semi_oracle.semi_oracle(table, vehicles, spec.truth, prior_none=prior_none)
    row["oracle_diagnosed"] = semi_oracle.oracle_decision(oracle, oracle_threshold)
    # What it would name at any threshold below its statistic (the yardstick at equal false alarms).
    row["oracle_pick"] = semi_oracle.oracle_decision(oracle, -np.inf)
    row["oracle_statistic"] = oracle.statistic
    row["oracle_posterior_true"] = oracle.probabilities.get(spec.effect, np.nan)
    return row, diag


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
    check_options(n_boot)
    specs = plan(n_runs, seed, n)
    prior_none = prior_none_of(specs)
    threshold, _ = semi_oracle.calibrate(accidents, vehicles, oracle_tables, seed=seed, n=n, n_jobs=n_jobs)
    items = [(s, accidents, vehicles, n_boot, prior_none, threshold, False) for s in specs]
    out = run_rows(run_one, items, prior_none, n_jobs, scheduler, "campaign" if progress else None)
    out.attrs["oracle_threshold"] = threshold
    return out
