"""The case study of one accident (lib.case): physics by its laws and limits, intervals, but-for,
sensitivity, coverage on synthetic accidents, and the command line's refusals."""

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.integrate import quad

from lib import case as study
from lib import data, inline
from lib.accident import O_DX1, O_DX2, scenario, simulate_accident, simulate_batch
from lib.case import skid
from lib.case.reconstruct import friction_from_speed, speed_from_friction
from lib.data import DataError
from lib.gap.synth import generate
from lib.traditional import traditional_method, traditional_table
from lib.units import G, kmh_to_mps
from lib.vehicle import vehicles_from_table

NONE = study.Uncertainty.none()
CONVENTIONS = [
    study.Conventions(),
    study.Conventions(braking_distance="marks"),
    study.Conventions(grade_pct=6.0),
    study.Conventions(grade_pct=-4.0),
    study.Conventions(buildup_s=0.3),
    study.Conventions(drag=True),
    study.Conventions("marks", -3.0, 0.2, True),
]


@pytest.fixture(scope="module")
def cars(vehicles):
    return vehicles_from_table(vehicles)


# --- the skid's closed forms --------------------------------------------------------------------


def test_skid_reduces_to_the_inline_closed_forms():
    v, d, mu = np.array([3.0, 8.0, 14.0]), np.array([2.0, 10.0, 30.0]), np.array([0.1, 0.2, 0.35])
    a0 = skid.base_deceleration(mu)
    np.testing.assert_allclose(skid.stop_distance(v, a0), inline.stop_distance(v, mu), rtol=1e-13)
    np.testing.assert_allclose(skid.end_speed(v, d, a0), inline.speed_after_skid(v, d, mu), rtol=1e-12)
    np.testing.assert_allclose(
        skid.start_speed(0.0, d, a0) ** 2, 2 * G * mu * d, rtol=1e-13
    )  # v'^2 = 2 g mu d of the TM


@given(
    st.floats(0.5, 30.0),
    st.floats(0.1, 40.0),
    st.floats(0.03, 0.9),
    st.floats(0.0, 0.01),
    st.floats(-0.1, 0.1),
)
@example(1.0, 1.0, 0.5, 5e-324, 0.0)  # a subnormal drag factor: its series, not log1p's underflow
def test_start_and_end_speed_are_inverse_and_stop_distance_integrates_the_deceleration(v, d, mu, k, grade):
    a0 = float(skid.base_deceleration(mu, grade))
    if a0 <= 0.05:
        return
    start = float(skid.start_speed(v, d, a0, k))
    assert float(skid.end_speed(start, d, a0, k)) == pytest.approx(v, rel=1e-9)
    exact, _ = quad(lambda u: u / (a0 + k * u * u), 0.0, v, epsabs=1e-13, epsrel=1e-12)
    assert float(skid.stop_distance(v, a0, k)) == pytest.approx(exact, rel=1e-9)
    assert float(skid.friction_of(a0, grade)) == pytest.approx(mu, rel=1e-12)


@given(st.floats(2.0, 30.0), st.floats(0.05, 0.8), st.floats(0.01, 1.0))
def test_buildup_matches_lockup_friction_and_its_ramp(v, mu, tb):
    a0 = G * mu
    if v - 0.5 * a0 * tb <= 0.1:
        return
    # The skid after lock-up that stops the car: lib.inline.lockup_friction's model.
    after = float(skid.stop_distance(skid.lock_speed(v, a0, tb), a0))
    assert float(inline.lockup_friction(v, after, tb)) == pytest.approx(mu, rel=1e-9)
    ramp, _ = quad(lambda t: v - a0 * t * t / (2 * tb), 0.0, tb)
    assert float(skid.buildup_distance(v, a0, tb)) == pytest.approx(ramp, rel=1e-10)


