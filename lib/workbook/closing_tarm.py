"""The closing "Found" sections of the TARM notebooks 03 and 04 (:mod:`lib.workbook.closing` shows them).

Kept apart from :mod:`lib.workbook.closing` only for its size; the rules are the same: every
number formatted from the inputs, every case list complete, every verdict word from a stated
comparison.
"""

from __future__ import annotations

import numpy as np

from lib.data import DISTANCE_STEP_M
from lib.tarm import REST_TOLERANCE_M
from lib.workbook.words import case_list as _cases
from lib.workbook.words import join_words as _join
from lib.workbook.words import plain

__all__ = ["EQUAL_E", "LITTLE", "PHYSICAL_E", "bullets", "found_03", "found_04"]

EQUAL_E = 1e-6
"""A restitution within this of 0 counts as exactly zero (equal post-impact distances). [-]"""
PHYSICAL_E = 1 + 1e-9
"""A restitution above this is impossible (the impact would create kinetic energy). [-]"""
LITTLE = 1e-3
"""A mean difference within this of 0 is "no difference": the fits' own precision. [-]"""


def bullets(lines):
    """Markdown bullets, one per line, effects named in words.

    Parameters
    ----------
    lines : list of str

    Returns
    -------
    str
    """
    return "\n".join(f"* {plain(line)}" for line in lines) + "\n"


def _claim(mean, claim):
    """The paper's "TARM a little larger on average" against a mean difference TARM - TM."""
    if mean > LITTLE:
        return f"The paper's {claim} is **reproduced**"
    return f"The paper's {claim} is **not reproduced**"


def _mean_words(mean):
    if abs(mean) <= LITTLE:
        return "no difference"
    return "larger values" if mean > 0 else "lower values"


