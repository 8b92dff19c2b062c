"""The detection's and the misfit's calibration: null tables simulated from a fitted model.

The detection's statistic is the log of the menu's summed Bayes factors
against the baseline (:attr:`lib.gap.inference.posterior.ModelPosterior.statistic`),
calibrated by a parametric bootstrap: null tables simulated from the fitted
baseline through the generator's recording process (braking distances
measured with noise too), drawn one after another and stopped as soon as the
answer is settled (Besag & Clifford 1991, Biometrika 78(2) 301-304), so that
a clearly null table costs a few null tables and a clear detection the full
number. The misfit's statistic (minus the maximised log-likelihood) is
calibrated on the same tables (:class:`NullBank`), and a fitted effect's own
misfit on tables simulated from its fit (:func:`model_misfit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lib.gap.inference.fitting import fit
from lib.gap.inference.posterior import model_posterior
from lib.gap.model.design import design_from_table
from lib.gap.model.synth import design_from_accidents, simulate_table, truth_of
from lib.parallel import run_parallel

__all__ = [
    "ALPHA",
    "ROBUST_TABLES",
    "TEST_TOLERANCE",
    "NullBank",
    "Track",
    "bootstrap_null",
    "critical_value",
    "model_misfit",
    "null_table_statistics",
    "stop_count",
    "table_statistics",
]

ALPHA = 0.05
"""Family-wise false-alarm rate of the detection."""
TEST_TOLERANCE = math.inf
"""The detection's statistic integrates the magnitude on its nodes without refinement
(:func:`lib.gap.inference.evidence.effect_evidence`): about half the cost, within 0.2 nats of the refined
value, and the same function on the data, the null and the power tables, so the test is exact."""


def critical_value(null_statistics, alpha=ALPHA):
    """The statistic the data must exceed for the Monte Carlo test to reject at ``alpha``.

    Parameters
    ----------
    null_statistics : array
        The statistic on each null table.
    alpha : float
        The test's level.

    Returns
    -------
    float
        inf when there are too few null tables to reject at ``alpha``.
    """
    ordered = np.sort(np.asarray(null_statistics, dtype=float))[::-1]
    allowed = int(math.floor(alpha * (ordered.size + 1))) - 1  # null statistics allowed at or above
    return float(ordered[allowed]) if 0 <= allowed < ordered.size else float("inf")


@dataclass(frozen=True)
class Track:
    """One test on the null tables: the data's statistic and the null tables' (larger is more extreme)."""

    observed: float
    values: np.ndarray
    n_max: int

    @property
    def complete(self):
        return self.values.size == self.n_max

    @property
    def exceed(self):
        """Null statistics at or above the data's."""
        return int(np.sum(self.values >= self.observed))

    def p_value(self):
        """Monte Carlo p-value; Besag & Clifford's ``h / k`` when the draw stopped early."""
        if self.complete:
            return float((1.0 + self.exceed) / (self.n_max + 1.0))
        return float(self.exceed / self.values.size)

    def critical(self, alpha=ALPHA):
        """The statistic a table must exceed to be detected (needs the complete bank)."""
        return critical_value(self.values, alpha) if self.complete else float("nan")


ROBUST_TABLES = 19
"""The robust likelihood's tests are drawn on the first 19 null tables only (a Monte Carlo test at 5 %)."""


