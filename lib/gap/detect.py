"""Detection: is there more gap than noise, and which candidate effect could explain it.

The detection's statistic is the log of the menu's summed Bayes factors
against the baseline (:attr:`lib.gap.posterior.ModelPosterior.statistic`),
calibrated by a parametric bootstrap: null tables simulated from the fitted
baseline through the generator's recording process (braking distances
measured with noise too), drawn one after another and stopped as soon as the
answer is settled (Besag & Clifford 1991, Biometrika 78(2) 301-304), so that
a clearly null table costs a few null tables and a clear detection the full
number. The point answer is then a rule on the posterior (:func:`decide`).

Beside it, for the ranking and the "where it lies" probes: maximum-likelihood
fits of every effect nested in the baseline, their likelihood-ratio statistics
and efficient scores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from lib.gap import effects
from lib.gap.design import design_from_table
from lib.gap.fitting import Fit, fit, fit_box, fit_nested, null_magnitude
from lib.gap.likelihood import loglik, loglik_and_grad
from lib.gap.posterior import model_posterior, pick
from lib.gap.synth import design_from_accidents, simulate_table, truth_of
from lib.parallel import run_parallel

ALPHA = 0.05
TEST_TOLERANCE = math.inf
"""The detection's statistic integrates the magnitude on its nodes without refinement
(:func:`lib.gap.evidence.effect_evidence`): about half the cost, within 0.2 nats of the refined
value, and the same function on the data, the null and the power tables, so the test is exact."""
"""Family-wise false-alarm rate of the detection."""
ABSORBED = 1e-6
"""An effect keeping less than this share of its information is absorbed by the shared parameters."""


def _free(box, x, grad=None):
    """Coordinates that may move: not fixed, and not held at a bound by the gradient."""
    free = []
    for j, (lo, hi) in enumerate(box):
        if hi - lo <= 0:
            continue
        span = hi - lo
        if grad is not None and (
            (x[j] - lo <= 1e-6 * span and grad[j] < 0) or (hi - x[j] <= 1e-6 * span and grad[j] > 0)
        ):
            continue
        free.append(j)
    return free


def efficient_scores(design, base, menu=None):
    """Each effect's per-accident score at the fitted baseline, raw and with the shared part removed.

    ``g_i`` is accident i's score for the effect's magnitude at its null; the
    shared parameters' per-accident scores are regressed out of it (least
    squares over accidents), which is what refitting them can absorb. The
    residual ``r`` is the effect's *signature*: ``sum(r)`` its efficient score
    and ``r @ r`` its efficient (outer-product) information.

    Returns
    -------
    dict
        ``{effect: (g, r)}``, each (n,).
    """
    menu = list(effects.MENU) if menu is None else menu
    p = base.params
    x = p.vector()
    cache = np.full(design.n, np.nan)
    _, gb = loglik_and_grad(p, design, cache)
    gb = gb[:, _free(fit_box(design, "none", x), x, gb.sum(axis=0))]
    out = {}
    for eid in menu:
        g = loglik_and_grad(replace(p, effect=eid, magnitude=null_magnitude(eid)), design, cache)[1][:, 5]
        out[eid] = (g, g - gb @ np.linalg.lstsq(gb, g, rcond=None)[0])
    return out


def score_statistics(design, base, menu=None):
    """Rao score statistic of each menu effect at the fitted baseline.

    Returns
    -------
    pandas.DataFrame
        Per effect: ``z``, the efficient score over its standard error (see
        :func:`efficient_scores`), and ``retained_information``, the share of
        the effect's information the shared parameters leave to it (near 0:
        they absorb the effect).
    """
    rows = []
    for eid, (g, r) in efficient_scores(design, base, menu).items():
        eff_info, total_info = r @ r, g @ g
        retained = eff_info / total_info if total_info > 0 else 0.0
        # An effect the shared parameters absorb leaves a residual of round-off: its z is noise.
        absorbed = retained < ABSORBED
        rows.append(
            {
                "effect": eid,
                "z": float("nan") if absorbed else r.sum() / math.sqrt(eff_info),
                "retained_information": retained,
                "absorbed": bool(absorbed),
            }
        )
    return pd.DataFrame(rows)


def fit_menu(design, menu=None, base=None, scores=None):
    """Baseline and every menu effect fitted, each started nested in the baseline.

    An effect whose efficient score at the baseline points out of its range
    (a one-sided effect with ``z <= 0``) is not refitted: it keeps its null
    magnitude and adds nothing (its likelihood-ratio statistic is 0). The
    diagnosis uses this gated statistic on the data and on every null table
    alike, so the bootstrap calibrates exactly what is tested.

    Returns
    -------
    dict
        ``{"none": Fit, effect: Fit, ...}``.
    """
    menu = list(effects.MENU) if menu is None else menu
    base = fit(design) if base is None else base
    scores = score_statistics(design, base, menu) if scores is None else scores
    z = dict(zip(scores["effect"], scores["z"], strict=True))
    fits = {"none": base}
    for eid in menu:
        if effects.get(eid).lower >= null_magnitude(eid) and not z[eid] > 0:  # NaN: absorbed
            start = replace(base.params, effect=eid, magnitude=null_magnitude(eid))
            fits[eid] = Fit(start, base.loglik, True, 0, gated=True)
        else:
            fits[eid] = fit_nested(design, base, eid)
    return fits


def lrt(fits):
    """Likelihood-ratio statistics of each effect against the baseline: ``{effect: 2 (l1 - l0)}``."""
    base = fits["none"].loglik
    return {k: 2.0 * (f.loglik - base) for k, f in fits.items() if k != "none"}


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


def lrt_shares(design, fits, effect):
    """Each accident's share of ``effect``'s likelihood-ratio statistic (they sum to it). (n,)

    Parameters
    ----------
    design : lib.gap.Design
    fits : dict
        From :func:`fit_menu` (``none`` and ``effect`` among them).
    effect : str
    """
    return 2.0 * (loglik(fits[effect].params, design) - loglik(fits["none"].params, design))


def signatures(design, base, menu=None):
    """Cosines between effects' signatures once the shared parameters are refitted.

    The signature of an effect (:func:`efficient_scores`) is the change of every
    accident's log-likelihood per unit magnitude at the fitted baseline, with
    the part the shared parameters can absorb projected out: two effects with
    nearly parallel signatures cannot be told apart on this design.

    Parameters
    ----------
    design : lib.gap.Design
    base : lib.gap.Fit
        The fitted baseline.
    menu : list of str, optional

    Returns
    -------
    pandas.DataFrame
        Effects by effects, cosines in [-1, 1] (NaN for an effect with no signature).
    """
    sig = {eid: r for eid, (_, r) in efficient_scores(design, base, menu).items()}
    names = list(sig)
    mat = np.full((len(names), len(names)), np.nan)
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            na, nb = np.linalg.norm(sig[a]), np.linalg.norm(sig[b])
            if na > 0 and nb > 0:
                mat[i, j] = sig[a] @ sig[b] / (na * nb)
    return pd.DataFrame(mat, index=names, columns=names)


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

    The robust tests see the same table with each accident replaced, with the outlier
    component's prior probability, by an outlier (both distances drawn evenly over its
    range at the recording step): the robust model's own null.
    """
    accidents, vehicles, base_params, seed_seq, outliers = args
    rng = np.random.default_rng(seed_seq)
    truth = truth_of(base_params, effect="none", magnitude=0.0)  # braking distances recorded with noise too
    table, _ = simulate_table(design_from_accidents(accidents), truth, vehicles, rng)
    design = design_from_table(table, vehicles)
    stats, log_bf, _ = table_statistics(design, base_params)
    robust_log_bf = None
    if outliers is not None:
        # The robust tests need only the plain baseline's fit on the contaminated table (their
        # start), not its posterior.
        contaminated = outliers.contaminate(design, rng)
        start = fit(contaminated, start=base_params).params
        robust_stats, robust_log_bf = _robust_statistics(contaminated, start, outliers)
        stats.update(robust_stats)
    return stats, log_bf, robust_log_bf


