"""The numbered notebooks' closing "Found" sections, written from their runs.

One pure function per notebook (``found_01`` ... ``found_06``, ``found_09``): it takes the results
the notebook computed (tables, numbers) and returns Markdown bullets in which every number is
formatted from those inputs, every case list names all the cases that meet its rule, and every
verdict word ("not reproduced", "agrees in part") follows from a comparison stated in the
function's docstring. The same notebook run on another table describes that table.

Rules in brief: a restitution above :data:`PHYSICAL_E` is impossible, within :data:`EQUAL_E` of 0
zero; a mean difference within 1e-3 (the fits' precision) is "no difference".
"""

from __future__ import annotations

import numpy as np

from lib.data import DISTANCE_STEP_M, speed_steps_kmh
from lib.workbook.closing_tarm import EQUAL_E, LITTLE, PHYSICAL_E, bullets, found_03, found_04
from lib.workbook.words import case_list as _cases
from lib.workbook.words import effect_words, plus_minus, tally, value_range
from lib.workbook.words import join_words as _join

__all__ = [
    "EQUAL_E",
    "PHYSICAL_E",
    "found_01",
    "found_02",
    "found_03",
    "found_04",
    "found_05",
    "found_06",
    "found_09",
]


def found_01(accidents, rounding, step_m=DISTANCE_STEP_M):
    """Notebook 01's findings: the table's make-up and what the speed rounding does to the TM.

    Parameters
    ----------
    accidents : pandas.DataFrame
        The accident table (:func:`lib.data.load_accidents`).
    rounding : pandas.DataFrame
        :func:`lib.traditional.speed_rounding_range` of it (``speed_kmh``, ``mu_low``, ``mu``,
        ``mu_high``, ``e_low``, ``e_high``).
    step_m : float
        The distances' recording step. [m]

    Returns
    -------
    str
        Markdown bullets. The restitution is called independent of the speed when it moves by less
        than 1e-12 over the rounding step.
    """
    moving = accidents.loc[accidents["struck_speed_kmh"] != 0, "case"].tolist()
    at_rest = "every struck car at rest" if not moving else f"struck car moving in {_cases(moving)}"
    med1, med2 = accidents["striking_post_impact_m"].median(), accidents["struck_post_impact_m"].median()
    counts = accidents["surface"].value_counts()
    surfaces = _join(f"{int(counts[k])} on {k}" for k in sorted(counts.index, key=lambda k: (-counts[k], k)))
    first = (
        f"{len(accidents)} accidents, {surfaces} roads; striking cars {tally(accidents['striking_type'])}, "
        f"struck cars {tally(accidents['struck_type'])}; {at_rest}. Median post-impact distance "
        f"{med1:.2f} m (striking car) and {med2:.2f} m (struck car), against a recording step "
        f"of {step_m:g} m."
    )
    steps = np.unique(speed_steps_kmh(accidents))
    step_words = f"{steps[0]:g} km/h" if steps.size == 1 else "reporting-step"
    spread = (rounding["mu_high"] - rounding["mu_low"]) / rounding["mu"]
    widest = sorted({float(v) for v in rounding.loc[spread == spread.max(), "speed_kmh"]})
    at = _join(f"{v:g}" for v in widest)
    second = (
        f"The {step_words} rounding of the reported speeds alone spans a median {spread.median():.0%} (up to "
        f"{spread.max():.0%}, at {at} km/h) of the Traditional Method's friction per accident. The data "
        "fix each accident's friction only within that range."
    ).replace("%", " %")
    e_change = float((rounding["e_high"] - rounding["e_low"]).abs().max())
    if e_change < 1e-12:
        third = (
            "The Traditional Method's restitution does not depend on the reported speed at all "
            "(unchanged to 1e-12 over the rounding step): scaling the speed scales the friction by its "
            "square and every speed alike, so `e` depends only on the ratio of the two post-impact "
            "distances and the mass ratio."
        )
    else:
        third = f"The Traditional Method's restitution moves by up to {e_change:.3g} over the rounding step."
    return bullets([first, second, third])


