"""The sim-to-real diagnosis: its likelihood, its reduced model, and its decisions."""

import json

import numpy as np
import pytest
from conftest import run_cli

from lib import gap
from lib.data import DataError
from lib.gap import effects
from lib.gap.detect import stop_count
from lib.gap.posterior import ModelPosterior, indistinguishable, prior_shares
from lib.gap.synth import Truth, generate


def test_null_tables_are_consistent_with_the_baseline(accidents, vehicles):
    truth = Truth(mu_icy=0.15, mu_snowy=0.25, tau=0.2, e0=0.15, sigma_d=0.1)
    z = []
    for seed in range(3):
        table = generate(accidents, vehicles, "none", seed=seed, truth=truth)[0]
        d = gap.design_from_table(table, vehicles)
        f = gap.fit(d)
        assert f.params.mu_icy == pytest.approx(0.15, rel=0.35)
        assert f.params.e0 == pytest.approx(0.15, abs=0.06)
        assert f.params.sigma_d == pytest.approx(0.1, rel=0.5)
        pred = gap.cross_validate(d, f).predictions
        z += list(pred["d1_err"] / pred["d1_sd"]) + list(pred["d2_err"] / pred["d2_sd"])
    assert 0.6 < np.std(z) < 1.5  # out-of-sample residuals as wide as the model says


def fake_posterior(probabilities):
    return ModelPosterior(probabilities, prior_shares(list(probabilities)[1:]), {})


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


@pytest.fixture(scope="module")
def strong_rolling(accidents, vehicles):
    table = generate(accidents, vehicles, "struck_rolling", magnitude=0.7, seed=21)[0]
    return gap.diagnose(table, vehicles, n_boot=19, seed=1, power=False)


def test_diagnosis_names_a_strong_withheld_effect(strong_rolling):
    dg = strong_rolling
    assert dg.detected and dg.effect == "struck_rolling"
    assert (dg.phase, dg.vehicle) == ("post_impact", "struck")
    assert dg.magnitude["low"] <= 0.7 <= dg.magnitude["high"]
    assert dg.probabilities["struck_rolling"] > 0.9 and dg.credible_set()[0] == "struck_rolling"
    assert dg.gap_after_m < dg.gap_before_m and dg.gap_after_nested_m < dg.gap_before_m


def test_diagnosis_of_a_null_table_names_nothing(accidents, vehicles):
    table = generate(accidents, vehicles, "none", seed=11)[0]
    dg = gap.diagnose(table, vehicles, n_boot=19, seed=2, power=False)
    assert dg.effect == "none" and dg.magnitude is None and dg.gap_after_m == dg.gap_before_m
    assert "none" in dg.credible_set() and abs(sum(dg.probabilities.values()) - 1) < 1e-12


def test_bootstrap_identical_in_parallel_and_stops_when_settled(accidents, vehicles):
    d = gap.design_from_table(accidents, vehicles)
    base = gap.fit(d)
    observed = {"detection": 0.0, "misfit": -base.loglik}
    serial = gap.bootstrap_null(accidents, vehicles, base, observed, 19, seed=3, n_jobs=1, stop_early=False)
    parallel = gap.bootstrap_null(accidents, vehicles, base, observed, 19, seed=3, n_jobs=2, stop_early=False)
    np.testing.assert_array_equal(serial.statistics, parallel.statistics)
    assert serial.complete and serial.p_value() == pytest.approx((1 + serial.exceed) / 20)
    misfit = serial.tracks["misfit"]
    assert misfit.complete and misfit.p_value() == pytest.approx((1 + misfit.exceed) / 20)
    # Against a statistic every null table reaches, the draw stops at the first stop_count tables.
    low = gap.bootstrap_null(
        accidents, vehicles, base, {"detection": -1e9, "misfit": -1e9}, 19, seed=3, n_jobs=2
    )
    assert low.statistics.size == stop_count(19) == 1 and low.p_value() == 1.0
    np.testing.assert_array_equal(low.statistics, serial.statistics[:1])


def test_too_few_accidents_or_a_moving_struck_car(accidents, vehicles):
    with pytest.raises(DataError, match="at least 6"):
        gap.design_from_table(accidents.head(5), vehicles)
    moving = accidents.copy()
    moving.attrs = accidents.attrs
    moving.loc[3, "struck_speed_kmh"] = 10.0
    with pytest.raises(DataError, match="case 4.*struck_speed_kmh"):
        gap.design_from_table(moving, vehicles)


