"""How the headline answer moves (lib.gap.checks.sensitivity), on hand-made posteriors."""

import numpy as np
import pytest

from lib.gap.checks.sensitivity import answer_sensitivity, decisive_cases, headline
from tests.gap.test_result import diagnosis


def test_the_headline_is_the_most_probable_model_with_its_probability():
    assert headline({"none": 0.2, "a": 0.5, "b": 0.3}) == ("a", 0.5)


def test_decisive_cases_are_the_ones_whose_removal_changes_the_answer():
    folds = [{"none": 0.1, "a": 0.9}, {"none": 0.6, "a": 0.4}, {"none": 0.2, "a": 0.3, "b": 0.5}]
    assert decisive_cases(np.array([4, 7, 9]), folds, "a") == [7, 9]
    assert decisive_cases(np.array([4, 7, 9]), folds, "none") == [4, 9]


def test_a_high_prior_of_none_turns_a_modest_bayes_factor_into_none():
    # The hand-made posterior: struck_rolling 14 times the baseline's odds (posterior 0.7).
    d = diagnosis()
    table = answer_sensitivity(d, priors_none=(0.1, 0.9), outlier_shares=())
    assert table["change"].tolist() == ["none (as fitted)", "prior of none 0.1", "prior of none 0.9"]
    assert table["effect"].tolist() == ["struck_rolling", "struck_rolling", "none"]
    menu = len(d.probabilities) - 1
    prior_effect = 0.1 / menu  # at prior of none 0.9, each effect's share
    odds = {k: prior_effect * np.exp(d.posterior.log_bf[k]) for k in d.probabilities if k != "none"}
    assert table["probability"].iloc[2] == pytest.approx(0.9 / (0.9 + sum(odds.values())))
    assert (table["scope"] == "all").all()
