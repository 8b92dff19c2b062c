"""The verdict on misfit and cause, and the point answer's rule (lib.gap.checks.verdict)."""

from lib import gap
from lib.gap.checks.verdict import MISFIT_VERDICTS, VERDICT_WORDS, decide, verdict
from lib.gap.inference.posterior import ModelPosterior, indistinguishable, prior_shares


def test_the_four_verdicts():
    assert verdict(False, "none", None) == "fits"
    assert verdict(False, "struck_rolling", None) == "undecided"
    assert verdict(True, "none", None) == "unexplained"
    assert verdict(True, "struck_rolling", True) == "unexplained"  # the effect's own fit rejected too
    assert verdict(True, "struck_rolling", False) == "explained"
    # The targeted test detected it and its own fit stands: explained, even with the omnibus misfit
    # test not rejecting the baseline (the usual pattern of a real effect: the targeted test is stronger).
    assert verdict(False, "struck_rolling", False) == "explained"
    assert verdict(False, "struck_rolling", True) == "undecided"
    assert set(MISFIT_VERDICTS) == {"fits", "explained", "unexplained", "undecided"}


def fake_posterior(probabilities):
    return ModelPosterior(probabilities, prior_shares(list(probabilities)[1:]), {})


# decide, with what the diagnosis names beside it (indistinguishable, localise).
def test_point_answer_rule():
    post = fake_posterior({"none": 0.2, "a": 0.5, "b": 0.3})
    assert gap.decide(post, p_value=0.2) == "none"  # not detected: nothing named
    assert gap.decide(post, p_value=0.05) == "a"  # detected (p <= 5 %): the most probable effect
    assert indistinguishable(post.probabilities, "a") == ("b",)  # within a Bayes factor of 3
    assert indistinguishable({"none": 0.05, "a": 0.9, "b": 0.05}, "a") == ()
    # Detected, but the baseline is still the most probable under the prior: nothing is named.
    assert gap.decide(fake_posterior({"none": 0.6, "a": 0.3, "b": 0.1}), p_value=0.01) == "none"
    assert gap.localise("lockup_delay", ("speed_bias",)) == ("pre_impact", "striking")
    assert gap.localise("lockup_delay", ("struck_rolling",)) == (None, None)


def test_decide_at_the_level_and_without_a_p_value():
    post = fake_posterior({"none": 0.2, "a": 0.5, "b": 0.3})
    assert decide(post, p_value=0.05) == "a"  # at the level: rejected (p <= alpha)
    assert decide(post, p_value=0.0501) == "none"
    assert decide(post, p_value=0.09, alpha=0.1) == "a"
    assert decide(post, p_value=float("nan")) == "none"  # no test: nothing named
    assert set(VERDICT_WORDS) == set(MISFIT_VERDICTS)