def test_a_car_that_stops_within_the_buildup_covers_the_ramps_distance():
    v, a0, tb = 1.0, 3.0, 1.0  # v(t) = 1 - 1.5 t^2 reaches 0 at t = sqrt(2/3) < tb
    t_stop = math.sqrt(2 / 3)
    expected, _ = quad(lambda t: v - a0 * t * t / (2 * tb), 0.0, t_stop)
    assert float(skid.total_stop_distance(v, a0, 0.0, tb)) == pytest.approx(expected, rel=1e-12)


# --- friction from speed: the TM closure, its conventions, and TARM ---------------------------------


def test_paper_conventions_give_the_traditional_method_on_table1(accidents, vehicles):
    m1, m2 = data.masses_kg(accidents, vehicles)
    s = {
        "speed_mps": kmh_to_mps(accidents["striking_speed_kmh"].to_numpy(float)),
        "braking_m": accidents["braking_distance_m"].to_numpy(float),
        "d1": accidents["striking_post_impact_m"].to_numpy(float),
        "d2": accidents["struck_post_impact_m"].to_numpy(float),
        "m1": m1,
        "m2": m2,
    }
    kin = friction_from_speed(s, study.Conventions(), s["braking_m"], 0.0, 0.0)
    tm = traditional_method(s["speed_mps"], s["braking_m"], s["d1"], s["d2"], m1, m2)
    np.testing.assert_allclose(kin.mu, tm.mu, rtol=1e-13)
    np.testing.assert_allclose(kin.e, tm.e, rtol=1e-12)
    np.testing.assert_allclose(kin.impact_mps, tm.impact_speed_mps, rtol=1e-12)


@pytest.mark.parametrize("conv", CONVENTIONS, ids=lambda c: c.describe())
def test_both_directions_are_inverse_under_every_convention(accidents, vehicles, cars, conv):
    """Friction from speed, then speed from that friction: the speed comes back (momentum closes)."""
    for c in (1, 5, 8, 18):
        acc = study.accident_from_table(accidents, c)
        res = study.reconstruct_case(
            acc, cars, conventions=conv, uncertainty=NONE, samples=50, simulate=False
        )
        s = study.sample_inputs(acc, cars, 1, np.random.default_rng(0), NONE)
        cg = conv.braking_cg(s["braking_m"], cars[acc.striking_type].wheelbase_m)
        k = [study.reconstruct.drag_factor_of(conv, s[m]) for m in ("m1", "m2")]
        back = speed_from_friction(s, res.tm.mu[:1], conv, cg, *k)
        assert float(back.speed_mps[0]) == pytest.approx(kmh_to_mps(acc.speed_kmh), rel=1e-9)
        assert float(back.e[0]) == pytest.approx(float(res.tm.e[0]), rel=1e-8, abs=1e-12)


def test_zero_uncertainty_collapses_every_interval_onto_the_tm_point(accidents, vehicles):
    tm = traditional_table(accidents, vehicles).set_index("case")
    for c in (1, 2, 8, 13):
        res = study.case_study(accidents, vehicles, c, uncertainty=NONE, samples=200)
        iv = res.intervals()
        for key, col in (("mu", "mu"), ("e", "e"), ("impact_speed_kmh", "impact_speed_kmh")):
            median, low, high = iv[key]
            assert low == pytest.approx(high, abs=1e-12) and median == pytest.approx(
                tm.loc[c, col], rel=1e-12
            )
        assert float(res.point.mu[0]) == pytest.approx(tm.loc[c, "mu"], rel=1e-12)


def test_marks_are_one_wheelbase_longer_than_the_cg_travel(accidents, vehicles, cars):
    acc = study.accident_from_table(accidents, 5)
    wb = cars[acc.striking_type].wheelbase_m
    marks = study.reconstruct_case(
        acc, cars, conventions=study.Conventions("marks"), uncertainty=NONE, samples=10, simulate=False
    )
    shorter = pd.DataFrame([{**accidents.iloc[4].to_dict(), "braking_distance_m": acc.braking_m - wb}])
    tm = traditional_table(shorter, vehicles)
    assert float(marks.tm.mu[0]) == pytest.approx(tm["mu"][0], rel=1e-12)