def found_02(accidents, tm, sens, mass_change):
    """Notebook 02's findings: the TM's frictions, margins, restitutions and mass sensitivity.

    Parameters
    ----------
    accidents : pandas.DataFrame
    tm : pandas.DataFrame
        :func:`lib.traditional.traditional_table` (``case``, ``surface``, ``mu``, ``e``, ``mu_critical``).
    sens : pandas.DataFrame
        :func:`lib.traditional.mass_sensitivity` (``case``, ``variant``, ``mu``, ``d_mu``, ``d_e``).
    mass_change : float
        The relative mass change of ``sens``. [-]

    Returns
    -------
    str
        Markdown bullets. ``e`` above :data:`PHYSICAL_E` is impossible, within :data:`EQUAL_E` of 0
        zero; the cases with the largest change of ``e`` are those within 1e-9 of the maximum.
    """
    surfaces = ", ".join(
        f"{value_range(part['mu'])} on {surface} roads" for surface, part in tm.groupby("surface", sort=True)
    )
    margin = tm["mu_critical"] - tm["mu"]
    lo, hi = tm.loc[margin.idxmin(), "case"], tm.loc[margin.idxmax(), "case"]
    where = (
        "in every accident" if (margin > 0).all() else f"in {int((margin > 0).sum())} of {len(tm)} accidents"
    )
    lines = [
        f"Friction by the Traditional Method: {surfaces}; the critical friction exceeds it {where}, by a "
        f"median {margin.median():.3f} ({margin.min():.3f} in case {lo} to {margin.max():.3f} in case {hi})."
    ]
    e = tm["e"]
    bad = tm.loc[e > PHYSICAL_E, "case"].tolist()
    d1 = accidents.set_index("case").loc[bad, "striking_post_impact_m"] if bad else None
    zero = tm.loc[e.abs() <= EQUAL_E, "case"].tolist()
    negative = tm.loc[e < -EQUAL_E, "case"].tolist()
    rest = e[(e > EQUAL_E) & (e <= PHYSICAL_E)]
    parts = []
    if bad:
        values = _join(sorted({f"{v:.2f}" for v in e[e > PHYSICAL_E]}))
        why = ""
        if (d1 == 0).all():
            types = _join(sorted(set(accidents.set_index("case").loc[bad, "striking_type"])))
            why = f": the striking {types} stopped at the impact point, so `e = m1/m2`"
        parts.append(
            f"{_cases(bad).capitalize()} need{'s' if len(bad) == 1 else ''} `e` = {values} > 1, "
            f"which is impossible{why}."
        )
    else:
        parts.append("No accident needs `e > 1`.")
    parts.append(
        f"{len(zero)} accidents ({_join(zero)}) give `e = 0`" if zero else "No accident gives `e = 0`"
    )
    parts[-1] += f"; the rest {value_range(rest)}." if len(rest) else "."
    if negative:
        parts.append(f"{_cases(negative).capitalize()} give a negative `e`.")
    else:
        parts.append(
            "None is negative, since no striking car moved farther after the impact than the car it struck."
        )
    lines.append(" ".join(parts))
    d_mu = sens["d_mu"].abs()
    rel = (d_mu / (sens["mu"] - sens["d_mu"])).max()
    d_e = sens["d_e"].abs()
    top = sorted(set(sens.loc[d_e >= d_e.max() - 1e-9, "case"].astype(int)))
    note = ", where `e` equals the mass ratio" if top and set(top) <= set(bad) else ""
    lines.append(
        f"A {plus_minus(mass_change)} change of one car's mass moves `μ` by at most {d_mu.max():.3f} "
        f"({rel:.1%}) and `e` by at most {d_e.max():.2f} ({_cases(top)}{note}); scaling both masses "
        "alike changes nothing.".replace("%)", " %)")
    )
    return bullets(lines)


def _counts(e):
    return {
        "negative": int((e < -1e-9).sum()),
        "zero": int((e.abs() <= EQUAL_E).sum()),
        "positive": int((e > EQUAL_E).sum()),
        "above 1": int((e > PHYSICAL_E).sum()),
    }


