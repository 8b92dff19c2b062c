"""Planar impulse impact model: conservation laws, the 1-D limit and the sliding treatment."""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from lib.impact import (
    K_NN,
    K_NT,
    K_TT,
    N_COMPLIANCE,
    STATUS_ENERGY_CREATED,
    STATUS_NO_APPROACH,
    STATUS_OK,
    inline_impact,
    planar_impact,
    sliding_impulse,
)

mass = st.floats(500.0, 3000.0)
inertia = st.floats(300.0, 5000.0)
coord = st.floats(-3.0, 3.0)
speed = st.floats(-20.0, 20.0)
yaw = st.floats(-2.0, 2.0)
coef = st.floats(0.0, 1.0)


def cross(r, p):
    return r[..., 0] * p[..., 1] - r[..., 1] * p[..., 0]


@given(
    mass,
    inertia,
    mass,
    inertia,
    coord,
    coord,
    coord,
    coord,
    st.floats(-np.pi, np.pi),
    speed,
    speed,
    yaw,
    speed,
    speed,
    yaw,
    coef,
    st.floats(-1.0, 1.0),
    st.floats(0.0, 1.5),
)
def test_momentum_conserved_and_energy_never_silently_created(
    m1, i1, m2, i2, c1x, c1y, c2x, c2y, angle, v1x, v1y, w1, v2x, v2y, w2, e_n, e_t, mu_c
):
    # Both cars' centres of gravity and the impact centre in a fixed frame.
    g1 = np.array([c1x, c1y])
    g2 = np.array([c2x, c2y])
    centre = np.array([0.3, -0.2])
    normal = np.array([np.cos(angle), np.sin(angle)])
    r1, r2 = centre - g1, centre - g2
    v1, v2 = np.array([v1x, v1y]), np.array([v2x, v2y])
    res = planar_impact(m1, i1, m2, i2, r1, r2, normal, v1, w1, v2, w2, e_n, e_t, mu_c)
    if res.status == STATUS_NO_APPROACH:
        return
    p_before = m1 * v1 + m2 * v2
    p_after = m1 * res.v1 + m2 * res.v2
    scale = m1 * np.abs(v1).max() + m2 * np.abs(v2).max() + 1.0
    np.testing.assert_allclose(p_after, p_before, atol=1e-12 * scale)
    # Angular momentum about the origin: each car's spin plus its orbital part.
    l_before = i1 * w1 + m1 * cross(g1, v1) + i2 * w2 + m2 * cross(g2, v2)
    l_after = i1 * res.w1 + m1 * cross(g1, res.v1) + i2 * res.w2 + m2 * cross(g2, res.v2)
    assert l_after == pytest.approx(l_before, abs=1e-10 * scale * 10)
    if res.status == STATUS_OK:
        total = 0.5 * (m1 * v1 @ v1 + m2 * v2 @ v2 + i1 * w1**2 + i2 * w2**2)
        assert res.energy_change_j <= 1e-9 * max(total, 1.0)
    else:
        assert res.flags[0]


@given(
    mass,
    inertia,
    mass,
    inertia,
    coord,
    coord,
    coord,
    coord,
    st.floats(-np.pi, np.pi),
    speed,
    speed,
    yaw,
    speed,
    speed,
    yaw,
    coef,
)
def test_equal_coefficients_without_sliding_never_create_energy(
    m1, i1, m2, i2, c1x, c1y, c2x, c2y, angle, v1x, v1y, w1, v2x, v2y, w2, e
):
    centre = np.array([0.3, -0.2])
    res = planar_impact(
        m1,
        i1,
        m2,
        i2,
        centre - [c1x, c1y],
        centre - [c2x, c2y],
        [np.cos(angle), np.sin(angle)],
        [v1x, v1y],
        w1,
        [v2x, v2y],
        w2,
        e,
        e,
        1e9,
    )
    if res.status == STATUS_NO_APPROACH:
        return
    assert res.status != STATUS_ENERGY_CREATED
    total = 0.5 * (m1 * (v1x**2 + v1y**2) + m2 * (v2x**2 + v2y**2) + i1 * w1**2 + i2 * w2**2)
    assert res.energy_change_j <= 1e-9 * max(total, 1.0)


