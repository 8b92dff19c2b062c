"""What the diagnosis found on one table: one small result per stage, and the whole answer.

:mod:`lib.gap.diagnosis` runs the stages; each returns one of :class:`Detection`,
:class:`Calibration`, :class:`Naming`, :class:`GapMeasure` and :class:`Checks`, and
:class:`Diagnosis` holds them with the answer's text (:meth:`Diagnosis.summary`), its JSON
interface (:meth:`Diagnosis.to_json`) and the record the report's index shows
(:meth:`Diagnosis.verdict_record`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from lib.gap import text
from lib.gap.answer import model_space, sampler_check
from lib.gap.checks.anomalies import as_json
from lib.gap.checks.crash_tests import external_check_records
from lib.gap.checks.power import POWER_KEYS
from lib.gap.checks.sensitivity import answer_sensitivity, decisive_cases, prior_limited
from lib.gap.checks.verdict import MISFIT_VERDICTS
from lib.gap.inference.crossval import share_removed
from lib.gap.inference.null_tables import ALPHA
from lib.gap.inference.posterior import CREDIBLE_LEVEL
from lib.gap.inference.samplers import NESTED_LIVE
from lib.gap.model import effects
from lib.ranges import BASE

__all__ = [
    "UNSEEN_POWER",
    "VERDICT_KEYS",
    "Calibration",
    "Checks",
    "Detection",
    "Diagnosis",
    "GapMeasure",
    "Naming",
]

UNSEEN_POWER = 0.5
"""An effect named at the top of its range less often than this (the whole 95 % interval) is unseen."""


@dataclass(frozen=True)
class Detection:
    """Stage 1: the fits and the posterior over the models on the data.

    Attributes
    ----------
    design : lib.gap.model.design.Design
    base : lib.gap.inference.fitting.Fit
        The fitted baseline.
    scores : pandas.DataFrame
        Each effect's score statistic at the baseline (:func:`lib.gap.inference.scores.score_statistics`).
    fits : dict
        ``{model: Fit}``, every effect nested in the baseline (:func:`lib.gap.inference.scores.fit_menu`).
    posterior : lib.gap.inference.posterior.ModelPosterior
    outliers : lib.gap.model.likelihood.Outliers or None
        The robust likelihood, when asked for; then also its baseline and posterior.
    robust_base, robust_posterior
    """

    design: object = field(repr=False)
    base: object
    scores: pd.DataFrame = field(repr=False)
    fits: dict = field(repr=False)
    posterior: object = field(repr=False)
    outliers: object = None
    robust_base: object = None
    robust_posterior: object = field(default=None, repr=False)


@dataclass(frozen=True)
class Calibration:
    """Stage 2: the tests on the data against null tables (a :class:`.null_tables.NullBank`)."""

    bank: object = field(repr=False)
    observed: dict
    n_max: int

    @property
    def p_value(self):
        """The detection's Monte Carlo p-value."""
        return self.bank.p_value()

    @property
    def detected(self):
        return self.p_value <= ALPHA

    @property
    def misfit_p(self):
        """The baseline's goodness of fit (parametric bootstrap)."""
        return self.bank.p_value("misfit")

    @property
    def statistic(self):
        """The detection's statistic on the data (log summed Bayes factor). [nats]"""
        return self.observed["detection"]

    @property
    def null_statistics(self):
        return self.bank.statistics


@dataclass(frozen=True)
class Naming:
    """Stage 3: the point answer, where it lies, and its magnitude (None when nothing is named)."""

    effect: str
    phase: str | None
    vehicle: str | None
    indistinguishable_from: tuple = ()
    magnitude: dict | None = None


@dataclass(frozen=True)
class GapMeasure:
    """Stage 4: the gap out of sample, per model and with the model chosen inside each fold.

    Attributes
    ----------
    effect : str
        The named effect (its own out-of-sample gap is ``after_m``).
    cv : dict
        ``{model: CrossValidation}`` (the baseline's at least).
    nested : lib.gap.inference.crossval.NestedCrossValidation or None
    ranking : pandas.DataFrame
        The menu ranked by posterior, with each effect's out-of-sample score and gap.
    rests_on : tuple
        Cases without which the detection's statistic falls to the critical value.
    """

    effect: str
    cv: dict = field(repr=False)
    nested: object = field(repr=False)
    ranking: pd.DataFrame = field(repr=False)
    rests_on: tuple = ()

    @property
    def _after(self):
        return self.cv.get(self.effect, self.cv["none"])

    @property
    def before_m(self):
        """The baseline's out-of-sample RMS rest-position error. [m]"""
        return self.cv["none"].gap_m()

    @property
    def after_m(self):
        """The named effect's own out-of-sample gap (selected after the fact). [m]"""
        return self._after.gap_m()

    @property
    def floor_m(self):
        """The noise floor of the named model. [m]"""
        return self._after.floor_m()

    @property
    def baseline_floor_m(self):
        return self.cv["none"].floor_m()

    @property
    def nested_m(self):
        """The gap with the model chosen inside each fold (no selection bias). [m]"""
        return self.nested.gap_m() if self.nested is not None else float("nan")

    @property
    def averaged_m(self):
        """The gap of the posterior's model-averaged prediction. [m]"""
        return self.nested.averaged_gap_m() if self.nested is not None else float("nan")

    @property
    def removed(self):
        """Share of the out-of-sample gap the model chosen inside each fold removes. [-]"""
        return share_removed(self.before_m, self.nested_m)


