"""Simulation-based calibration (lib.gap.validation.sbc) and the shared parameters' posterior it ranks."""

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import expit, ndtr

from lib.gap.inference.evidence import effect_evidence
from lib.gap.inference.fitting import fit
from lib.gap.inference.laplace import SharedPosterior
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
        ("x",), np.array([low]), np.array([span]), np.array([[mode]]), np.array([[scale]]), np.ones(1)
    )


@settings(max_examples=60, deadline=None)
@given(st.floats(-4, 4), st.floats(0.05, 3), st.floats(0.001, 0.999))
def test_one_laplace_normal_in_logit_coordinates_gives_the_normal_cdf_of_the_logit(mode, scale, share):
    post = one_node(mode, scale, low=0.1, span=0.4)
    value = 0.1 + 0.4 * share
    expected = ndtr((math.log(share / (1 - share)) - mode) / scale)
    assert post.cdf("x", value) == pytest.approx(expected, abs=1e-12)
    assert post.cdf("x", 0.1) == 0.0 and post.cdf("x", 0.5) == 1.0 and post.cdf("x", -3.0) == 0.0
    assert post.cdf("x", 0.1 + 0.4 * expit(mode)) == pytest.approx(0.5, abs=1e-12)  # the mode is the median
    assert math.isnan(post.cdf("y", value))


def test_a_mixture_over_nodes_weighs_each_nodes_normal():
    post = SharedPosterior(
        ("x",),
        np.zeros(1),
        np.ones(1),
        np.array([[-1.0], [2.0]]),
        np.array([[0.5], [1.0]]),
        np.array([0.25, 0.75]),
    )
    value = float(expit(0.3))
    expected = 0.25 * ndtr((0.3 + 1.0) / 0.5) + 0.75 * ndtr((0.3 - 2.0) / 1.0)
    assert post.cdf("x", value) == pytest.approx(expected, abs=1e-12)
    grid = np.linspace(0.001, 0.999, 200)
    assert np.all(np.diff([post.cdf("x", v) for v in grid]) >= 0)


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
