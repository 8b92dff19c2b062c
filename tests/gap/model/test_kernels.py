"""The diagnosis' compiled kernels (lib.gap.model._integrand and _kernels): the quadrature against fine
references, the analytic gradients against finite differences."""

import math
from dataclasses import replace

import numpy as np
import pytest

from lib import gap
from lib.gap.model import _integrand as I
from lib.gap.model import effects, likelihood
from lib.gap.model.design import design_from_table
from lib.gap.model.likelihood import Params, loglik, loglik_and_grad
from lib.gap.model.synth import generate


def brute_loglik(p, design, n=6000):
    """The same marginal likelihood by a fine trapezoid rule in log z (the reference)."""
    t = np.linspace(math.log(1e-4), math.log(400.0), n)
    speeds = likelihood.speed_nodes(design)
    th, rows = p.kernel_vector(), design.rows()
    out = []
    for i in range(design.n):
        median = p.mu_snowy if design.surface[i] == 1 else p.mu_icy
        num = den = 0.0
        for k in range(speeds.shape[1]):
            vals = np.array([I.log_integrand(p.code, th, rows[i], speeds[i, k], tt)[0] for tt in t])
            num += I.LEGENDRE_W[k] * np.trapezoid(np.exp(vals), t)
            mu_c = I.point(p.code, th, rows[i], speeds[i, k], 0.0)[0]
            den += (
                I.LEGENDRE_W[k]
                * 0.5
                * math.erfc(-(math.log(mu_c) - math.log(median)) / (p.tau * math.sqrt(2)))
            )
        out.append(math.log(num) - math.log(den))
    return np.array(out)


def assert_gradient_equals_differences(p, design, rel):
    """The analytic gradient of the summed log-likelihood against central differences, each parameter."""
    _, g = loglik_and_grad(p, design)
    x = p.vector()
    for j in range(x.size):
        h = 1e-6 * max(abs(x[j]), 0.05)
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        fd = (
            loglik(Params.from_vector(up, p.effect), design).sum()
            - loglik(Params.from_vector(down, p.effect), design).sum()
        ) / (2 * h)
        assert g[:, j].sum() == pytest.approx(fd, rel=rel, abs=0.05), j


@pytest.mark.parametrize(
    "effect,magnitude", [("none", 0.0), ("struck_rolling", 0.4), ("restitution_speed", 0.15)]
)
def test_quadrature_matches_a_fine_reference(accidents, vehicles, effect, magnitude):
    for table in (accidents, generate(accidents, vehicles, "none", seed=1)[0]):
        d = design_from_table(table, vehicles)
        p = Params(0.15, 0.25, 0.3, 0.15, 0.12, effect, magnitude)
        np.testing.assert_allclose(loglik(p, d), brute_loglik(p, d), atol=0.03)


@pytest.mark.parametrize("effect", ["none", *effects.MENU])
def test_analytic_gradient_equals_finite_differences(accidents, vehicles, effect):
    d = design_from_table(generate(accidents, vehicles, "none", seed=2)[0], vehicles)
    magnitude = 0.5 * sum(effects.get(effect).realistic) if effect != "none" else 0.0
    assert_gradient_equals_differences(Params(0.15, 0.24, 0.25, 0.15, 0.12, effect, magnitude), d, rel=2e-3)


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
        num.append(np.trapezoid(np.exp([I.log_integrand(p.code, th, row, v, x)[0] for x in t]), t))
        mu_c = I.point(p.code, th, row, v, 0.0)[0]
        den.append(I.collision_probability(mu_c, math.log(median), p.tau))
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


# Student-t errors of the recorded distances (Design.with_t_errors).