def found_05(accidents, tm, fits, families, variants, tm_sens, mass_change):
    """Notebook 05's findings: the TM's and TARM's restitutions, the family, the mass sensitivity.

    Parameters
    ----------
    accidents : pandas.DataFrame
    tm : pandas.DataFrame
        :func:`lib.traditional.traditional_table`.
    fits : pandas.DataFrame
        :func:`lib.tarm.reconstruct`.
    families : pandas.DataFrame
        :func:`lib.tarm.family_table` on its default grids (``e`` from -0.5).
    variants : pandas.DataFrame
        One row per mass variant: ``max|de| TARM``, ``max|de| TM``, ``max|dmu| TARM``.
    tm_sens : pandas.DataFrame
        :func:`lib.traditional.mass_sensitivity` (per case: where the TM's ``e`` moves most).
    mass_change : float

    Returns
    -------
    str
        Markdown bullets. Rules: zero within :data:`EQUAL_E`; "all positive" holds if every TM value
        is, "only loosely" if none is negative; the paper's "large difference" would need TARM and TM
        more than 0.1 apart where the TM's ``e`` is physical; at the bound when within 1e-4 of 1.
    """
    e = tm["e"]
    c = _counts(e)
    above = tm.loc[e > PHYSICAL_E, "case"].tolist()
    zero = tm.loc[e.abs() <= EQUAL_E, "case"].tolist()
    acc = accidents.set_index("case")
    equal_d = bool((acc.loc[zero, "striking_post_impact_m"] == acc.loc[zero, "struck_post_impact_m"]).all())
    parts = [f"TM restitution: {c['positive']} positive"]
    if above:
        parts[0] += (
            f" ({len(above)} of them, {_cases(above)}, at the impossible "
            f"{_join(sorted({f'{v:.2f}' for v in e[e > PHYSICAL_E]}))})"
        )
    parts.append(
        f"{c['zero']} exactly zero"
        + (" (the accidents with equal post-impact distances)" if zero and equal_d else "")
    )
    parts.append("none negative" if not c["negative"] else f"{c['negative']} negative")
    if c["negative"]:
        holds = "does not hold"
    elif c["zero"]:
        holds = f"holds only loosely: {c['zero']} {'is' if c['zero'] == 1 else 'are'} zero"
    else:
        holds = "holds"
    first = f'{_join(parts)}. So the paper\'s "all positive" {holds}.'
    physical = e <= PHYSICAL_E
    diff = (fits["e"] - e)[physical].abs().max()
    eq = (
        "equals the TM's to better than 1e-3"
        if diff < LITTLE
        else f"differs from the TM's by up to {diff:.3f}"
    )
    at_bound = fits.loc[fits["e"] > 1 - 1e-4, ["case", "rest_error_m"]]
    bound = ""
    if len(at_bound):
        errs = _join(f"{1000 * r:.0f} mm" for r in at_bound["rest_error_m"])
        bound = f"; in {_cases(at_bound['case'])} it sits on the bound `e = 1` (rest error {errs})"
    neg = int((fits["e"] < -1e-9).sum())
    large = diff > 0.1
    if not large and not neg:
        verdict = 'so the paper\'s "large difference" and its negative TARM values are **not reproduced**'
    elif large and neg:
        verdict = 'so the paper\'s "large difference" and its negative TARM values are **reproduced**'
    else:
        verdict = (
            f'so the paper\'s "large difference" is **{"" if large else "not "}reproduced** and its negative '
            f"TARM values are **{'' if neg else 'not '}reproduced**"
        )
    negatives = "No TARM value is negative" if not neg else f"{neg} TARM values are negative"
    second = (
        f"TARM restitution with one road friction per accident {eq} wherever the TM's is physical{bound}. "
        f"{negatives}, {verdict}."
    )
    reach = families.loc[families["members_e_negative"] > 0]
    third = (
        f"Negative restitution is reachable along the family of exact fits in {len(reach)} "
        f"of {len(families)} "
        f"accidents (down to the grid's edge at {families['e_min'].min():.1f})"
        + (", but only with the struck car braking less than the striking car" if not c["negative"] else "")
        + "; it implies interpenetration, so the workbook treats it as impossible rather than as a finding."
    )
    d_e = tm_sens["d_e"].abs()
    top = sorted(set(tm_sens.loc[d_e >= d_e.max() - 1e-9, "case"].astype(int)))
    ratio = ", where it equals the mass ratio" if top and set(top) <= set(above) else ""
    pinned = set(fits.loc[fits["e"] > 1 - 1e-4, "case"])
    pin = "; TARM's is pinned at the bound 1 there" if top and set(top) <= pinned else ""
    fourth = (
        f"A {plus_minus(mass_change)} change of one car's mass moves TARM's `e` by at most "
        f"{variants['max|de| TARM'].max():.3f} and its pre-impact friction by at most "
        f"{variants['max|dmu| TARM'].max():.3f}. The TM's `e` moves by up to "
        f"{variants['max|de| TM'].max():.3f}, "
        f"in {_cases(top)}{ratio}{pin}."
    )
    return bullets([first, second, third, fourth])


