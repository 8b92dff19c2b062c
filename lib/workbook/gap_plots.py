"""Plots of the sim-to-real diagnosis: the posterior, calibration, power, the campaign, and the
diagnosis under a wrong model (per-accident checks, partial effects, the crash-test comparison,
what would settle it, the campaign under wrong nuisance models).

Each takes an ``ax`` and returns it (as :mod:`lib.workbook.plots`); no backend is set here. Effects
are named in words on axes, legends and titles (:func:`lib.workbook.words.plain`); their
identifiers stay in the data.
"""

from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.patches import Rectangle

from lib.gap.result import UNSEEN_POWER
from lib.workbook.plots import case_axis
from lib.workbook.words import effect_words, plain


def _label(key, width=14):
    """A model's, a phase's or a car's name as a tick label: in words, wrapped to ``width``."""
    key = str(key)
    words = effect_words(key) if key == "none" or "_" in key else key
    words = plain(words).replace("_", "-")
    return "\n".join(textwrap.wrap(words, width)) or words


__all__ = [
    "rest_errors",
    "null_distribution",
    "detection_curve",
    "gap_ratios",
    "posterior_bars",
    "reliability",
    "rank_histogram",
    "power_bars",
    "oracle_ratios",
    "predictive_checks",
    "acted_bars",
    "restitution_check",
    "settle_bars",
    "misspecified_rates",
]


def rest_errors(ax, breakdown, after=None, label_after="with the named effect"):
    """Out-of-sample rest-position error per accident (both cars), before and after an effect.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    breakdown : pandas.DataFrame
        From :func:`lib.gap.breakdown` (``case, rest_error_m``). [m]
    after : array, optional
        The same error with an effect added, per case. [m]
    label_after : str

    Returns
    -------
    matplotlib.axes.Axes
    """
    cases = breakdown["case"].to_numpy()
    x = np.arange(len(cases))
    w = 0.4 if after is not None else 0.6
    ax.bar(
        x - (w / 2 if after is not None else 0),
        breakdown["rest_error_m"],
        w,
        color="0.45",
        label="baseline (leave one out)",
    )
    if after is not None:
        ax.bar(x + w / 2, after, w, color="tab:orange", label=label_after)
    ax.set_ylabel("rest-position error [m]")
    ax.set_yscale("symlog", linthresh=0.5)
    ax.legend(fontsize=8)
    return case_axis(ax, cases)


