"""Plots of the diagnosis under a wrong model: per-accident checks, partial effects, the crash-test
comparison, what would settle it, and the campaign under wrong nuisance models.

Each takes an ``ax`` and returns it (as :mod:`lib.workbook.plots`); no backend is set here.
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Rectangle

from lib.workbook.plots import case_axis

__all__ = ["predictive_checks", "acted_bars", "restitution_check", "settle_bars", "misspecified_rates"]


def predictive_checks(ax, anomalies, level):
    """Each accident's left-out predictive p-value on a log axis, the anomalous ones marked.

    Parameters
    ----------
    anomalies : list of lib.gap.anomalies.Anomaly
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
    partial : lib.gap.partial.Partial
    """
    cases = list(partial.acted)
    ax.bar(np.arange(len(cases)), [partial.acted[c] for c in cases], color="tab:purple")
    case_axis(ax, cases)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("P(acted here) [-]")
    low, high = partial.fraction_interval
    ax.set_title(
        f"{partial.effect} in some accidents: share {partial.fraction_mean:.2f} "
        f"[{low:.1f}, {high:.1f}], log BF {partial.log_bf:.1f}",
        fontsize="small",
    )
    return ax


def restitution_check(ax, implied, tests, law=None, e_top=1.2):
    """The restitution the accidents imply against the struck car's velocity change, beside crash tests.

    Parameters
    ----------
    implied : pandas.DataFrame
        From :func:`lib.gap.external.implied_restitution`.
    tests : pandas.DataFrame
        From :func:`lib.data.load_restitution_tests` (drawn as shaded bands).
    law : tuple of array, optional
        ``(delta_v_kmh, e)`` of the named law (:func:`lib.gap.external.law_curve`).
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
    for _, row in implied.iterrows():
        top = row["e_hi"] if np.isfinite(row["e_hi"]) else e_top
        x = row["delta_v_kmh"]
        ax.plot([row["delta_v_lo_kmh"], row["delta_v_hi_kmh"]], [row["e_lo"]] * 2, color="0.6", lw=0.8)
        ax.plot([x, x], [row["e_lo"], min(top, e_top)], color="tab:blue", lw=1.5)
        if not np.isfinite(row["e_hi"]) or row["e_hi"] > e_top:
            ax.annotate(
                "", (x, e_top), (x, e_top - 0.08), arrowprops={"arrowstyle": "->", "color": "tab:blue"}
            )
        ax.annotate(
            str(int(row["case"])), (x, row["e_lo"]), fontsize=7, xytext=(2, -9), textcoords="offset points"
        )
    if law is not None:
        ax.plot(law[0], law[1], color="tab:red", label="restitution_speed law (its fit)")
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.set_xlim(0, max(35.0, float(implied["delta_v_hi_kmh"].max()) * 1.05))
    ax.set_ylim(0, e_top)
    ax.set_xlabel("struck car's velocity change [km/h]")
    ax.set_ylabel("restitution [-]")
    ax.plot([], [], color="tab:blue", label="accident: range its two distances allow")
    ax.legend(loc="upper right", fontsize="small")
    return ax


def settle_bars(ax, table):
    """Mean posterior of the truth per measurement added, one group per candidate truth.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`lib.gap.settle.settle`.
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
    ax.set_xticks(np.arange(len(truths)), truths, fontsize="small")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("posterior of the truth [-]")
    ax.legend(fontsize="small", ncol=2)
    return ax


def misspecified_rates(ax, summary, target):
    """False alarms and the misfit alarm's rate per nuisance model, with 95 % Wilson intervals.

    Parameters
    ----------
    summary : pandas.DataFrame
        From :func:`lib.gap.misspecified.summarize_misspecified`.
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
    ax.set_xticks(x, summary["misspecify"], rotation=20, fontsize="small")
    ax.set_ylim(0, 1.0)
    ax.set_ylabel("share of runs [-]")
    ax.legend(fontsize="small")
    return ax
