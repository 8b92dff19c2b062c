"""Maximum-likelihood calibration (lib.gap.inference.fitting): what it recovers, its bounds, nesting."""

from dataclasses import replace

import numpy as np
import pytest

from lib import gap
from lib.gap.inference.fitting import bounds, fit, fit_box, fit_nested, null_magnitude, profile_interval
from lib.gap.model import effects
from lib.gap.model.likelihood import loglik
from lib.gap.model.synth import Truth, generate
from lib.ranges import BASE, PHYSICAL, PLAUSIBLE


# The fit recovers the truth; its cross-validated residuals are as wide as it says.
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


def test_every_effect_vanishes_at_its_null_magnitude(null_design, null_base):
    base = loglik(null_base.params, null_design)
    for eid in [*effects.MENU, *effects.PROBES]:
        at_null = replace(null_base.params, effect=eid, magnitude=null_magnitude(eid))
        np.testing.assert_allclose(loglik(at_null, null_design), base, rtol=0, atol=1e-9, err_msg=eid)
    assert null_magnitude("none") == 0.0


def test_bounds_and_the_box_of_a_design_on_one_surface(null_design):
    assert bounds("none") == [PLAUSIBLE[k] for k in BASE]
    assert bounds("none", "physical") == [PHYSICAL[k] for k in BASE]
    spec = effects.get("lockup_delay")
    assert bounds("lockup_delay")[-1] == (spec.lower, spec.upper) and len(bounds("lockup_delay")) == 6
    icy = null_design.take(np.flatnonzero(null_design.surface == 0))
    x = np.array([0.2, 0.3, 0.2, 0.1, 0.1, 0.4])
    box = fit_box(icy, "lockup_delay", x, fixed_magnitude=0.4)
    assert box[1] == (0.3, 0.3) and box[5] == (0.4, 0.4)  # no snowy accident: its median held
    assert box[0] == PLAUSIBLE["mu_icy"]


def test_a_fit_stays_in_its_box_and_a_nested_fit_never_loses(null_design, null_base):
    for k, (low, high) in zip(BASE, bounds("none"), strict=True):
        assert low <= getattr(null_base.params, k) <= high
    assert null_base.converged and null_base.loglik == pytest.approx(
        loglik(null_base.params, null_design).sum()
    )
    for eid in ("struck_rolling", "restitution_speed"):
        nested = fit_nested(null_design, null_base, eid)
        assert nested.params.effect == eid and nested.loglik >= null_base.loglik
    held = fit(null_design, "struck_rolling", start=null_base.params, fixed_magnitude=0.0)
    assert held.params.magnitude == 0.0 and held.loglik == pytest.approx(null_base.loglik, abs=1e-6)


def test_the_profile_interval_holds_the_best_magnitude(tables, vehicles):
    d = gap.design_from_table(tables["rolling"], vehicles)  # struck_rolling at 0.6
    best = fit_nested(d, fit(d), "struck_rolling")
    low, high = profile_interval(d, "struck_rolling", best)
    spec = effects.get("struck_rolling")
    assert spec.lower <= low < best.params.magnitude < high <= spec.upper
    assert low < 0.6 < high


@pytest.mark.parametrize("fraction", [0.2, 0.6])
def test_a_mixture_fit_maximises_the_mixtures_own_likelihood(null_design, null_base, fraction):
    # Each accident has the effect with probability f: the fit's log-likelihood is the sum of
    # log((1 - f) p_i(0) + f p_i(m)) at its parameters, and it is no lower there than at the fit
    # of the effect in every accident (where the per-accident probabilities used to be read).
    effect, magnitude = "struck_rolling", 0.6
    start = replace(null_base.params, effect=effect, magnitude=magnitude)
    everywhere = fit(null_design, effect, start=start, fixed_magnitude=magnitude)
    mixed = fit(null_design, effect, start=start, fixed_magnitude=magnitude, fraction=fraction)

    def mixture_loglik(params):
        with_effect = loglik(params, null_design)
        without = loglik(replace(params, effect="none", magnitude=0.0), null_design)
        return float(np.sum(np.logaddexp(np.log1p(-fraction) + without, np.log(fraction) + with_effect)))

    assert mixed.loglik == pytest.approx(mixture_loglik(mixed.params), abs=1e-6)
    assert mixed.params.magnitude == magnitude
    assert mixed.loglik >= mixture_loglik(everywhere.params) - 1e-6
