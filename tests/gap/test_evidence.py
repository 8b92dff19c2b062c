"""Evidence, Bayes factors and the posterior over the models."""

import math
from dataclasses import replace

import numpy as np
import pytest

from lib import gap
from lib.gap import effects
from lib.gap.evidence import effect_evidence, menu_evidence
from lib.gap.posterior import expected_calibration_error, model_posterior, prior_shares
from lib.gap.power import accidents_for
from lib.gap.rates import paired_ratio, wilson
from lib.gap.reference import importance_log_z
from lib.gap.synth import generate
from lib.ranges import MAGNITUDES


@pytest.fixture(scope="module")
def tables(accidents, vehicles):
    return {
        "real": accidents,
        "null": generate(accidents, vehicles, "none", seed=5)[0],
        "rolling": generate(accidents, vehicles, "struck_rolling", magnitude=0.6, seed=2)[0],
    }


def reference_log_bf(design, effect, start, n_nodes=12, n=3000):
    """The Bayes factor by importance sampling at Gauss-Legendre nodes of the magnitude (the reference)."""
    low, high = MAGNITUDES[effect].realistic
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    ms = low + (high - low) * (x + 1) / 2
    log_z = [importance_log_z(design, effect, start, magnitude=m, n=n, seed=j)[0] for j, m in enumerate(ms)]
    log_z0 = importance_log_z(design, "none", start, n=4 * n, seed=99)[0]
    return float(np.log(np.sum(np.exp(np.array(log_z) - log_z0) * w / 2)))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,effect",
    [
        ("real", "restitution_speed"),
        ("real", "lockup_delay"),
        ("null", "speed_bias"),
        ("rolling", "struck_rolling"),
    ],
)
def test_bayes_factors_match_importance_sampling(tables, vehicles, name, effect):
    d = gap.design_from_table(tables[name], vehicles)
    base = gap.fit(d)
    ours = effect_evidence(d, effect, base.params).log_bf
    assert ours == pytest.approx(reference_log_bf(d, effect, base.params), abs=0.15)


def test_laplace_underestimates_the_absolute_evidence_by_a_stated_amount(tables, vehicles):
    """The common error that cancels in Bayes factors (module text of lib.gap.evidence)."""
    d = gap.design_from_table(tables["null"], vehicles)
    base = gap.fit(d)
    laplace = effect_evidence(d, "none", base.params).log_z
    reference, se, ess = importance_log_z(d, "none", base.params, n=20000)
    assert se < 0.03 and ess > 1000
    assert -1.0 < laplace - reference < 0.0


def test_an_effect_at_zero_is_the_baseline(tables, vehicles):
    d = gap.design_from_table(tables["null"], vehicles)
    base = gap.fit(d)
    ev = menu_evidence(d, base.params, list(effects.MENU))
    for eid in effects.MENU:
        assert ev[eid].nodes[0] == 0.0 and ev[eid].node_log_z[0] == ev["none"].log_z
        assert ev[eid].log_z == pytest.approx(ev["none"].log_z + ev[eid].log_bf)
        assert np.trapezoid(ev[eid].density, ev[eid].grid) == pytest.approx(1.0, abs=1e-6)


def test_posterior_sums_to_one_and_the_detection_ignores_the_prior_of_none(tables, vehicles):
    d = gap.design_from_table(tables["rolling"], vehicles)
    base = gap.fit(d)
    even = model_posterior(d, base.params)
    sceptic = model_posterior(d, base.params, prior_none=0.9)
    for post in (even, sceptic):
        assert sum(post.probabilities.values()) == pytest.approx(1.0)
        assert sum(post.phase_posterior().values()) == pytest.approx(1.0)
        assert sum(post.vehicle_posterior().values()) == pytest.approx(1.0)
    assert sceptic.statistic == pytest.approx(even.statistic)
    assert sceptic.probabilities["none"] > even.probabilities["none"]
    odds = even.probabilities["struck_rolling"] / even.probabilities["none"]
    assert odds == pytest.approx(math.exp(even.log_bf["struck_rolling"]))  # equal prior shares
    assert even.best_effect() == "struck_rolling"
    assert even.phase_posterior()["post_impact"] == pytest.approx(even.probabilities["struck_rolling"])


