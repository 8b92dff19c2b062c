"""Simulation-based calibration (lib.gap.validation.sbc) and the shared parameters' posterior it ranks."""

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import expit, logsumexp, ndtr
from scipy.stats import multivariate_t

from lib.gap.inference.evidence import effect_evidence
from lib.gap.inference.fitting import fit
from lib.gap.inference.laplace import (
    IMPORTANCE_DRAWS,
    SharedPosterior,
    Space,
    log_posterior_and_grad,
    log_posterior_many,
)
from lib.gap.model import effects
from lib.gap.model.design import design_from_table
from lib.gap.validation import sbc
from lib.ranges import BASE, MAGNITUDES, PLAUSIBLE


def test_every_truth_is_drawn_from_the_analysis_priors():
    specs = sbc.plan_sbc(3000, seed=1)
    for spec in specs:
        for name in BASE:
            low, high = PLAUSIBLE[name]
            assert low <= getattr(spec.truth, name) <= high
        if spec.effect != "none":
            low, high = MAGNITUDES[spec.effect].realistic
            assert low <= spec.magnitude <= high and spec.effect in effects.MENU
        assert spec.noise_scale == 1.0
    share_none = np.mean([s.effect == "none" for s in specs])
    # Binomial(3000, 1/3): sd 0.0086, so 4 sd either side.
    assert abs(share_none - sbc.PRIOR_NONE) < 4 * math.sqrt(sbc.PRIOR_NONE * (1 - sbc.PRIOR_NONE) / 3000)
    assert [s.truth for s in sbc.plan_sbc(20, seed=1)] == [s.truth for s in specs[:20]]


def one_node(mode, scale, low=0.0, span=1.0):
    return SharedPosterior(
        ("x",), np.array([low]), np.array([span]), np.array([[mode]]), np.array([[[scale**2]]]), np.ones(1)
    )


@settings(max_examples=60, deadline=None)
@given(st.floats(-4, 4), st.floats(0.05, 3), st.floats(0.001, 0.999))
def test_one_laplace_normal_in_logit_coordinates_gives_the_normal_cdf_of_the_logit(mode, scale, share):
    post = one_node(mode, scale, low=0.1, span=0.4)
    value = 0.1 + 0.4 * share
    expected = ndtr((math.log(share / (1 - share)) - mode) / scale)
    assert post.laplace_cdf("x", value) == pytest.approx(expected, abs=1e-12)
    assert post.laplace_cdf("x", 0.1) == 0.0 and post.laplace_cdf("x", 0.5) == 1.0
    assert post.laplace_cdf("x", -3.0) == 0.0
    assert post.laplace_cdf("x", 0.1 + 0.4 * expit(mode)) == pytest.approx(0.5, abs=1e-12)  # mode = median
    assert math.isnan(post.laplace_cdf("y", value)) and math.isnan(post.cdf("y", value))


def test_a_mixture_over_nodes_weighs_each_nodes_normal():
    post = SharedPosterior(
        ("x",),
        np.zeros(1),
        np.ones(1),
        np.array([[-1.0], [2.0]]),
        np.array([[[0.25]], [[1.0]]]),
        np.array([0.25, 0.75]),
    )
    value = float(expit(0.3))
    expected = 0.25 * ndtr((0.3 + 1.0) / 0.5) + 0.75 * ndtr((0.3 - 2.0) / 1.0)
    assert post.laplace_cdf("x", value) == pytest.approx(expected, abs=1e-12)
    grid = np.linspace(0.001, 0.999, 200)
    assert np.all(np.diff([post.laplace_cdf("x", v) for v in grid]) >= 0)


def test_a_flat_or_curving_down_direction_gets_the_priors_variance_not_an_infinite_one(accidents, vehicles):
    space = Space.of(design_from_table(accidents, vehicles))
    d = len(space.names)
    rotation = np.linalg.qr(np.random.default_rng(2).normal(size=(d, d)))[0]
    curvature = rotation @ np.diag([4.0, -1.0, 0.0, 1e-9, 2.0][:d]) @ rotation.T
    post = SharedPosterior.of(space, None, "none", [0.0], [np.zeros(d)], [curvature], [0.0])
    cov = post.covariances[0]
    assert np.allclose(cov, cov.T, atol=1e-15)
    expected = np.sort([0.25, math.pi**2 / 3, math.pi**2 / 3, math.pi**2 / 3, 0.5][:d])
    assert np.linalg.eigvalsh(cov) == pytest.approx(expected, rel=1e-9)