@dataclass(frozen=True)
class NullBank:
    """The diagnosis' tests on null tables simulated from the fitted baseline.

    Attributes
    ----------
    tracks : dict
        ``{"detection": Track, "misfit": Track}``, and with the robust likelihood also
        ``"robust_detection"`` and ``"robust_misfit"``. The detection's statistic is the
        log of the menu's summed Bayes factors; the misfit's is minus the baseline's
        maximised log-likelihood (a parametric-bootstrap goodness-of-fit test).
    log_bf : list of dict
        Each null table's log Bayes factors against the baseline (decisions and power).
    robust_log_bf : list of dict or None
    n_max : int
        The null tables the tests allow; fewer were drawn when every answer settled early.
    """

    tracks: dict
    log_bf: list
    robust_log_bf: list | None
    n_max: int

    @property
    def statistics(self):
        """The detection's statistic on each null table drawn. [nats]"""
        return self.tracks["detection"].values

    @property
    def observed(self):
        return self.tracks["detection"].observed

    @property
    def complete(self):
        return self.tracks["detection"].complete

    @property
    def exceed(self):
        return self.tracks["detection"].exceed

    def p_value(self, track="detection"):
        return self.tracks[track].p_value()

    def critical(self, alpha=ALPHA, track="detection"):
        return self.tracks[track].critical(alpha)


def stop_count(n_max, alpha=ALPHA):
    """Null statistics at or above the data's that settle 'not rejected' (``floor(alpha (n + 1))``)."""
    return int(math.floor(alpha * (n_max + 1) + 1e-9))


def table_statistics(design, start, outliers=None):
    """The tests' statistics on one table: ``{track: value}``, and the log Bayes factors.

    Returns
    -------
    stats : dict
        ``detection`` (log summed Bayes factor) and ``misfit`` (minus the maximised
        log-likelihood of the baseline), and the ``robust_`` ones when ``outliers`` is given.
    log_bf, robust_log_bf : dict, dict or None
    """
    base = fit(design, start=start)
    post = model_posterior(design, base.params, tolerance=TEST_TOLERANCE)
    stats = {"detection": post.statistic, "misfit": -base.loglik}
    robust_log_bf = None
    if outliers is not None:
        robust_stats, robust_log_bf = _robust_statistics(design, base.params, outliers)
        stats.update(robust_stats)
    return stats, post.log_bf, robust_log_bf


def _robust_statistics(design, start, outliers):
    """The robust tests' statistics (``robust_detection``, ``robust_misfit``) and log Bayes factors.

    ``start`` is the plain baseline's fit on ``design``, where the robust fit starts.
    """
    robust = fit(design, start=start, outliers=outliers)
    robust_post = model_posterior(design, robust.params, outliers=outliers, tolerance=TEST_TOLERANCE)
    return {"robust_detection": robust_post.statistic, "robust_misfit": -robust.loglik}, robust_post.log_bf


def null_table_statistics(args):
    """The tests' statistics on one null table (a picklable task).

    The robust tests see a table simulated from the robust baseline's fit with each accident
    replaced, with the outlier component's prior probability, by an outlier (both distances drawn
    evenly over its range at the recording step): the robust model's own null.
    """
    accidents, vehicles, base_params, seed_seq, outliers, robust_params = args
    rng = np.random.default_rng(seed_seq)
    truth = truth_of(base_params, effect="none", magnitude=0.0)  # braking distances recorded with noise too
    table, _ = simulate_table(design_from_accidents(accidents), truth, vehicles, rng)
    design = design_from_table(table, vehicles)
    stats, log_bf, _ = table_statistics(design, base_params)
    robust_log_bf = None
    if outliers is not None:
        # The robust tests' own null: a table simulated from the robust baseline's fit (not the
        # plain one's: their spread and restitution differ), then contaminated at the outlier
        # component's rate. The plain baseline's fit on it is only the robust fit's start.
        source = base_params if robust_params is None else robust_params
        robust_truth = truth_of(source, effect="none", magnitude=0.0)
        robust_table, _ = simulate_table(design_from_accidents(accidents), robust_truth, vehicles, rng)
        contaminated = outliers.contaminate(design_from_table(robust_table, vehicles), rng)
        start = fit(contaminated, start=source).params
        robust_stats, robust_log_bf = _robust_statistics(contaminated, start, outliers)
        stats.update(robust_stats)
    return stats, log_bf, robust_log_bf