@pytest.mark.slow
def test_cli_diagnose_json(tmp_path, accidents, vehicles):
    table = generate(accidents, vehicles, "struck_rolling", magnitude=0.7, seed=21)[0]
    path = tmp_path / "t.csv"
    table.to_csv(path, index=False)
    proc = run_cli("diagnose", "--data", str(path), "--json", "--bootstrap", "19", "--seed", "1")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in (
        "effect",
        "phase",
        "vehicle",
        "gap_before_m",
        "gap_after_m",
        "magnitude",
        "indistinguishable_from",
        "ranking",
        "posterior",
        "credible_set",
        "credible_level",
        "phase_posterior",
        "upper_limits",
        "power",
        "gap_after_nested_m",
    ):
        assert key in out
    assert sum(out["posterior"].values()) == pytest.approx(1.0)
    assert set(out["posterior"]) == {"none", *effects.MENU} and out["credible_set"][0] in out["posterior"]
    assert sum(out["phase_posterior"].values()) == pytest.approx(1.0)
    for eid, p in out["power"].items():
        assert 0.0 <= p["at_top"] <= 1.0 and set(p) == {
            "at_top",
            "magnitude_50",
            "magnitude_90",
            "accidents_for_90",
        }
        assert effects.get(eid).realistic[0] <= out["upper_limits"][eid] <= effects.get(eid).realistic[1]
    assert out["effect"] in ("none", *effects.MENU)
    # The diagnosis under a wrong model (issue 12): the misfit apart from the cause, the verdict,
    # the accidents outside the model, and the same answer with an outlier component.
    assert set(out["misfit"]) >= {"p_value", "rejected"} and 0 < out["misfit"]["p_value"] <= 1
    assert out["misfit"]["rejected"] == (out["misfit"]["p_value"] <= 0.05)
    assert out["verdict"] in ("fits", "explained", "unexplained", "undecided")
    for anomaly in out["anomalous_cases"]:
        assert set(anomaly) >= {"case", "p_value", "reconciled_by"} and anomaly["case"] in set(table["case"])
        assert all(isinstance(text, str) and text for text in anomaly["reconciled_by"])
    assert out["robust"]["verdict"] in ("fits", "explained", "unexplained", "undecided")
    assert {"effect", "misfit", "verdict", "posterior"} <= set(out["robust"])
    assert set(out["robust"]["outlier_probability"]) == {str(c) for c in table["case"]}
    assert all(0.0 <= p <= 1.0 for p in out["robust"]["outlier_probability"].values())
    assert {"name", "value", "low", "high", "unit"} <= set(out["magnitude"])
    assert len(out["ranking"]) == len(effects.MENU)
    assert all({"effect", "gap_after_m", "score"} <= set(r) for r in out["ranking"])


def test_cli_refuses_a_bootstrap_that_cannot_reject():
    proc = run_cli("diagnose", "--bootstrap", "5")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("error: ") and "19 null tables" in proc.stderr


def test_critical_value_and_stop_count():
    null = np.arange(1.0, 40.0)  # 39 null statistics
    assert gap.critical_value(null) == 38.0  # at most one null statistic may reach the data's
    assert gap.critical_value(np.arange(1.0, 20.0)) == 19.0
    assert gap.critical_value(np.arange(1.0, 10.0)) == float("inf")  # 9 tables cannot reject at 5 %
    assert stop_count(39) == 2 and stop_count(19) == 1 and stop_count(9) == 0


def test_real_verdict_is_reported_with_what_it_rests_on(accidents, vehicles):
    # Table 1's verdict (notebook 07): restitution falling with speed, carried by case 2.
    dg = gap.diagnose(accidents, vehicles, n_boot=39, seed=0, power=False)
    assert dg.effect == "restitution_speed" and dg.credible_set() == ["restitution_speed"]
    assert 2 in dg.rests_on
    # The two noise floors are named apart: the baseline's, and the one with the named effect.
    summary = dg.summary()
    assert f"the baseline's own noise floor of {dg.baseline_floor_m:.2f} m" in summary
    assert f"noise floor with restitution_speed {dg.noise_floor_m:.2f} m" in summary
    assert round(dg.baseline_floor_m, 2) != round(dg.noise_floor_m, 2)
