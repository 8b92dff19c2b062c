"""Proper scores of the campaign's posterior against the prior's, and the yardstick at equal false alarms.

A calibration error alone can be met by ignoring the data: the prior itself,
returned whatever the table, is calibrated over a campaign drawn from it. A
proper score cannot be met that way. Per run in the menu, with ``p`` the
posterior over ``none`` and the menu and ``y`` the withheld truth:

- the log score ``-log p[y]`` [nats];
- the Brier score ``sum_k (p[k] - [k == y])**2`` [-].

The skill of the posterior is ``1 - mean(score) / mean(prior's score)`` on the
same runs (1: certain and right every time; 0: no better than the prior;
negative: worse), with a paired bootstrap interval over the runs.

The semi-oracle (:mod:`lib.gap.validation.semi_oracle`) has its own threshold,
set on other null tables; comparing right answers at different false-alarm
rates flatters whichever alarms more. :func:`equal_alarm_yardstick` resets the
semi-oracle's threshold on the campaign's own null tables so that it alarms on
exactly as many of them as the workbook did, then compares the two on the
effect runs.
"""

from __future__ import annotations

import math

import numpy as np

from lib.gap.inference.posterior import prior_shares
from lib.gap.model import effects
from lib.gap.validation.campaign import MODELS
from lib.stats import paired_ratio

__all__ = [
    "SKILL_BOOT",
    "equal_alarm_threshold",
    "equal_alarm_yardstick",
    "skill",
    "skill_sentence",
    "yardstick_sentence",
]

SKILL_BOOT = 2000
"""Bootstrap resamples of the runs behind each skill's interval."""

LEVEL = 0.95
"""Level of the skills' and the yardstick's intervals."""


def _scores(results, prior_none):
    """Per run in the menu: truth, log and Brier scores of the posterior and of the prior."""
    runs = results[results["in_menu"].astype(bool)]
    truth = runs["true_effect"].to_numpy()
    at_truth = (np.arange(truth.size), np.array([MODELS.index(t) for t in truth], dtype=int))
    onehot = np.zeros((truth.size, len(MODELS)))
    onehot[at_truth] = 1.0
    post = np.stack([runs[f"posterior_{k}"].to_numpy(float) for k in MODELS], axis=1)
    if all(f"log_posterior_{k}" in runs for k in MODELS):
        # From the log evidences: a truth given 1e-400 scores 920 nats, not infinity.
        log_post = np.stack([runs[f"log_posterior_{k}"].to_numpy(float) for k in MODELS], axis=1)
    else:
        with np.errstate(divide="ignore"):
            log_post = np.log(post)
    shares = prior_shares(effects.MENU, prior_none)
    prior = np.array([shares[k] for k in MODELS])
    return {
        "truth": truth,
        "log": -log_post[at_truth],
        "log_prior": -np.log(prior)[at_truth[1]],
        "brier": ((post - onehot) ** 2).sum(axis=1),
        "brier_prior": ((prior[None, :] - onehot) ** 2).sum(axis=1),
    }


def _skill(score, reference, rng, n_boot):
    """``1 - mean(score)/mean(reference)`` with a paired percentile bootstrap interval."""
    n = score.size
    if n == 0:
        return {"value": math.nan, "low": math.nan, "high": math.nan, "runs": 0}
    value = 1.0 - score.mean() / reference.mean()
    idx = rng.integers(0, n, (n_boot, n))
    boot = 1.0 - score[idx].mean(axis=1) / reference[idx].mean(axis=1)
    tail = 0.5 * (1.0 - LEVEL)
    low, high = np.quantile(boot, [tail, 1.0 - tail])
    return {"value": float(value), "low": float(low), "high": float(high), "runs": int(n)}


def skill(results, prior_none=None, n_boot=SKILL_BOOT, seed=0):
    """Log and Brier skill of the campaign's posterior against the prior's, overall and per truth.

    Parameters
    ----------
    results : pandas.DataFrame
        From :func:`lib.gap.validation.campaign.run_campaign`.
    prior_none : float, optional
        The prior of ``none`` the diagnosis was told (default ``results.attrs["prior_none"]``).
    n_boot : int
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    dict
        ``{"log_skill": ..., "brier_skill": ...}``, each ``{"overall", "low", "high", "runs",
        "score", "prior_score", "per_truth": {model: {"value", "low", "high", "runs"}}}``;
        ``score`` and ``prior_score`` are the mean scores ([nats] for the log score).
    """
    if prior_none is None:
        prior_none = results.attrs["prior_none"]
    s = _scores(results, prior_none)
    out = {}
    for j, (name, key) in enumerate((("log_skill", "log"), ("brier_skill", "brier"))):
        rng = np.random.default_rng([seed, j])
        total = _skill(s[key], s[f"{key}_prior"], rng, n_boot)
        per_truth = {}
        for model in MODELS:
            sel = s["truth"] == model
            per_truth[model] = _skill(s[key][sel], s[f"{key}_prior"][sel], rng, n_boot)
        out[name] = {
            "overall": total["value"],
            "low": total["low"],
            "high": total["high"],
            "runs": total["runs"],
            "score": float(s[key].mean()) if s[key].size else math.nan,
            "prior_score": float(s[f"{key}_prior"].mean()) if s[key].size else math.nan,
            "per_truth": per_truth,
        }
    return out


