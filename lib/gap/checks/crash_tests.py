"""The real verdict checked from outside: the restitution the accidents imply beside crash tests.

Published low-speed crash tests give the restitution of rear impacts into a stationary car
against the struck car's velocity change (``data/restitution_tests.csv``, loaded by
:func:`lib.data.load_restitution_tests`). For the real accidents both come from the two recorded
distances in the reduced in-line model (one friction for both cars, the struck car at rest):

* the struck car's velocity change is its post-impact speed, ``sqrt(2 g mu d2)``, with ``mu``
  the fitted friction of its surface (its interval from the fitted log-normal spread);
* the restitution is the range the accident's own two distances allow
  (:func:`lib.gap.checks.anomalies.own_restitution`), independent of the friction.

The ``restitution_speed`` law ``e = e0 exp(-k v_closing)``, where named, is drawn in the same
terms (the struck car's velocity change is ``(1 + e) m1 / (m1 + m2) v_closing``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.stats import norm

from lib.gap.checks.anomalies import own_restitution
from lib.gap.model.design import Design
from lib.units import G, kmh_to_mps, mps_to_kmh

__all__ = ["FRICTION_LEVEL", "consistency", "external_check_records", "implied_restitution", "law_curve"]

FRICTION_LEVEL = 0.90
"""Central share of the fitted friction spread behind each velocity change's interval. [-]"""


def implied_restitution(design: Design, params, level=FRICTION_LEVEL):
    """Per accident: the struck car's velocity change and the restitution its distances allow.

    Parameters
    ----------
    design : Design
    params : Params
        A fitted model (its friction medians, their spread ``tau`` and the noise ``sigma_d``).
    level : float
        Central share of the friction spread behind the velocity change's interval.

    Returns
    -------
    pandas.DataFrame
        ``case``, ``delta_v_kmh`` (at the surface's median friction) with ``delta_v_lo_kmh`` /
        ``delta_v_hi_kmh``, and ``e_lo`` / ``e_hi`` (``e_hi`` may be infinite: a striking car
        recorded at 0 m, which may have moved back).
    """
    z = norm.ppf(0.5 + 0.5 * level)
    rows = []
    for i in range(design.n):
        median = params.mu_snowy if design.surface[i] == 1 else params.mu_icy
        mus = median * np.exp(np.array([0.0, -z, z]) * params.tau)
        dv = mps_to_kmh(np.sqrt(2.0 * G * mus * max(design.d2[i], 0.0)))
        e_lo, e_hi = own_restitution(design.d1[i], design.d2[i], design.m1[i], design.m2[i], params.sigma_d)
        rows.append(
            {
                "case": int(design.case[i]),
                "delta_v_kmh": float(dv[0]),
                "delta_v_lo_kmh": float(dv[1]),
                "delta_v_hi_kmh": float(dv[2]),
                "e_lo": e_lo,
                "e_hi": e_hi,
            }
        )
    return pd.DataFrame(rows)


def law_curve(params, mass_ratio, closing_kmh):
    """The ``restitution_speed`` law in the crash tests' terms.

    Parameters
    ----------
    params : Params
        A ``restitution_speed`` fit (``e0`` and ``magnitude`` k [s/m]).
    mass_ratio : float
        ``m1 / (m1 + m2)``. [-]
    closing_kmh : array
        Closing speeds. [km/h]

    Returns
    -------
    delta_v_kmh, e : array
        The struck car's velocity change [km/h] and the restitution [-] at each closing speed.
    """
    closing = np.asarray(closing_kmh, float)
    e = params.e0 * np.exp(-params.magnitude * kmh_to_mps(closing))
    return (1.0 + e) * mass_ratio * closing, e


def consistency(tests, implied, params=None, mass_ratio=0.5):
    """Each published band beside the law (where named) and the accidents within it.

    Parameters
    ----------
    tests : pandas.DataFrame
        From :func:`lib.data.load_restitution_tests`.
    implied : pandas.DataFrame
        From :func:`implied_restitution`.
    params : Params, optional
        A ``restitution_speed`` fit: its law is compared with each band.
    mass_ratio : float
        ``m1 / (m1 + m2)`` for the law's velocity change (0.5: equal cars).

    Returns
    -------
    pandas.DataFrame
        Per band: the band itself (``test``, ``source``, ``struck_delta_v_lo_kmh`` /
        ``struck_delta_v_hi_kmh``, ``e_lo`` / ``e_hi``), ``law_e_lo`` / ``law_e_hi`` (the law's
        restitution over the band's velocity changes; NaN without a law) and ``law_within`` (both
        inside the band), ``accidents`` (whose velocity-change interval meets the band's) and
        ``accidents_agreeing`` (of those, whose own restitution range meets the band's).
    """
    closing = np.linspace(0.1, 80.0, 4000)
    law = law_curve(params, mass_ratio, closing) if params is not None else None
    rows = []
    for _, band in tests.iterrows():
        lo, hi = band["struck_delta_v_lo_kmh"], band["struck_delta_v_hi_kmh"]
        row = {
            "test": int(band["test"]),
            "source": band["source"],
            "struck_delta_v_lo_kmh": lo,
            "struck_delta_v_hi_kmh": hi,
            "e_lo": band["e_lo"],
            "e_hi": band["e_hi"],
            "law_e_lo": math.nan,
            "law_e_hi": math.nan,
            "law_within": None,
        }
        if law is not None:
            inside = (law[0] >= lo) & (law[0] <= hi)
            if inside.any():
                e_lo, e_hi = float(law[1][inside].min()), float(law[1][inside].max())
                row.update(
                    law_e_lo=e_lo,
                    law_e_hi=e_hi,
                    law_within=bool(e_lo >= band["e_lo"] and e_hi <= band["e_hi"]),
                )
        meets = (implied["delta_v_hi_kmh"] >= lo) & (implied["delta_v_lo_kmh"] <= hi)
        agree = meets & (implied["e_hi"] >= band["e_lo"]) & (implied["e_lo"] <= band["e_hi"])
        row.update(
            accidents=[int(c) for c in implied.loc[meets, "case"]],
            accidents_agreeing=[int(c) for c in implied.loc[agree, "case"]],
        )
        rows.append(row)
    return pd.DataFrame(rows)


def external_check_records(table):
    """The crash-test check as the report's index keeps it: one record per published band.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`consistency`'s table.

    Returns
    -------
    list of dict
    """
    return [
        {
            "source": row["source"],
            "delta_v_kmh": [row["struck_delta_v_lo_kmh"], row["struck_delta_v_hi_kmh"]],
            "e": [row["e_lo"], row["e_hi"]],
            "law_e": [row["law_e_lo"], row["law_e_hi"]],
            "law_within": row["law_within"],
            "accidents": row["accidents"],
            "accidents_agreeing": row["accidents_agreeing"],
        }
        for _, row in table.iterrows()
    ]
