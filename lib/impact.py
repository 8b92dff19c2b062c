"""Planar car-to-car impulse impact model (paper section 2.2, 1).

Two rigid bodies in the plane, three degrees of freedom each (two
translations and yaw), meet at an impact centre C. A single impulse ``P``
acts on the struck car 2 at C (and ``-P`` on the striking car 1). Six
equations fix the six post-impact velocities (Ishikawa 1993, SAE 930654;
Brach 1983): four from the conservation of linear momentum and of each car's
angular momentum about C, two from restitution conditions at C,

    g_n' = -e_n g_n,        g_t' = -e_t g_t

on the normal (n, from car 1 into car 2) and tangential (t) components of
the velocity of car 2's material point at C relative to car 1's. ``e_t = 0``
ends the impact with a common tangential velocity at C, ``e_t = -1`` leaves
the tangential relative velocity unchanged. The change of relative velocity
is linear in the impulse, ``dg = K P`` with

    K = (1/m1 + 1/m2) I + r1p r1p^T / I1 + r2p r2p^T / I2,   rp = (-r_y, r_x)

where ``r_i`` runs from car i's centre of gravity to C.

Sliding: when the tangential impulse those two conditions need exceeds
``mu_c`` times the normal impulse, the cars slide on each other, and the
impact is followed through in normal-impulse space with Coulomb friction
opposing the current slip (:func:`sliding_impulse`, after Stronge): the slip
may halt and then stick (if ``|k_nt| <= mu_c k_tt``) or reverse, and the
impact ends when the work of the normal impulse during restitution is
``e_n**2`` times its work during compression (Stronge's energetic coefficient
of restitution). The kinetic-energy change is then ``(1 - e_n**2) W_c +
W_friction``, never positive for ``0 <= e_n <= 1``, whatever the friction,
the geometry or the coupling.

This replaces Brach's rule (Brach 1983; Brach & Brach's planar impact
mechanics), which the workbook used before issue 10: ``P_t = mu_c P_n`` for
the whole impact in the direction of the impulse that sticking would need,
with Newton's kinematic restitution for ``P_n``. Both give the same impulse
whenever the slip keeps its direction through the impact (then ``g_n`` is
linear in ``p`` and the energetic coefficient equals Newton's) -- in the
accident chain that is every impact without a heading difference between
the cars, where the tangential slip starts at zero. Where slip halts or
reverses they differ, and Brach's rule can create energy: in 200,000 random
eccentric two-car impacts (any normal, contact points within 2.5 m, 45,600
of them sliding) it did so in 741 sliding impacts (1.6 %), the treatment here
in none; they agree to 1e-9 in 92 % of the sliding impacts. Stronge (J. Appl.
Mech. 58, 1991, "Unraveling paradoxical theories for rigid body
collisions") shows that Newton's law yields such paradoxical energy gains
where slip reverses, and that the energetic coefficient does not. We could
not access a published worked example with numbers (Stronge, *Impact
Mechanics*, 2000; Brach, *Mechanical Impact Dynamics*, 1991): the tests
compare the treatment with the closed forms where it has them (constant slip
direction; a central impact whose slip halts) and with an independent
time-domain simulation of the same contact (a stiff spring unloading with
stiffness ``k / e_n**2`` and Coulomb friction).

Ishikawa's paper was not accessible to us as text; the formulation above is
the two-coefficient impulse-momentum model it names (see data/README.md).
The kinetic-energy change ``dT`` is returned. Inside the friction cone, with
``e_n = e_t`` in [0, 1] it is never positive, but with unequal coefficients
and an eccentric impact the algebraic model can create energy (for example
``e_n`` near 1 with the cars turned against each other): such results are
flagged, never altered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

__all__ = [
    "B_IZ",
    "B_MASS",
    "B_VX",
    "B_VY",
    "B_W",
    "C_E_N",
    "C_E_T",
    "C_MU",
    "C_NX",
    "C_NY",
    "C_R1X",
    "C_R1Y",
    "C_R2X",
    "C_R2Y",
    "I_D_ENERGY",
    "I_P_N",
    "I_P_T",
    "I_SLIDING",
    "I_STATUS",
    "I_V1X",
    "I_V1Y",
    "I_V2X",
    "I_V2Y",
    "I_W1",
    "I_W2",
    "K_NN",
    "K_NT",
    "K_TT",
    "N_BODY",
    "N_COMPLIANCE",
    "N_CONTACT",
    "N_IMPACT",
    "STATUS_ENERGY_CREATED",
    "STATUS_JAMMED",
    "STATUS_NO_APPROACH",
    "STATUS_OK",
    "STATUS_TEXT",
    "ImpactResult",
    "body_vector",
    "contact_vector",
    "impact_kernel",
    "inline_impact",
    "planar_impact",
    "sliding_impulse",
]

STATUS_OK = 0
STATUS_NO_APPROACH = 1  # the cars do not approach at C: no impact
STATUS_JAMMED = 2  # the sliding solution has no positive normal impulse
STATUS_ENERGY_CREATED = 3  # the restitution pair would create kinetic energy

STATUS_TEXT = {
    STATUS_OK: "",
    STATUS_NO_APPROACH: "no_approach: the cars do not approach each other at the impact centre",
    STATUS_JAMMED: "jammed: sliding contact with no positive normal impulse (friction paradox)",
    STATUS_ENERGY_CREATED: "energy_created: the restitution coefficients would create kinetic energy",
}


# Body vector of one car at the impact (inside compiled code): mass, yaw inertia, velocity of
# the centre of gravity and yaw rate.
B_MASS, B_IZ, B_VX, B_VY, B_W = range(5)
N_BODY = 5

# Contact vector: the impact centre relative to each car's centre of gravity, the contact
# normal (from car 1 into car 2), the restitution coefficients and the friction between the cars.
C_R1X, C_R1Y, C_R2X, C_R2Y, C_NX, C_NY, C_E_N, C_E_T, C_MU = range(9)
N_CONTACT = 9

# Result vector of impact_kernel: post-impact velocities, impulses on car 2, whether the cars slid
# on each other (1.0), the kinetic energy change and a STATUS_* code.
(
    I_V1X,
    I_V1Y,
    I_W1,
    I_V2X,
    I_V2Y,
    I_W2,
    I_P_N,
    I_P_T,
    I_SLIDING,
    I_D_ENERGY,
    I_STATUS,
) = range(11)
N_IMPACT = 11


@numba.njit(cache=True)
def _fill(out, v1x, v1y, w1, v2x, v2y, w2, p_n, p_t, sliding, d_energy, status):
    out[I_V1X] = v1x
    out[I_V1Y] = v1y
    out[I_W1] = w1
    out[I_V2X] = v2x
    out[I_V2Y] = v2y
    out[I_W2] = w2
    out[I_P_N] = p_n
    out[I_P_T] = p_t
    out[I_SLIDING] = sliding
    out[I_D_ENERGY] = d_energy
    out[I_STATUS] = status
    return out


# The inverse effective mass at the contact in the (n, t) frame: dg = K dP.
K_NN, K_NT, K_TT = range(3)
N_COMPLIANCE = 3

_MAX_SEGMENTS = 4  # segments: split by a halt of the slip and the end of compression
_STICKING = 0.0  # slip mode of sliding_impulse when the contact sticks (else the slip's sign, +-1)


@numba.njit(cache=True)
def sliding_impulse(g_n, g_t, k, e_n, mu_c):
    """Impulse of an impact with Coulomb friction, followed through the impact (Stronge).

    The normal impulse ``p`` is the independent variable. While the contact slips in the
    direction ``s = sign(g_t)`` friction adds ``dP_t = -s mu_c dp``; if the slip halts it
    sticks (``dP_t = -k_nt / k_tt dp`` keeps ``g_t = 0``) when ``|k_nt| <= mu_c k_tt``, else
    it reverses. The relative velocity is linear in ``p`` on each such segment. Compression
    ends where ``g_n = 0``; restitution ends where the work of the normal impulse during
    restitution is ``e_n**2`` times minus its work during compression (the energetic
    coefficient), so that the energy change, ``(1 - e_n**2) W_c + W_friction``, is never
    positive for ``0 <= e_n <= 1``.

    Parameters
    ----------
    g_n, g_t : float
        Normal (negative: approach) and tangential velocity of car 2's contact point relative
        to car 1's. [m/s]
    k : array, shape (N_COMPLIANCE,)
        ``K_NN, K_NT, K_TT``: the inverse effective mass. [1/kg]
    e_n : float
        Energetic coefficient of restitution. [-]
    mu_c : float
        Friction between the cars. [-]

    Returns
    -------
    p_n, p_t : float
        Normal and tangential impulse on car 2. [N s]
    jammed : bool
        The normal velocity stops growing while the bodies still approach (friction paradox).
    """
    k_nn = k[K_NN]
    k_nt = k[K_NT]
    k_tt = k[K_TT]
    can_stick = abs(k_nt) <= mu_c * k_tt
    # Mode: +1 or -1 slipping in that direction, or _STICKING.
    if g_t != 0.0:
        mode = 1.0 if g_t > 0.0 else -1.0
    elif can_stick:
        mode = _STICKING
    else:
        mode = 1.0 if k_nt > 0.0 else -1.0  # the slip the normal impulse starts
    p_n = 0.0
    p_t = 0.0
    work = 0.0  # of the normal impulse during compression: integral of g_n dp (negative)
    left = 0.0  # work the normal impulse has still to do in restitution (set when compression ends)
    compressing = g_n < 0.0
    for _ in range(_MAX_SEGMENTS):
        ratio = -k_nt / k_tt if mode == _STICKING else -mode * mu_c  # dP_t / dp on this segment
        a_n = k_nn + k_nt * ratio
        a_t = 0.0 if mode == _STICKING else k_nt + k_tt * ratio
        if a_n <= 0.0:
            return p_n, p_t, True
        # How much normal impulse until the slip halts, and until the phase (compression or
        # restitution) ends; restitution ends where g_n d + a_n d^2 / 2 = left (the root written
        # without cancellation).
        # Opposite signs compared directly: their product underflows to 0 for a subnormal slip.
        opposed = (g_t > 0.0 and a_t < 0.0) or (g_t < 0.0 and a_t > 0.0)
        to_halt = -g_t / a_t if mode != _STICKING and opposed else math.inf
        if compressing:
            to_phase = -g_n / a_n
        elif left > 0.0:
            to_phase = 2.0 * left / (g_n + math.sqrt(g_n * g_n + 2.0 * a_n * left))
        else:
            to_phase = 0.0
        step = min(to_halt, to_phase)
        done = g_n * step + 0.5 * a_n * step * step
        if compressing:
            work += done
        else:
            left -= done
        p_n += step
        p_t += ratio * step
        g_n += a_n * step
        g_t += a_t * step
        if to_phase <= to_halt:
            if not compressing:
                return p_n, p_t, False
            compressing = False
            g_n = 0.0
            left = -e_n * e_n * work
        if to_halt <= to_phase:
            g_t = 0.0
            mode = _STICKING if can_stick else (1.0 if k_nt > 0.0 else -1.0)
    # Not reached: a slip halts at most once (sticking or reversed it cannot halt again), so
    # there are at most three events. Reported as a jam rather than returned unfinished.
    return p_n, p_t, True


@numba.njit(cache=True)
def impact_kernel(body1, body2, contact, out):
    """One planar impact (scalar kernel); see the module text.

    Parameters
    ----------
    body1, body2 : array, shape (N_BODY,)
        Striking and struck car before the impact (``B_*``). [kg, kg m^2, m/s, m/s, rad/s]
    contact : array, shape (N_CONTACT,)
        Impact centre, normal, restitution and friction (``C_*``). [m, -, -, -]
    out : array, shape (N_IMPACT,)
        Filled with the result (``I_*``): post-impact velocities [m/s, rad/s],
        the normal and tangential impulse on car 2 [N s], 1.0 if the cars slid
        on each other, the kinetic energy change [J] and a ``STATUS_*`` code.

    Returns
    -------
    array
        ``out``.
    """
    m1 = body1[B_MASS]
    i1 = body1[B_IZ]
    v1x = body1[B_VX]
    v1y = body1[B_VY]
    w1 = body1[B_W]
    m2 = body2[B_MASS]
    i2 = body2[B_IZ]
    v2x = body2[B_VX]
    v2y = body2[B_VY]
    w2 = body2[B_W]
    r1x = contact[C_R1X]
    r1y = contact[C_R1Y]
    r2x = contact[C_R2X]
    r2y = contact[C_R2Y]
    e_n = contact[C_E_N]
    e_t = contact[C_E_T]
    mu_c = contact[C_MU]
    nx = contact[C_NX]
    ny = contact[C_NY]
    norm = math.sqrt(nx * nx + ny * ny)
    nx /= norm
    ny /= norm
    tx = -ny
    ty = nx
    # Velocity of each car's material point at C.
    u1x = v1x - w1 * r1y
    u1y = v1y + w1 * r1x
    u2x = v2x - w2 * r2y
    u2y = v2y + w2 * r2x
    gx = u2x - u1x
    gy = u2y - u1y
    g_n = gx * nx + gy * ny
    g_t = gx * tx + gy * ty
    if g_n >= 0.0:
        return _fill(out, v1x, v1y, w1, v2x, v2y, w2, 0.0, 0.0, 0.0, 0.0, STATUS_NO_APPROACH)
    # K in the (n, t) frame.
    inv_m = 1.0 / m1 + 1.0 / m2
    p1n = -r1y * nx + r1x * ny  # r1p . n
    p1t = -r1y * tx + r1x * ty
    p2n = -r2y * nx + r2x * ny
    p2t = -r2y * tx + r2x * ty
    k_nn = inv_m + p1n * p1n / i1 + p2n * p2n / i2
    k_nt = p1n * p1t / i1 + p2n * p2t / i2
    k_tt = inv_m + p1t * p1t / i1 + p2t * p2t / i2
    dg_n = -(1.0 + e_n) * g_n
    dg_t = -(1.0 + e_t) * g_t
    det = k_nn * k_tt - k_nt * k_nt
    imp_n = (k_tt * dg_n - k_nt * dg_t) / det
    imp_t = (-k_nt * dg_n + k_nn * dg_t) / det
    sliding = 0.0
    status = STATUS_OK
    if abs(imp_t) > mu_c * imp_n:
        # Outside the friction cone: the cars slide on each other (module text).
        sliding = 1.0
        k = np.empty(N_COMPLIANCE)
        k[K_NN] = k_nn
        k[K_NT] = k_nt
        k[K_TT] = k_tt
        imp_n, imp_t, jammed = sliding_impulse(g_n, g_t, k, e_n, mu_c)
        if jammed:
            return _fill(out, v1x, v1y, w1, v2x, v2y, w2, 0.0, 0.0, 1.0, 0.0, STATUS_JAMMED)
    px = imp_n * nx + imp_t * tx
    py = imp_n * ny + imp_t * ty
    v1x_p = v1x - px / m1
    v1y_p = v1y - py / m1
    w1_p = w1 - (r1x * py - r1y * px) / i1
    v2x_p = v2x + px / m2
    v2y_p = v2y + py / m2
    w2_p = w2 + (r2x * py - r2y * px) / i2
    e_before = 0.5 * (
        m1 * (v1x * v1x + v1y * v1y) + i1 * w1 * w1 + m2 * (v2x * v2x + v2y * v2y) + i2 * w2 * w2
    )
    e_after = 0.5 * (
        m1 * (v1x_p * v1x_p + v1y_p * v1y_p)
        + i1 * w1_p * w1_p
        + m2 * (v2x_p * v2x_p + v2y_p * v2y_p)
        + i2 * w2_p * w2_p
    )
    d_energy = e_after - e_before
    if d_energy > 1e-9 * max(e_before, 1.0):
        status = STATUS_ENERGY_CREATED
    return _fill(out, v1x_p, v1y_p, w1_p, v2x_p, v2y_p, w2_p, imp_n, imp_t, sliding, d_energy, status)


def body_vector(mass_kg, yaw_inertia_kgm2, vx_mps, vy_mps, yaw_rate):
    """A body vector (``B_*``) for :func:`impact_kernel`."""
    body = np.empty(N_BODY)
    body[B_MASS] = mass_kg
    body[B_IZ] = yaw_inertia_kgm2
    body[B_VX] = vx_mps
    body[B_VY] = vy_mps
    body[B_W] = yaw_rate
    return body


def contact_vector(r1, r2, normal, e_n, e_t=0.0, mu_c=0.6):
    """A contact vector (``C_*``) for :func:`impact_kernel`; ``r1``, ``r2``, ``normal`` are (x, y)."""
    contact = np.empty(N_CONTACT)
    contact[C_R1X], contact[C_R1Y] = r1
    contact[C_R2X], contact[C_R2Y] = r2
    contact[C_NX], contact[C_NY] = normal
    contact[C_E_N] = e_n
    contact[C_E_T] = e_t
    contact[C_MU] = mu_c
    return contact


@dataclass(frozen=True)
class ImpactResult:
    """Post-impact state of both cars (arrays, SI units) and what happened."""

    v1: np.ndarray  # (..., 2) striking car CG velocity [m/s]
    w1: np.ndarray  # striking car yaw rate [rad/s]
    v2: np.ndarray
    w2: np.ndarray
    impulse_n: np.ndarray  # [N s]
    impulse_t: np.ndarray  # [N s]
    sliding: np.ndarray  # bool
    energy_change_j: np.ndarray  # kinetic energy after minus before [J]
    status: np.ndarray  # STATUS_* codes

    @property
    def flags(self):
        """Per impact, the reason text of a non-OK status (empty when fine)."""
        return [STATUS_TEXT[int(s)] for s in np.ravel(self.status)]


def planar_impact(m1, i1, m2, i2, r1, r2, normal, v1, w1, v2, w2, e_n, e_t=0.0, mu_c=0.6):
    """Planar impulse impact of two cars, vectorised over numpy arrays.

    Parameters
    ----------
    m1, m2 : array
        Masses of the striking and struck car. [kg]
    i1, i2 : array
        Yaw moments of inertia. [kg m^2]
    r1, r2 : array, shape (..., 2)
        Impact centre relative to each car's centre of gravity. [m]
    normal : array, shape (..., 2)
        Normal of the contact plane, from car 1 into car 2. [-]
    v1, v2 : array, shape (..., 2)
        Pre-impact velocities of the centres of gravity. [m/s]
    w1, w2 : array
        Pre-impact yaw rates. [rad/s]
    e_n, e_t : array
        Normal and tangential restitution coefficients. [-]
    mu_c : array
        Friction coefficient between the cars at the contact. [-]

    Returns
    -------
    ImpactResult
    """
    r1, r2, normal, v1, v2 = (np.asarray(a, dtype=float) for a in (r1, r2, normal, v1, v2))
    args = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (m1, i1, m2, i2)),
        r1[..., 0],
        r1[..., 1],
        r2[..., 0],
        r2[..., 1],
        normal[..., 0],
        normal[..., 1],
        v1[..., 0],
        v1[..., 1],
        np.asarray(w1, dtype=float),
        v2[..., 0],
        v2[..., 1],
        np.asarray(w2, dtype=float),
        *(np.asarray(a, dtype=float) for a in (e_n, e_t, mu_c)),
    )
    shape = args[0].shape
    flat = [np.ravel(a) for a in args]
    out = np.empty((flat[0].size, N_IMPACT))
    for k in range(flat[0].size):
        m1, i1, m2, i2, r1x, r1y, r2x, r2y, nx, ny, v1x, v1y, w1_, v2x, v2y, w2_, en, et, mu = (
            a[k] for a in flat
        )
        impact_kernel(
            body_vector(m1, i1, v1x, v1y, w1_),
            body_vector(m2, i2, v2x, v2y, w2_),
            contact_vector((r1x, r1y), (r2x, r2y), (nx, ny), en, et, mu),
            out[k],
        )
    out = out.reshape(*shape, N_IMPACT)
    return ImpactResult(
        v1=out[..., I_V1X : I_V1Y + 1],
        w1=out[..., I_W1],
        v2=out[..., I_V2X : I_V2Y + 1],
        w2=out[..., I_W2],
        impulse_n=out[..., I_P_N],
        impulse_t=out[..., I_P_T],
        sliding=out[..., I_SLIDING] > 0.5,
        energy_change_j=out[..., I_D_ENERGY],
        status=out[..., I_STATUS].astype(int),
    )


def inline_impact(m1, m2, v1, e):
    """The in-line (1-D) rear-end limit with the struck car at rest.

    Returns
    -------
    v1_post, v2_post : array
        ``(m1 - e m2) v1 / (m1 + m2)`` and ``m1 (1 + e) v1 / (m1 + m2)``. [m/s]

    Examples
    --------
    A 1400 kg wagon hits a 1250 kg sedan at 5 m/s with e = 0.2; the planar model
    gives the same in line, and momentum is conserved:

    >>> v1p, v2p = inline_impact(1400.0, 1250.0, 5.0, 0.2)
    >>> round(v1p, 4), round(v2p, 4)
    (2.1698, 3.1698)
    >>> r = planar_impact(1400, 2372, 1250, 2028, [2.0, 0.0], [-2.5, 0.0], [1.0, 0.0],
    ...                   [5.0, 0.0], 0.0, [0.0, 0.0], 0.0, 0.2)
    >>> round(float(r.v2[0]), 4), round(float(1400 * r.v1[0] + 1250 * r.v2[0] - 1400 * 5.0), 9)
    (3.1698, 0.0)
    """
    total = m1 + m2
    return (m1 - e * m2) * v1 / total, m1 * (1.0 + e) * v1 / total
