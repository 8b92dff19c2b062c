"""Simulation-based calibration (Talts et al. 2018): truths drawn from the analysis' own priors.

The campaign's truths come from its own draws (:data:`lib.ranges.CAMPAIGN_DRAWS`, the noise at
one value), so its rank histograms test something other than the posterior the diagnosis
states. Here every truth is drawn from the priors the diagnosis assumes: the hypothesis with
probability :data:`PRIOR_NONE` for ``none`` and equal shares over the menu (the prior the diagnosis
is told), each shared parameter uniform over its plausible range (:data:`lib.ranges.PLAUSIBLE`,
``sigma_d`` included), the magnitude uniform over the effect's realistic range. If the posterior
were exact for the model that generated the tables, the truth's posterior rank (the posterior CDF
at the true value, under the true hypothesis) would be uniform for every parameter, every central
interval would cover at its level, and the credible set would hold the truth as often as its mass
says. The generator is richer than the diagnosis' model (the full two-wheel simulation, braking
distances measured with noise), so a departure measures the approximations and that difference
together.

The posterior of the shared parameters is Laplace's normals in logit coordinates at the
magnitude's nodes, importance-reweighted by the exact posterior
(:class:`lib.gap.inference.laplace.SharedPosterior`): at commit 74eac4b, on 60 runs of seed 0, the
normals alone gave rank uniformity p of 3e-9 for ``tau`` and 7e-6 for ``sigma_d`` (skewed
posteriors, their medians above the modes), the reweighted ones 0.74 and 0.18.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lib.gap.diagnosis import check_options
from lib.gap.model import effects
from lib.gap.model.synth import Truth
from lib.gap.validation.campaign import RunSpec, run_one, run_rows
from lib.ranges import BASE, MAGNITUDES, PLAUSIBLE
from lib.stats import rank_histogram, share

__all__ = ["PARAMETERS", "PRIOR_NONE", "RANK_BINS", "plan_sbc", "run_sbc", "sbc_sentence", "summarize_sbc"]

PRIOR_NONE = 1 / 3
"""Prior probability of ``none``, as drawn and as told to the diagnosis (the campaign's null share)."""
RANK_BINS = 10
"""Bins of the rank histograms (chi-square uniformity test: at least 50 runs for 5 a bin)."""
PARAMETERS = (*BASE, "magnitude")
"""The continuous parameters ranked: the shared ones and the true effect's magnitude."""


def plan_sbc(n_runs=60, seed=0, n=18):
    """The runs: every truth drawn from the analysis' priors (see the module's text)."""
    rng = np.random.default_rng(seed)
    seeds = np.random.SeedSequence(seed).generate_state(n_runs)
    menu = list(effects.MENU)
    specs = []
    for run in range(n_runs):
        effect = "none" if rng.uniform() < PRIOR_NONE else menu[int(rng.integers(len(menu)))]
        base = {name: float(rng.uniform(*PLAUSIBLE[name])) for name in BASE}
        magnitude = float(rng.uniform(*MAGNITUDES[effect].realistic)) if effect != "none" else 0.0
        truth = Truth(**base, effect=effect, magnitude=magnitude)
        specs.append(RunSpec(run, n, truth, int(seeds[run])))
    return specs


def run_sbc(accidents, vehicles, n_runs=60, seed=0, n_boot=19, n=18, n_jobs=1, progress=True, scheduler=None):
    """The SBC runs diagnosed blind (:func:`lib.gap.validation.campaign.run_one`'s rows)."""
    check_options(n_boot)  # refused before a run starts, not in its worker
    specs = plan_sbc(n_runs, seed, n)
    items = [(s, accidents, vehicles, n_boot, PRIOR_NONE, None, False) for s in specs]
    return run_rows(run_one, items, PRIOR_NONE, n_jobs, scheduler, "sbc" if progress else None)


def summarize_sbc(results, bins=RANK_BINS):
    """Ranks, interval coverage and the credible set of the SBC runs.

    Returns
    -------
    dict
        ``parameters``: one row per parameter (``runs``, ``uniformity_p`` of the rank histogram,
        ``coverage_50`` and ``coverage_90`` of the central posterior intervals with 95 % Wilson
        intervals); ``ranks``: the histograms (a column per parameter); ``credible_set``:
        ``{"coverage", "low", "high", "mass_mean", "runs"}``; ``uniformity_p``: ``{parameter: p}``.
    """
    rows, ranks = [], {}
    for name in PARAMETERS:
        column = "true_pit" if name == "magnitude" else f"pit_{name}"
        pit = results[column].to_numpy(float) if column in results else np.array([])
        pit = pit[np.isfinite(pit)]
        counts, p_uniform = rank_histogram(pit, bins)
        ranks[name] = counts
        c50, _, _, c50_ci = share(np.abs(pit - 0.5) <= 0.25)
        c90, _, _, c90_ci = share(np.abs(pit - 0.5) <= 0.45)
        rows.append(
            {
                "parameter": name,
                "runs": int(pit.size),
                "uniformity_p": p_uniform,
                "coverage_50": c50,
                "coverage_50_low": c50_ci[0],
                "coverage_50_high": c50_ci[1],
                "coverage_90": c90,
                "coverage_90_low": c90_ci[0],
                "coverage_90_high": c90_ci[1],
            }
        )
    table = pd.DataFrame(rows)
    cover, _, n_set, cover_ci = share(results["truth_in_set"].astype(bool))
    return {
        "parameters": table,
        "ranks": pd.DataFrame(ranks, index=[f"{k / bins:.1f}-{(k + 1) / bins:.1f}" for k in range(bins)]),
        "credible_set": {
            "coverage": cover,
            "low": cover_ci[0],
            "high": cover_ci[1],
            "mass_mean": float(results["set_mass"].mean()),
            "runs": n_set,
        },
        "uniformity_p": dict(zip(table["parameter"], table["uniformity_p"], strict=True)),
    }


def sbc_sentence(summary, n_runs, judged=lambda key, value: ""):
    """:func:`summarize_sbc`'s result in words."""
    t = summary["parameters"]
    worst = t.loc[t["uniformity_p"].idxmin()] if t["uniformity_p"].notna().any() else None
    cs = summary["credible_set"]
    parts = [
        f"{row.parameter} p {row.uniformity_p:.3f} (90 % intervals cover {row.coverage_90:.0%} of {row.runs})"
        for row in t.itertuples()
        if row.runs
    ]
    text = (
        f"**Simulation-based calibration** ({n_runs} runs, every truth drawn from the analysis' priors): "
        f"rank uniformity {'; '.join(parts)}."
    )
    if worst is not None:
        low = int((t["uniformity_p"] <= 0.01).sum())
        text += (
            f" {low} of {int(t['uniformity_p'].notna().sum())} parameters at p <= 0.01; the lowest p is "
            f"{worst['parameter']}'s{judged('sbc_min_uniformity_p', float(worst['uniformity_p']))}."
        )
    text += (
        f" The 90 % credible set held the truth in {cs['coverage']:.0%} of {cs['runs']} runs "
        f"({cs['low']:.0%}-{cs['high']:.0%}), against its mean mass {cs['mass_mean']:.2f}."
    )
    return text
