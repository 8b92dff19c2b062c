"""The data as the diagnosis sees it: an accident table as arrays (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import cached_property

import numpy as np

from lib.data import DataError, masses_kg, require_struck_at_rest, speed_steps_kmh
from lib.gap.model import layout
from lib.gap.model._integrand import LEGENDRE_U, LEGENDRE_U_MEASURED, t_log_beta
from lib.units import kmh_to_mps

__all__ = [
    "MIN_ACCIDENTS",
    "Design",
    "design_from_table",
]

_SCALARS = ("mu_log_sd", "t_dof")

MIN_ACCIDENTS = 6
"""The diagnosis refuses smaller tables: too few accidents to fit five shared parameters."""


@dataclass(frozen=True)
class Design:
    """An accident table as arrays (SI units), one element per accident.

    Attributes
    ----------
    case : array of int
        Case numbers.
    surface : array of int
        0 icy, 1 snowy.
    speed_lo, speed_hi : array
        The reported speed's rounding step, ``reported -/+ half a step`` (the row's
        ``speed_step_kmh``, 10 km/h where absent; equal for a measured speed, step 0). [m/s]
    braking : array
        Braking distance of the striking car. [m]
    m1, m2 : array
        Masses of the striking and the struck car. [kg]
    d1, d2 : array
        Recorded post-impact distances of the striking and the struck car. [m]
    reported_kmh : array
        The reported speed. [km/h]
    mu_measured : array, optional
        A road friction measured at the scene (a test skid), NaN where not measured. [-]
    mu_log_sd : float
        The measurement's error: the sd of its log (about its relative error). [-]
    t_dof : float
        The recorded distances' error model: 0 for Gaussian errors of sd ``sigma_d``, else Student-t
        errors of scale ``sigma_d`` with these degrees of freedom (:meth:`with_t_errors`). [-]
    """

    case: np.ndarray
    surface: np.ndarray
    speed_lo: np.ndarray
    speed_hi: np.ndarray
    braking: np.ndarray
    m1: np.ndarray
    m2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    reported_kmh: np.ndarray
    mu_measured: np.ndarray | None = field(default=None, compare=False)
    mu_log_sd: float = 0.1
    t_dof: float = 0.0

    @property
    def n(self):
        return self.case.size

    def take(self, idx):
        """The accidents at positions ``idx`` (a sub-design)."""
        arrays = {
            f.name: None if getattr(self, f.name) is None else np.asarray(getattr(self, f.name))[idx]
            for f in fields(self)
            if f.name not in _SCALARS
        }
        return Design(**arrays, **{k: getattr(self, k) for k in _SCALARS})

    def with_friction(self, mu_measured, mu_log_sd=0.1):
        """This design with a road friction measured in each accident (NaN: not measured)."""
        mu = np.broadcast_to(np.asarray(mu_measured, float), (self.n,)).copy()
        if np.any(mu[np.isfinite(mu)] <= 0.0) or not mu_log_sd > 0.0:
            raise ValueError("a measured friction and its error must be positive")
        return replace(self, mu_measured=mu, mu_log_sd=float(mu_log_sd))

    def with_t_errors(self, dof):
        """This design with Student-t errors of ``dof`` degrees of freedom on the recorded distances
        (0: Gaussian errors)."""
        if not (dof == 0.0 or (math.isfinite(dof) and dof > 0.0)):
            raise ValueError(f"Student-t degrees of freedom must be positive (0: Gaussian), not {dof}")
        return replace(self, t_dof=float(dof))

    @cached_property
    def speed_nodes(self):
        """Speeds at the Gauss-Legendre nodes of each rounding step, (n, Q), kept. [m/s]

        Q is 4, or 16 once a friction is measured (the likelihood is then sharp across the step).
        """
        mid = 0.5 * (self.speed_lo + self.speed_hi)
        half = 0.5 * (self.speed_hi - self.speed_lo)
        measured = self.mu_measured is not None and np.isfinite(self.mu_measured).any()
        u = LEGENDRE_U_MEASURED if measured else LEGENDRE_U
        nodes = mid[:, None] + half[:, None] * u[None, :]
        nodes.flags.writeable = False
        return nodes

    @cached_property
    def packed(self):
        """:meth:`rows` with both distances used, kept (the likelihood's every call needs them)."""
        rows = self.rows()
        rows.flags.writeable = False
        return rows

    def rows(self, use1=True, use2=True):
        """The accidents packed for the compiled kernels: (n, N_ROW), ``A_*`` columns (:mod:`.layout`).

        ``use1``/``use2`` (bool or per-accident bools): whether each post-impact
        distance enters the likelihood (else it is predicted).
        """
        rows = np.empty((self.n, layout.N_ROW))
        rows[:, layout.A_SURFACE] = self.surface
        rows[:, layout.A_BRAKING] = self.braking
        rows[:, layout.A_M1] = self.m1
        rows[:, layout.A_M2] = self.m2
        rows[:, layout.A_D1] = self.d1
        rows[:, layout.A_D2] = self.d2
        rows[:, layout.A_USE1] = np.broadcast_to(np.asarray(use1, bool), (self.n,))
        rows[:, layout.A_USE2] = np.broadcast_to(np.asarray(use2, bool), (self.n,))
        measured = np.full(self.n, np.nan) if self.mu_measured is None else self.mu_measured
        known = np.isfinite(measured)
        rows[:, layout.A_MU_MEASURED] = np.where(known, measured, 1.0)
        rows[:, layout.A_MU_LOG_SD] = np.where(known, self.mu_log_sd, 0.0)
        rows[:, layout.A_T_DOF] = self.t_dof
        rows[:, layout.A_T_LOG_BETA] = t_log_beta(self.t_dof)
        return rows


def design_from_table(accidents, vehicles):
    """The :class:`Design` of an accident table (validated like the loader does).

    Parameters
    ----------
    accidents : pandas.DataFrame
        From :func:`lib.data.load_accidents`.
    vehicles : pandas.DataFrame
        From :func:`lib.data.load_vehicles`.

    Returns
    -------
    Design

    Raises
    ------
    DataError
        A struck car that was moving, fewer than six accidents, an unknown body type.
    """
    require_struck_at_rest(accidents, "the sim-to-real diagnosis")
    if len(accidents) < MIN_ACCIDENTS:
        source = accidents.attrs.get("source", "accidents")
        raise DataError(f"{source}: {len(accidents)} accidents; the diagnosis needs at least {MIN_ACCIDENTS}")
    m1, m2 = masses_kg(accidents, vehicles)
    speed = accidents["striking_speed_kmh"].to_numpy(float)
    half = 0.5 * speed_steps_kmh(accidents)
    lo = np.minimum(np.maximum(speed - half, 1.0), speed)  # a measured speed (step 0): lo == hi
    return Design(
        case=accidents["case"].to_numpy(),
        surface=(accidents["surface"].to_numpy() == "snowy").astype(int),
        speed_lo=kmh_to_mps(lo),
        speed_hi=kmh_to_mps(speed + half),
        braking=accidents["braking_distance_m"].to_numpy(float),
        m1=m1,
        m2=m2,
        d1=accidents["striking_post_impact_m"].to_numpy(float),
        d2=accidents["struck_post_impact_m"].to_numpy(float),
        reported_kmh=speed,
    )