def test_the_reweighted_posterior_agrees_with_a_wide_independent_importance_sample_on_table_1(
    accidents, vehicles
):
    """The reweighted marginal against a reference drawn from another proposal (Student-t with 2
    degrees of freedom and 3 times Laplace's scale): the CDF at the reference's quartiles within 4
    standard errors of the two samples (from their effective sizes), at the default draws and at
    ten times them. On Table 1 the reweighted medians are those of the nested sampler (mu_icy 0.239,
    tau 0.375, against Laplace's 0.214 and 0.324)."""
    design = design_from_table(accidents, vehicles)
    base = fit(design)
    post = effect_evidence(design, "none", base.params).shared
    theta, w = post.reweighted()
    assert w.sum() == pytest.approx(1.0, abs=1e-12) and np.all(w >= 0) and post.effective_size() > 200
    rng = np.random.default_rng(11)
    proposal = multivariate_t(loc=post.modes[0], shape=9.0 * post.covariances[0], df=2)
    u = proposal.rvs(size=20000, random_state=rng)
    log_w = log_posterior_many(post.space, design, "none", 0.0, u) - proposal.logpdf(u)
    ref_w = np.exp(log_w - logsumexp(log_w))
    ref_theta = post.low + post.span * expit(u)
    ref_ess = 1.0 / np.sum(ref_w**2)
    assert ref_ess > 1000
    for n in (sbc_draws := IMPORTANCE_DRAWS, 10 * sbc_draws):
        theta, w = post.reweighted(n)
        ess = post.effective_size(n)
        for j in range(len(post.names)):
            order = np.argsort(ref_theta[:, j])
            for q in (0.25, 0.5, 0.75):
                value = ref_theta[order, j][np.searchsorted(np.cumsum(ref_w[order]), q)]
                tolerance = 4 * math.sqrt(q * (1 - q) * (1 / ess + 1 / ref_ess))
                assert np.sum(w[theta[:, j] <= value]) == pytest.approx(q, abs=tolerance), (n, j, q)
    # The reweighting is what moves it to the reference: Laplace's normals are off at the medians.
    for j, name in enumerate(post.names):
        order = np.argsort(ref_theta[:, j])
        median = ref_theta[order, j][np.searchsorted(np.cumsum(ref_w[order]), 0.5)]
        if name in ("mu_icy", "tau"):
            assert abs(post.cdf(name, median) - 0.5) < abs(post.laplace_cdf(name, median) - 0.5) - 0.05
    again = effect_evidence(design, "none", base.params).shared
    assert again.cdf("tau", 0.3) == post.cdf("tau", 0.3)  # the draws' seed is fixed
    with pytest.raises(ValueError, match="no design to reweight on: use laplace_cdf"):
        one_node(0.0, 1.0).cdf("x", 0.5)


def test_log_posterior_many_equals_the_point_by_point_value(accidents, vehicles):
    design = design_from_table(accidents, vehicles)
    space = Space.of(design)
    u = np.random.default_rng(3).normal(size=(5, len(space.names)))
    cache = np.full(design.n, np.nan)
    for effect, m in (("none", 0.0), ("struck_rolling", 0.5)):
        each = [log_posterior_and_grad(space, design, effect, m, x, cache)[0] for x in u]
        assert log_posterior_many(space, design, effect, m, u) == pytest.approx(each, abs=1e-6)


def test_the_evidence_carries_the_shared_posterior_of_table_1(accidents, vehicles):
    design = design_from_table(accidents, vehicles)
    base = fit(design)
    none = effect_evidence(design, "none", base.params)
    rolling = effect_evidence(design, "struck_rolling", base.params)
    assert none.shared.names == tuple(BASE) and len(none.shared.weights) == 1
    assert len(rolling.shared.weights) == len(
        rolling.nodes
    ) and rolling.shared.weights.sum() == pytest.approx(1)
    for ev in (none, rolling):
        for name in BASE:
            low, high = PLAUSIBLE[name]
            values = [ev.shared_cdf(name, v) for v in np.linspace(low, high, 30)]
            assert values[0] == 0.0 and values[-1] == 1.0 and np.all(np.diff(values) >= -1e-15)
    # Each node's weight is its share of the magnitude's posterior: log Z there times its trapezoid width.
    xs = rolling.nodes
    widths = np.diff(xs, prepend=xs[0]) / 2 + np.diff(xs, append=xs[-1]) / 2
    expected = np.exp(rolling.node_log_z - rolling.node_log_z.max()) * widths
    assert np.allclose(rolling.shared.weights, expected / expected.sum(), rtol=1e-12, atol=1e-15)


def runs_with_pits(pits_by_parameter, in_set=True, mass=0.9):
    n = len(next(iter(pits_by_parameter.values())))
    frame = pd.DataFrame({f"pit_{k}": v for k, v in pits_by_parameter.items() if k != "magnitude"})
    frame["true_pit"] = pits_by_parameter.get("magnitude", np.full(n, np.nan))
    frame["truth_in_set"] = in_set
    frame["set_mass"] = mass
    return frame


def test_uniform_ranks_pass_and_overconfident_ones_fail():
    rng = np.random.default_rng(0)
    good = sbc.summarize_sbc(runs_with_pits({k: rng.uniform(size=400) for k in sbc.PARAMETERS}))
    assert all(p > 0.01 for p in good["uniformity_p"].values())
    table = good["parameters"].set_index("parameter")
    assert table["coverage_50"].between(0.42, 0.58).all() and table["coverage_90"].between(0.85, 0.95).all()
    # A posterior too narrow puts the truth in its tails: ranks pile up at 0 and 1.
    narrow = {k: np.where(rng.uniform(size=400) < 0.5, 0.02, 0.98) * rng.uniform(0.9, 1.0, 400) for k in BASE}
    bad = sbc.summarize_sbc(runs_with_pits(narrow))
    assert all(bad["uniformity_p"][k] < 0.01 for k in BASE)
    assert (bad["parameters"].set_index("parameter").loc[list(BASE), "coverage_90"] < 0.5).all()
    assert bad["parameters"].set_index("parameter").loc["magnitude", "runs"] == 0


def test_the_sentence_names_every_parameter_and_the_worst():
    rng = np.random.default_rng(1)
    pits = {k: rng.uniform(size=60) for k in sbc.PARAMETERS}
    pits["tau"] = np.full(60, 0.99)
    text = sbc.sbc_sentence(sbc.summarize_sbc(runs_with_pits(pits, in_set=[True] * 54 + [False] * 6)), 60)
    assert "(60 runs, every truth drawn from the analysis' priors)" in text
    assert "1 of 6 parameters at p <= 0.01; the lowest p is tau's" in text
    assert "held the truth in 90% of 60 runs" in text
