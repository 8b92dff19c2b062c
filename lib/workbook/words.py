"""The report's plain words: effects by their display names, and the glossary of its terms.

An effect's identifier (``struck_rolling``) stays in JSON, on the command line and in code; pages
and figures name it in words (:func:`lib.gap.model.effects.display_name`: "struck car rolls
free"). :func:`plain` rewrites the identifiers in a text meant for a reader.

>>> plain("named: restitution_speed (posterior 1.00); none of struck_rolling")
'named: restitution falls with speed (posterior 1.00); none of struck car rolls free'
>>> effect_words("none")
'no effect (the baseline)'
>>> case_list([5, 11, 12])
'cases 5, 11 and 12'
"""

from __future__ import annotations

import functools
import re

import numpy as np

__all__ = [
    "GLOSSARY",
    "case_list",
    "effect_id_pattern",
    "effect_words",
    "join_words",
    "plain",
    "plus_minus",
    "tally",
    "value_range",
]


def _effects():
    # Imported on first use: lib.gap is heavy, and a page of notebook 01 needs none of it.
    from lib.gap.model import effects

    return effects


@functools.cache
def effect_id_pattern():
    """An effect's or a probe's identifier as a whole word (``none`` aside: it is also a word).

    Returns
    -------
    re.Pattern
    """
    ids = sorted(_effects().ALL, key=len, reverse=True)
    return re.compile(r"\b(?:" + "|".join(ids) + r")\b")


def effect_words(effect_id):
    """An effect in plain words (``none``: the baseline); an unknown label is returned as it is.

    Parameters
    ----------
    effect_id : str

    Returns
    -------
    str
    """
    try:
        return _effects().display_name(effect_id)
    except ValueError:
        return str(effect_id)


def plain(text):
    """``text`` with every effect identifier replaced by the effect's display name.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    text = str(text)
    if "_" not in text:  # no identifier: spare the import
        return text
    return effect_id_pattern().sub(lambda m: _effects().display_name(m.group(0)), text)


def join_words(items):
    """``a, b and c``.

    Parameters
    ----------
    items : iterable

    Returns
    -------
    str
    """
    items = [str(i) for i in items]
    return "".join(items) if len(items) <= 1 else ", ".join(items[:-1]) + " and " + items[-1]


def case_list(cases):
    """``case 7``, ``cases 2 and 7``, ``no case``: every case given, in the order given.

    Parameters
    ----------
    cases : iterable of int

    Returns
    -------
    str
    """
    cases = [int(c) for c in cases]
    if not cases:
        return "no case"
    return ("case " if len(cases) == 1 else "cases ") + join_words(cases)


def tally(series):
    """``14 sedans and 4 wagons``: a column's values counted, most frequent first, then by name.

    Parameters
    ----------
    series : pandas.Series

    Returns
    -------
    str
    """
    counts = series.value_counts()
    order = sorted(counts.index, key=lambda k: (-counts[k], str(k)))
    return join_words(f"{int(counts[k])} {k}{'s' if counts[k] != 1 else ''}" for k in order)


def value_range(values, fmt=".3f"):
    """``0.086–0.274``: the smallest and the largest value.

    Parameters
    ----------
    values : array-like
    fmt : str

    Returns
    -------
    str
    """
    values = np.asarray(values, dtype=float)
    return f"{values.min():{fmt}}–{values.max():{fmt}}"


def plus_minus(change):
    """``±10 %`` for a relative change of 0.1.

    Parameters
    ----------
    change : float

    Returns
    -------
    str
    """
    return f"±{change:.0%}".replace("%", " %")


GLOSSARY = {
    "baseline": (
        "the reconstruction with its physical parameters shared by all the accidents (a friction "
        "distribution per road surface, one restitution) and held to published ranges, with no "
        "unmodelled effect added: what the diagnosis starts from."
    ),
    "effect": (
        "one physical mechanism the baseline leaves out, with a magnitude, such as a struck car "
        "whose brakes were released after the impact; the diagnosis weighs a short list of them "
        "(its menu) against the baseline."
    ),
    "gap": (
        "how far the reconstruction's rest positions land from the recorded ones, each accident "
        "predicted by a fit to the others (out of sample)."
    ),
    "noise floor": (
        "the gap the model itself expects from measurement noise and the scatter between "
        "accidents alone: a model that were right would leave about this much."
    ),
    "misfit": (
        "the baseline fails its own goodness-of-fit test: the data are less likely under it than "
        "tables simulated from it. It says the model is wrong somewhere, not where."
    ),
    "posterior probability": (
        "how probable each explanation (the baseline or one effect) is after the data, under the "
        "stated priors."
    ),
    "credible set": (
        "the fewest explanations whose posterior probabilities together reach the stated level: "
        "those the data cannot rule out."
    ),
    "yardstick": (
        "a version of the diagnosis (the semi-oracle) told two things the real one must estimate, "
        "each table's friction spread and distance noise: the best this design of accidents allows, "
        "against which the diagnosis is measured."
    ),
    "sensitivity check": (
        "the same question asked again under a changed assumption (an allowance for outlying "
        "accidents, one accident left out, another model of the errors), to see whether the primary "
        "answer depends on it; it is not a second answer."
    ),
    "error model": (
        "what the analysis assumes about how the data were recorded: each speed known only to the "
        "step it was reported in, distances with measurement noise and rounding, and, in the "
        "sensitivity check with outliers, a small chance that an accident is unlike the others."
    ),
    "TM and TARM": (
        "the paper's two methods: the Traditional Method (closed-form momentum and skid equations) and "
        "the Traffic Accident Reconstruction Method (an impact model, a tire model and a driving "
        "simulation fitted to the rest positions)."
    ),
}
"""The terms of the report in plain words (the index shows them)."""
