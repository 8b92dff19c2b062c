"""speed_step_kmh in the diagnosis' design and the generator (issue 13): a measured speed (step 0)
makes the speed's integral a point, and the likelihood still works."""

import numpy as np

from lib.gap.design import design_from_table
from lib.gap.likelihood import Params, loglik
from lib.gap.synth import generate


def test_step_zero_collapses_the_speed_range_and_the_likelihood_is_its_limit(accidents, vehicles):
    measured = accidents.assign(speed_step_kmh=0.0)
    tiny = accidents.assign(speed_step_kmh=1e-6)
    d0, dt, d10 = (design_from_table(t, vehicles) for t in (measured, tiny, accidents))
    np.testing.assert_array_equal(d0.speed_lo, d0.speed_hi)
    np.testing.assert_allclose(d10.speed_hi - d10.speed_lo, 10 / 3.6)
    p = Params(0.15, 0.25, 0.3, 0.15, 0.12, "none", 0.0)
    ll0, llt, ll10 = loglik(p, d0), loglik(p, dt), loglik(p, d10)
    assert np.isfinite(ll0).all()
    np.testing.assert_allclose(ll0, llt, atol=1e-5)  # the Gauss-Legendre nodes coincide: a point
    assert not np.allclose(ll0, ll10)


def test_mixed_steps_per_accident(accidents, vehicles):
    steps = np.where(accidents["case"] % 2 == 0, 0.0, 20.0)
    d = design_from_table(accidents.assign(speed_step_kmh=steps), vehicles)
    np.testing.assert_allclose((d.speed_hi - d.speed_lo) * 3.6, steps)  # every speed >= 20 km/h


def test_the_generator_records_the_speed_on_the_design_rows_step(accidents, vehicles):
    measured = accidents.assign(speed_step_kmh=0.0)
    table, _, latents = generate(measured, vehicles, "none", n=18, seed=3)
    assert (table["speed_step_kmh"] == 0.0).all()
    np.testing.assert_allclose(table["striking_speed_kmh"], latents["true_speed_kmh"], rtol=1e-12)
    table, _, latents = generate(accidents.assign(speed_step_kmh=4.0), vehicles, "none", n=18, seed=3)
    assert (np.abs(latents["true_speed_kmh"] - table["striking_speed_kmh"]) <= 2.0).all()
    plain, _, _ = generate(accidents, vehicles, "none", n=18, seed=3)
    assert "speed_step_kmh" not in plain  # a table without the column stays in the fixed schema
