"""The diagnosis under a wrong model: misfit and verdict, anomalous accidents, the robust likelihood,
partial effects, a measured friction, the crash-test check, what would settle it, the campaign
under wrong nuisance models."""

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lib import gap
from lib.data import DataError, load_restitution_tests
from lib.gap import _kernels as K
from lib.gap import external, misspecified, partial, settle
from lib.gap.anomalies import own_restitution, reconcile, restitution_for_ratio, split_ratio
from lib.gap.detect import MISFIT_VERDICTS, verdict
from lib.gap.evidence import effect_evidence
from lib.gap.likelihood import Outliers, loglik, loglik_and_grad
from lib.gap.synth import MISSPECIFIED_EDGES, check_misspecification, generate
from lib.units import G, mps_to_kmh
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def null_design(accidents, vehicles):
    return gap.design_from_table(generate(accidents, vehicles, "none", seed=11)[0], vehicles)


# --- verdict -----------------------------------------------------------------------------------


def test_the_four_verdicts():
    assert verdict(False, "none", None) == "fits"
    assert verdict(False, "struck_rolling", None) == "undecided"
    assert verdict(True, "none", None) == "unexplained"
    assert verdict(True, "struck_rolling", True) == "unexplained"  # the effect's own fit rejected too
    assert verdict(True, "struck_rolling", False) == "explained"
    assert set(MISFIT_VERDICTS) == {"fits", "explained", "unexplained", "undecided"}


# --- the split of the impact, in line -----------------------------------------------------------


@given(
    e=st.floats(0.0, 1.0),
    m1=st.floats(600.0, 3000.0),
    m2=st.floats(600.0, 3000.0),
)
def test_split_ratio_is_momentum_and_restitution(e, m1, m2):
    # Struck car at rest, one friction for both cars: sqrt(d1 / d2) = v1' / v2'.
    v = 10.0
    v1 = (m1 - e * m2) / (m1 + m2) * v
    v2 = m1 * (1 + e) / (m1 + m2) * v
    assert m1 * v1 + m2 * v2 == pytest.approx(m1 * v, rel=1e-12)  # momentum
    assert v2 - v1 == pytest.approx(e * v, abs=1e-12)  # restitution
    assert split_ratio(e, m1, m2) == pytest.approx(v1 / v2, rel=1e-12, abs=1e-12)
    assert restitution_for_ratio(split_ratio(e, m1, m2), m1, m2) == pytest.approx(e, abs=1e-9)


def test_a_striking_car_recorded_at_rest_needs_the_mass_ratio():
    # Case 2 of Table 1: the striking wagon recorded at 0 m, the struck sedan 5.5 m.
    m1, m2 = 1400.0, 1250.0
    low, high = own_restitution(0.0, 5.5, m1, m2, 0.1)
    assert math.isinf(high) and 0.9 < low < m1 / m2
    base = gap.Params(**{**gap.START, "e0": 0.1})
    lines = reconcile(2, 0.0, 5.5, m1, m2, base, 0.24, 0.1)
    assert any(f"{m1 / m2:.2f} if it stopped exactly" in line for line in lines)
    assert any("kg" in line for line in lines)  # the struck car's mass that would reconcile it


def test_predictive_checks_are_p_values_and_a_null_table_has_few_anomalies(null_design):
    base = gap.fit(null_design)
    items = gap.anomalies.anomalies(null_design, base, seed=0, draws=200)
    p = np.array([a.p_value for a in items])
    assert p.shape == (null_design.n,) and np.all((p > 0) & (p <= 1))
    assert sum(a.anomalous for a in items) <= 1  # 18 accidents at p < 0.01
    assert all(a.reconciled_by == () for a in items if not a.anomalous)


def test_the_checks_reuse_the_cross_validation_refits(null_design):
    # The left-out checks take the baseline refitted without each accident from cross-validation
    # (same training set, same start): the p-values equal a fresh refit's exactly.
    base = gap.fit(null_design)
    cv = gap.cross_validate(null_design, base)
    fresh = gap.anomalies.leave_one_out_p_values(null_design, base, seed=3, draws=200)
    reused = gap.anomalies.leave_one_out_p_values(
        null_design, base, seed=3, draws=200, fold_params=cv.fold_params
    )
    assert len(cv.fold_params) == null_design.n and np.array_equal(fresh, reused)


# --- the robust likelihood ----------------------------------------------------------------------