def test_a_grade_moves_the_friction_by_its_sine_and_leaves_the_speeds(accidents, vehicles):
    flat = study.case_study(accidents, vehicles, 3, uncertainty=NONE, samples=10, simulate=False)
    up = study.case_study(
        accidents, vehicles, 3, conventions=study.Conventions(grade_pct=8.0), uncertainty=NONE, samples=10
    )
    theta = math.atan(0.08)
    assert float(up.tm.mu[0]) == pytest.approx((float(flat.tm.mu[0]) - math.sin(theta)) / math.cos(theta))
    assert float(up.tm.impact_mps[0]) == pytest.approx(float(flat.tm.impact_mps[0]), rel=1e-12)


def test_drag_and_buildup_lower_the_friction_a_little(accidents, vehicles):
    table = study.conventions_table(accidents, vehicles)
    drag = table[table["variant"] == "aerodynamic drag"]
    assert (drag["d_mu"] < 0).all() and (drag["d_mu"] > -0.01).all()
    build = table[table["variant"] == "brake build-up 0.17 s"]
    assert (build["d_mu"] < 0).all() and (build["d_impact_kmh"] < 0).all()


def test_tarm_samples_through_the_full_simulation_agree_with_the_inline_closure(accidents, vehicles):
    """TARM's in-line fit per sample, simulated: rests reproduced to under a millimetre."""
    for c in (1, 8, 16):
        res = study.case_study(accidents, vehicles, c, samples=400, seed=2)
        assert res.tarm_info["usable"].sum() > 300
        assert res.tarm_info["residual_m"] < 1e-3
        usable = res.tarm_info["usable"]
        np.testing.assert_allclose(res.tarm.impact_mps[usable], res.tm.impact_mps[usable], atol=2e-4)


def test_simulate_batch_with_a_car_pair_per_row_equals_one_pair_at_a_time(cars):
    car1, car2 = cars["wagon"], cars["sedan"]
    thetas = np.stack([scenario(8.0 + i, 12.0, 0.15, 0.1 * i) for i in range(5)])
    factors = 1.0 + 0.05 * np.arange(5)
    rows = simulate_batch(
        np.stack([car1.vector(f) for f in factors]), np.stack([car2.vector(2 - f) for f in factors]), thetas
    )
    for i, f in enumerate(factors):
        one = simulate_batch(car1.vector(f), car2.vector(2 - f), thetas[i : i + 1])
        np.testing.assert_array_equal(rows[i], one[0])
    with pytest.raises(ValueError, match="vehicle rows"):
        simulate_batch(np.stack([car1.vector()] * 2), car2.vector(), thetas)


def test_cases_2_and_7_are_flagged_as_reproduced_by_no_parameter(accidents, vehicles):
    for c in (2, 7):
        res = study.case_study(accidents, vehicles, c, uncertainty=NONE, samples=20)
        assert any(f.startswith("no_parameter_reproduces") for f in res.flags), res.flags
        assert res.tarm_info["usable"].sum() == 0
        assert math.isnan(res.intervals("TARM")["impact_speed_kmh"][0])  # shown as missing, not clipped
        assert res.intervals()["e"][0] > 1.0  # the TM's impossible restitution is reported as it is


# --- speed from friction -----------------------------------------------------------------------------


