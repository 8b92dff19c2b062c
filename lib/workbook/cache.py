"""Long results kept on disk under a key of everything that made them.

The campaign's runs (notebook 08) and the diagnosis with its sampler check
(:func:`lib.gap.study.checked_diagnosis`, notebook 07) take minutes and are deterministic for a
given seed, so a second report with nothing changed need not run them again. The key is the SHA-256 of

- every ``*.py`` file under ``lib/`` (its path and bytes): an edit anywhere in the library,
  including a module a compiled kernel calls, gives a new key (numba's own cache does not notice
  such an edit, which is why the key does not rely on function code alone);
- the versions of Python and of the numerical packages (:data:`PACKAGES`);
- each table passed in (its columns, dtypes, index and values);
- the function's qualified name and its keyword arguments, except those that cannot change the
  result (the number of workers, the scheduler, progress printing: the runs carry their own seeds).
  With a Dask scheduler the key is the local sources': the workers must run the same checkout.

A stored result is read back with joblib; one that cannot be read is computed again and replaced.
It is written through :func:`lib.csvfiles.write_atomic`, so an interrupted write leaves no
half-written entry. The folder, ``.workbook-cache/`` in the workbook's folder, is not under
``reports/`` (a new report replaces that folder whole) and is not in git; ``make clean`` removes it.
"""

from __future__ import annotations

import hashlib
import inspect
import io
import json
import os
import shutil
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import joblib
import pandas as pd

from lib.csvfiles import ROOT, write_atomic

__all__ = [
    "CACHE_DIR",
    "NOT_IN_KEY",
    "PACKAGES",
    "Cached",
    "cached_call",
    "call_key",
    "keep_campaign",
    "sources_digest",
    "versions",
]

CACHE_DIR = ROOT / os.environ.get("WORKBOOK_CACHE", ".workbook-cache")
"""Where results are kept (ignored by git); ``WORKBOOK_CACHE`` moves it (a relative path from the
workbook's folder, so notebooks, run from ``notebooks/``, and ``make campaign`` share one folder)."""

PACKAGES = ("numpy", "scipy", "pandas", "numba", "joblib", "dynesty")
"""Packages whose versions are in the key: an upgrade can change a result without a change in lib."""

NOT_IN_KEY = frozenset({"n_jobs", "scheduler", "progress"})
"""Keyword arguments left out of the key: they change how a result is computed, not what it is."""

LIB_DIR = ROOT / "lib"


@dataclass(frozen=True)
class Cached:
    """A result, the key it is stored under and whether it was read from the cache."""

    value: object
    key: str
    from_cache: bool

    def words(self):
        """``"from cache (key 1a2b3c4d5e6f)"`` or ``"computed (key 1a2b3c4d5e6f)"``."""
        return f"{'from cache' if self.from_cache else 'computed'} (key {self.key[:12]})"


def sources_digest(lib_dir=LIB_DIR):
    """SHA-256 (hex) of every ``*.py`` file under ``lib_dir``: each one's relative path and bytes."""
    digest = hashlib.sha256()
    lib_dir = Path(lib_dir)
    for path in sorted(lib_dir.rglob("*.py")):
        digest.update(str(path.relative_to(lib_dir)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def _frame_digest(frame):
    # The values' hash treats bool and int, or category and str, alike: the dtypes and names go in too.
    layout = repr((list(frame.columns), [str(t) for t in frame.dtypes], list(frame.index.names)))
    rows = pd.util.hash_pandas_object(frame, index=True).to_numpy()
    return hashlib.sha256(layout.encode() + rows.tobytes()).hexdigest()


def versions():
    """Python's and :data:`PACKAGES`' versions, as the key holds them."""
    return {"python": sys.version, **{name: metadata.version(name) for name in PACKAGES}}


def call_key(function, frames, params, lib_dir=LIB_DIR):
    """The key of ``function(*frames, **params)`` at the library's present sources.

    The call is bound to the function's signature with its defaults applied, so a keyword given
    at its default value and one left out give the same key (``make campaign`` and notebook 08
    call the same runs in different words).

    Parameters
    ----------
    function : callable
        Named in the key by its module and qualified name.
    frames : sequence of pandas.DataFrame
        The tables passed positionally.
    params : dict
        Keyword arguments; those in :data:`NOT_IN_KEY` are left out. Values must be plain
        (numbers, strings, None, lists): anything else is refused rather than keyed by its ``repr``.
    """
    bound = inspect.signature(function).bind(*frames, **params)
    bound.apply_defaults()
    tables = {k: _frame_digest(v) for k, v in bound.arguments.items() if isinstance(v, pd.DataFrame)}
    kept = {k: v for k, v in bound.arguments.items() if k not in NOT_IN_KEY and k not in tables}
    try:
        params_text = json.dumps(kept, sort_keys=True)
    except TypeError as exc:
        raise TypeError(f"cached_call: keyword arguments must be plain values to be keyed ({exc})") from None
    record = {
        "function": f"{function.__module__}.{function.__qualname__}",
        "lib": sources_digest(lib_dir),
        "versions": versions(),
        "frames": tables,
        "params": params_text,
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def cached_call(function, *frames, cache_dir=CACHE_DIR, **params):
    """``function(*frames, **params)``, read from ``cache_dir`` when the same call was stored there.

    ``cache_dir=None`` computes and stores nothing (the key is still given). Returns a
    :class:`Cached`.
    """
    key = call_key(function, frames, params)
    if cache_dir is None:
        return Cached(function(*frames, **params), key, False)
    cache_dir = Path(cache_dir)
    path = cache_dir / f"{key}.joblib"
    if path.exists():
        try:
            return Cached(joblib.load(path), key, True)
        except Exception:  # a damaged entry is recomputed and replaced, never trusted
            pass
    value = function(*frames, **params)
    buffer = io.BytesIO()
    joblib.dump(value, buffer)
    write_atomic(path, buffer.getvalue())
    return Cached(value, key, False)


def keep_campaign(out, build):
    """Copy ``make campaign``'s stored results (``out/campaign``) into a new report's ``build``.

    A new report replaces ``reports/`` whole; the full campaign takes up to half an hour, so its
    results are carried into the new folder rather than lost with the old one. Copied, not moved:
    should the swap fail, the old report still holds them. Returns the copy's path, or None.
    """
    stored = Path(out) / "campaign"
    target = Path(build) / "campaign"
    if not stored.is_dir() or target.exists():
        return None
    shutil.copytree(stored, target, ignore=shutil.ignore_patterns("*.part"))  # a campaign still writing
    return target
