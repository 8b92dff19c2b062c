"""The campaign with one bad accident: a gross recording error in one accident of each table.

On Table 1 one accident decides the answer: case 2, whose striking car is
recorded at 0 m after the impact. This scenario asks what one such accident
does to the diagnosis. Each run draws a truth as the campaign does (null, or a
menu effect with its magnitude stratified over the realistic range), generates
its table through the recording process, and then spoils one accident, chosen
at random, with a gross error from :data:`GROSS_ERRORS`. The same table
without the error is diagnosed too, with the same seed (a paired design): the
difference between the two is the error's doing alone.

Scored (:func:`summarize_contaminated`): false naming on null tables, the
truth's naming rate and posterior on effect tables against the clean twins,
and how often the spoilt accident is among the anomalous ones (its left-out
predictive p-value below :data:`lib.gap.checks.anomalies.ANOMALY_P`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lib.data import DISTANCE_STEP_M
from lib.gap.checks.anomalies import ANOMALY_P, leave_one_out_p_values
from lib.gap.diagnosis import check_options
from lib.gap.model import effects
from lib.gap.model.synth import table_from_truth
from lib.gap.validation.campaign import RunSpec, diagnose_row, prior_none_of, run_rows, stratified_truths
from lib.stats import paired_ratio, share

__all__ = [
    "GROSS_ERRORS",
    "OFFSET_M",
    "contaminate",
    "contaminated_sentence",
    "plan_contaminated",
    "run_contaminated",
    "summarize_contaminated",
]

OFFSET_M = 3.0
"""The size of the ``distance_off`` error. [m]"""

GROSS_ERRORS = {
    "post_impact_zero": "one car's post-impact distance recorded as 0 m (as case 2 of Table 1)",
    "distance_off": f"one car's post-impact distance off by {OFFSET_M:g} m",
    "distances_swapped": "the two cars' post-impact distances swapped",
    "braking_halved": "the braking distance recorded at half its length",
}
"""The gross recording errors, one of which spoils one accident of each table."""

POST_IMPACT = ("striking_post_impact_m", "struck_post_impact_m")
CONTAMINATION_STREAM = 1
"""The gross error's random stream beside the table's (which accident, which car, which sign)."""


def contaminate(table, kind, rng):
    """``table`` with one accident, chosen by ``rng``, spoilt by the gross error ``kind``.

    Parameters
    ----------
    table : pandas.DataFrame
        In the accidents.csv schema (distances [m]); not modified.
    kind : str
        A key of :data:`GROSS_ERRORS`.
    rng : numpy.random.Generator

    Returns
    -------
    spoilt : pandas.DataFrame
    case : int
        The spoilt accident's case number.

    Raises
    ------
    ValueError
        ``kind`` is not a gross error of :data:`GROSS_ERRORS`.
    """
    if kind not in GROSS_ERRORS:
        raise ValueError(f"unknown gross error {kind!r}; known: {', '.join(GROSS_ERRORS)}")
    out = table.copy()
    row = int(rng.integers(len(out)))
    at = out.index[row]
    car = POST_IMPACT[int(rng.integers(2))]
    if kind == "post_impact_zero":
        out.loc[at, car] = 0.0
    elif kind == "distance_off":
        # Added or taken off at random; taken off only where the distance stays a distance.
        recorded = float(out.loc[at, car])
        down = bool(rng.integers(2)) and recorded >= OFFSET_M
        out.loc[at, car] = recorded - OFFSET_M if down else recorded + OFFSET_M
    elif kind == "distances_swapped":
        first, second = (float(out.loc[at, c]) for c in POST_IMPACT)
        out.loc[at, POST_IMPACT[0]], out.loc[at, POST_IMPACT[1]] = second, first
    else:
        # On the recording grid, as every recorded distance is.
        halved = float(out.loc[at, "braking_distance_m"]) / 2
        out.loc[at, "braking_distance_m"] = round(halved / DISTANCE_STEP_M) * DISTANCE_STEP_M
    return out, int(out.loc[at, "case"])


def plan_contaminated(n_null=8, n_menu=10, seed=0, n=18):
    """The runs: ``n_null`` null and ``n_menu`` menu-effect truths, each with a gross error.

    Truths are drawn as :func:`lib.gap.validation.campaign.plan` draws them (base parameters from
    the campaign's ranges, magnitudes stratified over each effect's realistic range, noise at its
    assumed scale); the gross errors cycle through :data:`GROSS_ERRORS`.

    Returns
    -------
    list of (RunSpec, str)
    """
    rng = np.random.default_rng(seed)
    menu = list(effects.MENU)
    labels = ["none"] * n_null + [menu[i % len(menu)] for i in range(n_menu)]
    seeds = np.random.SeedSequence(seed).generate_state(len(labels))
    kinds = list(GROSS_ERRORS)
    return [
        (RunSpec(run, n, truth, int(seeds[run])), kinds[run % len(kinds)])
        for run, truth in enumerate(stratified_truths(labels, rng))
    ]


def _run_item(args):
    """One table of a pair: clean (``gross`` None) or with its gross error, diagnosed blind."""
    spec, accidents, vehicles, n_boot, prior_none, gross = args
    table, _ = table_from_truth(accidents, vehicles, spec.truth, n=spec.n, seed=spec.seed)
    if gross is not None:
        # Seeded apart from the table's own draws, so the clean twin is the same table.
        table, case = contaminate(table, gross, np.random.default_rng([spec.seed, CONTAMINATION_STREAM]))
    row, diag = diagnose_row(spec, table, vehicles, n_boot, prior_none)
    row["gross_error"] = gross
    if gross is not None:
        i = int(np.flatnonzero(np.asarray(diag.design.case) == case)[0])
        base = diag.fits["none"]
        p = leave_one_out_p_values(
            diag.design, base, seed=spec.seed + 2, fold_params=diag.gap.cv["none"].fold_params, which=[i]
        )[i]
        row.update(contaminated_case=case, contaminated_p=float(p), contaminated_flagged=bool(p < ANOMALY_P))
    return row


def run_contaminated(
    accidents, vehicles, n_null=8, n_menu=10, seed=0, n_boot=19, n=18, n_jobs=1, progress=True, scheduler=None
):
    """Each planned run diagnosed twice, blind: its clean table and the same table with the gross error.

    Returns
    -------
    pandas.DataFrame
        Two rows per run (:func:`lib.gap.validation.campaign.run_one`'s), ``contaminated`` False
        then True; the spoilt row adds ``gross_error``, ``contaminated_case`` and that accident's
        left-out predictive ``contaminated_p`` and ``contaminated_flagged``.
    """
    check_options(n_boot)  # refused before a run starts, not in its worker
    planned = plan_contaminated(n_null, n_menu, seed, n)
    prior_none = prior_none_of([spec for spec, _ in planned])
    items = [
        (spec, accidents, vehicles, n_boot, prior_none, gross)
        for spec, kind in planned
        for gross in (None, kind)
    ]
    out = run_rows(_run_item, items, prior_none, n_jobs, scheduler, "contaminated" if progress else None)
    out["contaminated"] = out["gross_error"].notna()
    return out


def summarize_contaminated(results):
    """The gross error's doing: each rate on the spoilt tables beside the clean twins'.

    Returns
    -------
    dict
        ``false_alarm_rate`` (spoilt null tables naming an effect) and ``false_alarm_rate_clean``;
        ``naming_rate_clean`` and ``naming_rate_contaminated`` (effect tables whose truth is named),
        ``naming_ratio`` (paired bootstrap: ``{"ratio", "low", "high"}``),
        ``truth_probability_clean`` / ``_contaminated`` (the truth's mean posterior);
        ``flagged_rate`` (spoilt accidents found anomalous); each rate with its 95 % Wilson interval
        under ``*_interval`` and its count of runs; ``per_error`` (one row per gross error).
    """
    clean = results[~results["contaminated"]].set_index("run").sort_index()
    dirty = results[results["contaminated"]].set_index("run").sort_index()
    null = clean["true_effect"] == "none"
    eff = clean["true_effect"].isin(list(effects.MENU))
    alarm_clean = clean.loc[null, "diagnosed"] != "none"
    alarm_dirty = dirty.loc[null, "diagnosed"] != "none"
    right_clean = (clean.loc[eff, "diagnosed"] == clean.loc[eff, "true_effect"]).to_numpy()
    right_dirty = (dirty.loc[eff, "diagnosed"] == dirty.loc[eff, "true_effect"]).to_numpy()

    def truth_probability(frame):
        part = frame[frame["true_effect"].isin(list(effects.MENU))]
        return np.array([part.loc[r, f"posterior_{t}"] for r, t in part["true_effect"].items()])

    out = {"runs": int(len(clean)), "null_runs": int(null.sum()), "effect_runs": int(eff.sum())}
    for key, values in (
        ("false_alarm_rate", alarm_dirty),
        ("false_alarm_rate_clean", alarm_clean),
        ("naming_rate_clean", right_clean),
        ("naming_rate_contaminated", right_dirty),
        ("flagged_rate", dirty["contaminated_flagged"].astype(bool)),
    ):
        rate, _, _, interval = share(values)
        out[key], out[f"{key}_interval"] = rate, interval
    out["naming_ratio"] = paired_ratio(right_dirty, right_clean)
    out["naming_drop"] = out["naming_rate_clean"] - out["naming_rate_contaminated"]
    out["truth_probability_clean"] = float(truth_probability(clean).mean()) if eff.any() else np.nan
    out["truth_probability_contaminated"] = float(truth_probability(dirty).mean()) if eff.any() else np.nan
    rows = []
    for kind in GROSS_ERRORS:
        sel = (dirty["gross_error"] == kind).to_numpy()
        part, twin = dirty[sel], clean[sel]
        part_null = part["true_effect"] == "none"
        part_eff = ~part_null
        rows.append(
            {
                "gross_error": kind,
                "runs": int(sel.sum()),
                "false_alarms": int((part.loc[part_null, "diagnosed"] != "none").sum()),
                "null_runs": int(part_null.sum()),
                "named_clean": int(
                    (twin.loc[part_eff, "diagnosed"] == twin.loc[part_eff, "true_effect"]).sum()
                ),
                "named_contaminated": int(
                    (part.loc[part_eff, "diagnosed"] == part.loc[part_eff, "true_effect"]).sum()
                ),
                "effect_runs": int(part_eff.sum()),
                "flagged": int(part["contaminated_flagged"].astype(bool).sum()),
            }
        )
    out["per_error"] = pd.DataFrame(rows)
    return out


def contaminated_sentence(summary, judged=lambda key, value: ""):
    """:func:`summarize_contaminated`'s result in words (``judged`` as in scoring's ``_judged``)."""
    s = summary
    fa_lo, fa_hi = s["false_alarm_rate_interval"]
    fl_lo, fl_hi = s["flagged_rate_interval"]
    return (
        f"**One bad accident** (a gross recording error in one accident of each of {s['runs']} tables, "
        f"paired with the same tables without it): {s['false_alarm_rate']:.0%} of {s['null_runs']} spoilt "
        f"null tables named an effect ({fa_lo:.0%}-{fa_hi:.0%}"
        f"{judged('contaminated_false_alarm_rate', s['false_alarm_rate'])}), their clean twins "
        f"{s['false_alarm_rate_clean']:.0%}; on {s['effect_runs']} effect tables the truth was named in "
        f"{s['naming_rate_clean']:.0%} clean and {s['naming_rate_contaminated']:.0%} spoilt (a drop of "
        f"{100 * s['naming_drop']:.0f} points{judged('contaminated_naming_drop', s['naming_drop'])}), its "
        f"mean posterior {s['truth_probability_clean']:.2f} and {s['truth_probability_contaminated']:.2f}. "
        f"The spoilt accident was among the anomalous ones in {s['flagged_rate']:.0%} of the tables "
        f"({fl_lo:.0%}-{fl_hi:.0%})."
    )