def null_distribution(ax, null_statistics, statistic):
    """The detection test: the statistic on the data against null tables from the fitted baseline.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    null_statistics : array
        The statistic on each null table. [-]
    statistic : float
        The statistic on the data. [-]

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax.hist(null_statistics, bins=15, color="0.6", label=f"{len(null_statistics)} null tables")
    ax.axvline(statistic, color="tab:red", lw=2, label=f"data: {statistic:.1f}")
    ax.set_xlabel("max likelihood-ratio statistic over the menu")
    ax.set_ylabel("count")
    ax.legend(fontsize=8)
    return ax


def detection_curve(ax, magnitudes, detected, right, name, m50=None, m90=None):
    """Detection and right-effect rate against the withheld magnitude (points and binned rates).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    magnitudes : array
        Withheld magnitude of each run, in the effect's unit.
    detected, right : array of bool
        Per run: any effect named; the right one named.
    name : str
        Title (the effect).
    m50, m90 : float, optional
        Magnitudes detected 50 % and 90 % of the time, marked.

    Returns
    -------
    matplotlib.axes.Axes
    """
    magnitudes = np.asarray(magnitudes, dtype=float)
    rng = np.random.default_rng(0)
    jitter = 0.03 * rng.standard_normal(magnitudes.size)
    ax.plot(
        magnitudes,
        np.asarray(detected, float) + jitter,
        "o",
        ms=3,
        alpha=0.5,
        color="tab:blue",
        label="detected (any effect)",
    )
    ax.plot(
        magnitudes,
        np.asarray(right, float) - 0.06 + jitter,
        "s",
        ms=3,
        alpha=0.5,
        color="tab:green",
        label="right effect named",
    )
    if magnitudes.size:
        edges = np.linspace(magnitudes.min(), magnitudes.max() + 1e-12, 5)
        mids, rates = [], []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = (magnitudes >= lo) & (magnitudes < hi)
            if sel.any():
                mids.append(0.5 * (lo + hi))
                rates.append(np.mean(np.asarray(right)[sel]))
        ax.plot(mids, rates, "-", color="tab:green", lw=2)
    for value, style in ((m50, ":"), (m90, "--")):
        if value is not None and np.isfinite(value):
            ax.axvline(value, color="k", ls=style, lw=1)
    ax.set_title(plain(name), fontsize=9)
    ax.set_ylim(-0.2, 1.15)
    ax.set_xlabel("withheld magnitude")
    ax.grid(alpha=0.3)
    return ax


def gap_ratios(ax, effect_ratio, null_ratio):
    """Out-of-sample gap over its noise floor: the right effect added, against null tables.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    effect_ratio, null_ratio : array
        Out-of-sample gap over its noise floor, per run. [-]

    Returns
    -------
    matplotlib.axes.Axes
    """
    bins = np.linspace(0.6, 2.0, 29)
    ax.hist(np.clip(null_ratio, bins[0], bins[-1]), bins=bins, alpha=0.6, label="null tables, baseline")
    ax.hist(
        np.clip(effect_ratio, bins[0], bins[-1]),
        bins=bins,
        alpha=0.6,
        label="effect tables, true effect added",
    )
    ax.axvline(1.0, color="k", lw=1)
    ax.set_xlabel("gap / noise floor")
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)
    return ax


def posterior_bars(ax, probabilities, prior=None, credible=(), title=None):
    """Posterior probability of each model (bars), its prior (ticks), the credible set marked.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    probabilities : dict
        ``{model: probability}`` (``none`` and the menu, or phases). [-]
    prior : dict, optional
        ``{model: prior probability}``, drawn as horizontal ticks. [-]
    credible : iterable of str
        Models in the credible set (drawn solid; the others pale).
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    names = list(probabilities)
    x = np.arange(len(names))
    credible = set(credible)
    colours = ["tab:blue" if k in credible else "0.75" for k in names]
    ax.bar(x, [probabilities[k] for k in names], 0.7, color=colours)
    if prior is not None:
        ax.hlines(
            [prior.get(k, np.nan) for k in names], x - 0.35, x + 0.35, colors="k", lw=1.5, label="prior"
        )
        ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    for xi, k in zip(x, names, strict=True):
        ax.annotate(
            f"{probabilities[k]:.2f}",
            (xi, probabilities[k]),
            xytext=(0, 2),
            textcoords="offset points",
            ha="center",
            fontsize=7,
        )
    ax.set_xticks(x)
    ax.set_xticklabels([_label(k) for k in names], fontsize=8)
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("posterior probability [-]")
    ax.grid(axis="y", alpha=0.3)
    if title:
        ax.set_title(plain(title), fontsize=9)
    return ax