def bootstrap_null(
    accidents, vehicles, base, observed, n_max, seed, n_jobs=1, stop_early=True, progress=False, outliers=None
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
    outliers : lib.gap.likelihood.Outliers, optional
        Also the robust likelihood's tests.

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
            (accidents, vehicles, base.params, ss, outliers if start + k < ROBUST_TABLES else None)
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


MISFIT_VERDICTS = {
    "fits": "the baseline fits: its misfit is not rejected and no effect is detected",
    "explained": "the baseline does not fit, and the named effect explains it (its own fit is not rejected)",
    "unexplained": "the baseline does not fit, and no menu effect explains it",
    "undecided": "not enough data to tell: an effect is detected, but the baseline's fit is not rejected",
}
"""The four verdicts on misfit and cause."""


def verdict(misfit_rejected, effect, effect_misfit_rejected):
    """Which of :data:`MISFIT_VERDICTS` holds (``effect_misfit_rejected`` None: not measured)."""
    if not misfit_rejected:
        return "fits" if effect == "none" else "undecided"
    if effect == "none" or effect_misfit_rejected in (None, True):
        return "unexplained"
    return "explained"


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

    Tables are simulated from ``fitted`` (a :class:`lib.gap.fitting.Fit` of the baseline or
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


def fit_effect_robust(design, robust_base, effect, outliers):
    """``effect`` fitted with the robust likelihood from the robust baseline; never worse than it."""
    start = replace(robust_base.params, effect=effect, magnitude=null_magnitude(effect))
    f = fit(design, effect, start=start, outliers=outliers)
    return f if f.loglik >= robust_base.loglik else Fit(start, robust_base.loglik, f.converged, f.n_evals)


def decide(posterior, p_value, alpha=ALPHA):
    """The point answer: the most probable effect, when the detection fires and it beats ``none``.

    The rule on the posterior: the test on the summed Bayes factors holds the
    family-wise false-alarm rate at ``alpha`` whatever the prior of ``none``;
    then the effect named is the one the posterior puts first among the menu,
    provided it is also more probable than the baseline under the stated prior.
    """
    if not p_value <= alpha:
        return "none"
    return pick(posterior.probabilities)