@dataclass(frozen=True)
class Checks:
    """Stage 5: misfit and verdict, the robust answer, anomalies, power, edges and probes."""

    misfit_p: float
    effect_misfit_p: float | None
    verdict: str  # lib.gap.checks.verdict.MISFIT_VERDICTS
    robust: dict | None = field(default=None, repr=False)
    anomalies: list | None = field(default=None, repr=False)  # lib.gap.checks.anomalies.Anomaly
    power: dict | None = field(default=None, repr=False)
    parameters: pd.DataFrame = field(default=None, repr=False)
    probes: pd.DataFrame | None = field(default=None, repr=False)

    def unseen(self):
        """Effects the design cannot see: the Wilson interval of the share named at the top below 1/2."""
        return [k for k, v in (self.power or {}).items() if v["at_top_interval"][1] < UNSEEN_POWER]


VERDICT_KEYS = (
    "answer",
    "decisive_cases",
    "statistic",
    "p_value",
    "n_bootstrap",
    "effect",
    "phase",
    "vehicle",
    "gap_before_m",
    "gap_after_m",
    "gap_after_nested_m",
    "magnitude",
    "indistinguishable_from",
    "rests_on_cases",
    "posterior",
    "credible_set",
    "phase_posterior",
    "upper_limits",
    "power",
    "misfit",
    "verdict",
    "verdict_text",
    "anomalous_cases",
)
"""The keys of :meth:`Diagnosis.to_json` the report's index shows."""