def found_06(sens, accidents, fits, half_step_kmh, rises=(0.05, 0.10)):
    """Notebook 06's findings: the friction margins and the accidents a friction rise would have prevented.

    Parameters
    ----------
    sens : pandas.DataFrame
        :func:`lib.tarm.sensitivity_table` (``case``, ``margin``, ``margin_low``, ``margin_high``).
    accidents : pandas.DataFrame
    fits : pandas.DataFrame
        :func:`lib.tarm.reconstruct` (``impact_speed_kmh``).
    half_step_kmh : float or array
        The speed change of the ``low``/``high`` columns. [km/h]
    rises : tuple of float
        The friction rises asked about (the paper's 0.05 and 0.1), smallest first.

    Returns
    -------
    str
        Markdown bullets. Rules: an accident is prevented by a rise at least its margin; the paper's
        claim "agrees" if the largest rise prevents every accident, "agrees in part" if it prevents
        more than half, else it is "not reproduced"; a skid is "short" below the table's median
        braking distance.
    """
    m = sens["margin"]
    n = len(m)
    where = (
        "Every accident had a positive margin"
        if (m > 0).all()
        else f"{int((m > 0).sum())} of {n} accidents had a positive margin"
    )
    first = (
        f"{where}: the friction that would have stopped the striking car at the impact point exceeds TARM's "
        f"estimate by {m.min():.3f} (case {sens.loc[m.idxmin(), 'case']}) to {m.max():.3f} (case "
        f"{sens.loc[m.idxmax(), 'case']}), median {m.median():.3f}."
    )
    prevented = [int((m <= r).sum()) for r in rises]
    missed = sens.loc[m > rises[-1]]
    detail = ""
    if len(missed):
        acc = accidents.set_index("case")
        sp = fits.set_index("case")["impact_speed_kmh"]
        skids = acc.loc[missed["case"], "braking_distance_m"]
        short = "short " if (skids < accidents["braking_distance_m"].median()).all() else ""
        detail = (
            f" (all but {_cases(missed['case'])}, which needed "
            f"{_join(f'{v:.3f}' for v in missed['margin'])}: "
            f"{short}skids of {_join(f'{v:g} m' for v in skids)} ending in impacts at "
            f"{_join(f'{sp[c]:.0f}' for c in missed['case'])} km/h)"
        )
    span = f"{rises[0]:g}–{rises[-1]:g}"
    if prevented[-1] == n:
        claim = f"The paper's claim **agrees**: {span} would have prevented every accident."
    elif prevented[-1] > n / 2:
        claim = f"The paper's claim **agrees in part**: {span} would have prevented most accidents, not all."
    else:
        claim = f"The paper's claim is **not reproduced**: {span} would have prevented only {prevented[-1]}."
    first_rise = f"A rise of {rises[0]:.2f} would have prevented {prevented[0]} of the {n} accidents"
    more = _join(f"a rise of {r:.2f} {k} of {n}" for r, k in zip(rises[1:], prevented[1:], strict=True))
    second = f"{first_rise}" + (f" and {more}" if more else "") + f"{detail}. {claim}"
    step = np.unique(np.asarray(half_step_kmh, dtype=float))
    by = f"{step[0]:g} km/h" if step.size == 1 else "half their reporting step"

    def counts(col):
        return _join(str(int((sens[col] <= r).sum())) for r in rises)

    third = (
        f"The counts depend on the speed rounding: were every true speed {by} higher than reported (the "
        f"reconstruction redone at that speed), a rise of {_join(f'{r:.2f}' for r in rises)} would have "
        f"prevented {counts('margin_high')} accidents; {by} lower, {counts('margin_low')}."
    )
    return bullets([first, second, third])