@given(mass, mass, st.floats(0.5, 20.0), coef, inertia, inertia)
def test_inline_rear_end_equals_the_1d_result(m1, m2, v, e, i1, i2):
    res = planar_impact(
        m1, i1, m2, i2, [2.0, 0.0], [-2.5, 0.0], [1.0, 0.0], [v, 0.0], 0.0, [0.0, 0.0], 0.0, e
    )
    v1p, v2p = inline_impact(m1, m2, v, e)
    assert res.v1[0] == pytest.approx((m1 - e * m2) * v / (m1 + m2), rel=1e-12, abs=1e-12)
    assert res.v2[0] == pytest.approx(m1 * (1 + e) * v / (m1 + m2), rel=1e-12)
    assert res.v1[0] == pytest.approx(v1p, abs=1e-12) and res.v2[0] == pytest.approx(v2p, rel=1e-12)
    assert res.v1[1] == 0.0 and res.w1 == 0.0 and res.w2 == 0.0
    # Restitution as eq. (2) defines it.
    assert (res.v2[0] - res.v1[0]) / v == pytest.approx(e, abs=1e-12)


def test_sliding_limit_caps_the_tangential_impulse():
    # Oblique closing velocity at the contact, small contact friction: the cars slide.
    res = planar_impact(
        1250,
        2000,
        1250,
        2000,
        [2.0, 0.5],
        [-2.3, 0.5],
        [1.0, 0.0],
        [8.0, 3.0],
        0.0,
        [0.0, 0.0],
        0.0,
        0.2,
        0.0,
        0.02,
    )
    assert res.sliding
    assert abs(res.impulse_t) == pytest.approx(0.02 * res.impulse_n, rel=1e-12)


def test_separating_cars_do_not_collide():
    res = planar_impact(
        1250, 2000, 1250, 2000, [2.0, 0.0], [-2.3, 0.0], [1.0, 0.0], [1.0, 0.0], 0.0, [3.0, 0.0], 0.0, 0.2
    )
    assert res.status == STATUS_NO_APPROACH


# --- the sliding treatment (Stronge): impulse space, slip that halts or reverses ---------------


def _compliance(m1, i1, m2, i2, r1, r2, normal):
    """K in the (n, t) frame, from its definition (dg = K P)."""
    n = np.asarray(normal, float) / np.hypot(*normal)
    t = np.array([-n[1], n[0]])
    rp1 = np.array([-r1[1], r1[0]])
    rp2 = np.array([-r2[1], r2[0]])
    big_k = (1 / m1 + 1 / m2) * np.eye(2) + np.outer(rp1, rp1) / i1 + np.outer(rp2, rp2) / i2
    k = np.empty(N_COMPLIANCE)
    k[K_NN], k[K_NT], k[K_TT] = n @ big_k @ n, n @ big_k @ t, t @ big_k @ t
    return k, n, t


def _apply(m1, i1, m2, i2, r1, r2, v1, w1, v2, w2, impulse):
    """Post-impact velocities of both cars under ``impulse`` on car 2 at C (-impulse on car 1)."""
    cross = lambda r, p: r[0] * p[1] - r[1] * p[0]  # noqa: E731
    return (
        v1 - impulse / m1,
        w1 - cross(r1, impulse) / i1,
        v2 + impulse / m2,
        w2 + cross(r2, impulse) / i2,
    )


def _energy(m1, i1, m2, i2, v1, w1, v2, w2):
    return 0.5 * (m1 * v1 @ v1 + m2 * v2 @ v2 + i1 * w1**2 + i2 * w2**2)


vec = st.tuples(coord, coord)