@dataclass(frozen=True)
class Diagnosis:
    """Everything the diagnosis found on one table: the five stages' results."""

    detection: Detection
    calibration: Calibration
    naming: Naming
    gap: GapMeasure
    checks: Checks
    credible_level: float = CREDIBLE_LEVEL

    @property
    def effect(self):
        """The point answer (``none`` or a menu effect)."""
        return self.naming.effect

    @property
    def design(self):
        return self.detection.design

    @property
    def fits(self):
        return self.detection.fits

    @property
    def cv(self):
        """Leave-one-out cross-validation of each model measured: ``{effect: CrossValidation}``."""
        return self.gap.cv

    @property
    def posterior(self):
        return self.detection.posterior

    @property
    def probabilities(self):
        """``{model: posterior probability}``."""
        return self.posterior.probabilities

    @functools.cached_property
    def space(self):
        """The one model space (:func:`lib.gap.answer.model_space`; computed once, on first use)."""
        return model_space(self.design, self.detection.base.params, prior_none=self.posterior.prior["none"])

    @property
    def answer_space(self):
        """The space the answer is read from: the sampler-checked one once it ran, else :attr:`space`."""
        return self.__dict__.get("checked_space", self.space)

    def sampler_checked(self, nlive=NESTED_LIVE, seed=0, n_jobs=-1):
        """The space with every evidence checked by nested sampling (:func:`lib.gap.answer.sampler_check`;
        computed once, with the first call's options)."""
        if "checked_space" not in self.__dict__:
            self.__dict__["checked_space"] = sampler_check(self.space, self.design, nlive, seed, n_jobs)
        return self.__dict__["checked_space"]

    @functools.cached_property
    def sensitivity(self):
        """The one answer under each change of an assumption (:func:`lib.gap.checks.sensitivity.
        answer_sensitivity`; computed once, on first use, on all cores)."""
        return answer_sensitivity(self.design, self.detection.base.params, self.space, n_jobs=-1)

    def decisive_cases(self):
        """The accidents without which the one answer is another (effect, scope)."""
        return decisive_cases(self.sensitivity)

    def credible_set(self):
        return self.posterior.credible_set(self.credible_level)

    def upper_limits(self):
        """Each effect's magnitude upper limit at the credible level (if it acts)."""
        return {k: self.posterior.upper_limit(k, self.credible_level) for k in effects.MENU}

    def prior_limited(self):
        """The effects whose magnitude interval reaches the far end of its prior range
        (:func:`lib.gap.checks.sensitivity.prior_limited`)."""
        return prior_limited(self.posterior, self.credible_level)

    def summary(self):
        """The one-paragraph verdict (notebook 07, the command line and the report's index print it)."""
        return text.summary(self)

    def to_json(self):
        """The JSON of ``python -m lib diagnose`` (keys: the README; ``margin_sd`` None: flat nulls)."""
        cal, nm, gap, chk = self.calibration, self.naming, self.gap, self.checks
        cvb = gap.cv["none"].predictions
        named = gap.cv.get(nm.effect, gap.cv["none"]).predictions
        margin = text.misfit_margin(self)
        space = self.answer_space
        return {
            "effect": nm.effect,
            "phase": nm.phase,
            "vehicle": nm.vehicle,
            "detected": cal.detected,
            "p_value": cal.p_value,
            "statistic": cal.statistic,
            "alpha": ALPHA,
            "n_bootstrap": int(cal.null_statistics.size),
            "n_bootstrap_max": int(cal.n_max),
            "gap_before_m": gap.before_m,
            "gap_after_m": gap.after_m,
            "gap_after_nested_m": gap.nested_m,
            "gap_after_averaged_m": gap.averaged_m,
            "gap_removed": gap.removed,
            "noise_floor_m": gap.floor_m,
            "baseline_noise_floor_m": gap.baseline_floor_m,
            "magnitude": nm.magnitude,
            "indistinguishable_from": list(nm.indistinguishable_from),
            "rests_on_cases": [int(c) for c in gap.rests_on],
            "posterior": dict(self.probabilities),
            "prior": dict(self.posterior.prior),
            "log_bayes_factors": self.posterior.log_bf,
            "credible_set": self.credible_set(),
            "credible_level": self.credible_level,
            "phase_posterior": self.posterior.phase_posterior(),
            "vehicle_posterior": self.posterior.vehicle_posterior(),
            "upper_limits": self.upper_limits(),
            "prior_limited": self.prior_limited(),
            "answer": space.answer(),
            "hypotheses": space.hypotheses.to_dict(orient="records"),
            "sampler_checked": space.sampled is not None,
            "sensitivity": self.sensitivity.to_dict(orient="records"),
            "decisive_cases": self.decisive_cases(),
            "power": None
            if chk.power is None
            else {
                k: {key: v[key] for key in POWER_KEYS} | {"at_top_interval": list(v["at_top_interval"])}
                for k, v in chk.power.items()
            },
            "misfit": {
                "p_value": chk.misfit_p,
                "rejected": bool(chk.misfit_p <= ALPHA),
                "margin_sd": margin["margin_sd"] if np.isfinite(margin["margin_sd"]) else None,
                "null_max": margin["null_max"],
            },
            "effect_misfit_p_value": chk.effect_misfit_p,
            "verdict": chk.verdict,
            "verdict_text": MISFIT_VERDICTS[chk.verdict],
            "anomalous_cases": None if chk.anomalies is None else as_json(chk.anomalies),
            "robust": chk.robust,
            "ranking": gap.ranking.to_dict(orient="records"),
            "gap_by_observable": {
                "striking_rest_m": {"before": _rms(cvb["d1_err"]), "after": _rms(named["d1_err"])},
                "struck_rest_m": {"before": _rms(cvb["d2_err"]), "after": _rms(named["d2_err"])},
                "speed_kmh": {"before": _rms(cvb["speed_err_kmh"]), "after": _rms(named["speed_err_kmh"])},
            },
            "baseline": {k: getattr(self.detection.base.params, k) for k in BASE},
            "parameters": chk.parameters.to_dict(orient="records"),
        }

    def verdict_record(self, notebook, crash_tests=None):
        """What the report's index shows of the verdict (``verdict.json``).

        Parameters
        ----------
        notebook : str
            The notebook that ran the diagnosis (the index links to its page).
        crash_tests : pandas.DataFrame, optional
            The crash-test check (:func:`lib.gap.checks.crash_tests.consistency`, one row per
            published band with its ``source``, velocity-change and restitution band).
        """
        result = self.to_json()
        record = {"summary": self.summary(), "notebook": notebook, **{k: result[k] for k in VERDICT_KEYS}}
        if result["robust"] is not None:
            record["robust"] = {
                k: result["robust"][k] for k in ("effect", "verdict", "p_value", "misfit", "credible_set")
            }
        if crash_tests is not None:
            record["external_check"] = external_check_records(crash_tests)
        return record


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))
