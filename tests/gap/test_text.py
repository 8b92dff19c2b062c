"""The answer in words (lib.gap.text, lib.gap.closing): every number from the run, every case that
meets a rule listed, on hand-made diagnoses (tests.gap.test_result builds them)."""

import dataclasses
import re

import numpy as np
import pandas as pd
import pytest

from lib.gap import closing, text
from lib.gap.checks.anomalies import Anomaly
from lib.gap.error_models import ERROR_MODEL_WORDS
from lib.gap.inference.fitting import Fit
from lib.gap.inference.null_tables import NullBank, Track
from lib.gap.model.likelihood import Params
from lib.gap.result import Calibration, Diagnosis
from lib.ranges import PLAUSIBLE, START
from tests.gap.test_answer import hand_made
from tests.gap.test_result import diagnosis


@pytest.fixture(autouse=True)
def _hand_made_space(monkeypatch):
    """The hand-made stages have no design to compute the model space on: a stated one stands in."""
    monkeypatch.setattr(Diagnosis, "space", property(lambda self: hand_made()))


def test_the_one_answer_comes_first_with_its_error_models_and_each_alone():
    d = made()
    first = text.found_sentences(d)[0]
    answer = hand_made().answer()
    full = text.answer_sentence(hand_made())
    assert full.startswith(
        "The one answer, over every effect, its scope and 2 error models: struck_rolling (in a share of "
        f"the accidents), probability {answer['probability']:.3f}"
    )
    for e, a in answer["by_error_model"].items():
        assert f"with {ERROR_MODEL_WORDS[e]} alone, {text.scoped(a['effect'], a['scope'])}" in full
    assert first == (
        "The one answer: struck_rolling (in a share of the accidents), probability "
        f"{answer['probability']:.3f}, with Gaussian errors "
        f"({answer['error_model_probabilities']['gauss']:.3f}) over 2 error models."
    )
    full = text.answer_sentence(hand_made())
    assert closing.found_markdown(d).startswith(f"* **The one answer.** {full}")
    tiny = text.answer_sentence(hand_made(gauss_shift=-20.0))
    assert "Gaussian errors < 0.001" in tiny


def with_checks(d, **changes):
    return dataclasses.replace(d, checks=dataclasses.replace(d.checks, **changes))


def made(verdict="unexplained", misfit_p=0.025, effect_misfit_p=0.04, rests_on=(2,), anomalies=()):
    d = diagnosis(anomalies=anomalies, rests_on=rests_on)
    d.detection.design.surface = np.array([0, 0, 1])
    return with_checks(d, verdict=verdict, misfit_p=misfit_p, effect_misfit_p=effect_misfit_p)


@pytest.mark.parametrize(
    ("verdict", "words"),
    [
        ("unexplained", "does not repair it"),
        ("explained", "explains the 3 accidents"),
        ("fits", "no unmodelled effect is needed"),
        ("undecided", "cannot tell"),
    ],
)
def test_the_primary_answer_states_its_verdict_with_the_runs_numbers(verdict, words):
    d = made(verdict=verdict, misfit_p=0.037)
    first = text.found_sentences(d)[1]
    assert words in first
    assert "0.037" in re.findall(r"p = (\d\.\d{3})", first)
    assert first.endswith("the detection rests on case 2.")
    changed = made(verdict=verdict, misfit_p=0.012)
    assert "0.012" in text.found_sentences(changed)[1] and "0.037" not in text.found_sentences(changed)[1]


def test_every_case_the_detection_rests_on_and_every_left_out_set_is_named():
    d = made(rests_on=(2, 8, 13))
    assert "rests on cases 2, 8 and 13." in text.found_sentences(d)[1]
    other = dataclasses.replace(d, naming=dataclasses.replace(d.naming, effect="none"))
    without = {(2,): other, (8,): d, (2, 8): other}
    line = text.found_sentences(d, without=without)[2]
    assert line.startswith("Sensitivity check, without case 2, nothing is named")
    assert "without case 8, struck_rolling is named" in line and "without cases 2 and 8, nothing" in line


def test_a_magnitude_at_its_ranges_edge_is_said_with_the_range():
    d = made()
    assert not any(s.startswith("At a range") for s in text.found_sentences(d))  # 0.4-0.8 inside 0-1
    spec_range = text.effects.get("struck_rolling").realistic
    top = dict(d.naming.magnitude, high=spec_range[1], value=0.95 * spec_range[1])
    at_top = dataclasses.replace(d, naming=dataclasses.replace(d.naming, magnitude=top))
    edge = [s for s in text.found_sentences(at_top) if s.startswith("At a range")]
    assert len(edge) == 1 and f"at the top of its range of {spec_range[0]:g} to {spec_range[1]:g}" in edge[0]


