"""The sim-to-real gap: where the reconstruction departs from the accidents, and why.

Beyond the paper. A model that gives every accident its own parameters (as
TARM does) fits every accident exactly and hides its gap inside them
(Brynjarsdottir & O'Hagan 2014, Inverse Problems 30(11) 114007; Kennedy &
O'Hagan 2001, J. R. Statist. Soc. B 63(3) 425-464). Here the reconstruction
is calibrated with physical parameters shared across accidents, each within a
plausible range from published measurements (``data/README.md``):

* the friction of each accident is drawn from a log-normal distribution with
  a median per road surface and a spread ``tau`` (both cars, both phases);
* one restitution law, ``e = e0`` (a candidate effect lets it fall with speed);
* a measurement model of the data as recorded: the true speed lies uniformly
  within the 10 km/h step it was reported in; distances carry Gaussian noise
  ``sigma_d`` and are rounded to 0.1 m (a car that did not move forward is
  recorded at 0 m); only accidents that happened are recorded (the friction
  must let the striking car reach the impact point).

The model is the in-line limit of the reconstruction (:mod:`lib.inline`, the
tests show it agrees with the full simulation to well under a millimetre).
Per accident, the unknown friction and true speed are integrated out: the
speed by Gauss-Legendre quadrature over its rounding step, the friction
through the distance ``z`` the striking car would have slid past the impact
point (post-impact distances are linear in ``z`` in the baseline, nearly so
with the effects), by adaptive Gauss-Hermite quadrature in ``log z``
centred on the mode of each accident's integrand.

The gap is measured out of sample: each accident is left out, the shared
parameters are fitted on the others, and its observations are predicted;
each post-impact distance from the other car's and the reported speed, and
the reported speed from both distances.

Which candidate effect (:mod:`lib.gap.effects`) explains it is answered with
probabilities: each model's marginal likelihood under stated priors (each
shared parameter uniform over its plausible range, each magnitude over its
realistic range), the posterior over the baseline and the menu, by phase and
by car, and the credible set, which keeps every effect the data cannot tell
from the baseline. A point answer is named by a stated rule: the detection's
statistic (the menu's summed Bayes factors) must exceed what null tables from
the fitted baseline produce (a Monte Carlo test at 5 %, family-wise), and the
named effect is the most probable one. The power of the design says what the
table could have seen, and the gap is remeasured with the model chosen inside
each fold, so that the share removed carries no selection bias.

Under a wrong model: the baseline's misfit is tested apart from naming an
effect (a parametric bootstrap of its maximised likelihood), and the verdict
says which of four holds (fits, misfit explained by an effect, misfit no menu
effect explains, not enough data to tell). Each accident gets a left-out
predictive check and, where anomalous, the smallest change that would
reconcile it; an outlier component (its own prior share) gives the verdict
that no single accident decides. Effects that may act in some accidents only
have a mixture version; the restitution the accidents imply is compared with
published crash tests; and simulation says which extra measurement would
most raise the posterior of the right answer.

Layout, in the order the method runs (each subpackage lists its modules):

``model/``        what the diagnosis assumes: the effects and the reduced model, and the generator
  ``effects``       the candidate unmodelled effects and what each does to the full simulation
  ``design``        an accident table as the diagnosis sees it (arrays, SI units)
  ``layout``        the compiled model's named array indices and effect codes
  ``_integrand``    compiled: the reduced model at one (speed, z), the distances' error model and
                    each accident's integrand
  ``_nodes``        compiled: the quadrature nodes over the integrand (Gauss-Hermite; a heavy-tail
                    rule under Student-t errors)
  ``_kernels``      compiled: each accident's marginal likelihood, its gradient, the speed posterior
  ``likelihood``    the readable API of the kernels: parameters, forward model, likelihood, predictions
  ``synth``         synthetic tables with a withheld effect (the full simulation as truth)
  ``misspecify``    wrong nuisance models of a synthetic table's truth
``inference/``    from the data to probabilities and tests
  ``fitting``       maximum-likelihood calibration within the published ranges (:mod:`lib.ranges`)
  ``laplace``       Laplace's method over the shared parameters in logit coordinates
  ``evidence``      marginal likelihood of each model: quadrature over the magnitude, Bayes factors
  ``samplers``      the evidence checked by sampling (importance sampling)
  ``posterior``     posterior probabilities of the models, by phase and car, the credible set
  ``scores``        score tests and nested fits of the menu at the baseline; the signatures
  ``null_tables``   the tests' calibration on null tables (parametric bootstrap), the misfit test
  ``crossval``      the gap out of sample (leave one out; nested: the model chosen inside each fold)
``checks/``       what the answer rests on, and what would change it
  ``verdict``       the verdict on misfit and cause, and the point answer's decision rule
  ``anomalies``     per-accident predictive checks and what reconciles an anomalous accident
  ``location``      where the gap lies: per accident, per parameter range, per phase and car
  ``mixtures``      effects acting in a share of the accidents, per-accident probabilities
  ``crash_tests``   the implied restitution beside published crash tests (``data/restitution_tests.csv``)
  ``power``         what the design could have seen: power per effect, accidents needed
  ``next_measurement`` which extra measurement would settle the answer (simulated from the candidates)
  ``sensitivity``   how the one answer moves under each prior, range and accident left out
``answer``        the one answer: one posterior over effect x scope x error model
``error_models``  the recorded distances' error models (Gaussian, Student-t, an outlier component),
                  each one's evidences over the menu
``diagnosis``     the diagnosis in stages: detect, calibrate, name, measure the gap, check (:func:`diagnose`)
``study``         the diagnosis, its sampler check and its sensitivity in one call (notebook 07, cached)
``result``        what each stage found, and the whole answer (:class:`Diagnosis`: text, JSON, record)
``text``          the answer in words, built from the run (the summary, the index's "What we found")
``closing``       notebook 07's closing section, built from the run
``validation/``   the diagnosis run blind on tables whose truth is known
  ``semi_oracle``   the yardstick: the Bayes classifier that knows the friction spread and the noise
  ``campaign``      the blind runs of the diagnosis on synthetic tables
  ``scoring``       the campaign scored against its withheld truths and the targets
  ``wrong_models``  the campaign under wrong nuisance models (friction patches, heavy-tailed errors, ...)
  ``contaminated``  the campaign with one gross recording error in one accident of each table
  ``skill``         proper scores against the prior's, and the yardstick at equal false alarms
  ``sbc``           simulation-based calibration: every truth drawn from the analysis' priors

Imports run one way: ``model`` <- ``inference`` <- ``checks``/``answer`` <- ``diagnosis`` <- ``validation``;
rates and intervals come from :mod:`lib.stats`, below the whole package.
"""

