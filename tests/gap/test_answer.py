"""The one model space (lib.gap.answer) and the one answer's sensitivity (lib.gap.checks.sensitivity)."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import beta

from lib.gap import answer as answer_module
from lib.gap import error_models
from lib.gap.answer import ModelSpace, model_space
from lib.gap.checks.sensitivity import answer_sensitivity, decisive_cases, dof_prior_rows, magnitude_ranges
from lib.gap.error_models import error_model_log_z, outlier_log_z, outlier_share_nodes
from lib.gap.inference.evidence import dof_posterior
from lib.gap.inference.fitting import fit
from lib.gap.model.design import design_from_table
from lib.gap.model.likelihood import Outliers
from lib.gap.model.synth import generate

MENU = ("struck_rolling", "restitution_speed")


def hand_made(gauss_shift=0.0):
    """A space over a two-effect menu with stated evidences (struck_rolling partial)."""
    keys = [
        ("none", "all"),
        ("struck_rolling", "all"),
        ("struck_rolling", "share"),
        ("restitution_speed", "all"),
    ]
    gauss = dict(zip(keys, np.array([-10.0, -9.0, -7.0, -8.0]) + gauss_shift, strict=True))
    outlier = dict(zip(keys, [-9.5, -9.5, -9.0, -9.6], strict=True))
    return ModelSpace(
        {"gauss": gauss, "outlier": outlier}, MENU, None, {"gauss": 0.5, "outlier": 0.5}, (1, 19), (0.05,)
    )


def test_the_posterior_over_every_hypothesis_is_one_distribution_with_the_stated_prior():
    space = hand_made()
    h = space.hypotheses
    assert (
        len(h) == 8
        and h["probability"].sum() == pytest.approx(1.0)
        and h["prior"].sum() == pytest.approx(1.0)
    )
    # none and each effect a third; struck_rolling's third split between its two scopes; errors halved.
    prior = h.set_index(["effect", "scope", "error_model"])["prior"]
    assert prior[("none", "all", "gauss")] == pytest.approx(1 / 6)
    assert prior[("struck_rolling", "share", "outlier")] == pytest.approx(1 / 12)
    # Posterior by hand: prior times evidence, normalised.
    w = {
        k: prior[k] * math.exp(v)
        for k, v in h.set_index(["effect", "scope", "error_model"])["log_evidence"].items()
    }
    total = sum(w.values())
    probability = h.set_index(["effect", "scope", "error_model"])["probability"]
    for k, v in w.items():
        assert probability[k] == pytest.approx(v / total, rel=1e-12)


def test_the_answer_is_summed_over_the_error_models_and_given_under_each_alone():
    space = hand_made()
    answer = space.answer()
    assert (answer["effect"], answer["scope"]) == ("struck_rolling", "share")
    h = space.hypotheses
    rows = h[(h["effect"] == "struck_rolling") & (h["scope"] == "share")]
    assert answer["probability"] == pytest.approx(rows["probability"].sum())
    assert sum(answer["error_model_probabilities"].values()) == pytest.approx(1.0)
    # Under the outlier model alone, the evidences are nearly flat and none's larger prior wins.
    assert answer["by_error_model"]["outlier"]["effect"] == "none"
    assert answer["by_error_model"]["gauss"]["effect"] == "struck_rolling"
    # An evidence 20 nats lower under the Gaussian errors: the outlier model carries the answer.
    low = hand_made(gauss_shift=-20.0).answer()
    assert low["error_model_probabilities"]["outlier"] > 0.999 and low["effect"] == "none"


def test_a_prior_moves_the_answer_without_a_refit_and_bad_priors_are_refused():
    space = hand_made()
    assert space.reweighted(prior_none=0.99).headline()[0] == "none"
    only = space.reweighted(prior_error={"gauss": 1.0})
    assert set(only.hypotheses["error_model"]) == {"gauss"}
    with pytest.raises(ValueError, match="sum to 1"):
        space.reweighted(prior_error={"gauss": 0.7})
    with pytest.raises(ValueError, match="error-model priors"):
        space.reweighted(prior_error={"student": 1.0})
    with pytest.raises(ValueError, match="a, b > 0"):
        outlier_share_nodes((0.0, 19.0))


def test_the_outlier_share_nodes_split_the_prior_into_equal_masses():
    nodes = outlier_share_nodes((1.0, 19.0), 5)
    assert beta.cdf(nodes, 1.0, 19.0) == pytest.approx([0.1, 0.3, 0.5, 0.7, 0.9])
    assert np.all(np.diff(nodes) > 0)


def test_magnitude_ranges_move_the_end_away_from_the_null_within_the_fit_bounds():
    assert magnitude_ranges("restitution_speed") == [("halved", (0.0, 0.1)), ("doubled", (0.0, 0.3))]
    # Already at its fit bound: only halved.
    assert magnitude_ranges("struck_rolling") == [("halved", (0.0, 0.45))]
    assert magnitude_ranges("lockup_delay") == [("halved", (0.0, 0.3)), ("doubled", (0.0, 1.0))]


def test_decisive_cases_are_the_left_out_accidents_that_change_effect_or_scope():
    table = pd.DataFrame(
        [
            ("none (Laplace's evidences)", "a", "share", 0.9),
            ("prior of none 0.9", "none", "all", 0.6),  # not an accident: not decisive
            ("without case 3", "a", "share", 0.4),
            ("without case 5", "a", "all", 0.5),  # same effect, other scope: decisive
            ("without case 7", "b", "all", 0.8),
        ],
        columns=["change", "effect", "scope", "probability"],
    )
    assert decisive_cases(table) == [5, 7]


@pytest.fixture(scope="module")
def clean_and_dirty(accidents, vehicles):
    table = generate(accidents, vehicles, "none", seed=3)[0]
    dirty = table.copy()
    dirty.loc[dirty.index[4], "striking_post_impact_m"] = 0.0  # one gross recording error
    out = {}
    for label, t in (("clean", table), ("dirty", dirty)):
        d = design_from_table(t, vehicles)
        out[label] = (d, fit(d))
    return out


@pytest.mark.slow
def test_one_gross_recording_error_is_carried_by_the_outlier_error_model(clean_and_dirty):
    d, base = clean_and_dirty["clean"]
    clean = model_space(d, base.params).error_model_probabilities()
    d, base = clean_and_dirty["dirty"]
    dirty = model_space(d, base.params).error_model_probabilities()
    assert clean["gauss"] > 0.5  # Occam: the outlier component costs where nothing is outlying
    assert dirty["outlier"] > 0.99


@pytest.mark.slow
def test_a_concentrated_share_prior_gives_the_fixed_share_evidence(clean_and_dirty):
    d, base = clean_and_dirty["dirty"]
    nodes = outlier_share_nodes((500.0, 9500.0), 3)  # 5 % +- 0.2 %
    spread = outlier_log_z(d, base.params, MENU, nodes, fractions=(0.0, 1.0))
    fixed = error_model_log_z(d, base.params, MENU, Outliers(share=0.05), fractions=(0.0, 1.0))
    for key, value in fixed.items():
        assert spread[key] == pytest.approx(value, abs=0.05)


@pytest.mark.slow
def test_the_sensitivity_recomputes_the_answer_under_each_change(clean_and_dirty):
    d, base = clean_and_dirty["dirty"]
    space = model_space(d, base.params, menu=MENU)
    table = answer_sensitivity(d, base.params, space, leave_out=False)
    assert table["change"].iloc[0] == "none (Laplace's evidences)"
    assert tuple(table.iloc[0][["effect", "scope"]]) == space.headline()[:2]
    assert table["probability"].iloc[0] == pytest.approx(space.headline()[2])
    changes = table["change"].tolist()
    assert "prior of none 0.9" in changes and "Gaussian errors only" in changes
    assert any(c.startswith("sigma_d over 0.01-3 m") for c in changes)
    assert sum(c.startswith("restitution falls with speed: range") for c in changes) == 2
    assert table["probability"].between(0.0, 1.0).all()
    # The reweighted rows equal the space reweighted by hand.
    row = table[table["change"] == "prior of none 0.9"].iloc[0]
    assert row["probability"] == pytest.approx(space.reweighted(prior_none=0.9).headline()[2])


def test_the_sampler_check_keeps_laplace_within_the_tolerance_and_uses_the_sampler_beyond(monkeypatch):
    space = hand_made()
    # A sampler whose absolute log Z is 1 nat above Laplace's everywhere (the offset cancels in the
    # Bayes factors) and 0.5 nat further for one hypothesis.
    odd = ("outlier", "struck_rolling", "share")

    def fake(task):
        _, error_model, effect, scope, *_ = task
        value = (
            space.log_z[error_model][(effect, scope)]
            + 1.0
            + (0.5 if (error_model, effect, scope) == odd else 0.0)
        )
        return value, 0.1

    monkeypatch.setattr(answer_module, "_sample_one", fake)
    checked = answer_module.sampler_check(space, design=None)
    h = checked.hypotheses.set_index(["error_model", "effect", "scope"])
    # One hypothesis 0.5 nat off: the sampler's evidences for all, on Laplace's scale.
    assert (h["evidence_from"] == "sampler").all()
    assert h.loc[odd, "log_evidence"] == pytest.approx(space.log_z["outlier"][odd[1:]] + 0.5)
    others = h.drop(index=[odd])
    assert np.allclose(others["log_evidence"], others["log_evidence_laplace"])  # the common 1 nat cancels
    assert (h["sampler_error"] == 0.1).all() and h["probability"].sum() == pytest.approx(1.0)
    assert checked.answer() != space.answer()
    # All within the tolerance: Laplace's kept.
    odd = None
    kept = answer_module.sampler_check(space, design=None).hypotheses
    assert (kept["evidence_from"] == "laplace").all()
    assert (kept["log_evidence"] == kept["log_evidence_laplace"]).all()
    # A checked space recomputed (a sensitivity) forgets the check.
    assert checked.replaced(space.log_z).sampled is None
    only_outlier = answer_module.replace(space, log_z={"outlier": space.log_z["outlier"]})
    with pytest.raises(ValueError, match="reference hypothesis"):
        answer_module.sampler_check(only_outlier, design=None)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["real", "synthetic"])
def test_the_nested_sampler_agrees_with_laplace_on_the_bayes_factors(
    which, accidents, vehicles, clean_and_dirty
):
    if which == "real":
        d = design_from_table(accidents, vehicles)
        base = fit(d)
    else:
        d, base = clean_and_dirty["dirty"]
    # 200 live points, half the notebook's: each run's error grows by about 1.4 (0.16-0.21 nats
    # expected from 0.11-0.15 at 400), still under the 0.3 asserted, at half the time.
    checked = answer_module.sampler_check(model_space(d, base.params, menu=MENU), d, nlive=200, n_jobs=-1)
    h = checked.hypotheses
    ref = h[(h["error_model"] == "gauss") & (h["effect"] == "none")].iloc[0]
    delta = (h["log_evidence_laplace"] - ref["log_evidence_laplace"]) - (
        h["log_evidence_sampler"] - ref["log_evidence_sampler"]
    )
    # Measured on Table 1 over the whole menu: at most 0.84 nats (restitution_speed with the outlier
    # component), each sampler run +- 0.11-0.15.
    assert delta.abs().max() < 1.5
    assert (h["sampler_error"] < 0.3).all()
    if (h["evidence_from"] == "laplace").all():
        assert (delta.abs() <= 0.3).all()
    else:
        assert (h["evidence_from"] == "sampler").all() and (delta.abs() > 0.3).any()
    assert h["probability"].sum() == pytest.approx(1.0)


# The Student-t error model (PRIOR_ERROR_ALL asks for it).

ONE = ("restitution_speed",)


@pytest.fixture(scope="module")
def table_one(accidents, vehicles):
    d = design_from_table(accidents, vehicles)
    return d, fit(d).params


def test_the_degrees_of_freedom_integral_equals_a_finer_grid_and_its_nodes_split_the_posterior(table_one):
    d, start = table_one
    log_z, dof = dof_posterior(d, start)
    fine_z, fine = dof_posterior(d, start, n_grid=65)
    # Laplace's evidence wiggles by up to 0.5 nats between neighbouring degrees of freedom (its
    # Newton stops within the quadrature's noise); the integral by 17 nodes is 0.023 from 65's.
    assert fine_z == pytest.approx(log_z, abs=0.05)
    assert fine.median == pytest.approx(dof.median, rel=0.1)  # 1.41 by 17 nodes, 1.32 by 65
    assert dof.posterior.sum() == pytest.approx(1.0)
    assert dof.low < dof.median < dof.high and dof.nodes[0] < dof.median < dof.nodes[-1]
    # The baseline's evidence peaks where the posterior does, and the nodes lie where its mass is.
    assert dof.low <= dof.nodes[0] and dof.nodes[-1] <= dof.high


def test_a_concentrated_degrees_of_freedom_prior_gives_the_evidence_at_that_value(table_one):
    d, start = table_one
    spread, dof = error_models.student_log_z(d, start, ONE, prior=(10.0, 10.001))
    fixed = error_model_log_z(d.with_t_errors(10.0), start, ONE)
    assert dof.median == pytest.approx(10.0, rel=1e-3)
    for key, value in fixed.items():
        # The prior's width in log dof is 1e-4: the log-uniform average is the value at 10 to 1e-3.
        assert spread[key] == pytest.approx(value, abs=1e-3)


def test_a_space_with_student_t_errors_refuses_a_prior_on_a_model_it_did_not_compute(table_one):
    d, start = table_one
    space = model_space(d, start, menu=ONE, prior_error={"gauss": 0.5, "student": 0.5})
    assert set(space.log_z) == {"gauss", "student"} and space.dof is not None
    assert "dof" in space.answer() and space.hypotheses["probability"].sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="did not compute"):
        space.reweighted(prior_error={"outlier": 1.0})
    # The degrees of freedom's prior moved above Table 1's posterior: its median follows the prior.
    (row,) = dof_prior_rows(d, start, space, priors=((2.0, 100.0),))
    assert row["change"] == "Student-t degrees of freedom over 2-100" and 2.0 <= row["dof_low"] < row["dof"]
    assert row["dof"] > space.dof.median and 0.0 < row["probability"] <= 1.0
    with pytest.raises(ValueError, match="0 < low < high"):
        dof_posterior(d, start, prior=(0.0, 100.0))


@pytest.mark.slow
def test_student_t_errors_are_told_from_gaussian_ones(accidents, vehicles):
    # 36-accident tables whose recorded distances carry Student-t errors of 3 degrees of freedom,
    # and the same designs with Gaussian errors, seeds 1-3 (measured: Student-t 0.98, 0.42, 0.86 on
    # the first; Gaussian 0.49-0.52 on the second, the Student-t model's extra parameter costing).
    spaces = {}
    for seed in (1, 2, 3):
        for label, misspecify in (("heavy", "t_errors"), ("clean", "none")):
            table = generate(accidents, vehicles, "none", seed=seed, misspecify=misspecify, n=36)[0]
            d = design_from_table(table, vehicles)
            prior = error_models.PRIOR_ERROR_ALL
            spaces[label, seed] = model_space(d, fit(d).params, menu=ONE, prior_error=prior)
    heavy = [spaces["heavy", s].error_model_probabilities() for s in (1, 2, 3)]
    clean = [spaces["clean", s].error_model_probabilities() for s in (1, 2, 3)]
    assert np.mean([p["student"] for p in heavy]) > 0.5 > np.mean([p["gauss"] for p in heavy])
    assert all(max(p, key=p.get) == "gauss" for p in clean)
    for seed in (1, 2, 3):  # the degrees of freedom's 90 % interval holds the truth; clean: far above
        assert spaces["heavy", seed].dof.low <= 3.0 <= spaces["heavy", seed].dof.high
        assert spaces["clean", seed].dof.median > spaces["heavy", seed].dof.median


@pytest.mark.slow
def test_the_nested_sampler_integrates_the_student_t_degrees_of_freedom(accidents, vehicles):
    # The first 8 accidents of Table 1: the baseline's log Bayes factor for Student-t errors over
    # Gaussian ones, by the sampler (the degrees of freedom sampled over their prior) and by Laplace
    # (their importance quadrature). Measured: 65.7 +- 0.3 and 64.5 nats. Laplace is low by 1.2, more
    # than the 0.3 the answer's sampler rule tolerates (one reason this model is not in the answer).
    from lib.gap.inference.samplers import nested_log_z

    d = design_from_table(accidents, vehicles).take(list(range(8)))
    student, student_error = nested_log_z(d, "none", dof_prior=(1.0, 100.0), nlive=100, seed=0)
    gauss, gauss_error = nested_log_z(d, "none", nlive=100, seed=1)
    space = model_space(d, fit(d).params, menu=ONE, prior_error=error_models.PRIOR_ERROR_ALL)
    laplace = space.log_z["student"][("none", "all")] - space.log_z["gauss"][("none", "all")]
    sampled = student - gauss
    assert sampled > 30.0  # heavy tails explain Table 1's worst accidents
    assert abs(sampled - laplace) < 2.0 + 3 * math.hypot(student_error, gauss_error)