@given(
    mass,
    inertia,
    mass,
    inertia,
    vec,
    vec,
    st.floats(-np.pi, np.pi),
    vec,
    yaw,
    vec,
    yaw,
    coef,
    # A subnormal friction (below 2.2e-308) keeps only a few digits in mu * p_n, so the friction
    # cone can be checked only to round-off of 5e-324: not a friction anyone measures.
    st.floats(0, 5, allow_subnormal=False),
)
# Found by hypothesis in CI: a normal 5e-324 rad off the x axis leaves a subnormal slip, whose
# product with the slip's rate underflowed to 0, so the slip was never halted and energy was made.
@example(
    500.0, 300.0, 500.0, 300.0, (0.0, 0.0), (0.0, 0.0), 5e-324, (1.0, 0.0), 0.0, (0.0, 0.0), 0.0, 0.0, 2.0
)
def test_sliding_treatment_never_creates_energy(m1, i1, m2, i2, r1, r2, angle, v1, w1, v2, w2, e_n, mu_c):
    # Any eccentric geometry, any friction (large friction: the slip halts and sticks).
    r1, r2, v1, v2 = (np.array(a, float) * f for a, f in ((r1, 1), (r2, 1), (v1, 6), (v2, 6)))
    k, n, t = _compliance(m1, i1, m2, i2, r1, r2, (np.cos(angle), np.sin(angle)))
    g = (v2 + w2 * np.array([-r2[1], r2[0]])) - (v1 + w1 * np.array([-r1[1], r1[0]]))
    g_n, g_t = g @ n, g @ t
    if g_n >= 0.0:
        return
    p_n, p_t, jammed = sliding_impulse(g_n, g_t, k, e_n, mu_c)
    if jammed:
        assert abs(k[K_NT]) * mu_c > 0.0  # only friction can jam an impact
        return
    assert p_n > 0.0 and abs(p_t) <= mu_c * p_n * (1 + 1e-12)
    after = _apply(m1, i1, m2, i2, r1, r2, v1, w1, v2, w2, p_n * n + p_t * t)
    before_e = _energy(m1, i1, m2, i2, v1, w1, v2, w2)
    assert _energy(m1, i1, m2, i2, *after) - before_e <= 1e-9 * max(before_e, 1.0)
    # The cars separate (or, e_n = 0, end with a common normal velocity) at the contact.
    g_after = (after[2] + after[3] * np.array([-r2[1], r2[0]])) - (
        after[0] + after[1] * np.array([-r1[1], r1[0]])
    )
    assert g_after @ n >= -1e-9 * (abs(g_n) + 1.0)


@given(coef, st.floats(0.01, 0.5), st.floats(-3.0, 3.0), st.floats(1.0, 20.0))
def test_slip_of_constant_direction_is_brachs_closed_form(e_n, mu_c, offset, closing):
    # The accident chain without a heading difference: tangential slip starts at zero and the
    # coupling drives it one way for the whole impact; energetic = Newton's restitution there.
    m1, i1, m2, i2 = 1400.0, 2372.0, 1250.0, 2028.0
    r1, r2 = np.array([2.0, offset]), np.array([-2.5, offset])
    k, n, t = _compliance(m1, i1, m2, i2, r1, r2, (1.0, 0.0))
    if abs(k[K_NT]) <= mu_c * k[K_TT]:
        return  # it would stick: not this case
    s = np.sign(k[K_NT])
    p_n, p_t, jammed = sliding_impulse(-closing, 0.0, k, e_n, mu_c)
    expected = (1 + e_n) * closing / (k[K_NN] - s * mu_c * k[K_NT])
    assert not jammed
    assert p_n == pytest.approx(expected, rel=1e-12)
    assert p_t == pytest.approx(-s * mu_c * expected, rel=1e-12)


