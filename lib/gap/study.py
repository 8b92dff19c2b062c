"""The whole study of one table in one call: the diagnosis, its sampler check and its sensitivity.

Notebook 07 needs all three, and together they take minutes (on Table 1 at the notebook's stored
settings the nested sampler and the sensitivity's refits take most of it). One plain function of
the tables and plain options is what :func:`lib.workbook.cache.cached_call` can key and store, so a
second run with nothing changed reads the result back.
"""

from __future__ import annotations

from lib.gap.diagnosis import diagnose
from lib.gap.inference.samplers import NESTED_LIVE

__all__ = ["checked_diagnosis"]


def checked_diagnosis(accidents, vehicles, nlive=NESTED_LIVE, seed=0, n_jobs=-1, **options):
    """The diagnosis with its one answer's evidence checked by nested sampling, and its sensitivity.

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
        As for :func:`lib.gap.diagnosis.diagnose`.
    nlive : int
        Live points of each hypothesis' sampler (:meth:`lib.gap.result.Diagnosis.sampler_checked`).
    seed : int
        Seed of the null and power tables and of the samplers.
    n_jobs : int
        Local workers (-1: all cores).
    **options
        Further keyword arguments of :func:`lib.gap.diagnosis.diagnose`.

    Returns
    -------
    lib.gap.result.Diagnosis
        With :meth:`~lib.gap.result.Diagnosis.sampler_checked` and
        :attr:`~lib.gap.result.Diagnosis.sensitivity` already computed, so that both are stored with it.
    """
    diag = diagnose(accidents, vehicles, seed=seed, n_jobs=n_jobs, **options)
    diag.sampler_checked(nlive=nlive, seed=seed, n_jobs=n_jobs)
    diag.sensitivity  # noqa: B018 (a cached property: computed now, so that it is pickled with the rest)
    return diag
