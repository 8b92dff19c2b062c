"""The power of the design: what the table at hand could have seen, and with how many accidents.

For each menu effect, synthetic tables on the table's own design are drawn from
the fitted baseline with the effect acting (:mod:`lib.gap.model.synth`, the full
simulation as truth), :data:`N_POWER` at the top of the effect's realistic range and
:data:`N_POWER_SPREAD` at magnitudes spread over it, and diagnosed with the same posterior and the
same critical value as the data (the complete null bank of the detection is
reused: it is the power curve's point at magnitude 0 and its critical value).

* ``at_top``: the share of tables at the top of the range that name the effect
  (with a Wilson interval over the tables drawn);
* ``magnitude_50``, ``magnitude_90``: where a logistic curve of "named" against
  the magnitude crosses 50 % and 90 % (None when it does not within the range);
* ``accidents_for_90``: accidents of this design's kind for 90 % at the top,
  extrapolated from the tables at the top. With ``m`` copies of the design,
  the log Bayes factor of a nested effect grows like half its likelihood-ratio
  statistic ``LR`` less ``(1/2) log m``, and the null statistic's critical value
  falls by the same ``(1/2) log m``, so detection is ``LR(m) >= L*`` with
  ``L* = 2 (critical - c)`` (``c`` the tables' mean of statistic minus ``LR/2``)
  and ``LR(m)`` a non-central chi-square with one degree of freedom and
  non-centrality ``m lambda`` (``lambda`` = mean ``LR`` at the top less 1). An
  approximation of large-sample theory, stated as such, and only extrapolated
  upward: a design that already reaches 90 % reports its own size. None means
  "more than 1,000" (or no growth of the statistic at all).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.stats import ncx2

from lib.gap.inference.fitting import fit, fit_nested
from lib.gap.inference.null_tables import TEST_TOLERANCE
from lib.gap.inference.posterior import model_posterior, pick, posterior_from_log_bf
from lib.gap.inference.scores import lrt
from lib.gap.model import effects
from lib.gap.model.design import design_from_table
from lib.gap.model.synth import design_from_accidents, simulate_table, truth_of
from lib.parallel import run_parallel
from lib.stats import logistic_points, wilson

__all__ = [
    "MOST_ACCIDENTS",
    "N_POWER",
    "N_POWER_SPREAD",
    "POWER_KEYS",
    "POWER_LEVEL",
    "accidents_for",
    "design_power",
    "named",
    "power_table",
]

N_POWER = 20
"""Tables per effect at the top of its range: the Wilson interval of the share named from 20 is at
most 0.40 wide (10 of 20), so "cannot see" (its upper end below :data:`lib.gap.result.UNSEEN_POWER`:
at most 5 of 20) can be said; from 4 tables the interval of 2 of 4 is 0.15-0.85."""
N_POWER_SPREAD = 4
"""Tables per effect spread over its range (the power curve's shape)."""
MOST_ACCIDENTS = 1000
"""Beyond this many accidents the design's power is reported as 'more than'."""
POWER_LEVEL = 0.9
POWER_KEYS = ("at_top", "tables_at_top", "magnitude_50", "magnitude_90", "accidents_for_90")
"""The scalar keys of an effect's power that ``diagnose --json`` carries (beside ``at_top_interval``)."""


def _effect_table(args):
    """One synthetic table with ``effect`` at ``magnitude``: its log Bayes factors and ``LR``."""
    accidents, vehicles, base_params, effect, magnitude, seed_seq = args
    rng = np.random.default_rng(seed_seq)
    truth = truth_of(base_params, effect=effect, magnitude=float(magnitude))
    table, _ = simulate_table(design_from_accidents(accidents), truth, vehicles, rng)
    d = design_from_table(table, vehicles)
    base = fit(d, start=base_params)
    post = model_posterior(d, base.params, tolerance=TEST_TOLERANCE)  # the test's own statistic
    lr = lrt({"none": base, effect: fit_nested(d, base, effect)})[effect]
    return post.statistic, post.log_bf, lr


def named(log_bf, statistic, critical, prior):
    """The effect a table names under the decision rule, given the design's critical value."""
    if not statistic > critical:
        return "none"
    return pick(posterior_from_log_bf(log_bf, prior))


def accidents_for(level, lr_top, excess, critical, n_design):
    """Accidents of this design's kind for detection with probability ``level`` at the top (or None)."""
    lam = float(np.mean(lr_top)) - 1.0
    if not lam > 0:
        return None
    threshold = 2.0 * (critical - float(np.mean(excess)))

    def short(m):
        return ncx2.sf(threshold, 1, m * lam) - level

    most = MOST_ACCIDENTS / n_design
    if short(most) < 0:
        return None
    if short(1.0) >= 0:
        return int(n_design)  # the design already suffices (no extrapolation below it)
    return int(np.ceil(n_design * brentq(short, 1.0, most, xtol=1e-4)))


def design_power(
    accidents,
    vehicles,
    base,
    bank,
    prior,
    menu=None,
    n_tables=N_POWER,
    seed=0,
    n_jobs=1,
    n_spread=N_POWER_SPREAD,
):
    """Power of the design for every menu effect (see the module text).

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
    base : Fit
        The fitted baseline of the table.
    bank : lib.gap.inference.null_tables.NullBank
        The complete null bank (its critical value, and the curve's point at 0).
    prior : dict
        The models' prior shares (as the diagnosis uses them).
    menu : list of str, optional
    n_tables : int
        Tables per effect at the top of the range.
    seed : int
    n_jobs : int
    n_spread : int
        Tables per effect spread over the range.

    Returns
    -------
    dict
        ``{effect: {"at_top", "at_top_interval", "magnitude_50", "magnitude_90",
        "accidents_for_90", "tables", "tables_at_top"}}``.
    """
    menu = list(effects.MENU) if menu is None else list(menu)
    critical = bank.critical()
    null_named = [named(bf, t, critical, prior) for t, bf in zip(bank.statistics, bank.log_bf, strict=True)]
    seeds = iter(np.random.SeedSequence(seed).spawn((n_tables + n_spread) * len(menu)))
    plan = []
    for eid in menu:
        low, high = effects.get(eid).realistic
        spread = low + (high - low) * (np.arange(n_spread) + 0.5) / n_spread
        plan += [(eid, high, True) for _ in range(n_tables)] + [(eid, m, False) for m in spread]
    items = [(accidents, vehicles, base.params, eid, m, next(seeds)) for eid, m, _ in plan]
    results = run_parallel(_effect_table, items, n_jobs=n_jobs)
    out = {}
    for eid in menu:
        rows = [(m, top, r) for (e, m, top), r in zip(plan, results, strict=True) if e == eid]
        hits = np.array([named(r[1], r[0], critical, prior) == eid for _, _, r in rows])
        tops = np.array([top for _, top, _ in rows])
        mags = np.array([m for m, _, _ in rows])
        x = np.concatenate([np.zeros(len(null_named)), mags])
        y = np.concatenate([[n == eid for n in null_named], hits]).astype(float)
        m50, m90 = logistic_points(x, y)
        lr_top = [r[2] for _, top, r in rows if top]
        excess = [r[0] - 0.5 * r[2] for _, top, r in rows if top]
        out[eid] = {
            "at_top": float(hits[tops].mean()),
            "at_top_interval": wilson(int(hits[tops].sum()), int(tops.sum())),
            "magnitude_50": None if not np.isfinite(m50) else m50,
            "magnitude_90": None if not np.isfinite(m90) else m90,
            "accidents_for_90": accidents_for(POWER_LEVEL, lr_top, excess, critical, len(accidents)),
            "tables": int(len(rows)),
            "tables_at_top": int(tops.sum()),
        }
    return out


def power_table(power, upper_limits, menu=None):
    """The design's power and the data's upper limits as one table, a row per effect (notebook 07).

    Parameters
    ----------
    power : dict
        :func:`design_power`'s result, ``{effect: {...}}``.
    upper_limits : dict
        ``{effect: 90 % upper limit of the magnitude}`` (:meth:`lib.gap.result.Diagnosis.upper_limits`).
    menu : sequence of str, optional
        The effects, in order (default: the menu).

    Returns
    -------
    pandas.DataFrame
        ``effect, range_low, range_high, unit, upper_90, at_top, at_top_low, at_top_high,
        magnitude_50, magnitude_90, accidents_for_90``; NaN where a curve never crosses its level.
    """
    import pandas as pd

    rows = []
    for eid in menu or effects.MENU:
        spec, p = effects.get(eid), power[eid]
        low, high = p["at_top_interval"]
        rows.append(
            {
                "effect": eid,
                "range_low": spec.realistic[0],
                "range_high": spec.realistic[1],
                "unit": spec.unit,
                "upper_90": upper_limits[eid],
                "at_top": p["at_top"],
                "at_top_low": low,
                "at_top_high": high,
                "magnitude_50": np.nan if p["magnitude_50"] is None else p["magnitude_50"],
                "magnitude_90": np.nan if p["magnitude_90"] is None else p["magnitude_90"],
                "accidents_for_90": np.nan if p["accidents_for_90"] is None else p["accidents_for_90"],
            }
        )
    return pd.DataFrame(rows)