def reliability(ax, table, title=None):
    """Reliability diagram: observed frequency against stated probability, per bin, with its count.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    table : pandas.DataFrame
        From :func:`lib.gap.inference.posterior.expected_calibration_error` (``low, high, count,
        confidence, frequency``).
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax.plot([0, 1], [0, 1], "k:", lw=1, label="perfect calibration")
    ax.plot(table["confidence"], table["frequency"], "o-", color="tab:blue", label="posterior")
    for _, row in table.iterrows():
        ax.annotate(
            str(int(row["count"])),
            (row["confidence"], row["frequency"]),
            xytext=(3, -9),
            textcoords="offset points",
            fontsize=7,
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("stated posterior probability [-]")
    ax.set_ylabel("observed frequency of the truth [-]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def rank_histogram(ax, counts, name):
    """Simulation-based calibration: how often the truth fell in each tenth of its posterior.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    counts : array
        Runs per bin of the truth's posterior rank (PIT). [-]
    name : str
        Title (the effect).

    Returns
    -------
    matplotlib.axes.Axes
    """
    counts = np.asarray(counts, float)
    bins = counts.size
    ax.bar((np.arange(bins) + 0.5) / bins, counts, 1.0 / bins * 0.9, color="tab:purple", alpha=0.7)
    ax.axhline(counts.sum() / bins, color="k", lw=1, ls=":", label="uniform")
    ax.set_xlim(0, 1)
    ax.set_xlabel("rank of the truth\nin its posterior [-]")
    ax.set_title("\n".join(textwrap.wrap(plain(name), 22)), fontsize=9)
    return ax


def power_bars(ax, power):
    """The design's power: the share of tables naming each effect at the top of its range.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    power : dict
        ``{effect: {"at_top", "at_top_interval", ...}}`` from :func:`lib.gap.design_power`. [-]

    Returns
    -------
    matplotlib.axes.Axes
    """
    names = list(power)
    x = np.arange(len(names))
    at = np.array([power[k]["at_top"] for k in names])
    lo = np.array([power[k]["at_top_interval"][0] for k in names])
    hi = np.array([power[k]["at_top_interval"][1] for k in names])
    ax.bar(x, at, 0.6, color="tab:green", alpha=0.7)
    ax.errorbar(x, at, yerr=[at - lo, hi - at], fmt="none", color="k", capsize=3)
    ax.axhline(0.9, color="k", ls="--", lw=1, label="90 %")
    ax.axhline(UNSEEN_POWER, color="tab:red", ls=":", lw=1, label="cannot see: whole interval below")
    ax.set_xticks(x)
    ax.set_xticklabels([_label(k) for k in names], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("named at the top of its range [-]")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return ax


def oracle_ratios(ax, per_effect):
    """The diagnosis' right-effect rate over the semi-oracle's, per effect, with paired intervals.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    per_effect : pandas.DataFrame
        From :func:`lib.gap.validation.scoring.summarize` (``effect, ratio_to_oracle, ratio_low,
        ratio_high``).

    Returns
    -------
    matplotlib.axes.Axes
    """
    x = np.arange(len(per_effect))
    r = per_effect["ratio_to_oracle"].to_numpy(float)
    lo = per_effect["ratio_low"].to_numpy(float)
    hi = per_effect["ratio_high"].to_numpy(float)
    ok = np.isfinite(r)
    ax.errorbar(x[ok], r[ok], yerr=[r[ok] - lo[ok], hi[ok] - r[ok]], fmt="o", color="tab:red", capsize=3)
    ax.axhline(1.0, color="k", lw=1)
    ax.axhline(0.9, color="k", ls="--", lw=1, label="target 0.9")
    ax.set_xticks(x)
    ax.set_xticklabels([_label(k) for k in per_effect["effect"]], fontsize=8)
    ax.set_ylabel("right-effect rate / semi-oracle's [-]")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return ax


def predictive_checks(ax, anomalies, level):
    """Each accident's left-out predictive p-value on a log axis, the anomalous ones marked.

    Parameters
    ----------
    anomalies : list of lib.gap.checks.anomalies.Anomaly
    level : float
        The p-value below which an accident is anomalous. [-]
    """
    cases = [a.case for a in anomalies]
    p = np.array([a.p_value for a in anomalies])
    colors = ["tab:red" if a.anomalous else "0.6" for a in anomalies]
    ax.bar(np.arange(len(cases)), p, color=colors)
    ax.set_yscale("log")
    ax.axhline(level, color="k", lw=0.8, ls="--", label=f"anomalous below p = {level:g}")
    case_axis(ax, cases)
    ax.set_ylabel("predictive p-value [-]")
    ax.set_ylim(min(p.min(), level) / 2, 1.05)
    ax.legend(loc="lower right", fontsize="small")
    return ax


def acted_bars(ax, partial):
    """The posterior probability, per accident, that a partial effect acted there.

    Parameters
    ----------
    partial : lib.gap.checks.mixtures.Partial
    """
    cases = list(partial.acted)
    ax.bar(np.arange(len(cases)), [partial.acted[c] for c in cases], color="tab:purple")
    case_axis(ax, cases)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("P(acted here) [-]")
    low, high = partial.fraction_interval
    ax.set_title(
        f"{effect_words(partial.effect)} in some accidents: share {partial.fraction_mean:.2f} "
        f"[{low:.1f}, {high:.1f}], log BF {partial.log_bf:.1f}",
        fontsize="small",
    )
    return ax


def restitution_check(ax, implied, tests, law=None, e_top=1.2):
    """The restitution the accidents imply against the struck car's velocity change, beside crash tests.

    Parameters
    ----------
    implied : pandas.DataFrame
        From :func:`lib.gap.checks.crash_tests.implied_restitution`.
    tests : pandas.DataFrame
        From :func:`lib.data.load_restitution_tests` (drawn as shaded bands).
    law : tuple of array, optional
        ``(delta_v_kmh, e)`` of the named law (:func:`lib.gap.checks.crash_tests.law_curve`).
    e_top : float
        Top of the axis; a range open upwards (a striking car recorded at 0 m) is drawn to it
        with an arrow, and its value is not hidden: the range is open. [-]
    """
    for _, band in tests.iterrows():
        ax.add_patch(
            Rectangle(
                (band["struck_delta_v_lo_kmh"], band["e_lo"]),
                band["struck_delta_v_hi_kmh"] - band["struck_delta_v_lo_kmh"],
                band["e_hi"] - band["e_lo"],
                color="tab:green",
                alpha=0.25,
                label=f"crash tests: {band['source'].split(':')[0]}",
            )
        )
    placed = []  # (x, e) of the labels so far: a label near another moves down a line
    for _, row in implied.sort_values("delta_v_kmh").iterrows():
        top = row["e_hi"] if np.isfinite(row["e_hi"]) else e_top
        x = row["delta_v_kmh"]
        ax.plot([row["delta_v_lo_kmh"], row["delta_v_hi_kmh"]], [row["e_lo"]] * 2, color="0.6", lw=0.8)
        ax.plot([x, x], [row["e_lo"], min(top, e_top)], color="tab:blue", lw=1.5)
        if not np.isfinite(row["e_hi"]) or row["e_hi"] > e_top:
            ax.annotate(
                "", (x, e_top), (x, e_top - 0.08), arrowprops={"arrowstyle": "->", "color": "tab:blue"}
            )
        near = sum(abs(x - px) < 1.2 and abs(row["e_lo"] - pe) < 0.08 for px, pe in placed)
        placed.append((x, row["e_lo"]))
        ax.annotate(
            str(int(row["case"])),
            (x, row["e_lo"]),
            fontsize=7,
            xytext=(2, -9 - 8 * near),
            textcoords="offset points",
        )
    if law is not None:
        named = effect_words("restitution_speed")
        ax.plot(law[0], law[1], color="tab:red", label=f"“{named}”: the law at its fit")
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.set_xlim(0, max(35.0, float(implied["delta_v_hi_kmh"].max()) * 1.05))
    ax.set_ylim(0, e_top)
    ax.set_xlabel("struck car's velocity change [km/h]")
    ax.set_ylabel("restitution [-]")
    ax.plot([], [], color="tab:blue", label="accident: range its two distances allow")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize="small", frameon=False)
    return ax


def settle_bars(ax, table):
    """Mean posterior of the truth per measurement added, one group per candidate truth.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`lib.gap.checks.next_measurement.settle`.
    """
    truths = list(dict.fromkeys(table["truth"]))
    measurements = list(dict.fromkeys(table["measurement"]))
    width = 0.8 / len(measurements)
    for k, m in enumerate(measurements):
        part = table[table["measurement"] == m].set_index("truth").loc[truths]
        x = np.arange(len(truths)) + (k - (len(measurements) - 1) / 2) * width
        y = part["posterior_truth"].to_numpy()
        err = np.vstack([y - part["posterior_lo"].to_numpy(), part["posterior_hi"].to_numpy() - y])
        ax.bar(x, y, width, yerr=err, capsize=2, label=m)
    ax.set_xticks(np.arange(len(truths)), [_label(t, 30) for t in truths], fontsize="small")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("posterior of the truth [-]")
    ax.legend(fontsize="small", ncol=4, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    return ax


def misspecified_rates(ax, summary, target):
    """False alarms and the misfit alarm's rate per nuisance model, with 95 % Wilson intervals.

    Parameters
    ----------
    summary : pandas.DataFrame
        From :func:`lib.gap.validation.wrong_models.summarize_misspecified`.
    target : float
        The false-alarm target (a dashed line). [-]
    """
    x = np.arange(len(summary))
    for offset, key, label, color in (
        (-0.2, "false_alarms", "false alarms (null runs)", "tab:red"),
        (0.2, "misfit_alarm", "misfit alarm (all runs)", "tab:blue"),
    ):
        y = summary[key].to_numpy()
        err = np.vstack([y - summary[f"{key}_lo"].to_numpy(), summary[f"{key}_hi"].to_numpy() - y])
        ax.bar(x + offset, y, 0.4, yerr=err, capsize=2, color=color, label=label)
    ax.axhline(target, color="k", lw=0.8, ls="--", label=f"target {target:.0%}")
    names = ["assumed model" if m == "none" else str(m).replace("_", " ") for m in summary["misspecify"]]
    ax.set_xticks(x, names, fontsize="small")
    ax.set_ylim(0, 1.0)
    ax.set_ylabel("share of runs [-]")
    ax.legend(fontsize="small", loc="upper right")
    return ax