@pytest.mark.parametrize("dof", [1.0, 3.0, 30.0])
def test_student_t_error_density_and_cdf_equal_scipy(dof):
    from scipy import stats

    for x in (-200.0, -20.0, -4.0, -1.0, -0.2, 0.0, 0.5, 2.0, 9.0):
        log_beta = I.t_log_beta(dof)
        assert I._log_t_pdf(x, dof, log_beta) == pytest.approx(stats.t.logpdf(x, dof), rel=1e-12, abs=1e-12)
        assert I._log_t_cdf(x, dof, log_beta) == pytest.approx(stats.t.logcdf(x, dof), rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("observed", [0.0, 1.3, 4.0])
def test_student_t_error_slopes_equal_finite_differences(observed):
    # Both slopes of a recorded distance's log-probability (in the true distance and in the scale),
    # censored (0 m) and not, with a gross error among them.
    se, h = I.sigma_eff(0.12), 1e-6
    for dof in (1.5, 4.0):
        log_beta = I.t_log_beta(dof)

        def logp(predicted, scale, dof=dof, log_beta=log_beta):
            return I.obs_logp(observed, predicted, scale, dof, log_beta)

        for predicted in (0.9, 1.2, 3.5):
            slope = I.obs_slope(observed, predicted, se, dof, log_beta)
            numeric = (logp(predicted + h, se) - logp(predicted - h, se)) / (2 * h)
            assert slope == pytest.approx(numeric, rel=1e-5, abs=1e-7)
            dse = I.obs_logp_dse(observed, predicted, se, dof, log_beta)
            numeric = (logp(predicted, se + h) - logp(predicted, se - h)) / (2 * h)
            assert dse == pytest.approx(numeric, rel=1e-5, abs=1e-7)


def test_student_t_errors_tend_to_gaussian_errors(accidents, vehicles):
    d = design_from_table(accidents, vehicles)
    p = Params(0.15, 0.25, 0.3, 0.15, 0.12, "none", 0.0)
    gaussian = loglik(p, d)
    # The leading difference is r^4 / (4 dof) for a residual of r scales (0.004 nats at case 2's 20);
    # the rest is the two rules' quadrature error, each within 0.03 of a fine reference.
    np.testing.assert_allclose(loglik(p, d.with_t_errors(1e7)), gaussian, atol=0.03)
    # Heavy tails: an accident far out of the model (case 2's striking car recorded at 0 m) costs
    # less under Student-t errors than under Gaussian errors.
    heavy = loglik(p, d.with_t_errors(3.0))
    worst = int(np.argmin(gaussian))
    assert heavy[worst] > gaussian[worst] + 5.0


def test_student_t_likelihood_matches_a_fine_reference(accidents, vehicles):
    # Heavy-tailed errors can make an accident's integrand in z two-peaked (the friction prior's mode
    # and the data's): the adaptive nodes must still find its integral (Table 1, with case 2).
    d = design_from_table(accidents, vehicles).with_t_errors(2.0)
    p = Params(0.15, 0.25, 0.3, 0.15, 0.12, "none", 0.0)
    np.testing.assert_allclose(loglik(p, d), brute_loglik(p, d), atol=0.03)


@pytest.mark.parametrize("table", ["real", "synthetic"])
def test_student_t_gradient_equals_finite_differences(accidents, vehicles, table):
    # Table 1, and a synthetic table where accident 5's integrand has two peaks (one where each
    # recorded distance is met). The nodes are held fixed in the gradient and move with the
    # parameters in the differences: agreement to 0.5 % (0.22 % at worst, measured).
    if table == "synthetic":
        accidents = generate(accidents, vehicles, "none", seed=2)[0]
    d = design_from_table(accidents, vehicles).with_t_errors(3.0)
    p = Params(0.15, 0.24, 0.25, 0.15, 0.12, "struck_rolling", 0.4)
    assert_gradient_equals_differences(p, d, rel=5e-3)


def test_student_t_finds_each_peak_of_a_two_peaked_integrand(accidents, vehicles):
    # Accident 5 of that synthetic table: the striking car's distance is met at t = 3.06, the struck
    # car's at t = 2.60, and the grid's best point lies by the lower peak, 4 nats under the other.
    d = design_from_table(generate(accidents, vehicles, "none", seed=2)[0], vehicles).with_t_errors(3.0)
    p = Params(0.15, 0.24, 0.25, 0.15, 0.12, "struck_rolling", 0.4)
    one = d.take([4])
    assert loglik(p, one)[0] == pytest.approx(brute_loglik(p, one)[0], abs=0.01)
