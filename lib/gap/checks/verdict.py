"""The verdict on misfit and cause, and the point answer's decision rule.

The baseline's misfit is tested apart from naming an effect (:func:`lib.gap.inference.null_tables.
model_misfit`); the verdict says which of four holds (:data:`MISFIT_VERDICTS`), and the point
answer is a rule on the posterior gated by the detection's test (:func:`decide`).
"""

from __future__ import annotations

from lib.gap.inference.null_tables import ALPHA
from lib.gap.inference.posterior import pick

__all__ = ["MISFIT_VERDICTS", "VERDICT_WORDS", "decide", "verdict"]


MISFIT_VERDICTS = {
    "fits": "the baseline fits: its misfit is not rejected and no effect is detected",
    "explained": "an effect is detected and its own fit is not rejected: the named effect explains the data",
    "unexplained": "the baseline does not fit, and no menu effect explains it",
    "undecided": (
        "not enough data to tell: an effect is detected, but neither the baseline's misfit nor the "
        "effect's own fit says it is needed"
    ),
}
"""The four verdicts on misfit and cause."""

VERDICT_WORDS = {
    "fits": "the baseline fits them",
    "explained": "an effect is detected and its own fit is not rejected: the named effect explains them",
    "unexplained": "the baseline does not fit them, and no menu effect explains it",
    "undecided": (
        "not enough data to tell (an effect is detected, yet its own fit is rejected or not measured)"
    ),
}
"""The verdicts as the summary says them of the table's accidents."""


def verdict(misfit_rejected, effect, effect_misfit_rejected):
    """Which of :data:`MISFIT_VERDICTS` holds (``effect_misfit_rejected`` None: not measured).

    The rule: an effect detected by the targeted test (the detection's Monte Carlo test on the
    menu's summed Bayes factors) whose own fit is not rejected is ``explained``, whether or not the
    omnibus misfit test rejected the baseline: the targeted test is the more powerful of the two, so
    a real effect is usually detected before the baseline's misfit shows. An effect whose own fit is
    rejected explains nothing: ``unexplained`` where the baseline's misfit is rejected too, else
    ``undecided``. With nothing named: ``fits`` or ``unexplained`` by the baseline's misfit.
    """
    if effect == "none":
        return "unexplained" if misfit_rejected else "fits"
    if effect_misfit_rejected is False:
        return "explained"
    return "unexplained" if misfit_rejected else "undecided"


def decide(posterior, p_value, alpha=ALPHA):
    """The point answer: the most probable effect, when the detection fires and it beats ``none``.

    The rule on the posterior: the test on the summed Bayes factors holds the
    family-wise false-alarm rate at ``alpha`` whatever the prior of ``none``;
    then the effect named is the one the posterior puts first among the menu,
    provided it is also more probable than the baseline under the stated prior.
    """
    if not p_value <= alpha:
        return "none"
    return pick(posterior.probabilities)