@given(
    values=st.lists(st.floats(-60.0, 5.0), min_size=1, max_size=20),
    share=st.floats(0.001, 0.5),
)
def test_outliers_combine_is_a_mixture(values, share):
    out = Outliers(share=share)
    total, _, inlier = out.combine(np.array(values))
    values = np.array(values)
    assert np.all(total >= np.log1p(-share) + values - 1e-12)  # never below the model's share
    assert np.all(total >= np.log(share) + out.log_density - 1e-12)  # nor below the outliers'
    assert np.all((inlier >= 0) & (inlier <= 1))
    assert np.all(np.diff(inlier[np.argsort(values)]) >= -1e-12)  # a better fit is more likely inlier


def test_outliers_gradient_is_weighted_by_the_inlier_probability(null_design):
    p = gap.fit(null_design).params
    values, grads = loglik_and_grad(p, null_design)
    _, grad, inlier = Outliers().combine(values, grads)
    np.testing.assert_allclose(grad, (inlier[:, None] * grads).sum(axis=0))


def test_contaminate_redraws_about_its_share_on_the_recording_step(null_design):
    out = Outliers(share=0.5)
    a = out.contaminate(null_design, np.random.default_rng(1))
    b = out.contaminate(null_design, np.random.default_rng(1))
    np.testing.assert_array_equal(a.d1, b.d1)  # reproducible by seed
    changed = (a.d1 != null_design.d1) | (a.d2 != null_design.d2)
    assert 2 <= changed.sum() <= 16
    assert np.allclose(np.round(a.d1 / 0.1) * 0.1, a.d1) and a.d1.max() <= out.range_m
    assert Outliers(share=1e-12).contaminate(null_design, np.random.default_rng(1)) is null_design


# --- a measured friction (a test skid) ------------------------------------------------------------


def test_a_vague_friction_measurement_adds_only_its_constant(null_design):
    p = gap.fit(null_design).params
    sd = 1e4
    vague = null_design.with_friction(np.full(null_design.n, 0.2), sd)
    # A log-normal with an sd of 1e4 is flat over any friction: -log(sd sqrt(2 pi)) per accident (to the
    # quadrature's accuracy: with a measurement each speed node has its own centre).
    np.testing.assert_allclose(
        loglik(p, vague) - loglik(p, null_design), -math.log(sd) - 0.5 * math.log(2 * math.pi), atol=2e-3
    )
    assert vague.take([0, 3]).mu_measured.tolist() == [0.2, 0.2]
    assert null_design.take([0]).mu_measured is None


def test_a_friction_measurement_gradient_agrees_with_finite_differences(accidents, vehicles):
    table, _, latents = generate(accidents, vehicles, "none", seed=4)
    d = gap.design_from_table(table, vehicles).with_friction(latents["mu"].to_numpy(), 0.1)
    p = replace(gap.fit(d).params, sigma_d=0.2, tau=0.3)
    grad = loglik_and_grad(p, d)[1].sum(axis=0)
    h = 1e-6
    for k, name in enumerate(gap.BASE):
        up = replace(p, **{name: getattr(p, name) + h})
        down = replace(p, **{name: getattr(p, name) - h})
        numeric = (loglik(up, d).sum() - loglik(down, d).sum()) / (2 * h)
        # The nodes follow the ridge and move with the parameters; the gradient holds them fixed (the
        # quadrature itself is checked against a fine reference above): agreement to 0.5 %.
        assert grad[k] == pytest.approx(numeric, rel=5e-3, abs=0.05), name


def _fine_loglik(p, design, i, nv=101, nt=2000):
    """One accident's likelihood by trapezoids over fine grids in speed and in log z (a reference)."""
    t = np.linspace(math.log(1e-4), math.log(400.0), nt)
    th, row = p.kernel_vector(), design.rows()[i]
    median = p.mu_snowy if design.surface[i] == 1 else p.mu_icy
    speeds = np.linspace(design.speed_lo[i], design.speed_hi[i], nv)
    num, den = [], []
    for v in speeds:
        num.append(np.trapezoid(np.exp([K.log_integrand(p.code, th, row, v, x)[0] for x in t]), t))
        mu_c = K.point(p.code, th, row, v, 0.0)[0]
        den.append(K.collision_probability(mu_c, math.log(median), p.tau))
    return math.log(np.trapezoid(num, speeds)) - math.log(np.trapezoid(den, speeds))


