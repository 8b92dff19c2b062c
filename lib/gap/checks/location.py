"""Where the gap lies: per accident, per parameter range, per phase and car.

:func:`breakdown` gives each accident's out-of-sample errors and z-scores under the
baseline; :func:`parameter_edges` sets the baseline's fit against its plausible ranges
(and where it goes when only the physical bounds hold it); :func:`where_it_lies` frees
one factor per phase and car (the probes of :data:`lib.gap.model.effects.PROBES`) and measures
how much of the out-of-sample gap each removes.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from lib.gap.inference.crossval import cross_validate, share_removed
from lib.gap.inference.fitting import fit, fit_nested
from lib.gap.model import effects
from lib.ranges import BASE, PLAUSIBLE

__all__ = [
    "EDGE_SHARE",
    "breakdown",
    "parameter_edges",
    "present_parameters",
    "range_end",
    "where_it_lies",
]


EDGE_SHARE = 0.01
"""A value within this share of its range's width from an end of the range lies at that end."""


def range_end(value, low, high, tol=EDGE_SHARE):
    """Which end of ``[low, high]`` ``value`` lies at: ``lower``, ``upper`` or ``""`` (neither)."""
    span = high - low
    return "lower" if value - low <= tol * span else "upper" if high - value <= tol * span else ""


def present_parameters(design):
    """The shared parameters a table's data bear on: a surface's friction only if it has accidents."""
    present = set(np.asarray(design.surface).tolist())
    return [
        k
        for k in BASE
        if not ((k == "mu_icy" and 0 not in present) or (k == "mu_snowy" and 1 not in present))
    ]


def parameter_edges(design, base, tol=EDGE_SHARE):
    """The baseline's parameters against their plausible ranges, and where they go unbounded.

    Returns
    -------
    pandas.DataFrame
        Per shared parameter: ``value``, ``plausible_low``/``plausible_high``,
        ``at_edge`` (``lower``, ``upper`` or empty), ``unbounded_value`` (the fit
        within the physical bounds) and ``beyond_plausible``.
    """
    wide = fit(design, start=base.params, kind="physical")
    rows = []
    for k in present_parameters(design):
        lo, hi = PLAUSIBLE[k]
        value = getattr(base.params, k)
        free = getattr(wide.params, k)
        span = hi - lo
        at_edge = range_end(value, lo, hi, tol)
        beyond = "below" if free < lo - tol * span else "above" if free > hi + tol * span else ""
        rows.append(
            {
                "parameter": k,
                "value": value,
                "plausible_low": lo,
                "plausible_high": hi,
                "at_edge": at_edge,
                "unbounded_value": free,
                "beyond_plausible": beyond,
            }
        )
    return pd.DataFrame(rows)


def where_it_lies(design, base, cv_base):
    """Per phase and car: how much of the out-of-sample gap one free factor there removes."""
    rows = []
    for pid, spec in effects.PROBES.items():
        f = fit_nested(design, base, pid)
        cv = cross_validate(design, f)
        rows.append(
            {
                "probe": pid,
                "phase": spec.phase,
                "vehicle": spec.vehicle,
                "factor": math.exp(f.params.magnitude),
                "lrt": 2.0 * (f.loglik - base.loglik),
                "score": cv.score - cv_base.score,
                "gap_after_m": cv.gap_m(),
                "gap_removed": share_removed(cv_base.gap_m(), cv.gap_m()),
            }
        )
    return pd.DataFrame(rows)


def breakdown(diag):
    """Per accident, out of sample under the baseline: each observable's error and z-score.

    Parameters
    ----------
    diag : Diagnosis

    Returns
    -------
    pandas.DataFrame
        Per case: surface, each observable's prediction, sd, error and z-score
        ([m], [km/h], [-]), ``rest_error_m`` [m] and the out-of-sample ``log_score`` [nats].
    """
    p = diag.cv["none"].predictions.copy()
    d = diag.design
    p.insert(1, "surface", np.where(d.surface == 1, "snowy", "icy"))
    p["rest_error_m"] = np.sqrt(p["d1_err"] ** 2 + p["d2_err"] ** 2)
    for k in ("d1", "d2"):
        p[f"{k}_z"] = p[f"{k}_err"] / p[f"{k}_sd"]
    p["speed_z"] = p["speed_err_kmh"] / p["speed_sd_kmh"]
    p["log_score"] = diag.cv["none"].log_score
    return p
