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

Modules, in the order the method runs:

``effects``     the candidate unmodelled effects and what each does to the full simulation
``design``      an accident table as the diagnosis sees it (arrays, SI units)
``_layout``     the compiled model's named array indices and effect codes
``_kernels``    all compiled code: the reduced model and its marginal likelihood
``likelihood``  the readable API of the kernels: parameters, forward model, likelihood, predictions
``fitting``     maximum-likelihood calibration within the published ranges (:mod:`lib.ranges`)
``evidence``    marginal likelihood of each model: Laplace over the shared parameters, quadrature
                over the magnitude, Bayes factors
``reference``   the brute-force check of the evidence (importance sampling)
``posterior``   posterior probabilities of the models, by phase and car, the credible set
``detect``      the detection's statistic and its bootstrap calibration; the point answer
``crossval``    the gap out of sample (leave one out; nested: the model chosen inside each fold)
``power``       what the design could have seen: power per effect, accidents needed
``locate``      where the gap lies: per accident, per parameter range, per phase and car
``anomalies``   per-accident predictive checks and what reconciles an anomalous accident
``partial``     effects acting in a share of the accidents (mixtures), per-accident probabilities
``diagnosis``   the whole answer and its report (:func:`diagnose`, :class:`Diagnosis`)
``external``    the implied restitution beside published crash tests (``data/restitution_tests.csv``)
``settle``      which extra measurement would settle the answer (simulated from the candidates)
``synth``       synthetic tables with a withheld effect (the full simulation as truth)
``rates``       rates and their intervals (Wilson, detection curves, paired ratios)
``yardstick``   the semi-oracle that knows the friction spread and the distance noise
``campaign``    the diagnosis run blind on many synthetic tables, scored against the truth
``misspecified`` the campaign under wrong nuisance models (friction patches, heavy-tailed errors, ...)
"""

from lib.gap import anomalies, campaign, effects, external, misspecified, partial, settle, synth, yardstick
from lib.gap.crossval import CrossValidation, cross_validate, cross_validate_menu, folds, share_removed
from lib.gap.design import Design, design_from_table
from lib.gap.detect import (
    ALPHA,
    NullBank,
    bootstrap_null,
    critical_value,
    decide,
    efficient_scores,
    fit_menu,
    lrt,
    lrt_shares,
    score_statistics,
    signatures,
)
from lib.gap.diagnosis import Diagnosis, diagnose, localise
from lib.gap.evidence import Evidence, menu_evidence
from lib.gap.fitting import INTERVAL_LEVEL, Fit, bounds, fit, fit_nested, null_magnitude, profile_interval
from lib.gap.likelihood import Params, forward, loglik, loglik_and_grad, predict, speed_posterior
from lib.gap.locate import breakdown, parameter_edges, where_it_lies
from lib.gap.posterior import CREDIBLE_LEVEL, ModelPosterior, model_posterior, prior_shares
from lib.gap.power import design_power
from lib.gap.reference import importance_log_z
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
    "bootstrap_null",
    "bounds",
    "breakdown",
    "campaign",
    "critical_value",
    "cross_validate",
    "cross_validate_menu",
    "decide",
    "design_from_table",
    "design_power",
    "diagnose",
    "effects",
    "efficient_scores",
    "external",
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
    "misspecified",
    "model_posterior",
    "null_magnitude",
    "parameter_edges",
    "partial",
    "predict",
    "prior_shares",
    "profile_interval",
    "score_statistics",
    "settle",
    "share_removed",
    "signatures",
    "speed_posterior",
    "synth",
    "where_it_lies",
    "yardstick",
]