def test_a_baseline_parameter_at_its_cap_is_said_with_where_it_goes_unbounded():
    table = pd.DataFrame(
        [
            {"parameter": "sigma_d", "value": 0.30, "plausible_low": 0.05, "plausible_high": 0.30}
            | {"at_edge": "upper", "unbounded_value": 0.87, "beyond_plausible": "above"},
            {"parameter": "tau", "value": 0.38, "plausible_low": 0.05, "plausible_high": 0.50}
            | {"at_edge": "", "unbounded_value": 0.42, "beyond_plausible": ""},
        ]
    )
    d = with_checks(made(), parameters=table)
    phrases = text.range_edges(d)
    assert phrases == [
        "in the baseline's fit, the distance noise sigma_d = 0.30 m at the top of 0.05 to 0.3 m "
        "(0.87 with its physical bounds)"
    ]
    # The effect's own fit at the edge of e0 is said too, unless only the compact phrases are asked.
    at_e0 = Params(**{**START, "e0": PLAUSIBLE["e0"][1]}, effect="struck_rolling", magnitude=0.6)
    d.detection.fits["struck_rolling"] = Fit(at_e0, -40.0, True, 10)
    full = text.range_edges(d)
    assert any(
        "in the fit with struck_rolling, the restitution e0 = 0.50 at the top of 0 to 0.5" in p for p in full
    )
    assert len(text.range_edges(d, compact=True)) == 1


def test_the_misfit_margin_counts_null_standard_deviations_and_the_largest_null():
    null = np.arange(19.0)
    tracks = {"detection": Track(3.0, np.zeros(19), 19), "misfit": Track(30.0, null, 19)}
    d = dataclasses.replace(
        made(),
        calibration=Calibration(NullBank(tracks, [], None, 19), {"detection": 3.0, "misfit": 30.0}, 19),
    )
    margin = text.misfit_margin(d)
    assert margin["margin_sd"] == pytest.approx((30.0 - 9.0) / null.std(ddof=1))
    assert margin["null_max"] == 18.0 and margin["n_null"] == 19
    assert "beyond all 19 null tables (largest 18.0 nats against its 30.0" in closing.found_markdown(d)


def test_the_closing_section_lists_every_anomalous_accident_and_says_a_flat_mixture_is_flat():
    odd = [Anomaly(c, 0.001, True, (1.1, 1.3), True, (f"fix {c}",)) for c in (5, 6, 9)]
    fine = Anomaly(7, 0.4, False, (0.1, 0.3), True, ())
    d = made(anomalies=[*odd, fine])
    flat = dataclasses.make_dataclass(
        "P", ["log_bf", "log_bf_full", "fraction_mean", "fraction_interval", "acted"]
    )
    partials = {
        "lockup_delay": flat(0.04, 0.06, 0.5, (0.0, 1.0), {1: 0.51, 2: 0.51}),
        "struck_rolling": flat(12.0, -0.7, 0.3, (0.2, 0.4), {1: 0.1, 2: 0.99, 3: 0.7}),
    }
    md = closing.found_markdown(d, partials=partials)
    assert "3 of 3." in md and all(f"Case {c} (p = 0.001" in md and f"fix {c}" in md for c in (5, 6, 9))
    assert "Case 7" not in md
    assert "lockup_delay:** log Bayes factor 0.04" in md and "the data cannot tell it from the baseline" in md
    assert "acting in case 2 (0.99), case 3 (0.70)." in md and "case 1 (0.10)" not in md
    settled = pd.DataFrame(
        [
            ("a", "as recorded", 0.2, 0.0, 0.0, 0.0, 8),
            ("a", "friction measured", 0.3, 0.1, 0.05, 0.13, 8),
            ("a", "speeds recorded", 0.21, 0.01, -0.02, 0.03, 8),
        ],
        columns=["truth", "measurement", "posterior_truth", "gain", "gain_lo", "gain_hi", "n_tables"],
    )
    md = closing.found_markdown(d, settled=settled)
    assert (
        "simulated from a (8 tables), friction measured raises the posterior of the truth from 0.200 to 0.300"
        in md
    )


def test_the_sensitivity_sentence_names_every_change_that_moves_the_answer_and_the_weakest_that_keeps_it():
    table = pd.DataFrame(
        [
            ("none (as computed)", "a", "all", 0.99),
            ("prior of none 0.9", "none", "all", 0.6),
            ("without case 3", "a", "all", 0.4),
            ("without case 5", "a", "share", 0.5),
            ("without case 7", "a", "all", 0.8),
        ],
        columns=["change", "effect", "scope", "probability"],
    )
    words = closing.sensitivity_words(table, [5])
    assert words.startswith(
        "The answer by Laplace's evidences, a (0.990), changes under prior of none 0.9 (to none, 0.600); "
    )
    assert (
        "without case 5 (to a (in a share of the accidents), 0.500); it stays under the other 2, its "
        "probability falling at most to 0.400" in words
    )
    assert words.endswith("(without case 3); the accidents whose removal changes it: 5.")
    steady = closing.sensitivity_words(table[table["scope"] == "all"].iloc[[0, 2, 3]], [])
    assert "stays under all 2 changes" in steady and steady.endswith(
        "no single accident's removal changes it."
    )