@pytest.mark.parametrize("conv", CONVENTIONS, ids=lambda c: c.describe())
def test_a_test_skid_on_the_same_road_at_the_same_speed_returns_that_speed(accidents, cars, conv):
    acc = study.accident_from_table(accidents, 1)
    forward = study.reconstruct_case(acc, cars, conventions=conv, uncertainty=NONE, samples=5, simulate=False)
    v0, mu = kmh_to_mps(acc.speed_kmh), float(forward.tm.mu[0])
    car = cars[acc.striking_type]
    a0 = float(skid.base_deceleration(mu, conv.grade))
    k = float(study.reconstruct.drag_factor_of(conv, car.mass_kg))
    # The test car from the accident's speed: its marks, read by the same convention.
    d_cg = float(skid.stop_distance(skid.lock_speed(v0, a0, conv.buildup_s), a0, k))
    marks = d_cg + car.wheelbase_m if conv.braking_distance == "marks" else d_cg
    test = study.FrictionEvidence.test_skid(marks, acc.speed_kmh)
    inverse = study.reconstruct_case(acc, cars, test, conventions=conv, uncertainty=NONE, samples=5)
    if conv.drag:  # the test car carries no occupants: its drag factor is the bare car's
        assert float(inverse.tm.mu[0]) == pytest.approx(mu, rel=1e-3)
    else:
        assert float(inverse.tm.mu[0]) == pytest.approx(mu, rel=1e-9)
        assert inverse.intervals()["speed_at_braking_kmh"][0] == pytest.approx(acc.speed_kmh, rel=1e-9)
        assert inverse.reported_within_interval


def test_test_skid_20_m_from_40_kmh_is_the_skid_formula():
    mu = study.test_skid_friction(np.array([20.0]), kmh_to_mps(40.0), study.Conventions(), 2.6, 0.0)
    assert float(mu[0]) == pytest.approx((40 / 3.6) ** 2 / (2 * G * 20.0), rel=1e-14)


def test_the_speed_rises_with_the_friction_evidence(accidents, vehicles):
    low = study.case_study(
        accidents, vehicles, 8, evidence=study.FrictionEvidence.uniform(0.08, 0.1), samples=500
    )
    high = study.case_study(
        accidents, vehicles, 8, evidence=study.FrictionEvidence.uniform(0.2, 0.22), samples=500
    )
    assert low.intervals()["speed_at_braking_kmh"][2] < high.intervals()["speed_at_braking_kmh"][1]
    assert low.reported_within_interval and not high.reported_within_interval
    assert any(f.startswith("reported_speed_outside_interval") for f in high.flags)
    # The restitution does not depend on the friction (all speeds scale with sqrt(mu)).
    np.testing.assert_allclose(low.tm.e, high.tm.e, rtol=1e-12)


def test_published_surface_range(accidents, vehicles):
    res = study.case_study(accidents, vehicles, 4, evidence=study.evidence_from("snowy"), samples=2000)
    mu = res.inputs["friction"]
    assert mu.min() >= 0.10 and mu.max() <= 0.45


# --- but for -----------------------------------------------------------------------------------------


def test_but_for_probabilities_by_their_limits(accidents, vehicles):
    res = study.case_study(accidents, vehicles, 12, samples=2000, seed=3)
    v0, mu = res.tm.speed_mps, res.tm.mu
    cg = res.inputs["braking distance"]
    args = (v0, mu, study.Conventions(), cg, 0.0)
    margin = inline.stop_friction(v0, cg) - mu  # the friction each sample was short of stopping
    assert margin.min() > 0
    assert study.avoided(*args, more_mu=0.0).mean() == 0.0  # every sample did collide
    assert study.avoided(*args, more_mu=float(margin.max()) + 1e-9).mean() == 1.0
    assert study.avoided(*args, slower_mps=float(v0.max())).mean() == 1.0
    p = [study.avoided(*args, more_mu=m).mean() for m in (0.01, 0.03, 0.05, 0.1)]
    assert p == sorted(p)
    q = [study.avoided(*args, slower_mps=kmh_to_mps(dv)).mean() for dv in (2, 5, 10, 15)]
    assert q == sorted(q)
    # The friction question against its closed form: stops when mu + dmu >= v0^2 / (2 g l).
    np.testing.assert_array_equal(
        study.avoided(*args, more_mu=0.05), mu + 0.05 >= inline.stop_friction(v0, cg)
    )