def test_credible_set_is_the_fewest_models_reaching_the_level(tables, vehicles):
    d = gap.design_from_table(tables["null"], vehicles)
    post = model_posterior(d, gap.fit(d).params)
    chosen = post.credible_set(0.9)
    ranked = [p for _, p in post.ranked()]
    assert sum(post.probabilities[k] for k in chosen) >= 0.9 - 1e-12
    assert sum(ranked[: len(chosen) - 1]) < 0.9  # one fewer does not reach it
    # An effect the data cannot tell from the baseline keeps about its prior share and stays in the set.
    assert "speed_bias" in chosen and abs(post.log_bf["speed_bias"]) < 1.5


def test_upper_limits_and_intervals_lie_in_the_prior_range(tables, vehicles):
    d = gap.design_from_table(tables["rolling"], vehicles)
    post = model_posterior(d, gap.fit(d).params)
    for eid in effects.MENU:
        low, high = MAGNITUDES[eid].realistic
        lo, mid, hi = post.interval(eid)
        assert low <= lo <= mid <= hi <= high
        assert post.evidences[eid].cdf(post.upper_limit(eid)) == pytest.approx(0.9, abs=1e-6)
    assert post.interval("struck_rolling")[0] < 0.6 < post.interval("struck_rolling")[2]


def test_prior_shares_and_bad_priors():
    shares = prior_shares(["a", "b"], 0.5)
    assert shares == {"none": 0.5, "a": 0.25, "b": 0.25}
    assert prior_shares(["a", "b"])["none"] == pytest.approx(1 / 3)
    for bad in (0.0, 1.0, -0.1, 1.5):
        with pytest.raises(ValueError, match="strictly between 0 and 1"):
            prior_shares(["a"], bad)


def test_expected_calibration_error():
    p = np.array([0.05, 0.15, 0.95, 0.85])
    assert expected_calibration_error(p, [0, 0, 1, 1])[0] == pytest.approx(0.1)
    ece, table = expected_calibration_error(np.full(100, 0.3), np.r_[np.ones(30), np.zeros(70)])
    assert ece == pytest.approx(0.0) and table[0]["count"] == 100


def test_rates_and_paired_ratio():
    low, high = wilson(5, 10)
    assert low < 0.5 < high and wilson(0, 0)[0] != wilson(0, 0)[0]  # NaN without trials
    ours = np.array([1, 1, 0, 1, 0, 1], bool)
    ref = np.array([1, 1, 1, 1, 0, 0], bool)
    r = paired_ratio(ours, ref, seed=1)
    assert r["ratio"] == pytest.approx(1.0) and r["ours_only"] == 1 and r["reference_only"] == 1
    assert r["low"] <= 1.0 <= r["high"]


def test_accidents_for_90_percent_follows_the_noncentral_chi_square():
    from scipy.stats import ncx2

    lr_top = np.full(8, 6.0)  # lambda = 5 at the design's 18 accidents
    n = accidents_for(0.9, lr_top, excess=np.zeros(8), critical=3.0, n_design=18)
    assert n > 18 and ncx2.sf(6.0, 1, 5.0 * n / 18) >= 0.9 > ncx2.sf(6.0, 1, 5.0 * (n - 1) / 18)
    assert accidents_for(0.9, np.full(8, 60.0), np.zeros(8), 3.0, 18) == 18  # the design suffices
    assert accidents_for(0.9, np.full(8, 0.5), np.zeros(8), 3.0, 18) is None  # no growth: never
    assert accidents_for(0.9, np.full(8, 1.02), np.zeros(8), 3.0, 18) is None  # more than 1,000


def test_yardstick_knows_tau_and_sigma(accidents, vehicles):
    from lib.gap.yardstick import known, oracle_decision, semi_oracle

    table, truth, _ = generate(accidents, vehicles, "struck_rolling", magnitude=0.7, seed=21)
    post = semi_oracle(table, vehicles, truth)
    assert known(truth) == {"tau": truth.tau, "sigma_d": truth.sigma_d}
    assert oracle_decision(post, threshold=1.0) == "struck_rolling"
    assert oracle_decision(post, threshold=post.statistic + 1.0) == "none"
    assert replace(truth, noise_scale=1.5).sigma_d * 1.5 == known(replace(truth, noise_scale=1.5))["sigma_d"]