def test_a_measured_friction_likelihood_matches_a_fine_reference(accidents, vehicles):
    # A measured friction makes the likelihood sharp across the speed step (16 speed nodes then).
    table, _, latents = generate(accidents, vehicles, "none", seed=4)
    mu = latents["mu"].to_numpy() * np.exp(0.1 * np.random.default_rng(0).standard_normal(len(table)))
    d = gap.design_from_table(table, vehicles).with_friction(mu, 0.1)
    p = gap.Params(0.15, 0.24, 0.25, 0.15, 0.12, "none", 0.0)
    ours = loglik(p, d)
    for i in (1, 3, 13):
        assert ours[i] == pytest.approx(_fine_loglik(p, d, i), abs=0.03)


def test_a_measured_friction_must_be_positive(null_design):
    with pytest.raises(ValueError, match="positive"):
        null_design.with_friction(np.full(null_design.n, -0.1))
    with pytest.raises(ValueError, match="positive"):
        null_design.with_friction(np.full(null_design.n, 0.2), 0.0)


# --- partial effects ------------------------------------------------------------------------------


def test_a_partial_effect_in_every_accident_is_the_effect(accidents, vehicles):
    d = gap.design_from_table(
        generate(accidents, vehicles, "struck_rolling", magnitude=0.7, seed=3)[0], vehicles
    )
    base = gap.fit(d)
    part = partial.partial_effect(d, base, "struck_rolling", fractions=(0.0, 0.5, 1.0))
    full = effect_evidence(d, "struck_rolling", base.params)
    assert part.log_bf_full == pytest.approx(full.log_bf, abs=1e-9)
    assert 0.0 <= part.fraction_mean <= 1.0
    assert all(0.0 <= v <= 1.0 for v in part.acted.values()) and set(part.acted) == set(d.case.tolist())


# --- the crash-test check ---------------------------------------------------------------------------


def test_implied_velocity_change_is_the_struck_cars_slide(null_design):
    p = gap.fit(null_design).params
    implied = external.implied_restitution(null_design, p)
    median = np.where(null_design.surface == 1, p.mu_snowy, p.mu_icy)
    np.testing.assert_allclose(implied["delta_v_kmh"], mps_to_kmh(np.sqrt(2 * G * median * null_design.d2)))
    assert (implied["delta_v_lo_kmh"] <= implied["delta_v_kmh"]).all()
    assert (implied["delta_v_kmh"] <= implied["delta_v_hi_kmh"]).all()


def test_the_law_in_the_crash_tests_terms_and_its_consistency():
    law = gap.Params(**{**gap.START, "e0": 0.5}, effect="restitution_speed", magnitude=0.25)
    dv, e = external.law_curve(law, 0.5, np.array([1e-9, 20.0]))
    assert e[0] == pytest.approx(0.5) and dv[1] == pytest.approx((1 + e[1]) * 0.5 * 20.0)
    bands = pd.DataFrame(
        {
            "test": [1, 2],
            "struck_delta_v_lo_kmh": [3.2, 3.2],
            "struck_delta_v_hi_kmh": [8.0, 8.0],
            "e_lo": [0.1, 0.6],
            "e_hi": [0.5, 0.9],
            "configuration": ["", ""],
            "source": ["a", "b"],
        }
    )
    none = pd.DataFrame(
        {
            "case": [1],
            "delta_v_kmh": [5.0],
            "delta_v_lo_kmh": [4.0],
            "delta_v_hi_kmh": [6.0],
            "e_lo": [0.1],
            "e_hi": [0.3],
        }
    )
    check = external.consistency(bands, none, law)
    assert check["law_within"].tolist() == [True, False]
    assert check["accidents_agreeing"].tolist() == [[1], []]


def test_the_published_crash_tests_load_and_bad_rows_are_refused(tmp_path):
    tests = load_restitution_tests()
    assert len(tests) >= 1 and tests["source"].str.len().min() > 0
    header = "test,struck_delta_v_lo_kmh,struck_delta_v_hi_kmh,e_lo,e_hi,configuration,source\n"
    cases = {
        "1,8,3,0.2,0.4,x,src\n": "row 2 \\(test 1\\), column 'struck_delta_v_lo_kmh': above",
        "1,3,8,0.2,1.4,x,src\n": "row 2 \\(test 1\\), column 'e_hi': 1.4 above 1",
        "1,3,8,0.2,0.4,x,\n": "row 2 \\(test 1\\), column 'source': empty",
        "1,3,8,0.2,abc,x,src\n": "row 2, column 'e_hi': 'abc' is not a number",
    }
    for row, message in cases.items():
        path = tmp_path / "tests.csv"
        path.write_text(header + row)
        with pytest.raises(DataError, match=message):
            load_restitution_tests(path)
    path.write_text(
        "test,struck_delta_v_lo_kmh,struck_delta_v_hi_kmh,e_lo,e_hi,configuration\n1,3,8,0.2,0.4,x\n"
    )
    with pytest.raises(DataError, match="missing required column.*'source'"):
        load_restitution_tests(path)


