"""The workbook's files: CSV tables read cell by cell with one-line errors, and safe writes.

Every table (``accidents.csv``, ``vehicles.csv``, ``restitution_tests.csv``) is read as
text and each cell checked by its :class:`Column` rule before anything is converted, so
that bad input gives one line naming the file, the row (with its key, e.g. the case) and
the column (:class:`DataError`; the command line prints it and exits with status 2).
Row numbers are line numbers in the file: the header is row 1.

What a spreadsheet adds and a reader obviously means is read, and said: a UTF-8
byte-order mark is dropped; a file separated by ``;`` (or tabs) instead of ``,`` is read
as such; blank lines are skipped and spaces around a value are removed. Every such
normalisation but the byte-order mark (which changes no value) is named in a
:class:`DataWarning` (file, row, column) and listed in ``frame.attrs['normalised']``. A
decimal comma is refused, naming the column it likely split: ``1,250`` could be a
thousands separator as well.

A relative path that does not exist relative to the working folder is read relative to
the workbook's folder (the repository root), so that ``data/accidents.csv`` means the
same file from the notebooks' folder too. Files are written through a temporary file
beside them (never half a file) and never over an existing one unless asked.

The schemas themselves (which columns, which rules) are in :mod:`lib.data`.
"""

from __future__ import annotations

import csv
import math
import os
import re
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "DECIMAL_COMMA",
    "OTHER_SEPARATORS",
    "ROOT",
    "Column",
    "DataError",
    "DataWarning",
    "RawTable",
    "default_mode",
    "jsonable",
    "normalised",
    "parse_table",
    "place",
    "read_rows",
    "refuse_overwrite",
    "resolve_path",
    "write_atomic",
]

ROOT = Path(__file__).resolve().parent.parent
"""The workbook's folder (the repository root)."""

# Separators a spreadsheet may use instead of ",": read when the header shows them unambiguously.
OTHER_SEPARATORS = {";": "';'", "\t": "tabs"}
DECIMAL_COMMA = re.compile(r"[-+]?\d+,\d+")


class DataError(ValueError):
    """Bad input: the message is one line naming file, row (case) and column."""


class DataWarning(UserWarning):
    """Input read after a normalisation; the message is one line naming what changed and where.

    ``warnings.simplefilter("error", DataWarning)`` makes every normalisation a refusal.
    """


def resolve_path(path):
    """``path`` as given, or relative to the workbook's folder when relative and absent as given.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Path
        The path as given if it exists or is absolute, else ``ROOT / path`` if that exists,
        else the path as given (the loader then names both folders it looked in).
    """
    path = Path(path)
    if path.is_absolute() or path.exists():
        return path
    rooted = ROOT / path
    return rooted if rooted.exists() else path


def refuse_overwrite(paths, force=False):
    """Raise :class:`DataError` if any of ``paths`` exists, unless ``force``.

    Called before a long computation, so that a run is never lost at its end.
    """
    if force:
        return
    for path in map(Path, paths):
        if path.exists():
            raise DataError(f"{path}: exists; not overwritten (use --force)")