def equal_alarm_threshold(alarm_statistics, n_alarms):
    """The threshold above which exactly ``n_alarms`` of ``alarm_statistics`` lie (ties aside).

    An alarm is ``statistic > threshold``; ``-inf`` entries never alarm. [nats]
    """
    s = np.sort(np.asarray(alarm_statistics, float))[::-1]
    if n_alarms <= 0:
        return float(s[0]) if s.size else math.inf
    if n_alarms >= s.size:
        return -math.inf
    return float(s[n_alarms])


def equal_alarm_yardstick(results, seed=0):
    """The workbook's right answers over the semi-oracle's, at the workbook's own false-alarm rate.

    The semi-oracle's threshold is reset on the campaign's null runs at the assumed noise (the
    tables ``false_alarm_rate_null`` is measured on) so that it names an effect on as many of them
    as the workbook did; on every effect run it then names ``oracle_pick`` when its statistic
    exceeds that threshold.

    Returns
    -------
    dict
        ``ratio``, ``low``, ``high`` (paired bootstrap, 95 %) and ``runs`` over every menu-effect
        run, ``false_alarm_rate`` (the workbook's), ``oracle_false_alarm_rate`` (the semi-oracle's
        at the reset threshold: the same but for ties), ``null_runs``,
        ``threshold`` [nats] and ``per_effect`` (``{effect: paired ratio}`` with the counts ``right``
        and ``oracle_right``); NaNs when the runs carry no ``oracle_pick``.
    """
    null = results[(results["true_effect"] == "none") & (results["noise_scale"] == 1.0)]
    if "oracle_pick" not in results or len(null) == 0:
        nan = math.nan
        return {"ratio": nan, "low": nan, "high": nan, "runs": 0, "false_alarm_rate": nan, "per_effect": {}}
    alarms = int((null["diagnosed"] != "none").sum())
    null_score = np.where(null["oracle_pick"] != "none", null["oracle_statistic"], -np.inf)
    threshold = equal_alarm_threshold(null_score, alarms)
    eff = results[results["true_effect"].isin(list(effects.MENU))]
    oracle_named = np.where(eff["oracle_statistic"] > threshold, eff["oracle_pick"], "none")
    ours = (eff["diagnosed"] == eff["true_effect"]).to_numpy()
    theirs = oracle_named == eff["true_effect"].to_numpy()
    total = paired_ratio(ours, theirs, seed=seed, level=LEVEL)
    per_effect = {}
    for k, eid in enumerate(effects.MENU):
        sel = (eff["true_effect"] == eid).to_numpy()
        per_effect[eid] = {
            **paired_ratio(ours[sel], theirs[sel], seed=seed + 1 + k, level=LEVEL),
            "right": int(ours[sel].sum()),
            "oracle_right": int(theirs[sel].sum()),
        }
    return {
        "ratio": total["ratio"],
        "low": total["low"],
        "high": total["high"],
        "runs": total["runs"],
        "false_alarm_rate": alarms / len(null),
        "oracle_false_alarm_rate": float(np.mean(null_score > threshold)),
        "null_runs": int(len(null)),
        "threshold": threshold,
        "per_effect": per_effect,
    }


def _ratio(row):
    """A paired ratio with its interval, or ``n/a`` where the semi-oracle was never right."""
    if not np.isfinite(row["ratio"]):
        return "n/a: the semi-oracle never right"
    return f"{row['ratio']:.2f}" + (
        f" [{row['low']:.2f}, {row['high']:.2f}]" if np.isfinite(row["low"]) else ""
    )


def _interval(score):
    return f"{score['overall']:+.2f} [{score['low']:+.2f}, {score['high']:+.2f}]"


def skill_sentence(summary, judged=lambda key, value: ""):
    """The skills in words, from :func:`lib.gap.validation.scoring.summarize`'s result.

    ``judged(key, value)``: the words judging ``value`` against its target (scoring's ``_judged``).
    """
    log, brier = summary["log_skill"], summary["brier_skill"]
    m = summary["metrics"]
    per = [
        f"{truth} {row['value']:+.2f} ({row['runs']} runs)"
        for truth, row in log["per_truth"].items()
        if row["runs"]
    ]
    return (
        f"**Against the prior:** log skill {_interval(log)}{judged('log_skill', log['overall'])} and Brier "
        f"skill {_interval(brier)}{judged('brier_skill', brier['overall'])} over {log['runs']} runs in the "
        f"menu (mean log score {log['score']:.2f} nats, the prior's {log['prior_score']:.2f}); log skill per "
        f"truth: {'; '.join(per)}. The prior returned whatever the table has skill 0 and a calibration error "
        f"of {m['expected_calibration_error_prior']:.3f} on the same runs."
    )


def yardstick_sentence(yardstick, judged=lambda key, value: ""):
    """The equal-false-alarm yardstick in words (:func:`equal_alarm_yardstick`'s result)."""
    if not yardstick["runs"]:
        return "**At equal false alarms:** no run carries the semi-oracle's pick; not measured."
    parts = []
    for eid, row in yardstick["per_effect"].items():
        if not row["runs"]:
            continue
        parts.append(
            f"{eid} {row['right']} vs {row['oracle_right']} of {row['runs']} (ratio {_ratio(row)}"
            f"{judged(f'equal_alarm_ratio_{eid}', row['ratio'])})"
        )
    return (
        f"**At equal false alarms:** with its threshold reset so that it names an effect on "
        f"{yardstick['false_alarm_rate']:.1%} of the {yardstick['null_runs']} null tables at the assumed "
        f"noise, as the workbook did (it then did on {yardstick['oracle_false_alarm_rate']:.1%}), the "
        f"workbook's right answers over the semi-oracle's: {_ratio(yardstick)} over {yardstick['runs']} "
        f"effect runs; per effect {'; '.join(parts)}."
    )
