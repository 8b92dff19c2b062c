"""Proper scores against the prior and the yardstick at equal false alarms (lib.gap.validation.skill)."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lib.gap import campaign, effects, scoring
from lib.gap.inference.posterior import (
    ModelPosterior,
    log_posterior_from_log_bf,
    posterior_from_log_bf,
    prior_shares,
)
from lib.gap.validation import skill

MENU = list(effects.MENU)
PRIOR_NONE = 0.4


def runs_with(truths, posteriors, log_posteriors=None):
    """Campaign rows holding only what the scores read: truths and posteriors over the models."""
    frame = pd.DataFrame({"true_effect": truths, "in_menu": True})
    for j, k in enumerate(campaign.MODELS):
        frame[f"posterior_{k}"] = [p[j] for p in posteriors]
        if log_posteriors is not None:
            frame[f"log_posterior_{k}"] = [lp[j] for lp in log_posteriors]
    frame.attrs["prior_none"] = PRIOR_NONE
    return frame


def prior_vector():
    shares = prior_shares(MENU, PRIOR_NONE)
    return np.array([shares[k] for k in campaign.MODELS])


def onehot(truth):
    return np.array([float(k == truth) for k in campaign.MODELS])


TRUTHS = ["none", "none", "struck_rolling", "restitution_speed", "lockup_delay", "none"]


def test_the_prior_returned_whatever_the_table_has_no_skill_though_it_is_calibrated():
    runs = runs_with(TRUTHS, [prior_vector()] * len(TRUTHS))
    out = skill.skill(runs)
    for name in ("log_skill", "brier_skill"):
        assert out[name]["overall"] == pytest.approx(0.0, abs=1e-12)
        assert out[name]["low"] == pytest.approx(0.0, abs=1e-12) and out[name]["runs"] == len(TRUTHS)
        for truth in set(TRUTHS):
            assert out[name]["per_truth"][truth]["value"] == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(out["log_skill"]["per_truth"]["speed_bias"]["value"])  # no run had that truth
    assert out["log_skill"]["prior_score"] == pytest.approx(
        np.mean([-math.log(prior_shares(MENU, PRIOR_NONE)[t]) for t in TRUTHS])
    )


def test_certain_and_right_scores_one_and_certain_and_wrong_scores_below_zero():
    right = [onehot(t) for t in TRUTHS]
    logs = [np.where(v > 0, 0.0, -800.0) for v in right]
    out = skill.skill(runs_with(TRUTHS, right, logs))
    assert out["log_skill"]["overall"] == 1.0 and out["brier_skill"]["overall"] == 1.0
    wrong = [onehot("speed_bias")] * len(TRUTHS)
    wrong_logs = [np.where(v > 0, 0.0, -800.0) for v in wrong]
    bad = skill.skill(runs_with(TRUTHS, wrong, wrong_logs))
    assert bad["brier_skill"]["overall"] < 0 and bad["brier_skill"]["high"] < 0
    # The log score reads the log posterior: a truth at probability exp(-800) scores 800 nats, not infinity.
    assert bad["log_skill"]["score"] == pytest.approx(800.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 1.0), st.integers(0, 2**16))
def test_brier_skill_of_the_prior_moved_toward_the_truth_is_closed_form(weight, seed):
    # q = w * truth + (1 - w) * prior gives Brier(q) = (1 - w)^2 Brier(prior) run by run.
    rng = np.random.default_rng(seed)
    truths = list(rng.choice(campaign.MODELS, 9))
    post = [weight * onehot(t) + (1 - weight) * prior_vector() for t in truths]
    out = skill.skill(runs_with(truths, post), seed=seed)
    assert out["brier_skill"]["overall"] == pytest.approx(1 - (1 - weight) ** 2, abs=1e-12)
    assert out["brier_skill"]["low"] <= out["brier_skill"]["overall"] + 1e-12
    assert out["brier_skill"]["high"] >= out["brier_skill"]["overall"] - 1e-12


def test_the_skills_and_their_intervals_are_the_same_for_the_same_seed():
    rng = np.random.default_rng(3)
    post = [p / p.sum() for p in rng.uniform(0.05, 1, (len(TRUTHS), len(campaign.MODELS)))]
    runs = runs_with(TRUTHS, post)
    assert skill.skill(runs, seed=5) == skill.skill(runs, seed=5)
    assert skill.skill(runs, seed=5)["log_skill"]["low"] != skill.skill(runs, seed=6)["log_skill"]["low"]


def test_log_probabilities_of_the_posterior_stay_finite_where_probabilities_underflow():
    prior = prior_shares(MENU, PRIOR_NONE)
    log_bf = {"none": 0.0, **{k: -2000.0 + i for i, k in enumerate(MENU)}}
    evidences = {k: SimpleNamespace(log_bf=v) for k, v in log_bf.items()}
    post = ModelPosterior(posterior_from_log_bf(log_bf, prior), prior, evidences)
    logs = post.log_probabilities
    assert post.probabilities["struck_rolling"] == 0.0 and np.isfinite(logs["struck_rolling"])
    # log prior + log BF - log(sum of prior x BF), the sum being the prior of none to round-off.
    expected = math.log(prior["struck_rolling"]) + log_bf["struck_rolling"] - math.log(prior["none"])
    assert logs["struck_rolling"] == pytest.approx(expected, rel=1e-14)
    moderate = {"none": 0.0, **{k: 0.7 * i - 1 for i, k in enumerate(MENU)}}
    probs = posterior_from_log_bf(moderate, prior)
    for k, v in log_posterior_from_log_bf(moderate, prior).items():
        assert math.exp(v) == pytest.approx(probs[k], rel=1e-13)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-50, 50) | st.just(-math.inf), min_size=1, max_size=30), st.integers(0, 40))
def test_the_equal_alarm_threshold_lets_exactly_that_many_through(stats, alarms):
    stats = np.array(stats)
    finite = np.isfinite(stats)
    if len(np.unique(stats[finite])) < finite.sum():
        return  # ties: no threshold can split them
    threshold = skill.equal_alarm_threshold(stats, alarms)
    assert int(np.sum(stats > threshold)) == min(alarms, int(finite.sum()))


def yardstick_runs():
    """Four null runs (the workbook alarms on one) and four struck_rolling runs with the semi-oracle's."""
    rows = [
        # true, diagnosed, oracle statistic, oracle pick
        ("none", "none", 1.0, "speed_bias"),
        ("none", "speed_bias", 2.0, "speed_bias"),
        ("none", "none", 9.0, "none"),  # pick is none: never an alarm, whatever its statistic
        ("none", "none", 3.0, "lockup_delay"),  # the semi-oracle's one alarm at the reset threshold (> 2.0)
        ("struck_rolling", "struck_rolling", 5.0, "struck_rolling"),
        ("struck_rolling", "struck_rolling", 2.5, "struck_rolling"),
        ("struck_rolling", "none", 1.5, "struck_rolling"),  # below the threshold: the semi-oracle says none
        ("struck_rolling", "struck_rolling", 4.0, "speed_bias"),
    ]
    frame = pd.DataFrame(rows, columns=["true_effect", "diagnosed", "oracle_statistic", "oracle_pick"])
    frame["noise_scale"] = 1.0
    return frame