def default_mode(directory=False):
    """The mode a new file (or folder) gets under the process's umask: 644 (755) under umask 022."""
    umask = os.umask(0)  # reading the umask means setting it; it is set back at once
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def write_atomic(path, text):
    """Write ``text`` (str, or bytes) to ``path`` through a temporary file beside it: never half a file.

    The file gets the mode of any new file (``mkstemp`` would leave it 600). A write that fails
    (a full disk) leaves ``path`` as it was and removes the temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb" if isinstance(text, bytes) else "w") as handle:
            handle.write(text)
        os.chmod(tmp, default_mode())
        os.replace(tmp, path)
    except BaseException:
        os.remove(tmp)
        raise


def jsonable(value):
    """Plain JSON types: numpy scalars and arrays as Python values, non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return jsonable(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


@dataclass(frozen=True)
class Column:
    """One column of a table and the rule its cells must obey."""

    name: str
    kind: str  # "int", "float" or "choice"
    unit: str = ""
    minimum: float | None = None
    strict: bool = False  # minimum excluded (> rather than >=)
    choices: tuple[str, ...] = ()
    description: str = ""


def place(path, line, case, column):
    """``"FILE: row N (case C), column 'X'"``: the place a one-line message names."""
    place = f"{path}: row {line}"
    if case is not None:
        place += f" (case {case})"
    if column is not None:
        place += f", column '{column}'"
    return place


def _parse_cell(raw, col, path, line, case):
    """Convert one text cell by its column rule, or raise a one-line DataError."""
    where = place(path, line, case, col.name)
    text = raw.strip()
    if text == "":
        raise DataError(f"{where}: value is missing")
    if col.kind == "choice":
        if text not in col.choices:
            allowed = ", ".join(col.choices)
            raise DataError(f"{where}: unknown value {text!r} (allowed: {allowed})")
        return text
    if col.kind == "int":
        try:
            value = int(text)
        except ValueError:
            raise DataError(f"{where}: {text!r} is not a whole number") from None
    else:
        try:
            value = float(text)
        except ValueError:
            hint = " (a decimal comma? use a point)" if DECIMAL_COMMA.fullmatch(text) else ""
            raise DataError(f"{where}: {text!r} is not a number{hint}") from None
        if not math.isfinite(value):
            raise DataError(f"{where}: {text!r} is not a finite number")
    if col.minimum is not None:
        if col.strict and not value > col.minimum:
            raise DataError(f"{where}: {text} must be greater than {col.minimum:g} {col.unit}".rstrip())
        if not col.strict and value < col.minimum:
            raise DataError(
                f"{where}: {text} must not be negative"
                if col.minimum == 0
                else f"{where}: {text} is below {col.minimum:g}"
            )
    return value


def _decode(path):
    """The file's text (UTF-8, a byte-order mark dropped), or a one-line DataError."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        where = (
            "" if path.is_absolute() else f" (looked for in {Path.cwd()} and in the workbook folder {ROOT})"
        )
        raise DataError(f"{path}: file not found{where}") from None
    except OSError as exc:
        raise DataError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise DataError(f"{path}: is UTF-16 text; save it as CSV UTF-8")
    try:
        text = raw.decode("utf-8-sig")  # a spreadsheet's "CSV UTF-8" starts with a byte-order mark
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DataError(f"{path}: row {line}: not UTF-8 text; save it as CSV UTF-8") from None
    if "\x00" in text:
        raise DataError(f"{path}: is not a text CSV file (NUL byte)")
    return text


def _rows_list(lines):
    """``"rows 3, 7"`` or ``"row 3"``."""
    return ("rows " if len(lines) > 1 else "row ") + ", ".join(str(n) for n in lines)


@dataclass
class RawTable:
    """A CSV file as text rows, before any cell is converted."""

    path: Path
    header: list
    header_line: int
    rows: list  # (line, cells)
    notes: list  # normalisations so far, one line each
    spaced: list  # (line, case, column, raw cell) of cells with spaces around them


def read_rows(path):
    """Header and rows of a CSV file as text, with their line numbers, and what was normalised."""
    path = resolve_path(path)
    text = _decode(path)
    lines = text.splitlines()
    notes = []
    first = next((line for line in lines if line.strip()), "")
    separator = ","
    if "," not in first:
        for other, name in OTHER_SEPARATORS.items():
            if other in first:
                separator = other
                notes.append(f"{path}: read as separated by {name} (the schema's separator is ',')")
                break
    try:
        records = list(csv.reader(lines, delimiter=separator))
    except csv.Error as exc:
        raise DataError(f"{path}: not a valid CSV file ({exc})") from None
    numbered = [(i + 1, row) for i, row in enumerate(records)]
    # Blank lines hold no data; skipping them loses nothing, but it is said.
    blank = [line for line, row in numbered if not any(cell.strip() for cell in row)]
    numbered = [(line, row) for line, row in numbered if any(cell.strip() for cell in row)]
    if not numbered:
        raise DataError(f"{path}: empty file (no header, no rows)")
    if blank:
        notes.append(f"{path}: {_rows_list(blank)}: blank line{'s' if len(blank) > 1 else ''} skipped")
    (header_line, raw_header), rows = numbered[0], numbered[1:]
    header = [h.strip() for h in raw_header]
    seen = set()
    for name in header:
        if name == "":
            raise DataError(f"{path}: row {header_line}: a column has no name")
        if name in seen:
            raise DataError(f"{path}: row {header_line}, column '{name}': column appears twice")
        seen.add(name)
    spaced = [(header_line, None, h.strip(), h) for h in raw_header if h != h.strip()]
    return RawTable(path, header, header_line, rows, notes, spaced)


def _spaces_note(path, spaced):
    """One line for every value whose surrounding spaces were removed (the first one named)."""
    line, case, column, raw = spaced[0]
    more = f" (and in {len(spaced) - 1} more cell{'s' if len(spaced) > 2 else ''})" if len(spaced) > 1 else ""
    return f"{place(path, line, case, column)}: spaces around {raw!r} removed{more}"


def _decimal_comma_hint(row, header, known, optional_names):
    """Which column(s) an unquoted decimal comma likely split, or None.

    Aligns the row's fields to the header's columns, letting a number column take two fields
    ``<digits>`` and ``<digits>`` (a split ``16,2``), and keeps the alignments in which every
    known column's cell is plausible for its rule.
    """
    extra = len(row) - len(header)
    if extra < 1:
        return None
    cells = [c.strip() for c in row]

    def plausible(col, text):
        if col is None:  # an unknown extra column: any text
            return True
        if text == "":
            return col.name in optional_names
        if col.kind == "choice":
            return text in col.choices
        try:
            value = int(text) if col.kind == "int" else float(text)
        except ValueError:
            return False
        return math.isfinite(value)

    found = []

    def walk(i, j, splits):
        if len(found) > 8:
            return
        if j == len(header):
            if i == len(cells):
                found.append(tuple(splits))
            return
        col = known.get(header[j])
        if i < len(cells) and plausible(col, cells[i]):
            walk(i + 1, j + 1, splits)
        number = col is not None and col.kind == "float"
        if number and i + 1 < len(cells) and DECIMAL_COMMA.fullmatch(f"{cells[i]},{cells[i + 1]}"):
            walk(i + 2, j + 1, [*splits, (header[j], f"{cells[i]},{cells[i + 1]}")])

    walk(0, 0, [])
    found = list(dict.fromkeys(found))
    if not found:
        return None
    if len(found) == 1:
        splits = found[0]
        names = " and ".join(f"'{name}' ('{text}')" for name, text in splits)
        many = len(splits) > 1
        return (
            f"column{'s' if many else ''} {names} {'look' if many else 'looks'} split by a decimal "
            f"comma{'s' if many else ''}: quote {'them' if many else 'it'} or use a point"
        )
    # Several readings fit: name every candidate, in the header's order.
    candidates = {}
    for splits in found:
        for name, text in splits:
            candidates.setdefault(name, []).append(text)
    named = [
        f"'{name}' ({' or '.join(repr(t) for t in dict.fromkeys(candidates[name]))})"
        for name in header
        if name in candidates
    ]
    if extra == 1:
        return (
            f"a decimal comma likely split one of the columns {' or '.join(named)}: "
            "quote the value or use a point"
        )
    return (
        f"{extra} decimal commas likely split some of the columns {', '.join(named)}: "
        "quote the values or use points"
    )


def parse_table(raw, required, optional, key):
    """Validate every cell; return a dict of column -> list of values, extra columns, line numbers.

    Spaces removed around known cells are added to ``raw.spaced``.
    """
    path, header, rows = raw.path, raw.header, raw.rows
    missing = [c.name for c in required if c.name not in header]
    if missing:
        names = ", ".join(f"'{m}'" for m in missing)
        hint = " (the header is one column: is the file separated by ','?)" if len(header) == 1 else ""
        raise DataError(f"{path}: row {raw.header_line}: missing required column(s) {names}{hint}")
    if not rows:
        raise DataError(f"{path}: empty table (a header but no rows)")
    known = {c.name: c for c in (*required, *optional)}
    optional_names = {c.name for c in optional}
    index = {name: i for i, name in enumerate(header)}
    values = {name: [] for name in header if name in known}
    extra = {name: [] for name in header if name not in known}
    lines = []
    first_line = {}
    for line, row in rows:
        if len(row) != len(header):
            first = row[index[key]].strip() if index[key] < len(row) else ""
            named = f" ({key} {first})" if first else ""
            hint = _decimal_comma_hint(row, header, known, optional_names)
            raise DataError(
                f"{path}: row {line}{named}: {len(row)} fields, the header has {len(header)}"
                + (f"; {hint}" if hint else "")
            )
        key_col = known[key]
        keyval = _parse_cell(row[index[key]], key_col, path, line, None)
        if keyval in first_line:
            raise DataError(
                f"{path}: row {line} ({key} {keyval}), column '{key}': "
                f"duplicate, already in row {first_line[keyval]}"
            )
        first_line[keyval] = line
        case = keyval if key == "case" else None
        for name in values:
            col = known[name]
            cell = row[index[name]]
            if cell.strip() and cell != cell.strip():
                raw.spaced.append((line, case, name, cell))
            if col in optional and cell.strip() == "":
                values[name].append(np.nan)  # optional and not observed
                continue
            values[name].append(_parse_cell(cell, col, path, line, case))
        for name in extra:
            extra[name].append(row[index[name]])
        lines.append(line)
    return values, extra, lines


def normalised(frame, raw):
    """Record and announce (one DataWarning each) what the loader normalised; returns ``frame``."""
    notes = list(raw.notes)
    if raw.spaced:
        notes.append(_spaces_note(raw.path, raw.spaced))
    frame.attrs["normalised"] = notes
    for note in notes:
        warnings.warn(note, DataWarning, stacklevel=3)
    return frame