from lib.gap import answer, closing, text
from lib.gap.checks import anomalies, crash_tests, mixtures, next_measurement, power
from lib.gap.checks.location import breakdown, parameter_edges, where_it_lies
from lib.gap.checks.power import design_power
from lib.gap.checks.verdict import decide
from lib.gap.diagnosis import diagnose, localise
from lib.gap.inference.crossval import (
    CrossValidation,
    cross_validate,
    cross_validate_menu,
    folds,
    share_removed,
)
from lib.gap.inference.evidence import Evidence, menu_evidence
from lib.gap.inference.fitting import (
    INTERVAL_LEVEL,
    Fit,
    bounds,
    fit,
    fit_nested,
    null_magnitude,
    profile_interval,
)
from lib.gap.inference.null_tables import ALPHA, NullBank, bootstrap_null, critical_value
from lib.gap.inference.posterior import CREDIBLE_LEVEL, ModelPosterior, model_posterior, prior_shares
from lib.gap.inference.samplers import importance_log_z
from lib.gap.inference.scores import efficient_scores, fit_menu, lrt, lrt_shares, score_statistics, signatures
from lib.gap.model import effects, synth
from lib.gap.model.design import Design, design_from_table
from lib.gap.model.likelihood import Params, forward, loglik, loglik_and_grad, predict, speed_posterior
from lib.gap.result import Diagnosis
from lib.gap.study import checked_diagnosis
from lib.gap.validation import campaign, contaminated, sbc, scoring, semi_oracle, skill, wrong_models
from lib.ranges import BASE, PHYSICAL, PLAUSIBLE, START

__all__ = [
    "ALPHA",
    "BASE",
    "CREDIBLE_LEVEL",
    "INTERVAL_LEVEL",
    "PHYSICAL",
    "PLAUSIBLE",
    "START",
    "CrossValidation",
    "Design",
    "Diagnosis",
    "Evidence",
    "Fit",
    "ModelPosterior",
    "NullBank",
    "Params",
    "anomalies",
    "answer",
    "bootstrap_null",
    "bounds",
    "breakdown",
    "campaign",
    "checked_diagnosis",
    "closing",
    "contaminated",
    "crash_tests",
    "critical_value",
    "cross_validate",
    "cross_validate_menu",
    "decide",
    "design_from_table",
    "design_power",
    "diagnose",
    "effects",
    "efficient_scores",
    "fit",
    "fit_menu",
    "fit_nested",
    "folds",
    "forward",
    "importance_log_z",
    "localise",
    "loglik",
    "loglik_and_grad",
    "lrt",
    "lrt_shares",
    "menu_evidence",
    "mixtures",
    "model_posterior",
    "next_measurement",
    "null_magnitude",
    "parameter_edges",
    "power",
    "predict",
    "prior_shares",
    "profile_interval",
    "sbc",
    "score_statistics",
    "scoring",
    "semi_oracle",
    "share_removed",
    "signatures",
    "skill",
    "speed_posterior",
    "synth",
    "text",
    "where_it_lies",
    "wrong_models",
]
