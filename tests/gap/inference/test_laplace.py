"""Laplace's method in logit coordinates (lib.gap.inference.laplace): the prior's density, the space,
the gradient, the mode, and the limits where nothing is integrated."""

import numpy as np
import pytest
from scipy.special import expit

from lib.gap.inference.laplace import (
    Space,
    acted_probability,
    laplace_log_z,
    log_logistic_density,
    log_posterior_and_grad,
    positive_definite,
)
from lib.gap.model.likelihood import Params, loglik
from lib.ranges import BASE, PLAUSIBLE


def test_the_logistic_density_is_the_uniform_prior_and_stable_far_out():
    u = np.linspace(-12.0, 12.0, 49)  # beyond, the reference itself loses digits to 1 - s
    s = expit(u)
    np.testing.assert_allclose(log_logistic_density(u), np.log(s * (1 - s)), rtol=1e-10)
    far = log_logistic_density(np.array([-800.0, 800.0]))
    assert np.all(np.isfinite(far)) and far == pytest.approx([-800.0, -800.0])
    # Its integral over the line is 1 (a density), as the uniform's over its range.
    x = np.linspace(-40, 40, 200_001)
    assert np.trapezoid(np.exp(log_logistic_density(x)), x) == pytest.approx(1.0, abs=1e-9)


def test_positive_definite_floors_the_eigenvalues_only():
    rot = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    a = rot @ np.diag([2.0, -1.0]) @ rot.T
    fixed, w = positive_definite(a, floor=0.05)
    assert w.tolist() == pytest.approx([0.05, 2.0])
    np.testing.assert_allclose(fixed, rot @ np.diag([2.0, 0.05]) @ rot.T, atol=1e-12)
    np.testing.assert_allclose(positive_definite(np.diag([3.0, 1.0]))[0], np.diag([3.0, 1.0]))


def test_the_space_leaves_out_fixed_and_absent_parameters_and_round_trips(null_design, null_base):
    full = Space.of(null_design)
    assert full.names == BASE
    assert Space.of(null_design, fixed={"tau": 0.3}).names == tuple(k for k in BASE if k != "tau")
    icy = null_design.take(np.flatnonzero(null_design.surface == 0))
    assert "mu_snowy" not in Space.of(icy).names
    held = Space.of(null_design, fixed={"tau": 0.3}).params(np.zeros(4), "none", 0.0)
    assert held.tau == 0.3 and held.mu_icy == pytest.approx(sum(PLAUSIBLE["mu_icy"]) / 2)  # u = 0: mid-range
    back = full.params(full.to_u(null_base.params), "none", 0.0)
    for k in BASE:
        assert getattr(back, k) == pytest.approx(getattr(null_base.params, k), rel=1e-12)


def test_the_log_posterior_gradient_agrees_with_finite_differences(null_design, null_base):
    space = Space.of(null_design)
    u = space.to_u(null_base.params) + np.array([0.3, -0.2, 0.1, 0.4, -0.3])
    cache = np.full(null_design.n, np.nan)
    _, grad = log_posterior_and_grad(space, null_design, "struck_rolling", 0.3, u, cache)
    h = 1e-5
    for j in range(u.size):
        e = np.zeros(u.size)
        e[j] = h
        up = log_posterior_and_grad(space, null_design, "struck_rolling", 0.3, u + e, cache)[0]
        down = log_posterior_and_grad(space, null_design, "struck_rolling", 0.3, u - e, cache)[0]
        assert grad[j] == pytest.approx((up - down) / (2 * h), rel=1e-3, abs=1e-3), space.names[j]


def test_the_mode_is_where_the_gradient_vanishes(null_design, null_base):
    space = Space.of(null_design)
    cache = np.full(null_design.n, np.nan)
    log_z, u, curvature, log_det = laplace_log_z(
        space, null_design, "none", 0.0, space.to_u(null_base.params), cache
    )
    value, grad = log_posterior_and_grad(space, null_design, "none", 0.0, u, cache)
    assert np.abs(grad).max() < 1e-2
    assert np.all(np.linalg.eigvalsh(curvature) > 0)  # a maximum
    assert log_z == pytest.approx(value + 2.5 * np.log(2 * np.pi) - 0.5 * log_det)


def test_with_every_parameter_known_the_evidence_is_the_likelihood(null_design):
    known = {"mu_icy": 0.15, "mu_snowy": 0.22, "tau": 0.3, "e0": 0.15, "sigma_d": 0.1}
    space = Space.of(null_design, fixed=known)
    log_z, u, _, log_det = laplace_log_z(
        space, null_design, "none", 0.0, np.zeros(0), np.full(null_design.n, np.nan)
    )
    assert u.size == 0 and log_det == 0.0
    assert log_z == pytest.approx(loglik(Params(**known), null_design).sum(), rel=1e-12)


def test_an_effect_that_does_not_act_leaves_each_accident_its_prior_share(null_design, null_base):
    # At its null magnitude the effect's likelihood is the baseline's: the posterior share is the prior.
    params = Params(*[getattr(null_base.params, k) for k in BASE], effect="struck_rolling", magnitude=0.0)
    np.testing.assert_allclose(acted_probability(0.3, params, null_design), 0.3, rtol=1e-12)
    moved = Params(*[getattr(null_base.params, k) for k in BASE], effect="struck_rolling", magnitude=0.8)
    acted = acted_probability(0.3, moved, null_design)
    assert np.all((acted >= 0) & (acted <= 1)) and acted.mean() < 0.3  # a null table: the effect fits worse


def test_under_student_t_errors_the_hessian_holds_the_quadrature_nodes(accidents, vehicles):
    # Table 1 at 1.24 degrees of freedom: with the nodes free to move between the finite differences,
    # the Hessian had a negative eigenvalue (floored) and the evidence came out 9.3 nats above its
    # neighbours'; with the nodes held (node_records), it lies between them.
    from lib.gap.inference.fitting import fit
    from lib.gap.inference.laplace import Space, laplace_log_z, minus_hessian, node_records
    from lib.gap.model.design import design_from_table

    plain = design_from_table(accidents, vehicles)
    start = fit(plain).params
    log_z = {}
    for dof in (1.155, 1.241, 1.334):
        d = plain.with_t_errors(dof)
        space = Space.of(d)
        assert node_records(space, d) is not None and node_records(space, plain) is None
        z, u, curvature, _ = laplace_log_z(space, d, "none", 0.0, space.to_u(start), np.full(d.n, np.nan))
        log_z[dof] = z
        assert np.linalg.eigvalsh(curvature).min() > 0.1
        wide = minus_hessian(space, d, "none", 0.0, u, np.full(d.n, np.nan), step=1e-3)
        np.testing.assert_allclose(np.linalg.eigvalsh(wide), np.linalg.eigvalsh(curvature), rtol=0.05)
    assert abs(log_z[1.241] - 0.5 * (log_z[1.155] + log_z[1.334])) < 0.2