def test_but_for_at_a_limit_above_every_speed_changes_nothing(accidents, vehicles):
    res = study.case_study(accidents, vehicles, 1, samples=300, but_for_limit_kmh=(80.0, 5.0))
    p = {q["question"]: q["probability_avoided"] for q in res.but_for}
    assert p["striking car at most 80 km/h"] == 0.0 and p["striking car at most 5 km/h"] == 1.0


# --- sensitivity ---------------------------------------------------------------------------------------


def test_first_order_indices_of_the_ishigami_function():
    """Closed form (a = 7, b = 0.1): S1 = 0.3139, S2 = 0.4424, S3 = 0."""
    rng = np.random.default_rng(1)
    x = rng.uniform(-np.pi, np.pi, (3, 100_000))
    y = np.sin(x[0]) + 7 * np.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * np.sin(x[0])
    s = study.first_order_indices({"x1": x[0], "x2": x[1], "x3": x[2]}, y)
    assert s["x1"] == pytest.approx(0.3139, abs=0.015)
    assert s["x2"] == pytest.approx(0.4424, abs=0.015)
    assert abs(s["x3"]) < 0.01


@given(st.floats(0.1, 5.0), st.floats(0.1, 5.0))
def test_first_order_indices_of_a_linear_model(a, b):
    rng = np.random.default_rng(7)
    x1, x2 = rng.standard_normal((2, 20_000))
    s1 = study.first_order_index(x1, a * x1 + b * x2)
    assert s1 == pytest.approx(a * a / (a * a + b * b), abs=0.02)
    assert study.first_order_index(np.ones(100), x1[:100]) == 0.0


def test_the_speed_step_dominates_case_8_and_vanishes_when_measured(accidents, vehicles):
    res = study.case_study(accidents, vehicles, 8, samples=4000)
    shares = res.sensitivity["impact_speed_kmh"]
    assert (
        max(shares, key=shares.get) == "speed at braking (within its step)"
        and shares[max(shares, key=shares.get)] > 0.9
    )
    measured = accidents.assign(speed_step_kmh=0.0)
    res0 = study.case_study(measured, vehicles, 8, samples=4000)
    assert res0.sensitivity["impact_speed_kmh"]["speed at braking (within its step)"] == 0.0
    assert set(res.tornado) >= {"speed at braking (within its step)", "struck mass"}


# --- determinism, coverage --------------------------------------------------------------------------


def test_the_same_seed_gives_the_same_numbers(accidents, vehicles):
    a = study.case_study(accidents, vehicles, 6, samples=500, seed=11).summary()
    b = study.case_study(accidents, vehicles, 6, samples=500, seed=11).summary()
    c = study.case_study(accidents, vehicles, 6, samples=500, seed=12).summary()
    assert json.dumps(a, default=str) == json.dumps(b, default=str)
    assert a["impact_speed_kmh"] != c["impact_speed_kmh"]


def test_intervals_cover_the_truth_of_synthetic_accidents(accidents, vehicles):
    """60 accidents per surface (the notebook runs 500): 90 % intervals, a wide binomial tolerance.

    With n = 60 a true 90 % coverage lies in 0.78-0.98 with probability above 99.8 %.
    """
    table, truth, latents = generate(accidents, vehicles, "none", n=300, seed=5)
    checks = study.coverage(
        table, latents, vehicles, study.generator_evidence(truth), samples=1000, per_surface=60
    )
    summary = study.coverage_summary(checks)
    assert len(summary) == 8 and (summary["accidents"] == 60).all()
    assert summary["coverage"].between(0.78, 0.98).all(), summary
    assert (
        (summary["wilson_low"] < summary["coverage"]) & (summary["coverage"] < summary["wilson_high"])
    ).all()


def test_wilson_interval():
    low, high = study.wilson(90, 100)
    assert low == pytest.approx(0.8256, abs=1e-4) and high == pytest.approx(0.9448, abs=1e-4)


# --- the accident and its refusals ------------------------------------------------------------------


