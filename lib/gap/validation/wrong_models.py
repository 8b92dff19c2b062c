"""The campaign under a wrong model: truths whose nuisance model differs from the diagnosis'.

Per misspecification of :data:`lib.gap.model.misspecify.MISSPECIFICATIONS` (and the correct model as the
control, ``none``), blind runs as in :mod:`lib.gap.validation.campaign`: null runs and runs with a menu
effect, each diagnosed with the plain and the robust likelihood. The summary is one row per
misspecification: the point answer's false alarms, the credible set's coverage, the misfit
alarm's rate and whether it fires in the runs that were false alarms, with Wilson intervals.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lib.gap.diagnosis import check_options
from lib.gap.model import effects
from lib.gap.model.misspecify import MISSPECIFICATIONS, at_edges
from lib.gap.validation.campaign import RunSpec, prior_none_of, run_one, run_rows, stratified_truths
from lib.stats import share
from lib.targets import TARGETS

__all__ = [
    "MODELS_TRIED",
    "FALSE_ALARM_TARGET",
    "plan_misspecified",
    "run_misspecified",
    "summarize_misspecified",
]

MODELS_TRIED = ("none", *MISSPECIFICATIONS)
"""The nuisance models the truths are drawn under: the assumed one first (the control)."""

FALSE_ALARM_TARGET = TARGETS["misspecified_false_alarms"].bound
"""False alarms of the point answer allowed under each misspecification (else the misfit alarm must fire)."""


def plan_misspecified(n_null=12, n_menu=8, seed=0, n=18, models=MODELS_TRIED):
    """The runs: per nuisance model ``n_null`` null runs and ``n_menu`` runs spread over the menu.

    Base parameters are drawn from the campaign's ranges (``edges``: from
    :data:`lib.gap.model.misspecify.MISSPECIFIED_EDGES`), magnitudes stratified over each effect's
    realistic range, noise at its assumed scale.
    """
    rng = np.random.default_rng(seed)
    menu = list(effects.MENU)
    seeds = np.random.SeedSequence(seed).generate_state(len(models) * (n_null + n_menu))
    specs = []
    for model in models:
        labels = ["none"] * n_null + [menu[i % len(menu)] for i in range(n_menu)]
        edges = (lambda truth: at_edges(truth, rng)) if model == "edges" else None
        for truth in stratified_truths(labels, rng, then=edges, misspecify=model):
            run = len(specs)
            specs.append(RunSpec(run, n, truth, int(seeds[run])))
    return specs


def run_misspecified(
    accidents,
    vehicles,
    n_null=12,
    n_menu=8,
    seed=0,
    n_boot=19,
    n=18,
    n_jobs=1,
    progress=True,
    scheduler=None,
    robust=True,
):
    """Run the campaign under each wrong model; one row per run (:func:`lib.gap.validation.campaign.run_one`).

    The prior of ``none`` told to the diagnosis is the plan's share of null runs.
    """
    check_options(n_boot)  # refused before a run starts, not in its worker
    specs = plan_misspecified(n_null, n_menu, seed, n)
    prior_none = prior_none_of(specs)
    items = [(s, accidents, vehicles, n_boot, prior_none, None, robust) for s in specs]
    return run_rows(run_one, items, prior_none, n_jobs, scheduler, "misspecified" if progress else None)


def summarize_misspecified(results):
    """One row per nuisance model: false alarms, coverage and the misfit alarm, with intervals.

    Returns
    -------
    pandas.DataFrame
        Per ``misspecify``: ``false_alarms`` (share of null runs naming an effect, with
        ``false_alarms_k``/``null_runs`` and a 95 % Wilson interval), the same with the robust
        likelihood (``robust_false_alarms``), ``misfit_alarm`` (share of all runs whose
        baseline misfit is rejected) and ``misfit_alarm_null``, ``alarms_flagged`` (of the false
        alarms, how many the misfit alarm flagged), ``coverage`` (the truth in the credible set,
        all runs) and ``robust_coverage``, ``right`` (menu runs named right), and ``target_met``
        (false alarms at most :data:`FALSE_ALARM_TARGET`, or every false alarm flagged).
    """
    rows = []
    for model in [m for m in MODELS_TRIED if m in set(results["misspecify"])]:
        part = results[results["misspecify"] == model]
        null = part[part["true_effect"] == "none"]
        menu = part[part["true_effect"] != "none"]
        alarm = (null["diagnosed"] != "none").to_numpy()
        fa, fa_k, n_null, fa_ci = share(alarm)
        flagged = int(np.sum(alarm & null["misfit_rejected"].to_numpy(bool)))
        misfit, _, _, misfit_ci = share(part["misfit_rejected"])
        misfit_null, _, _, _ = share(null["misfit_rejected"])
        cover, _, n_cover, cover_ci = share(part["truth_in_set"].astype(bool))
        row = {
            "misspecify": model,
            "runs": int(len(part)),
            "null_runs": n_null,
            "false_alarms": fa,
            "false_alarms_k": fa_k,
            "false_alarms_lo": fa_ci[0],
            "false_alarms_hi": fa_ci[1],
            "alarms_flagged": flagged,
            "misfit_alarm": misfit,
            "misfit_alarm_lo": misfit_ci[0],
            "misfit_alarm_hi": misfit_ci[1],
            "misfit_alarm_null": misfit_null,
            "coverage": cover,
            "coverage_lo": cover_ci[0],
            "coverage_hi": cover_ci[1],
            "right": float((menu["diagnosed"] == menu["true_effect"]).mean()) if len(menu) else np.nan,
            "target_met": bool(fa <= FALSE_ALARM_TARGET or flagged == fa_k),
        }
        if "robust_diagnosed" in part:
            robust_alarm = (null["robust_diagnosed"] != "none").to_numpy()
            rfa, rfa_k, _, rfa_ci = share(robust_alarm)
            rcover, _, _, _ = share(part["robust_truth_in_set"].astype(bool))
            row.update(
                robust_false_alarms=rfa,
                robust_false_alarms_k=rfa_k,
                robust_false_alarms_lo=rfa_ci[0],
                robust_false_alarms_hi=rfa_ci[1],
                robust_coverage=rcover,
            )
        rows.append(row)
    return pd.DataFrame(rows)