def test_the_yardstick_alarms_as_often_as_the_workbook_on_the_same_null_tables():
    out = skill.equal_alarm_yardstick(yardstick_runs())
    assert out["false_alarm_rate"] == 0.25 and out["oracle_false_alarm_rate"] == 0.25
    assert out["threshold"] == 2.0 and out["null_runs"] == 4
    # Workbook right on 3 of 4, the semi-oracle on 2 (statistics 5.0 and 2.5 above 2.0).
    assert out["ratio"] == pytest.approx(1.5) and out["runs"] == 4
    assert out["per_effect"]["struck_rolling"]["ratio"] == pytest.approx(1.5)
    assert math.isnan(out["per_effect"]["speed_bias"]["ratio"])


def test_without_the_semi_oracles_pick_the_yardstick_says_nothing_rather_than_guess():
    out = skill.equal_alarm_yardstick(yardstick_runs().drop(columns="oracle_pick"))
    assert math.isnan(out["ratio"]) and out["runs"] == 0


def test_the_summary_carries_the_skills_and_the_priors_own_calibration_error():
    from tests.gap.validation.test_scoring import made_runs

    frame = made_runs()
    summary = scoring.summarize(frame)
    in_menu = frame[frame["in_menu"]]
    assert summary["metrics"]["prior_none"] == pytest.approx((in_menu["true_effect"] == "none").mean())
    assert 0.0 <= summary["metrics"]["expected_calibration_error_prior"] <= 1.0
    assert summary["log_skill"]["runs"] == len(in_menu) and summary["brier_skill"]["runs"] == len(in_menu)
    assert math.isnan(summary["yardstick"]["ratio"])  # hand-made runs carry no oracle_pick


def test_a_skill_target_asks_for_more_than_the_prior_not_as_much():
    from lib.targets import TARGETS

    for key in ("log_skill", "brier_skill"):
        assert TARGETS[key].reached(0.0) is False and TARGETS[key].reached(0.01) is True
        assert TARGETS[key].text == "> 0.00"