def found_03(
    fits, compare, unknowns, families, family_case, paper, paper_seeds, tm, fam_phys, speed_fits, speed_drop
):
    """Notebook 03's findings: the fits, Box against DE, identifiability, Fig. 2, speed-dependent friction.

    Parameters
    ----------
    fits : pandas.DataFrame
        :func:`lib.tarm.reconstruct` (``case``, ``rest_error_m``, ``converged``, ``e``,
        ``mu_pre_striking``, ``impact_speed_kmh``, ``flags``).
    compare : pandas.DataFrame
        :func:`lib.tarm.compare_box_de_table`.
    unknowns : pandas.DataFrame
        :func:`lib.tarm.unknowns_table` (its ``attrs["observations"]``).
    families : pandas.DataFrame
        :func:`lib.tarm.family_table` on its default grids (``e`` from -0.5).
    family_case : int
    paper : pandas.DataFrame
        :func:`lib.tarm.paper_variant_table`, ``paper_seeds`` starts per accident.
    paper_seeds : int
    tm : pandas.DataFrame
        :func:`lib.traditional.traditional_table`.
    fam_phys : pandas.DataFrame
        :func:`lib.tarm.family_table` with ``0 <= e <= 1``.
    speed_fits : dict
        ``{"A1": fits, "A2": fits}`` refitted with the friction falling with sliding speed.
    speed_drop : float
        The fall of the friction from 0 to 10 m/s. [-]

    Returns
    -------
    str
        Markdown bullets. Rules: an unknown is effective if it acts in line and the method does not
        fix it; an objective below 1e-5 m is an exact fit; DE is "lower" where its objective is
        below a tenth of Box's; the paper's claim is reproduced only if the rule-based mean
        difference exceeds 1e-3; a refit "fits as before" if every refit is within the rest
        tolerance, converged and keeps its flags.
    """
    n = len(fits)
    err = fits["rest_error_m"]
    ok = bool((err <= REST_TOLERANCE_M).all())
    exact = err < 1e-5
    others = fits.loc[~exact]
    head = f"All {n} accidents fit" if ok else f"{int((err <= REST_TOLERANCE_M).sum())} of {n} accidents fit"
    parts = [f"rest-position error below 1e-5 m in {int(exact.sum())}"]
    for _, row in others.iterrows():
        parts.append(f"{row['rest_error_m']:.3f} m (case {row['case']})")
    bound = others["e"] >= 1 - 1e-4
    tail = " where `e` is held at its bound 1" if len(others) and bound.all() else ""
    conv = "all converged" if fits["converged"].all() else f"{int((~fits['converged']).sum())} not converged"
    box, de = compare["box_evals"], compare["de_evals"]
    close = (compare["box_objective_m"] - compare["de_objective_m"]).abs().max()
    lower = compare["de_objective_m"] < compare["box_objective_m"] / 10
    e_zero = set(fits.loc[fits["e"].abs() <= EQUAL_E, "case"])
    low_cases = set(compare.loc[lower, "case"])
    de_note = ""
    if low_cases:
        where = (
            "only where the optimum lies on the `e = 0` bound"
            if low_cases <= e_zero
            else f"in {_cases(sorted(low_cases))}"
        )
        worst = max(compare.loc[lower, "box_objective_m"].max(), compare.loc[lower, "de_objective_m"].max())
        below = " both far below any measurement" if worst < DISTANCE_STEP_M / 100 else ""
        de_note = (
            f", DE's being lower {where} (at most {compare.loc[lower, 'de_objective_m'].max():.0e} against "
            f"{compare.loc[lower, 'box_objective_m'].max():.0e} m,{below})"
        ).replace(",)", ")")
    same = "to the same minimum" if close <= 1e-5 else "to different minima"
    first = (
        f"{head}: {_join(parts)}{tail}; {conv}. Box's method needed {box.min():,}–{box.max():,} "
        f"evaluations per "
        f"accident ({box.sum():,} in all), differential evolution {de.min():,}–{de.max():,} ({de.sum():,}, "
        f"{de.sum() / box.sum():.1f} times as many) {same}: the objectives reached differ by at most "
        f"{close:.0e} m{de_note}."
    )
    effective = unknowns[
        ~unknowns["effect in line"].str.startswith("none") & ~unknowns["rule"].str.startswith("fixed")
    ]
    fam = families.set_index("case")
    row = fam.loc[family_case]
    empty = fam.index[fam["members"] == 0].tolist()
    edge = " down to the grid's edge at" if row["e_min"] <= families["e_min"].min() + 1e-12 else " down to"
    pp = paper["max_rest_error_m"].max()
    every = "from every start" if pp <= REST_TOLERANCE_M else "not from every start"
    runs = int(paper["converged_runs"].sum())
    spread = (paper["mu_pre_max"] - paper["mu_pre_min"]).median()
    pdiff = (paper["mu_pre_mean"] - tm["mu"]).mean()
    side = "*below*" if pdiff < 0 else "*above*"
    second = (
        f"**Identifiability:** {len(effective)} effective unknowns against {unknowns.attrs['observations']} "
        f"observations per accident. The exact fits of case {family_case} span pre-impact friction "
        f"{row['mu_pre_min']:.3f}–{row['mu_pre_max']:.3f} and restitution from {row['e_max']:.2f}{edge} "
        f"{row['e_min']:.1f}"
        + (f" ({_cases(empty)} {'has' if len(empty) == 1 else 'have'} none)" if empty else "")
        + "; with all "
        f"{len(effective)} parameters free (the paper's set-up) Box's method reproduced the rest positions "
        f"(within {pp * 1000:.1f} mm) {every} but converged in only {runs} of {len(paper) * paper_seeds} "
        f"runs, and the pre-impact friction it reported spread over a median {spread:.2f} between "
        f"{paper_seeds} starts, on average {abs(pdiff):.3f} {side} the TM."
    )
    diff = fits["mu_pre_striking"] - tm["mu"]
    physical = tm["e"] <= PHYSICAL_E
    agree = diff[physical].abs().max() < 1e-4
    held = _join(f"{abs(d):.4f}" for d in diff[~physical])
    words = "lower" if (diff[~physical] < 0).all() else "different"
    bad = tm.loc[~physical, "case"].tolist()
    eq = (
        "equals the TM's to better than 1e-4"
        if agree
        else f"differs from the TM's by up to {diff[physical].abs().max():.4f}"
    )
    inside = _inside(paper, fam_phys)
    third = (
        f"**Fig. 2:** with the stated tie, TARM's pre-impact friction {eq} in the {int(physical.sum())} "
        f"accidents whose TM restitution is physical (mean difference {diff.mean():+.4f}"
        + (
            f" including {_cases(bad)}, where TARM's friction is {held} {words} because `e` is held at 1"
            if bad
            else ""
        )
        + f"). {_claim(diff.mean(), 'TARM a little larger on average')}: a determined fit gives "
        f"{_mean_words(diff.mean())}, and the undetermined all-free fit gives {_mean_words(pdiff)}, "
        f"start-dependent values. "
        + (
            "Any reported difference lies inside the family of equally good fits, so it reflects where a "
            "search stopped, not the data."
            if inside == (fam_phys["members"] > 0).sum()
            else f"The all-free fits' mean lies inside the family of equally good fits in {inside} accidents."
        )
    )
    fourth = _speed_bullet(fits, speed_fits, speed_drop)
    return bullets([first, second, third, fourth])