# --- what would settle it ----------------------------------------------------------------------------


def test_settle_scores_each_measurement_on_the_same_tables(accidents, vehicles):
    truth = settle.truth_of(gap.fit(gap.design_from_table(accidents, vehicles)).params)
    table = settle.settle(accidents, vehicles, {"none": truth}, n_tables=2, seed=1)
    assert list(table["measurement"]) == list(settle.MEASUREMENTS)
    recorded = table.set_index("measurement").loc["as recorded"]
    assert recorded["gain"] == 0.0  # paired against itself
    assert ((table["posterior_truth"] >= 0) & (table["posterior_truth"] <= 1)).all()
    again = settle.settle(accidents, vehicles, {"none": truth}, n_tables=2, seed=1, n_jobs=2)
    pd.testing.assert_frame_equal(table, again)  # the workers do not change the result


# --- the campaign under wrong nuisance models ----------------------------------------------------------


def test_misspecified_plan_draws_each_model_and_the_edges_beyond_the_ranges():
    specs = misspecified.plan_misspecified(n_null=3, n_menu=2, seed=0)
    assert len(specs) == 5 * len(misspecified.MODELS_TRIED)
    by_model = {m: [s for s in specs if s.truth.misspecify == m] for m in misspecified.MODELS_TRIED}
    assert all(sum(s.effect == "none" for s in v) == 3 for v in by_model.values())
    for s in by_model["edges"]:
        for name, (low, high) in MISSPECIFIED_EDGES.items():
            assert low <= getattr(s.truth, name) <= high
    assert len({s.seed for s in specs}) == len(specs)


def test_misspecified_summary_counts_alarms_and_the_ones_flagged():
    rows = []
    for k in range(4):  # four null runs: one false alarm, flagged by the misfit alarm
        rows.append(
            {
                "misspecify": "t_errors",
                "true_effect": "none",
                "diagnosed": "struck_rolling" if k == 0 else "none",
                "misfit_rejected": k == 0,
                "truth_in_set": k != 0,
                "robust_diagnosed": "none",
                "robust_truth_in_set": True,
            }
        )
    rows.append(
        {
            "misspecify": "t_errors",
            "true_effect": "lockup_delay",
            "diagnosed": "lockup_delay",
            "misfit_rejected": False,
            "truth_in_set": True,
            "robust_diagnosed": "none",
            "robust_truth_in_set": False,
        }
    )
    table = misspecified.summarize_misspecified(pd.DataFrame(rows)).iloc[0]
    assert table["false_alarms"] == 0.25 and table["false_alarms_k"] == 1 and table["alarms_flagged"] == 1
    assert table["target_met"]  # above 10 %, but every false alarm was flagged
    assert table["misfit_alarm"] == pytest.approx(0.2) and table["coverage"] == pytest.approx(0.8)
    assert table["robust_false_alarms"] == 0.0 and table["right"] == 1.0
    assert table["false_alarms_lo"] < 0.25 < table["false_alarms_hi"]


def test_an_unknown_misspecification_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown misspecification 'bogus'.*patches"):
        check_misspecification("bogus")
    proc = run_cli("synth", "--effect", "none", "--misspecify", "bogus", "--out", str(tmp_path / "t.csv"))
    assert proc.returncode == 2 and "invalid choice: 'bogus'" in proc.stderr
    assert not (tmp_path / "t.csv").exists()


@pytest.mark.parametrize("name", ["patches", "t_errors", "under_reported", "masses", "edges"])
def test_each_misspecification_generates_a_valid_table(accidents, vehicles, name, tmp_path):
    table, truth, latents = generate(accidents, vehicles, "none", seed=2, misspecify=name)
    assert truth.misspecify == name and len(table) == len(accidents) == len(latents)
    assert (table["striking_post_impact_m"] >= 0).all() and (table["struck_post_impact_m"] >= 0).all()
    gap.design_from_table(table, vehicles)  # the diagnosis accepts it


def test_under_reported_speeds_lie_mostly_above_the_report(accidents, vehicles):
    table, _, latents = generate(accidents, vehicles, "none", n=180, seed=3, misspecify="under_reported")
    above = latents["true_speed_kmh"].to_numpy() > table["striking_speed_kmh"].to_numpy()
    # 70 % rounded down (true speed in the step above), the rest to the nearest step (half above).
    assert 0.75 <= above.mean() <= 0.95
