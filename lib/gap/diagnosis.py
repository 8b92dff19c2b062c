"""The diagnosis of one accident table: the gap, where it lies, which effect, how far it shrinks.

(The module is ``diagnosis`` rather than ``diagnose`` so that :func:`diagnose`, which
``lib.gap`` exports, does not shadow it in the package namespace.)

The answer is graded: the posterior probability of every model (the baseline
and each candidate effect), by phase and by car, the credible set, what the
data rule out (each magnitude's upper limit), what the design could have seen
(its power), and a point answer named by a stated rule whose false alarms are
held at 5 % (:func:`lib.gap.detect.decide`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from lib.gap import effects
from lib.gap.anomalies import anomalies, as_json
from lib.gap.crossval import cross_validate, cross_validate_menu, share_removed
from lib.gap.design import Design, design_from_table
from lib.gap.detect import (
    ALPHA,
    MISFIT_VERDICTS,
    bootstrap_null,
    decide,
    fit_effect_robust,
    fit_menu,
    lrt,
    model_misfit,
    score_statistics,
    table_statistics,
    verdict,
)
from lib.gap.fitting import fit
from lib.gap.likelihood import Outliers, Params, loglik
from lib.gap.locate import parameter_edges, where_it_lies
from lib.gap.posterior import CREDIBLE_LEVEL, indistinguishable, model_posterior
from lib.gap.power import N_POWER, design_power
from lib.ranges import BASE

VERDICT_WORDS = {
    "fits": "the baseline fits them",
    "explained": "the baseline does not fit them, and the named effect explains it",
    "unexplained": "the baseline does not fit them, and no menu effect explains it",
    "undecided": "not enough data to tell (an effect is detected, the baseline's fit is not rejected)",
}
UNSEEN_POWER = 0.5
"""An effect the design names less often than this at the top of its range is one it cannot see."""


@dataclass(frozen=True)
class Diagnosis:
    """Everything the diagnosis found on one table."""

    effect: str
    phase: str | None
    vehicle: str | None
    detected: bool
    p_value: float
    statistic: float
    null_statistics: np.ndarray = field(repr=False)
    gap_before_m: float = float("nan")
    gap_after_m: float = float("nan")
    noise_floor_m: float = float("nan")
    baseline_floor_m: float = float("nan")
    gap_after_nested_m: float = float("nan")
    gap_after_averaged_m: float = float("nan")
    magnitude: dict | None = None
    indistinguishable_from: tuple = ()
    rests_on: tuple = ()  # cases without which the statistic falls to the critical value
    posterior: object = field(default=None, repr=False)  # lib.gap.posterior.ModelPosterior
    credible_level: float = CREDIBLE_LEVEL
    power: dict | None = field(default=None, repr=False)
    n_bootstrap_max: int = 0
    ranking: pd.DataFrame = field(default=None, repr=False)
    scores: pd.DataFrame = field(default=None, repr=False)
    baseline: Params = None
    fits: dict = field(default=None, repr=False)
    cv: dict = field(default=None, repr=False)
    nested: object = field(default=None, repr=False)  # lib.gap.crossval.NestedCrossValidation
    parameters: pd.DataFrame = field(default=None, repr=False)
    probes: pd.DataFrame | None = field(default=None, repr=False)
    design: Design = field(default=None, repr=False)
    misfit_p: float = float("nan")  # the baseline's goodness of fit (parametric bootstrap)
    effect_misfit_p: float | None = None  # the named effect's own fit, when the baseline's is rejected
    verdict: str = "fits"  # lib.gap.detect.MISFIT_VERDICTS
    anomalies: list | None = field(default=None, repr=False)  # lib.gap.anomalies.Anomaly per accident
    robust: dict | None = field(default=None, repr=False)  # the answer with the robust likelihood
    bank: object = field(default=None, repr=False)  # lib.gap.detect.NullBank

    @property
    def gap_removed(self):
        """Share of the out-of-sample gap the model chosen inside each fold removes. [-]"""
        return share_removed(self.gap_before_m, self.gap_after_nested_m)

    @property
    def probabilities(self):
        """``{model: posterior probability}``."""
        return self.posterior.probabilities

    def credible_set(self):
        return self.posterior.credible_set(self.credible_level)

    def upper_limits(self):
        """Each effect's magnitude upper limit at the credible level (if it acts)."""
        return {k: self.posterior.upper_limit(k, self.credible_level) for k in effects.MENU}

    def unseen(self):
        """Effects this design names less than half the time at the top of their ranges (power)."""
        if not self.power:
            return []
        return [k for k, v in self.power.items() if v["at_top"] < UNSEEN_POWER]

    def summary(self):
        """The one-paragraph verdict (notebook 07, the command line and the report's index print it)."""
        p = self.probabilities
        first = self.posterior.ranked()[0][0]
        text = (
            f"Sim-to-real diagnosis of the {self.design.n} accidents: {VERDICT_WORDS[self.verdict]} "
            f"(the baseline's misfit p = {self.misfit_p:.3f}; detection p = {self.p_value:.3f}; "
            f"out-of-sample rest-position gap {self.gap_before_m:.2f} m against the baseline's own noise "
            f"floor of {self.baseline_floor_m:.2f} m). "
        )
        text += f"Most probable: {first} ({p[first]:.2f})"
        if self.effect != "none":
            m = self.magnitude
            text += (
                f"; named: {self.effect}, {m['name']} {m['value']:.3g} {m['unit']} "
                f"[{m['low']:.3g}, {m['high']:.3g}] ({100 * self.credible_level:.0f} % credible)"
            )
            if self.effect_misfit_p is not None:
                text += f", whose own misfit p = {self.effect_misfit_p:.3f}"
            if self.indistinguishable_from:
                text += f", hardly distinguishable from {', '.join(self.indistinguishable_from)}"
        text += f". {100 * self.credible_level:.0f} % credible set: {', '.join(self.credible_set())}."
        unseen = self.unseen()
        if unseen:
            text += (
                f" This design cannot see {', '.join(unseen)} (named less than half the time at the top "
                "of their realistic ranges): their posterior stays near their prior share."
            )
        flagged = [a for a in self.anomalies or () if a.anomalous]
        if flagged:
            outside = [a.case for a in flagged if not a.within_physical]
            text += (
                f" Accidents the fitted model does not reproduce (left-out predictive p < 0.01): "
                f"{', '.join(str(a.case) for a in flagged)}"
                + (f"; outside every physical parameter: {', '.join(map(str, outside))}" if outside else "")
                + "."
            )
        if self.robust is not None:
            r = self.robust
            text += (
                f" With an outlier component ({r['outlier_share']:.0%} prior per accident): "
                f"{VERDICT_WORDS[r['verdict']]}, named {r['effect']} (p = {r['p_value']:.3f})."
            )
        if np.isfinite(self.gap_after_nested_m):
            text += (
                f" Gap with the model chosen inside each fold {self.gap_after_nested_m:.2f} m "
                f"(model average {self.gap_after_averaged_m:.2f} m)"
            )
            if self.effect != "none":
                text += f"; noise floor with {self.effect} {self.noise_floor_m:.2f} m"
            text += "."
        if self.rests_on:
            text += (
                f" The detection rests on case(s) {', '.join(map(str, self.rests_on))}: without "
                f"{'it' if len(self.rests_on) == 1 else 'any one of them'} the statistic falls to the "
                "critical value (not robust)."
            )
        return text

    def to_json(self):
        """The JSON interface of ``python -m lib diagnose``."""
        cvb = self.cv["none"].predictions
        named = self.cv.get(self.effect, self.cv["none"]).predictions
        return {
            "effect": self.effect,
            "phase": self.phase,
            "vehicle": self.vehicle,
            "detected": self.detected,
            "p_value": self.p_value,
            "statistic": self.statistic,
            "alpha": ALPHA,
            "n_bootstrap": int(self.null_statistics.size),
            "n_bootstrap_max": int(self.n_bootstrap_max),
            "gap_before_m": self.gap_before_m,
            "gap_after_m": self.gap_after_m,
            "gap_after_nested_m": self.gap_after_nested_m,
            "gap_after_averaged_m": self.gap_after_averaged_m,
            "gap_removed": self.gap_removed,
            "noise_floor_m": self.noise_floor_m,
            "baseline_noise_floor_m": self.baseline_floor_m,
            "magnitude": self.magnitude,
            "indistinguishable_from": list(self.indistinguishable_from),
            "rests_on_cases": [int(c) for c in self.rests_on],
            "posterior": dict(self.probabilities),
            "prior": dict(self.posterior.prior),
            "log_bayes_factors": self.posterior.log_bf,
            "credible_set": self.credible_set(),
            "credible_level": self.credible_level,
            "phase_posterior": self.posterior.phase_posterior(),
            "vehicle_posterior": self.posterior.vehicle_posterior(),
            "upper_limits": self.upper_limits(),
            "power": None
            if self.power is None
            else {
                k: {key: v[key] for key in ("at_top", "magnitude_50", "magnitude_90", "accidents_for_90")}
                for k, v in self.power.items()
            },
            "misfit": {"p_value": self.misfit_p, "rejected": bool(self.misfit_p <= ALPHA)},
            "effect_misfit_p_value": self.effect_misfit_p,
            "verdict": self.verdict,
            "verdict_text": MISFIT_VERDICTS[self.verdict],
            "anomalous_cases": None if self.anomalies is None else as_json(self.anomalies),
            "robust": self.robust,
            "ranking": self.ranking.to_dict(orient="records"),
            "gap_by_observable": {
                "striking_rest_m": {"before": _rms(cvb["d1_err"]), "after": _rms(named["d1_err"])},
                "struck_rest_m": {"before": _rms(cvb["d2_err"]), "after": _rms(named["d2_err"])},
                "speed_kmh": {"before": _rms(cvb["speed_err_kmh"]), "after": _rms(named["speed_err_kmh"])},
            },
            "baseline": {k: getattr(self.baseline, k) for k in BASE},
            "parameters": self.parameters.to_dict(orient="records"),
        }


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def localise(effect, indistinguishable=()):
    """Phase and car of a diagnosis: those shared by every effect it could be."""
    if effect == "none":
        return None, None
    specs = [effects.get(e) for e in (effect, *indistinguishable)]
    phases = {s.phase for s in specs}
    cars = {s.vehicle for s in specs}
    return (phases.pop() if len(phases) == 1 else None), (cars.pop() if len(cars) == 1 else None)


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
        Null tables the detection may draw; the p-value is at least
        ``1 / (n_boot + 1)``, so below 19 the test at 5 % cannot reject (the
        command line refuses that).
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
        Prior probability of the baseline (default an equal share with each
        effect); the detection does not depend on it, the posterior does.
    credible_level : float
        Level of the credible set, the upper limits and the intervals.
    power : bool
        Also measure the design's power (draws every null table and
        ``2 n_power`` tables per effect).
    n_power : int
    nested : bool
        Also choose a model inside each leave-one-out fold (the gap without
        selection bias; one posterior per fold).
    robust : bool
        Also the answer with the robust likelihood (an outlier component per
        accident, :class:`lib.gap.likelihood.Outliers`), on the same null tables.
    check_cases : bool
        Also each accident's left-out predictive check and what would reconcile
        the anomalous ones (:mod:`lib.gap.anomalies`).

    Returns
    -------
    Diagnosis
    """
    design = design_from_table(accidents, vehicles)
    base = fit(design)
    scores = score_statistics(design, base)
    fits = fit_menu(design, base=base, scores=scores)
    stats = lrt(fits)
    post = model_posterior(design, base.params, prior_none=prior_none)
    outliers = Outliers() if robust else None
    # The tests' statistics on the data, as on every null table (detect.TEST_TOLERANCE).
    observed = table_statistics(design, base.params, outliers)[0]
    if robust:
        robust_base = fit(design, start=base.params, outliers=outliers)
        robust_post = model_posterior(design, robust_base.params, prior_none=prior_none, outliers=outliers)
    bank = bootstrap_null(
        accidents,
        vehicles,
        base,
        observed,
        n_boot,
        seed,
        n_jobs=n_jobs,
        stop_early=not power,
        progress=progress,
        outliers=outliers,
    )
    p_value = bank.p_value()
    detected = p_value <= ALPHA
    effect = decide(post, p_value)
    indist = indistinguishable(post.probabilities, effect)
    misfit_p = bank.p_value("misfit")
    effect_misfit_p = None
    if effect != "none" and misfit_p <= ALPHA:
        effect_misfit_p = model_misfit(accidents, vehicles, fits[effect], n_boot, seed, n_jobs).p_value()
    robust_answer = None
    if robust:
        robust_answer = _robust_answer(
            accidents, vehicles, design, bank, robust_base, robust_post, outliers, n_boot, seed, n_jobs
        )
    if detected or full_ranking:
        cv, nested = cross_validate_menu(design, fits, prior_none=prior_none, nested=nested, n_jobs=n_jobs)
    else:
        cv, nested = {"none": cross_validate(design, base)}, None
    base_score = cv["none"].score
    z = dict(zip(scores["effect"], scores["z"], strict=True))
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
    magnitude = None
    if effect != "none":
        spec = effects.get(effect)
        low, median, high = post.interval(effect, credible_level)
        magnitude = {
            "name": spec.name,
            "value": median,
            "low": low,
            "high": high,
            "mle": fits[effect].params.magnitude,
            "unit": spec.unit,
            "level": credible_level,
        }
    phase, vehicle = localise(effect, indist)
    rests_on = ()
    if effect != "none" and nested is not None and bank.complete:
        critical = bank.critical()
        rests_on = tuple(
            int(c) for c, t in zip(design.case, nested.fold_statistics, strict=True) if t <= critical
        )
    table_power = None
    if power:
        table_power = design_power(
            accidents, vehicles, base, bank, post.prior, n_tables=n_power, seed=seed + 1, n_jobs=n_jobs
        )
    after = cv.get(effect, cv["none"])
    effect_misfit_rejected = None if effect_misfit_p is None else effect_misfit_p <= ALPHA
    return Diagnosis(
        effect=effect,
        phase=phase,
        vehicle=vehicle,
        detected=detected,
        p_value=p_value,
        statistic=observed["detection"],
        null_statistics=bank.statistics,
        gap_before_m=cv["none"].gap_m(),
        gap_after_m=after.gap_m(),
        noise_floor_m=after.floor_m(),
        baseline_floor_m=cv["none"].floor_m(),
        gap_after_nested_m=nested.gap_m() if nested is not None else float("nan"),
        gap_after_averaged_m=nested.averaged_gap_m() if nested is not None else float("nan"),
        magnitude=magnitude,
        indistinguishable_from=indist,
        rests_on=rests_on,
        posterior=post,
        credible_level=credible_level,
        power=table_power,
        n_bootstrap_max=n_boot,
        ranking=ranking,
        scores=scores,
        baseline=base.params,
        fits=fits,
        cv=cv,
        nested=nested,
        parameters=parameter_edges(design, base),
        probes=where_it_lies(design, base, cv["none"]) if probes else None,
        design=design,
        misfit_p=misfit_p,
        effect_misfit_p=effect_misfit_p,
        verdict=verdict(misfit_p <= ALPHA, effect, effect_misfit_rejected),
        anomalies=anomalies(design, base, seed=seed, fold_params=cv["none"].fold_params)
        if check_cases
        else None,
        robust=robust_answer,
        bank=bank,
    )


def _robust_answer(
    accidents, vehicles, design, bank, robust_base, robust_post, outliers, n_boot, seed, n_jobs
):
    """The answer with the robust likelihood: the same tests on the same null tables, and outliers named."""
    p_value = bank.p_value("robust_detection")
    misfit_p = bank.p_value("robust_misfit")
    effect = decide(robust_post, p_value)
    effect_misfit_p = None
    if effect != "none" and misfit_p <= ALPHA:
        fitted = fit_effect_robust(design, robust_base, effect, outliers)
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