def _inside(paper, fam_phys, tol=0.005):
    """How many accidents' all-free mean pre-impact friction lies in the family's range (grid ``tol``)."""
    lo, hi = fam_phys["mu_pre_min"].to_numpy(), fam_phys["mu_pre_max"].to_numpy()
    mean = paper["mu_pre_mean"].to_numpy()
    return int(np.sum((mean >= lo - tol) & (mean <= hi + tol)))


def _speed_bullet(fits, speed_fits, speed_drop):
    d_mu, d_speed, d_e, means = [], [], [], []
    fit_all = same_flags = True
    same_err = 0.0
    for refit in speed_fits.values():
        dm = refit["mu_pre_striking"] - fits["mu_pre_striking"]
        d_mu.append(dm)
        d_speed.append(refit["impact_speed_kmh"] - fits["impact_speed_kmh"])
        d_e.append((refit["e"] - fits["e"]).abs().max())
        means.append(dm.mean())
        fit_all &= bool((refit["rest_error_m"] <= REST_TOLERANCE_M).all() and refit["converged"].all())
        same_flags &= [list(f) for f in refit["flags"]] == [list(f) for f in fits["flags"]]
        same_err = max(same_err, float((refit["rest_error_m"] - fits["rest_error_m"]).abs().max()))
    names = list(speed_fits)
    all_mu, all_speed = np.concatenate(d_mu), np.concatenate(d_speed)
    peak = np.max(np.vstack(d_speed), axis=0)
    k = int(np.argmax(peak))
    case = fits["case"].iloc[k]
    became = _join(f"{speed_fits[nm]['impact_speed_kmh'].iloc[k]:.1f} with `{nm}`" for nm in names)
    kept = []
    if same_err < 1e-3:
        kept.append("the same rest errors")
    if same_flags:
        kept.append("flags")
    kept_words = f"{' and '.join(kept)}, " if kept else ""
    subject = (
        "every accident still fits as before"
        if fit_all and same_flags
        else "not every accident fits as before"
    )
    up_mu = "higher" if all_mu.min() > 0 else "different"
    up_v = "higher" if all_speed.min() > 0 else "different"
    verdict = (
        "So non-zero factors would change no verdict on whether an accident fits"
        if fit_all and same_flags
        else "So non-zero factors would change whether some accidents fit"
    )
    moves = "every" if all_mu.min() > 0 and all_speed.min() > 0 else "the"
    return (
        f"**Friction falling with sliding speed** (last section). With the friction "
        f"{speed_drop:.0%} lower at "
        f"10 m/s, through {_join(f'`{nm}`' for nm in names).replace(' and ', ' or through ')}, {subject} "
        f"({kept_words}`e` within "
        f"{max(d_e):.3f}), but the friction at zero sliding speed comes out "
        f"{all_mu.min():.3f}–{all_mu.max():.3f} "
        f"{up_mu} (mean {_join(f'{m:.3f} with `{nm}`' for m, nm in zip(means, names, strict=True))}) and the "
        f"impact speed {all_speed.min():.1f}–{all_speed.max():.1f} km/h {up_v} (most in case {case}: "
        f"{fits['impact_speed_kmh'].iloc[k]:.1f} km/h becomes {became}). {verdict}, but they would move "
        f"{moves} reported friction and impact speed: the friction reported above is the skid's average "
        "only while the factors are 0."
    ).replace("%", " %")


