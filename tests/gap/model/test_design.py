"""An accident table as the diagnosis sees it (lib.gap.model.design): refusals, the speed step, a
measured friction, the packed rows."""

import numpy as np
import pytest

from lib import gap
from lib.data import DataError
from lib.gap.model import layout
from lib.gap.model.design import design_from_table
from lib.gap.model.likelihood import Params, loglik


def test_too_few_accidents_or_a_moving_struck_car(accidents, vehicles):
    with pytest.raises(DataError, match="at least 6"):
        gap.design_from_table(accidents.head(5), vehicles)
    moving = accidents.copy()
    moving.attrs = accidents.attrs
    moving.loc[3, "struck_speed_kmh"] = 10.0
    with pytest.raises(DataError, match="case 4.*struck_speed_kmh"):
        gap.design_from_table(moving, vehicles)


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


def test_a_measured_friction_must_be_positive(null_design):
    with pytest.raises(ValueError, match="positive"):
        null_design.with_friction(np.full(null_design.n, -0.1))
    with pytest.raises(ValueError, match="positive"):
        null_design.with_friction(np.full(null_design.n, 0.2), 0.0)


def test_rows_pack_each_accident_in_the_layout_s_columns(null_design):
    d = null_design
    rows = d.rows(use1=False)
    for column, values in (
        (layout.A_SURFACE, d.surface),
        (layout.A_BRAKING, d.braking),
        (layout.A_M1, d.m1),
        (layout.A_M2, d.m2),
        (layout.A_D1, d.d1),
        (layout.A_D2, d.d2),
    ):
        np.testing.assert_array_equal(rows[:, column], values)
    assert (rows[:, layout.A_USE1] == 0).all() and (rows[:, layout.A_USE2] == 1).all()
    # Not measured: a placeholder friction of 1 with a log-sd of 0 (the kernels skip it).
    assert (rows[:, layout.A_MU_MEASURED] == 1.0).all() and (rows[:, layout.A_MU_LOG_SD] == 0.0).all()
    mu = np.full(d.n, np.nan)
    mu[[0, 4]] = (0.12, 0.3)
    measured = d.with_friction(mu, 0.2).rows()
    assert measured[[0, 4], layout.A_MU_MEASURED].tolist() == [0.12, 0.3]
    assert measured[[0, 4, 1], layout.A_MU_LOG_SD].tolist() == [0.2, 0.2, 0.0]


def test_take_and_the_speed_nodes(null_design):
    d = null_design.with_friction(np.full(null_design.n, 0.2), 0.15)
    sub = d.take([2, 0])
    assert sub.case.tolist() == [d.case[2], d.case[0]] and sub.mu_log_sd == 0.15 and sub.n == 2
    plain, measured = null_design.speed_nodes, d.speed_nodes
    assert plain.shape == (d.n, 4) and measured.shape == (d.n, 16)  # sharper with a measured friction
    for nodes in (plain, measured):
        assert (nodes > d.speed_lo[:, None]).all() and (nodes < d.speed_hi[:, None]).all()
        np.testing.assert_allclose(nodes.mean(axis=1), 0.5 * (d.speed_lo + d.speed_hi))  # symmetric


def test_student_t_errors_are_packed_and_kept_and_bad_degrees_of_freedom_refused(null_design):
    import math

    from scipy.special import betaln

    assert (null_design.rows()[:, layout.A_T_DOF] == 0.0).all()  # Gaussian unless asked
    heavy = null_design.with_t_errors(3.0)
    rows = heavy.rows()
    assert (rows[:, layout.A_T_DOF] == 3.0).all()
    np.testing.assert_allclose(rows[:, layout.A_T_LOG_BETA], betaln(1.5, 0.5), rtol=1e-12)
    assert heavy.take([1, 0]).t_dof == 3.0 and heavy.with_t_errors(0.0).t_dof == 0.0
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="degrees of freedom must be positive"):
            null_design.with_t_errors(bad)