@given(coef, st.floats(0.05, 1.0), st.floats(-5.0, 5.0), st.floats(1.0, 20.0))
def test_central_impact_slip_halts_and_sticks(e_n, mu_c, slip, closing):
    # No coupling (k_nt = 0, a central impact): P_n = (1 + e) |g_n| / k_nn, and friction stops
    # the slip if it can (P_t = -g_t / k_tt), else takes mu P_n off it.
    k = np.empty(N_COMPLIANCE)
    k[K_NN], k[K_NT], k[K_TT] = 1.5e-3, 0.0, 2.0e-3
    p_n, p_t, jammed = sliding_impulse(-closing, slip, k, e_n, mu_c)
    assert not jammed and p_n == pytest.approx((1 + e_n) * closing / k[K_NN], rel=1e-12)
    assert p_t == pytest.approx(-np.sign(slip) * min(mu_c * p_n, abs(slip) / k[K_TT]), rel=1e-12, abs=1e-12)


def _compliant_contact(g_n, g_t, k, e_n, mu_c, stiffness=1e6, eps=1e-5):
    """The same contact integrated in time: a spring loading with ``stiffness`` and unloading
    with ``stiffness / e_n**2`` (work during restitution e_n**2 times that of compression) and
    Coulomb friction (regularised over ``eps`` m/s). Returns the normal and tangential impulse."""
    k_mat = np.array([[k[K_NN], k[K_NT]], [k[K_NT], k[K_TT]]])

    def force(state, unloading, peak):
        gn, gt, depth, _, _ = state
        if unloading:
            fn = max(peak - stiffness / e_n**2 * (peak / stiffness - depth), 0.0)
        else:
            fn = stiffness * max(depth, 0.0)
        return fn, -mu_c * fn * np.tanh(gt / eps)

    def rhs(_t, state, unloading, peak):
        fn, ft = force(state, unloading, peak)
        dg = k_mat @ np.array([fn, ft])
        return [dg[0], dg[1], -state[0], fn, ft]

    def turn(_t, state, unloading, peak):
        return state[0]

    turn.terminal, turn.direction = True, 1

    def release(_t, state, unloading, peak):
        return force(state, unloading, peak)[0] - 1e-9 * peak

    release.terminal, release.direction = True, -1
    scale = abs(g_n) / np.sqrt(stiffness * k[K_NN])  # a duration
    opts = dict(method="LSODA", rtol=1e-10, atol=1e-13, max_step=scale / 50)
    one = solve_ivp(rhs, (0, 100 * scale), [g_n, g_t, 0.0, 0.0, 0.0], events=turn, args=(False, 0.0), **opts)
    peak = stiffness * one.y[2, -1]
    two = solve_ivp(rhs, (0, 100 * scale), one.y[:, -1], events=release, args=(True, peak), **opts)
    return two.y[3, -1], two.y[4, -1]


@pytest.mark.parametrize(
    "g_t, offset, mu_c",
    [
        pytest.param(0.3, -0.8, 0.15, id="slips-one-way"),
        pytest.param(-1.5, 0.6, 0.3, id="halts-and-sticks"),
        pytest.param(0.8, 0.6, 0.3, id="halts-late-or-not"),
        pytest.param(-0.3, -0.8, 0.15, id="reverses"),
        pytest.param(-3.0, -0.8, 0.15, id="reverses-in-restitution"),
        pytest.param(-0.5, 0.8, 0.1, id="reverses-strong-coupling"),
    ],
)
@pytest.mark.parametrize("e_n", [0.2, 0.6])
def test_sliding_treatment_equals_a_compliant_contact_in_time(g_t, offset, mu_c, e_n):
    # Initial slips either way, so that the slip continues, halts and sticks, or reverses.
    k, _, _ = _compliance(1400.0, 2372.0, 1250.0, 2028.0, [2.0, offset], [-2.5, offset], (0.9, 0.3))
    p_n, p_t, jammed = sliding_impulse(-6.0, g_t, k, e_n, mu_c)
    q_n, q_t = _compliant_contact(-6.0, g_t, k, e_n, mu_c)
    assert not jammed
    assert q_n == pytest.approx(p_n, rel=1e-4)
    assert q_t == pytest.approx(p_t, rel=1e-4, abs=1e-4 * p_n)
