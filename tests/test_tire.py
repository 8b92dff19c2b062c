"""Gim-Nikravesh tire model: its limits and symmetries."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lib.tire import LOW_SPEED, SLIDE_REG, friction_coefficient, gim_forces

LOAD = st.floats(500.0, 8000.0)
MU = st.floats(0.03, 1.2)


@given(load=LOAD, mu0=MU, speed=st.floats(0.5, 30.0), a1=st.floats(0.0, 0.01), angle=st.floats(-1.2, 1.2))
def test_locked_wheel_slides_with_mu_of_sliding_speed(load, mu0, speed, a1, angle):
    fx, fy, mz, mu = gim_forces(1.0, angle, 0.0, load, mu0, speed=speed, reduction_1=a1)
    expected = friction_coefficient(mu0, speed, a1, 0.0)  # locked: the patch slides at the wheel speed
    assert mu == pytest.approx(expected, rel=1e-12)
    assert np.hypot(fx, fy) == pytest.approx(expected * load, rel=1e-9)
    # Coulomb friction: opposite to the sliding velocity.
    assert fx * np.cos(angle) + fy * np.sin(angle) == pytest.approx(-expected * load, rel=1e-9)
    assert mz == pytest.approx(0.0, abs=1e-9 * load)


@given(load=LOAD, mu0=MU, cs=st.floats(4.0, 25.0), ca=st.floats(4.0, 20.0))
def test_small_slip_limits_equal_the_stiffnesses(load, mu0, cs, ca):
    h = 1e-9
    fx, *_ = gim_forces(h, 0.0, 0.0, load, mu0, long_stiffness_per_load=cs, corner_stiffness_per_load=ca)
    assert -fx / h == pytest.approx(cs * load, rel=1e-5)
    _, fy, *_ = gim_forces(0.0, h, 0.0, load, mu0, long_stiffness_per_load=cs, corner_stiffness_per_load=ca)
    assert -fy / np.tan(h) == pytest.approx(ca * load, rel=1e-5)
    _, fyg, *_ = gim_forces(0.0, 0.0, h, load, mu0, camber_stiffness_per_load=0.8)
    assert fyg / h == pytest.approx(0.8 * load, rel=1e-5)


@given(load=LOAD, mu0=MU, slip=st.floats(0.0, 1.0), angle=st.floats(0.0, 1.2), speed=st.floats(0.5, 30))
def test_side_force_and_moment_odd_in_slip_angle(load, mu0, slip, angle, speed):
    plus = gim_forces(slip, angle, 0.0, load, mu0, speed=speed)
    minus = gim_forces(slip, -angle, 0.0, load, mu0, speed=speed)
    assert plus[0] == pytest.approx(minus[0], rel=1e-12, abs=1e-9)  # Fx even
    assert plus[1] == pytest.approx(-minus[1], rel=1e-12, abs=1e-9)  # Fy odd
    assert plus[2] == pytest.approx(-minus[2], rel=1e-12, abs=1e-9)  # Mz odd


@given(load=LOAD, mu0=MU, ratio=st.floats(0.05, 3.0))
def test_continuous_at_the_sliding_boundary(load, mu0, ratio):
    # Pure longitudinal slip: full sliding starts at S_s = 3 mu Fz / K_s.
    cs = 12.0
    s_crit = 3 * mu0 / cs * ratio
    if s_crit >= 1.0:
        return
    eps = 1e-9
    # At a wheel speed where the sliding speed S_s V exceeds the regularisation speed and the
    # rolling speed is above the low-speed regularisation of the slips.
    speed = max(2 * SLIDE_REG / s_crit, 2 * LOW_SPEED)
    below = gim_forces(
        s_crit * (1 - eps), 0.0, 0.0, load, mu0, speed=speed, long_stiffness_per_load=cs / ratio
    )
    above = gim_forces(
        s_crit * (1 + eps), 0.0, 0.0, load, mu0, speed=speed, long_stiffness_per_load=cs / ratio
    )
    assert below[0] == pytest.approx(above[0], rel=1e-6)
    assert -above[0] == pytest.approx(mu0 * load, rel=1e-6)


def test_force_saturates_monotonically():
    slips = np.linspace(0, 1, 200)
    fx, *_ = gim_forces(slips, 0.0, 0.0, 4000.0, 0.15)
    assert np.all(np.diff(-fx) >= -1e-9)
    assert -fx[-1] == pytest.approx(0.15 * 4000.0)


def test_friction_falls_with_sliding_speed():
    assert friction_coefficient(0.2, 10.0, 0.01, 0.001) == pytest.approx(0.2 * (1 - 0.1 - 0.1))


SPEED = st.floats(-30.0, 30.0)


@given(
    load=LOAD,
    mu0=MU,
    slip=st.floats(0.0, 1.0),
    forward=SPEED,
    lateral=SPEED,
    roll=st.floats(0.0, 0.05),
    a1=st.floats(0.0, 0.02),
    a2=st.floats(0.0, 0.001),
)
def test_total_force_never_exceeds_the_friction_limit(load, mu0, slip, forward, lateral, roll, a1, a2):
    # Rolling resistance included: the contact carries at most mu(V_s) Fz, at any speed.
    speed, angle = np.hypot(forward, lateral), np.arctan2(lateral, forward)
    fx, fy, _, mu = gim_forces(
        slip, angle, 0.0, load, mu0, speed=speed, rolling_resistance=roll, reduction_1=a1, reduction_2=a2
    )
    assert np.hypot(fx, fy) <= max(mu, 0.0) * load * (1 + 1e-12)


@given(
    load=LOAD,
    mu0=MU,
    speed=st.floats(0.5, 30.0),
    slip=st.floats(0.6, 1.0),
    a1=st.floats(0.0, 0.02),
    a2=st.floats(0.0, 0.0005),
)
def test_friction_falls_with_the_sliding_speed_by_its_formula(load, mu0, speed, slip, a1, a2):
    # Straight braking beyond full sliding: the contact slides at S_s V and the braking force is
    # mu0 (1 - A1 V_s - A2 V_s^2) Fz, written out here from the model's definition.
    sliding = slip * speed
    expected = mu0 * (1.0 - a1 * sliding - a2 * sliding**2)
    fx, fy, _, mu = gim_forces(slip, 0.0, 0.0, load, mu0, speed=speed, reduction_1=a1, reduction_2=a2)
    assert mu == pytest.approx(expected, rel=1e-12)
    if expected > 0 and sliding > SLIDE_REG and 12.0 * slip >= 3 * expected:  # fully sliding, not regularised
        assert -fx == pytest.approx(expected * load, rel=1e-9) and fy == 0.0


@given(
    load=LOAD,
    mu0=MU,
    slip=st.floats(0.0, 1.0),
    forward=st.floats(-0.2, 0.2),
    lateral=st.floats(-0.2, 0.2),
    delta=st.floats(1e-9, 1e-3),
    direction=st.floats(0.0, 2 * np.pi),
)
def test_forces_are_lipschitz_through_standstill(load, mu0, slip, forward, lateral, delta, direction):
    # No jump at u = 0 or anywhere near it: the force changes at most linearly with the velocity,
    # at the steepest regularised slope (sliding over SLIDE_REG, adhesion over LOW_SPEED).
    def force(u, v):
        speed, angle = np.hypot(u, v), np.arctan2(v, u)
        fx, fy, _, _ = gim_forces(slip, angle, 0.0, load, mu0, speed=speed, rolling_resistance=0.015)
        return np.array([fx, fy])

    du, dv = delta * np.cos(direction), delta * np.sin(direction)
    change = np.hypot(*(force(forward + du, lateral + dv) - force(forward, lateral)))
    slope = 3 * (mu0 / SLIDE_REG + (12.0 + 9.0) / LOW_SPEED + 0.015 / SLIDE_REG) * load
    assert change <= slope * delta * (1 + 1e-9)


def test_rolling_resistance_of_a_free_wheel_vanishes_linearly_at_standstill():
    speeds = np.array([-0.5, -SLIDE_REG, -0.5 * SLIDE_REG, 0.0, 0.5 * SLIDE_REG, SLIDE_REG, 0.5])
    fx, fy, mz, _ = gim_forces(
        0.0,
        np.where(speeds < 0, np.pi, 0.0),
        0.0,
        4000.0,
        0.15,
        speed=np.abs(speeds),
        rolling_resistance=0.015,
    )
    np.testing.assert_allclose(fx, -0.015 * 4000.0 * np.clip(speeds / SLIDE_REG, -1, 1), atol=1e-9)