def found_09(case, surface, own, all_fit, shared=None, named="none", anomalous=None):
    """Notebook 09's findings: one accident with its own TARM parameters and with a shared calibration.

    Parameters
    ----------
    case : int
    surface : str
        The accident's road surface (whose median friction the baseline uses).
    own : lib.workbook.explorer.Result
        The accident simulated with its TARM estimate (``rest_error_m``, ``impact_speed_kmh``).
    all_fit : bool
        Whether every TARM fit of the table is within :data:`lib.tarm.REST_TOLERANCE_M`.
    shared : list of (Settings, Result), optional
        The accident with the diagnosis' shared calibration: the baseline first, then an effect's
        (None: no diagnosis).
    named : str
        The effect the diagnosis named (``none``: none was).
    anomalous : list of int, optional
        The accidents the diagnosis' left-out predictive check finds anomalous (None: not checked).

    Returns
    -------
    str
        Markdown bullets. An own fit "ends on the rest positions" within 1 mm.
    """
    if own.rest_error_m < 1e-3:
        how = "ends on the observed rest positions (residuals below 1 mm)"
    else:
        how = f"misses the observed rest positions by {own.rest_error_m:.2f} m"
    every = (
        "; this is what every TARM fit does, whatever the physics"
        if all_fit
        else "; not every TARM fit of this table reaches its rest positions"
    )
    lines = [f"With its own TARM parameters, case {case}'s simulated motion {how}{every}."]
    if shared is None:
        lines.append("No diagnosis of this table: no shared calibration to compare with.")
    else:
        (sb, rb), (se, re_) = shared[0], shared[1]
        from lib.gap.model import effects  # lib.gap is heavy: only when a diagnosis is shown

        eff = effects.ALL[se.effect]
        if se.effect == named:
            which = "the named effect's"
        else:
            which = f"the calibration of “{effect_words(se.effect)}” (no effect named), its"
        text = (
            f"With the calibration shared across accidents (the baseline's median {surface} friction "
            f"{sb.mu_pre:.2f} and `e0 = {sb.e:.2f}`, at the reported speed) the same simulation "
            f"{_hit(rb)} instead of {own.impact_speed_kmh:.1f} and misses case {case}'s rest positions by "
            f"{rb.rest_error_m:.1f} m; with {which} own calibration (friction "
            f"{se.mu_pre:.2f}, `e0 = {se.e:.2f}`, "
            f"{eff.name.replace('_', ' ')} {se.magnitude:.3g} {eff.unit}) by "
            f"{re_.rest_error_m:.1f} m, {_hit(re_, short=True)}"
        )
        if anomalous is not None:
            if case in anomalous:
                text += (
                    f": case {case} is one of the {len(anomalous)} accidents whose left-out "
                    f"predictive check the "
                    f"diagnosis fails ({_cases(anomalous)}, notebook 07)"
                )
            else:
                text += f": case {case} passes the diagnosis' left-out predictive check (notebook 07)"
        lines.append(text + ".")
    lines.append(
        "How long one slider change takes (simulation and redraw) is measured in one place, the benchmark: "
        "`python -m lib bench`, key `explorer_redraw_ms` (the README's benchmark table)."
    )
    return bullets(lines)


def _hit(result, short=False):
    """``hits at 17.5 km/h`` (``at 17.5 km/h``), or how far short of the impact point it stops."""
    if result.impacted:
        return (
            f"at {result.impact_speed_kmh:.1f} km/h"
            if short
            else f"hits at {result.impact_speed_kmh:.1f} km/h"
        )
    return f"stopping {result.short_m:.2f} m short of the impact point"