def test_a_moving_struck_car_is_refused_with_the_reason(accidents, vehicles):
    moving = accidents.copy()
    moving.loc[moving["case"] == 3, "struck_speed_kmh"] = 10.0
    moving.attrs = accidents.attrs
    with pytest.raises(DataError, match=r"row 4 \(case 3\), column 'struck_speed_kmh'.*at rest"):
        study.case_study(moving, vehicles, 3)


def test_a_missing_case_is_refused(accidents, vehicles):
    with pytest.raises(DataError, match="column 'case': no accident 99"):
        study.case_study(accidents, vehicles, 99)


def test_an_accident_given_in_full_is_validated_like_a_file(vehicles):
    good = {
        "case": 30,
        "surface": "icy",
        "striking_type": "sedan",
        "striking_speed_kmh": 35,
        "braking_distance_m": 12.0,
        "striking_post_impact_m": 1.0,
        "struck_type": "van",
        "struck_speed_kmh": 0,
        "struck_post_impact_m": 2.0,
        "speed_step_kmh": 0,
    }
    table = study.accident_table(good)
    res = study.case_study(table, vehicles, 30, samples=200)
    assert res.intervals()["speed_at_braking_kmh"][1] == pytest.approx(35.0)  # a measured speed
    with pytest.raises(DataError, match=r"accident \(parameters\): row 2 \(case 30\), column 'surface'"):
        study.accident_table({**good, "surface": "wet"})
    with pytest.raises(DataError, match="column 'colour': unknown"):
        study.accident_table({**good, "colour": "red"})
    with pytest.raises(DataError, match="column 'speed_step_kmh'.*negative"):
        study.accident_table({**good, "speed_step_kmh": -5})


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"braking_distance": "skid"}, "unknown"),
        ({"grade_pct": 45.0}, "grade"),
        ({"buildup_s": 3.0}, "build-up"),
    ],
)
def test_bad_conventions_are_refused(kwargs, message):
    with pytest.raises(DataError, match=message):
        study.Conventions(**kwargs)


def test_marks_shorter_than_a_wheelbase_are_flagged(accidents, vehicles):
    res = study.case_study(accidents, vehicles, 13, conventions=study.Conventions("marks"), samples=100)
    assert not any(f.startswith("skid_shorter") for f in res.flags)  # 6 m of marks, 2.6 m wheelbase
    short = accidents.assign(
        braking_distance_m=np.where(accidents["case"] == 13, 2.0, accidents["braking_distance_m"])
    )
    short.attrs = accidents.attrs
    res = study.case_study(short, vehicles, 13, conventions=study.Conventions("marks"), samples=100)
    assert any(f.startswith("skid_shorter_than_wheelbase") for f in res.flags)


# --- the trajectory -----------------------------------------------------------------------------------


def test_the_trajectory_of_the_tm_point_ends_on_the_observed_rests(accidents, cars):
    acc = study.accident_from_table(accidents, 8)
    res = study.reconstruct_case(acc, cars, uncertainty=NONE, samples=5, simulate=False)
    p = res.point
    traj = study.trajectory(acc, cars, float(p.speed_mps[0]), float(p.mu[0]), float(p.e[0]))
    assert traj.ok and traj.note == ""
    assert traj.poses[("striking", "braking onset")][0] == pytest.approx(-acc.braking_m)
    assert traj.poses[("striking", "rest")][0] == pytest.approx(traj.observed_rest_x["striking"], abs=1e-3)
    assert traj.poses[("struck", "rest")][0] == pytest.approx(traj.observed_rest_x["struck"], abs=1e-3)
    corners = study.outline(cars["sedan"], (1.0, 2.0, math.pi / 2))
    assert corners[:, 0].min() == pytest.approx(1.0 - 0.85) and corners[:, 1].max() == pytest.approx(
        2.0 + 1.94
    )


