"""The diagnosis of one accident table, in stages: detect, calibrate, name, measure the gap, check.

(The module is ``diagnosis`` rather than ``diagnose`` so that :func:`diagnose`, which
``lib.gap`` exports, does not shadow it in the package namespace.)

Each stage is a function that returns a small result (:mod:`lib.gap.result`):

1. :func:`detect`: the fits and the posterior over the models on the data;
2. :func:`calibrate`: the tests' statistics on null tables simulated from the fitted baseline;
3. :func:`name`: the point answer by the stated rule (:func:`lib.gap.checks.verdict.decide`),
   its phase, car and magnitude;
4. :func:`measure_gap`: the gap out of sample, per model and with the model chosen inside
   each fold, and the ranking;
5. :func:`check`: the misfit and the verdict, the robust answer, the anomalous accidents,
   the design's power, the parameters at their edges and the "where it lies" probes.

:func:`diagnose` runs them in order and returns the :class:`lib.gap.result.Diagnosis`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lib.data import DataError
from lib.gap.checks.anomalies import anomalies
from lib.gap.checks.location import parameter_edges, where_it_lies
from lib.gap.checks.power import N_POWER, design_power
from lib.gap.checks.verdict import decide, verdict
from lib.gap.inference.crossval import cross_validate, cross_validate_menu
from lib.gap.inference.fitting import fit, fit_nested
from lib.gap.inference.null_tables import ALPHA, bootstrap_null, model_misfit, table_statistics
from lib.gap.inference.posterior import CREDIBLE_LEVEL, indistinguishable, model_posterior
from lib.gap.inference.scores import fit_menu, lrt, score_statistics
from lib.gap.model import effects
from lib.gap.model.design import design_from_table
from lib.gap.model.likelihood import Outliers, loglik
from lib.gap.result import Calibration, Checks, Detection, Diagnosis, GapMeasure, Naming
from lib.ranges import BASE

__all__ = [
    "MIN_NULL_TABLES",
    "calibrate",
    "check",
    "check_options",
    "detect",
    "diagnose",
    "localise",
    "measure_gap",
    "name",
]

MIN_NULL_TABLES = 19
"""Below this many null tables the Monte Carlo test at 5 % cannot reject (its p-value is at least
``1 / (n + 1)``)."""


def check_options(n_boot, prior_none=None, credible_level=CREDIBLE_LEVEL):
    """Refuse options the diagnosis cannot honour, in one line each (:class:`lib.data.DataError`)."""
    if n_boot < MIN_NULL_TABLES:
        raise DataError(
            f"bootstrap {n_boot}: the detection test at 5 % needs at least {MIN_NULL_TABLES} null tables"
        )
    for option, value in (("prior of none", prior_none), ("credible level", credible_level)):
        if value is not None and not 0.0 < value < 1.0:
            raise DataError(f"{option} {value}: must lie strictly between 0 and 1")


def localise(effect, indistinguishable=()):
    """Phase and car of a diagnosis: those shared by every effect it could be."""
    if effect == "none":
        return None, None
    specs = [effects.get(e) for e in (effect, *indistinguishable)]
    phases = {s.phase for s in specs}
    cars = {s.vehicle for s in specs}
    return (phases.pop() if len(phases) == 1 else None), (cars.pop() if len(cars) == 1 else None)


def detect(design, prior_none=None, robust=True):
    """Stage 1: the baseline and every menu effect fitted, and the posterior over the models.

    With ``robust``, also the robust likelihood's baseline and posterior (an outlier
    component per accident, :class:`lib.gap.model.likelihood.Outliers`).

    Returns
    -------
    lib.gap.result.Detection
    """
    base = fit(design)
    scores = score_statistics(design, base)
    fits = fit_menu(design, base=base, scores=scores)
    post = model_posterior(design, base.params, prior_none=prior_none)
    outliers = robust_base = robust_post = None
    if robust:
        outliers = Outliers()
        robust_base = fit(design, start=base.params, outliers=outliers)
        robust_post = model_posterior(design, robust_base.params, prior_none=prior_none, outliers=outliers)
    return Detection(design, base, scores, fits, post, outliers, robust_base, robust_post)


def calibrate(accidents, vehicles, detection, n_boot, seed, n_jobs=1, stop_early=True, progress=False):
    """Stage 2: the tests' statistics on the data, and on null tables from the fitted baseline.

    The data's statistics are computed as on every null table
    (:data:`lib.gap.inference.null_tables.TEST_TOLERANCE`); the draws stop once every test is
    settled unless ``stop_early`` is False (the design's power needs the complete bank).

    Returns
    -------
    lib.gap.result.Calibration
    """
    observed = table_statistics(detection.design, detection.base.params, detection.outliers)[0]
    bank = bootstrap_null(
        accidents,
        vehicles,
        detection.base,
        observed,
        n_boot,
        seed,
        n_jobs=n_jobs,
        stop_early=stop_early,
        progress=progress,
        outliers=detection.outliers,
        robust_base=detection.robust_base,
    )
    return Calibration(bank, observed, n_boot)


def name(detection, calibration, credible_level=CREDIBLE_LEVEL):
    """Stage 3: the point answer (:func:`lib.gap.checks.verdict.decide`), its phase, car and magnitude.

    Returns
    -------
    lib.gap.result.Naming
    """
    post = detection.posterior
    effect = decide(post, calibration.p_value)
    indist = indistinguishable(post.probabilities, effect)
    phase, vehicle = localise(effect, indist)
    magnitude = None
    if effect != "none":
        spec = effects.get(effect)
        low, median, high = post.interval(effect, credible_level)
        magnitude = {
            "name": spec.name,
            "value": median,
            "low": low,
            "high": high,
            "mle": detection.fits[effect].params.magnitude,
            "unit": spec.unit,
            "level": credible_level,
        }
    return Naming(effect, phase, vehicle, indist, magnitude)


def measure_gap(
    detection,
    calibration,
    naming,
    prior_none=None,
    credible_level=CREDIBLE_LEVEL,
    nested=True,
    full_ranking=True,
    n_jobs=1,
):
    """Stage 4: the gap out of sample, per model and chosen inside each fold, and the ranking.

    ``full_ranking`` False cross-validates the models only when the detection fires (the
    campaign's economy; the point answer is the same).

    Returns
    -------
    lib.gap.result.GapMeasure
    """
    design, fits, post = detection.design, detection.fits, detection.posterior
    if calibration.detected or full_ranking:
        cv, nested_cv = cross_validate_menu(design, fits, prior_none=prior_none, nested=nested, n_jobs=n_jobs)
    else:
        cv, nested_cv = {"none": cross_validate(design, detection.base)}, None
    stats = lrt(fits)
    base_score = cv["none"].score
    z = dict(zip(detection.scores["effect"], detection.scores["z"], strict=True))
    rows = []
    for eid in effects.MENU:
        spec = effects.get(eid)
        rows.append(
            {
                "effect": eid,
                "phase": spec.phase,
                "vehicle": spec.vehicle,
                "posterior": post.probabilities[eid],
                "log_bf": post.evidences[eid].log_bf,
                "score": cv[eid].score - base_score if eid in cv else np.nan,
                "lrt": stats[eid],
                "z": float(z[eid]),
                "gap_after_m": cv[eid].gap_m() if eid in cv else np.nan,
                "magnitude": fits[eid].params.magnitude,
                "upper_limit": post.upper_limit(eid, credible_level),
            }
        )
    ranking = pd.DataFrame(rows).sort_values(["posterior", "lrt"], ascending=False).reset_index(drop=True)
    rests_on = ()
    bank = calibration.bank
    if naming.effect != "none" and nested_cv is not None and bank.complete:
        critical = bank.critical()
        rests_on = tuple(
            int(c) for c, t in zip(design.case, nested_cv.fold_statistics, strict=True) if t <= critical
        )
    return GapMeasure(naming.effect, cv, nested_cv, ranking, rests_on)


def _robust_answer(accidents, vehicles, detection, calibration, n_boot, seed, n_jobs):
    """The answer with the robust likelihood: the same tests on the same null tables, and outliers named."""
    design, outliers = detection.design, detection.outliers
    robust_base, robust_post = detection.robust_base, detection.robust_posterior
    bank = calibration.bank
    p_value = bank.p_value("robust_detection")
    misfit_p = bank.p_value("robust_misfit")
    effect = decide(robust_post, p_value)
    effect_misfit_p = None
    if effect != "none":
        fitted = fit_nested(design, robust_base, effect, outliers=outliers)
        effect_misfit_p = model_misfit(accidents, vehicles, fitted, n_boot, seed, n_jobs, outliers).p_value()
    _, _, inlier = outliers.combine(loglik(robust_base.params, design))
    return {
        "effect": effect,
        "detected": p_value <= ALPHA,
        "p_value": p_value,
        "misfit": {"p_value": misfit_p, "rejected": misfit_p <= ALPHA},
        "verdict": verdict(
            misfit_p <= ALPHA, effect, None if effect_misfit_p is None else effect_misfit_p <= ALPHA
        ),
        "posterior": dict(robust_post.probabilities),
        "credible_set": robust_post.credible_set(),
        "outlier_share": outliers.share,
        "outlier_probability": {int(c): float(1 - w) for c, w in zip(design.case, inlier, strict=True)},
        "baseline": {k: getattr(robust_base.params, k) for k in BASE},
    }


def check(
    accidents,
    vehicles,
    detection,
    calibration,
    naming,
    gap,
    n_boot,
    seed,
    n_jobs=1,
    power=True,
    n_power=N_POWER,
    probes=False,
    check_cases=True,
):
    """Stage 5: the misfit and the verdict, the robust answer, anomalies, power, edges and probes.

    Returns
    -------
    lib.gap.result.Checks
    """
    design, base, effect = detection.design, detection.base, naming.effect
    misfit_p = calibration.misfit_p
    effect_misfit_p = None
    if effect != "none":  # the verdict needs the named effect's own fit, whatever the baseline's
        effect_misfit_p = model_misfit(
            accidents, vehicles, detection.fits[effect], n_boot, seed, n_jobs
        ).p_value()
    robust = None
    if detection.outliers is not None:
        robust = _robust_answer(accidents, vehicles, detection, calibration, n_boot, seed, n_jobs)
    table_power = None
    if power:
        table_power = design_power(
            accidents,
            vehicles,
            base,
            calibration.bank,
            detection.posterior.prior,
            n_tables=n_power,
            seed=seed + 1,
            n_jobs=n_jobs,
        )
    effect_misfit_rejected = None if effect_misfit_p is None else effect_misfit_p <= ALPHA
    return Checks(
        misfit_p=misfit_p,
        effect_misfit_p=effect_misfit_p,
        verdict=verdict(misfit_p <= ALPHA, effect, effect_misfit_rejected),
        robust=robust,
        anomalies=anomalies(design, base, seed=seed, fold_params=gap.cv["none"].fold_params)
        if check_cases
        else None,
        power=table_power,
        parameters=parameter_edges(design, base),
        probes=where_it_lies(design, base, gap.cv["none"]) if probes else None,
    )


def diagnose(
    accidents,
    vehicles,
    n_boot=39,
    seed=0,
    probes=False,
    n_jobs=1,
    full_ranking=True,
    progress=False,
    prior_none=None,
    credible_level=CREDIBLE_LEVEL,
    power=True,
    n_power=N_POWER,
    nested=True,
    robust=True,
    check_cases=True,
):
    """The sim-to-real diagnosis of an accident table (see :mod:`lib.gap`).

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
        From :func:`lib.data.load_accidents` and :func:`lib.data.load_vehicles`.
    n_boot : int
        Null tables the detection may draw, at least :data:`MIN_NULL_TABLES` (the p-value is at
        least ``1 / (n_boot + 1)``, so with fewer the test at 5 % could not reject).
    seed : int
        Seed of the null tables (and of the power's tables).
    probes : bool
        Also fit one free factor per phase and car ("where it lies").
    n_jobs : int
        Local workers for the null and the power tables (-1: all cores).
    full_ranking : bool
        ``False`` cross-validates the models only when the detection fires
        (the campaign's economy; the point answer is the same).
    progress : bool
        A text progress bar over the null tables (on stderr).
    prior_none : float, optional
        Prior probability of the baseline, strictly between 0 and 1 (default an equal share
        with each effect); the detection does not depend on it, the posterior does.
    credible_level : float
        Level of the credible set, the upper limits and the intervals (strictly between 0 and 1).
    power : bool
        Also measure the design's power (draws every null table and
        ``n_power`` tables per effect at the top of its range, ``N_POWER_SPREAD`` spread over it).
    n_power : int
    nested : bool
        Also choose a model inside each leave-one-out fold (the gap without
        selection bias; one posterior per fold).
    robust : bool
        Also the answer with the robust likelihood (an outlier component per
        accident, :class:`lib.gap.model.likelihood.Outliers`), on the same null tables.
    check_cases : bool
        Also each accident's left-out predictive check and what would reconcile
        the anomalous ones (:mod:`lib.gap.checks.anomalies`).

    Returns
    -------
    lib.gap.result.Diagnosis

    Raises
    ------
    lib.data.DataError
        Too few null tables, a prior or level outside (0, 1), or a table the diagnosis refuses
        (:func:`lib.gap.model.design.design_from_table`).
    """
    check_options(n_boot, prior_none, credible_level)
    design = design_from_table(accidents, vehicles)
    detection = detect(design, prior_none=prior_none, robust=robust)
    calibration = calibrate(
        accidents, vehicles, detection, n_boot, seed, n_jobs=n_jobs, stop_early=not power, progress=progress
    )
    naming = name(detection, calibration, credible_level)
    gap = measure_gap(
        detection,
        calibration,
        naming,
        prior_none=prior_none,
        credible_level=credible_level,
        nested=nested,
        full_ranking=full_ranking,
        n_jobs=n_jobs,
    )
    checks = check(
        accidents,
        vehicles,
        detection,
        calibration,
        naming,
        gap,
        n_boot,
        seed,
        n_jobs=n_jobs,
        power=power,
        n_power=n_power,
        probes=probes,
        check_cases=check_cases,
    )
    return Diagnosis(detection, calibration, naming, gap, checks, credible_level)