def bootstrap_null(
    accidents,
    vehicles,
    base,
    observed,
    n_max,
    seed,
    n_jobs=1,
    stop_early=True,
    progress=False,
    outliers=None,
    robust_base=None,
):
    """The :class:`NullBank` of a table: null tables drawn until its tests are settled.

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
        The table (its design is kept: surfaces, cars, reported speeds, braking distances).
    base : Fit
        The fitted baseline the null tables are drawn from.
    observed : dict
        The data's statistics, ``{track: value}`` (:func:`table_statistics`).
    n_max : int
        Null tables allowed (a p-value is at least ``1 / (n_max + 1)``).
    seed : int
    n_jobs : int
        Local workers; the tables are drawn in chunks and the result is the same
        whatever their number (each table has its own seed, the stop is decided in order).
    stop_early : bool
        Stop once every test has ``stop_count`` null statistics at or above the data's
        (every answer is then "not rejected" whatever follows); False draws all (the
        power of the design needs the complete bank).
    outliers : lib.gap.model.likelihood.Outliers, optional
        Also the robust likelihood's tests.
    robust_base : Fit, optional
        The robust likelihood's fitted baseline: the robust tests' null tables are drawn from it
        (default: from ``base``).

    Returns
    -------
    NullBank
    """
    seeds = np.random.SeedSequence(seed).spawn(n_max)
    chunk = max(4, 2 * (n_jobs if n_jobs > 0 else 2))
    values = {k: [] for k in observed}
    bfs, robust_bfs = [], []
    bar = "null tables" if progress else None

    track_max = {k: min(n_max, ROBUST_TABLES) if k.startswith("robust_") else n_max for k in values}
    track_stop = {k: max(stop_count(track_max[k]), 1) for k in values}

    def bank():
        tracks = {k: Track(float(observed[k]), np.array(v), track_max[k]) for k, v in values.items()}
        return NullBank(tracks, bfs, robust_bfs if outliers is not None else None, n_max)

    for start in range(0, n_max, chunk):
        items = [
            (
                accidents,
                vehicles,
                base.params,
                ss,
                outliers if start + k < ROBUST_TABLES else None,
                None if robust_base is None else robust_base.params,
            )
            for k, ss in enumerate(seeds[start : start + chunk])
        ]
        for stats, log_bf, robust_log_bf in run_parallel(
            null_table_statistics, items, n_jobs=n_jobs, progress=bar
        ):
            for k in values:
                if k in stats:
                    values[k].append(stats[k])
            bfs.append(log_bf)
            if robust_log_bf is not None:
                robust_bfs.append(robust_log_bf)
            settled = all(
                len(values[k]) >= track_max[k] or sum(v >= observed[k] for v in values[k]) >= track_stop[k]
                for k in values
            )
            if stop_early and settled:
                return bank()
    return bank()


def _effect_null_loglik(args):
    accidents, vehicles, params, seed_seq, outliers = args
    rng = np.random.default_rng(seed_seq)
    truth = truth_of(params)
    table, _ = simulate_table(design_from_accidents(accidents), truth, vehicles, rng)
    d = design_from_table(table, vehicles)
    if outliers is not None:
        d = outliers.contaminate(d, rng)
    return -fit(d, params.effect, start=params, outliers=outliers).loglik


def model_misfit(accidents, vehicles, fitted, n_max, seed, n_jobs=1, outliers=None):
    """Goodness of fit of one fitted model by parametric bootstrap: the p-value of its misfit.

    Tables are simulated from ``fitted`` (a :class:`lib.gap.inference.fitting.Fit` of the baseline or
    of an effect, at its maximum-likelihood parameters) and refitted (with ``outliers``, the
    robust likelihood, when ``fitted`` was); the statistic is minus the maximised
    log-likelihood. All ``n_max`` tables are drawn.

    Returns
    -------
    Track
    """
    seeds = np.random.SeedSequence([seed, 7]).spawn(n_max)
    items = [(accidents, vehicles, fitted.params, ss, outliers) for ss in seeds]
    values = np.array(run_parallel(_effect_null_loglik, items, n_jobs=n_jobs))
    return Track(-float(fitted.loglik), values, n_max)