def test_an_offset_turned_struck_car_is_drawn_where_the_impact_finds_it(cars):
    # The struck car stands still until the impact: before it, it is drawn at its impact pose,
    # lateral offset and heading included (not on the lane's axis).
    sim = simulate_accident(
        cars["sedan"], cars["wagon"], scenario(8.0, 6.0, 0.2, 0.2, offset_m=0.5, heading_struck_rad=0.2)
    )
    assert sim.ok
    traj = study.from_simulation(sim, cars["sedan"], cars["wagon"], 6.0, 1.0, 1.0)
    onset, impact = traj.poses[("struck", "braking onset")], traj.poses[("struck", "impact")]
    assert onset == impact and abs(impact[2] - 0.2) < 1e-9 and abs(impact[1]) > 0.1
    assert tuple(traj.paths["struck"][0]) == onset


def test_an_impossible_restitution_is_drawn_at_its_bound_and_said(accidents, cars):
    acc = study.accident_from_table(accidents, 2)
    traj = study.trajectory(acc, cars, kmh_to_mps(30.0), 0.088, 1.12)
    assert "impossible" in traj.note and "does not reproduce" in traj.note


# --- the command line ---------------------------------------------------------------------------------


def run_cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "lib", "case", *args], capture_output=True, text=True, cwd=ROOT, timeout=300
    )


def test_cli_json_for_case_8_and_a_test_skid():
    proc = run_cli("--case", "8", "--json", "--samples", "2000")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["case"] == 8 and out["direction"] == "friction_from_speed"
    for key, unit in study.OUTPUTS.items():
        v = out[key]
        assert set(v) == {"median", "low", "high", "unit"} and v["unit"] == unit
        assert v["low"] <= v["median"] <= v["high"]
    assert [q["question"] for q in out["but_for"]] == ["striking car 10 km/h slower", "road friction +0.05"]
    assert "speed at braking (within its step)" in out["sensitivity"]
    assert "reported_within_interval" not in out
    proc = run_cli("--case", "8", "--json", "--samples", "2000", "--test-skid", "20", "40")
    out = json.loads(proc.stdout)
    assert out["direction"] == "speed_from_friction" and out["reported_speed_kmh"] == 30.0
    assert out["reported_within_interval"] is False
    assert out["mu"]["median"] == pytest.approx((40 / 3.6) ** 2 / (2 * G * 20), rel=0.01)


@pytest.mark.parametrize(
    "args,message",
    [
        (["--case", "99"], "column 'case': no accident 99"),
        (["--case", "8", "--friction", "0.3", "0.1"], "--friction: 0.3 0.1"),
        (["--case", "8", "--test-skid", "0", "40"], "--test-skid: distance 0"),
        (["--case", "8", "--test-skid", "20", "-4"], "--test-skid: speed -4"),
        (["--case", "8", "--grade", "50"], "grade 50 %"),
        (["--case", "8", "--buildup", "2"], "build-up 2 s"),
        (["--case", "8", "--samples", "10"], "--samples 10"),
        (["--case", "8", "--but-for-friction", "-0.1"], "--but-for-friction -0.1"),
        (["--case", "8", "--but-for-speed", "0"], "--but-for-speed 0"),
        (["--case", "8", "--data", "missing.csv"], "missing.csv: file not found"),
        (
            ["--case", "8", "--test-skid", "2", "40", "--braking-distance", "marks"],
            "not longer than the sedan's",
        ),
    ],
)
def test_cli_bad_input_one_line_exit_2(args, message):
    proc = run_cli(*args)
    assert proc.returncode == 2, proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], proc.stderr


def test_cli_refuses_a_moving_struck_car_naming_row_and_column(tmp_path):
    table = (
        (ROOT / "data" / "accidents.csv")
        .read_text()
        .replace("1,icy,sedan,30,16.2,0.5,sedan,0,0.8", "1,icy,sedan,30,16.2,0.5,sedan,12,0.8")
    )
    path = tmp_path / "moving.csv"
    path.write_text(table)
    proc = run_cli("--case", "1", "--data", str(path))
    assert proc.returncode == 2
    assert "row 2 (case 1), column 'struck_speed_kmh'" in proc.stderr and "at rest" in proc.stderr