def found_04(tm, fits, families, paper, paper_seeds):
    """Notebook 04's findings: post-impact frictions by the rule, their families, the all-free fits.

    Parameters
    ----------
    tm : pandas.DataFrame
        :func:`lib.traditional.traditional_table`.
    fits : pandas.DataFrame
        :func:`lib.tarm.reconstruct` (``mu_post_striking``, ``mu_post_struck``, ``stage``).
    families : pandas.DataFrame
        :func:`lib.tarm.family_table` with ``0 <= e <= 1`` (``<friction>_min``, ``<friction>_max``).
    paper : pandas.DataFrame
        :func:`lib.tarm.paper_variant_table` (``<friction>_mean``, ``_min``, ``_max``).
    paper_seeds : int

    Returns
    -------
    str
        Markdown bullets. Rules: equal to the TM's means within 1e-3; a family "spans 0.01 to about
        1" when it reaches below 0.02 and above 0.95 for both cars; the paper's claim is reproduced
        only if a rule-based mean difference exceeds 1e-3; an all-free mean more than 0.1 from the
        TM's is "far" from it.
    """
    physical = tm["e"] <= PHYSICAL_E
    d1 = fits["mu_post_striking"] - tm["mu"]
    d2 = fits["mu_post_struck"] - tm["mu"]
    equal = max(d1[physical].abs().max(), d2[physical].abs().max()) < LITTLE
    eq = "equal the TM's friction" if equal else "differ from the TM's friction"
    if f"{d1.mean():+.4f} {d1.std():.4f}" == f"{d2.mean():+.4f} {d2.std():.4f}":
        means = f"the mean difference over all {len(tm)} is {d1.mean():+.4f} (sd {d1.std():.4f})"
    else:
        means = (
            f"the mean differences over all {len(tm)} are {d1.mean():+.4f} (sd {d1.std():.4f}, striking car) "
            f"and {d2.mean():+.4f} (sd {d2.std():.4f}, struck car)"
        )
    stage2 = fits.loc[fits["stage"] == 2, "case"].tolist()
    freed = (
        "No accident needed the struck car's friction freed (stage 2)."
        if not stage2
        else f"{_cases(stage2).capitalize()} needed the struck car's friction freed (stage 2)."
    )
    first = (
        f"With one road friction per accident (the rule of notebook 03), TARM's post-impact frictions "
        f"of both "
        f"cars {eq} in the {int(physical.sum())} accidents with a physical TM restitution; {means}. {freed}"
    )
    wide = np.ones(len(families), dtype=bool)
    for name in ("mu_post_striking", "mu_post_struck"):
        wide &= (families[f"{name}_min"] < 0.02).to_numpy() & (families[f"{name}_max"] > 0.95).to_numpy()
    second = (
        "The data do not fix the post-impact frictions: over the exact fits with `0 ≤ e ≤ 1` each spans "
        f"0.01 to about 1 in {int(wide.sum())} of {len(families)} accidents (the pre-impact friction and `e` "
        "move with it)."
    )
    p1 = (paper["mu_post_striking_mean"] - tm["mu"]).mean()
    p2 = (paper["mu_post_struck_mean"] - tm["mu"]).mean()
    spread = (paper["mu_post_struck_max"] - paper["mu_post_struck_min"]).median()
    far = "far " if min(abs(p1), abs(p2)) > 0.1 else ""
    side = "larger" if p1 > 0 and p2 > 0 else ("smaller" if p1 < 0 and p2 < 0 else "different")
    claim = _claim(min(d1.mean(), d2.mean()), "claim (TARM *a little larger* on average)")
    third = (
        f"{claim} by a determined fit. Fitting all frictions freely, as the paper did, gives post-impact "
        f"frictions {far}{side} than the TM's (mean differences {p1:+.2f} for the striking and {p2:+.2f} for "
        f"the struck car over {paper_seeds} starts), and they change from start to start (median spread "
        f"{spread:.2f} for the struck car): such values describe the search, not the accidents."
    )
    return bullets([first, second, third])