def test_cli_friction_and_test_skid_together_are_refused():
    proc = run_cli("--case", "8", "--friction", "0.1", "0.2", "--test-skid", "20", "40")
    assert proc.returncode == 2 and "not allowed with argument" in proc.stderr


def test_cli_html_refuses_to_overwrite_before_computing(tmp_path):
    page = tmp_path / "page.html"
    page.write_text("keep")
    proc = run_cli("--case", "8", "--html", str(page))
    assert proc.returncode == 2 and "exists; not overwritten (use --force)" in proc.stderr
    assert page.read_text() == "keep"


@pytest.mark.slow
def test_cli_html_writes_one_self_contained_page(tmp_path):
    page = tmp_path / "case8.html"
    proc = run_cli("--case", "8", "--samples", "2000", "--html", str(page))
    assert proc.returncode == 0, proc.stderr
    text = page.read_text()
    assert 'id="case-intervals"' in text and text.count("data:image/png;base64") >= 2
    assert "<title>10 · Case study" in text and 'src="http' not in text


# --- speed_step_kmh ------------------------------------------------------------------------------------


def test_speed_step_is_read_and_defaults_to_10(accidents, tmp_path):
    assert (data.speed_steps_kmh(accidents) == 10.0).all()
    path = tmp_path / "t.csv"
    path.write_text((ROOT / "data" / "template.csv").read_text())
    table = data.load_accidents(path)
    np.testing.assert_array_equal(data.speed_steps_kmh(table), [10.0, 0.0])
    path.write_text((ROOT / "data" / "template.csv").read_text().replace(",10,,,", ",,,,"))
    np.testing.assert_array_equal(data.speed_steps_kmh(data.load_accidents(path)), [10.0, 0.0])


def test_the_tm_speed_range_follows_each_accidents_step(accidents, vehicles):
    from lib.traditional import speed_rounding_range

    steps = accidents.assign(speed_step_kmh=np.where(accidents["case"] <= 9, 0.0, 4.0))
    steps.attrs = accidents.attrs
    r = speed_rounding_range(steps, vehicles)
    measured = r[r["case"] <= 9]
    assert (measured["mu_low"] == measured["mu"]).all() and (measured["mu_high"] == measured["mu"]).all()
    old = speed_rounding_range(accidents, vehicles, half_step_kmh=2.0)
    np.testing.assert_allclose(r[r["case"] > 9]["mu_low"], old[old["case"] > 9]["mu_low"])
    np.testing.assert_allclose(
        speed_rounding_range(accidents, vehicles)["mu_low"],
        speed_rounding_range(accidents, vehicles, 5.0)["mu_low"],
    )


def test_chosen_path_and_pick_case(accidents, monkeypatch):
    monkeypatch.delenv(data.DATA_ENV, raising=False)
    assert data.chosen_path(None) is None and data.chosen_path("x.csv") == "x.csv"
    monkeypatch.setenv(data.DATA_ENV, "/tmp/mine.csv")
    assert data.chosen_path(None) == "/tmp/mine.csv" and data.chosen_path("x.csv") == "x.csv"
    assert data.pick_case(accidents, 8) == (8, None)
    case, note = data.pick_case(accidents, 99)
    assert case == 1 and "case 99 is not in" in note


def test_batch_outputs_are_rest_distances(cars):
    """The TARM rows place both cars where the in-line closure says (a guard on the O_* indices used)."""
    out = simulate_batch(
        cars["sedan"].vector(), cars["sedan"].vector(), scenario(30 / 3.6, 16.2, 0.18869, 0.11696)
    )
    assert out[0, O_DX1] == pytest.approx(0.5, abs=2e-3) and out[0, O_DX2] == pytest.approx(0.8, abs=2e-3)
