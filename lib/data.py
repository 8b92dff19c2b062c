"""Table 1 of the paper and the vehicle table: loading and validation.

Both files are read as text and every cell is checked before anything is
converted, so that bad input gives one clear line naming the file, the row
(with its case number) and the column, and nothing is silently dropped or
coerced. ``DataError`` carries that line; the command line prints it and exits
with status 2.

Row numbers are line numbers in the file: the header is row 1, the first
accident row 2.

What a spreadsheet adds and a reader obviously means is read, and said: a
UTF-8 byte-order mark is dropped; a file separated by ``;`` (or tabs) instead of
``,`` is read as such; blank lines are skipped and spaces around a value are
removed. Every such normalisation but the byte-order mark (which changes no
value) is named in a :class:`DataWarning` (file, row, column) and listed in
``frame.attrs['normalised']``. A decimal comma is refused, naming the column it
likely split: ``1,250`` could be a thousands separator as well.

A relative path that does not exist relative to the working folder is read
relative to the workbook's folder (the repository root), so that
``data/accidents.csv`` means the same file from the notebooks' folder too.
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
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = ROOT / "data"
ACCIDENTS_CSV = DATA_DIR / "accidents.csv"
VEHICLES_CSV = DATA_DIR / "vehicles.csv"

# Recording steps of Table 1 (data/README.md): the generator records on them and the diagnosis
# models them, so both read them here.
SPEED_STEP_KMH = 10.0
DISTANCE_STEP_M = 0.1

SURFACES = ("icy", "snowy")
BODY_TYPES = ("sedan", "wagon", "van")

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
    """Write ``text`` to ``path`` through a temporary file beside it: never half a file.

    The file gets the mode of any new file (``mkstemp`` would leave it 600).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as handle:
        handle.write(text)
    os.chmod(tmp, default_mode())
    os.replace(tmp, path)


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


ACCIDENT_COLUMNS = (
    Column("case", "int", minimum=1, description="accident number"),
    Column("surface", "choice", choices=SURFACES, description="road surface"),
    Column("striking_type", "choice", choices=BODY_TYPES, description="striking car body"),
    Column(
        "striking_speed_kmh",
        "float",
        "km/h",
        minimum=0.0,
        strict=True,
        description="reported speed of the striking car at the onset of braking",
    ),
    Column(
        "braking_distance_m",
        "float",
        "m",
        minimum=0.0,
        strict=True,
        description="skid (braking) distance of the striking car up to the impact (the methods need a skid)",
    ),
    Column(
        "striking_post_impact_m",
        "float",
        "m",
        minimum=0.0,
        description="distance the striking car moved from impact to rest",
    ),
    Column("struck_type", "choice", choices=BODY_TYPES, description="struck car body"),
    Column(
        "struck_speed_kmh",
        "float",
        "km/h",
        minimum=0.0,
        description="speed of the struck car at the impact",
    ),
    Column(
        "struck_post_impact_m",
        "float",
        "m",
        minimum=0.0,
        description="distance the struck car moved from impact to rest",
    ),
)
"""The required columns of ``accidents.csv``, in their fixed order."""

OPTIONAL_ACCIDENT_COLUMNS = (
    Column(
        "impact_offset_m",
        "float",
        "m",
        description="lateral offset of the struck car's centre line from the striking car's "
        "(positive to the left of the direction of travel)",
    ),
    Column(
        "striking_rest_lateral_m",
        "float",
        "m",
        description="lateral position of the striking car's centre of gravity at rest",
    ),
    Column(
        "struck_rest_lateral_m",
        "float",
        "m",
        description="lateral position of the struck car's centre of gravity at rest",
    ),
    Column(
        "speed_step_kmh",
        "float",
        "km/h",
        minimum=0.0,
        description="how the striking speed is known: the step it is reported in (10 for Table 1's "
        "reported speeds, 0 for a measured one such as an event data recorder's); empty: 10",
    ),
)
"""Columns that may follow the required ones; an empty cell means 'not observed'."""

VEHICLE_COLUMNS = (
    Column("body_type", "choice", choices=BODY_TYPES),
    Column("mass_kg", "float", "kg", minimum=0.0, strict=True),
    Column("yaw_inertia_kgm2", "float", "kg m^2", minimum=0.0, strict=True),
    Column("length_m", "float", "m", minimum=0.0, strict=True),
    Column("width_m", "float", "m", minimum=0.0, strict=True),
    Column("wheelbase_m", "float", "m", minimum=0.0, strict=True),
    Column("cg_to_front_axle_m", "float", "m", minimum=0.0, strict=True),
    Column("front_overhang_m", "float", "m", minimum=0.0),
    Column("tire_contact_length_m", "float", "m", minimum=0.0, strict=True),
    Column("tire_contact_width_m", "float", "m", minimum=0.0, strict=True),
    Column("longitudinal_stiffness_per_load", "float", "1", minimum=0.0, strict=True),
    Column("cornering_stiffness_per_load", "float", "1/rad", minimum=0.0, strict=True),
    Column("camber_stiffness_per_load", "float", "1/rad", minimum=0.0),
    Column("friction_reduction_1_s_per_m", "float", "s/m", minimum=0.0),
    Column("friction_reduction_2_s2_per_m2", "float", "s^2/m^2", minimum=0.0),
    Column("rolling_resistance", "float", "1", minimum=0.0),
)
"""The columns of ``vehicles.csv`` (one row per body type)."""


def _where(path, line, case, column):
    place = f"{path}: row {line}"
    if case is not None:
        place += f" (case {case})"
    if column is not None:
        place += f", column '{column}'"
    return place


def _parse_cell(raw, col, path, line, case):
    """Convert one text cell by its column rule, or raise a one-line DataError."""
    where = _where(path, line, case, col.name)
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
class _Raw:
    """A CSV file as text rows, before any cell is converted."""

    path: Path
    header: list
    header_line: int
    rows: list  # (line, cells)
    notes: list  # normalisations so far, one line each
    spaced: list  # (line, case, column, raw cell) of cells with spaces around them


def _read_rows(path):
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
    return _Raw(path, header, header_line, rows, notes, spaced)


def _spaces_note(path, spaced):
    """One line for every value whose surrounding spaces were removed (the first one named)."""
    line, case, column, raw = spaced[0]
    more = f" (and in {len(spaced) - 1} more cell{'s' if len(spaced) > 2 else ''})" if len(spaced) > 1 else ""
    return f"{_where(path, line, case, column)}: spaces around {raw!r} removed{more}"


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


def _parse_table(raw, required, optional, key):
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


def _normalised(frame, raw):
    """Record and announce (one DataWarning each) what the loader normalised; returns ``frame``."""
    notes = list(raw.notes)
    if raw.spaced:
        notes.append(_spaces_note(raw.path, raw.spaced))
    frame.attrs["normalised"] = notes
    for note in notes:
        warnings.warn(note, DataWarning, stacklevel=3)
    return frame


def load_accidents(path=None):
    """Load and validate an accident table in the ``accidents.csv`` schema.

    Parameters
    ----------
    path : str or Path, optional
        CSV file; default ``data/accidents.csv`` of the workbook. A relative path that does
        not exist relative to the working folder is read relative to the workbook's folder
        (:func:`resolve_path`).

    Returns
    -------
    pandas.DataFrame
        One row per accident, required columns first in their fixed order,
        then any optional ones (NaN where not observed), then any unknown
        extra columns as text. ``attrs['source']`` holds the path read,
        ``attrs['rows']`` the file row of each accident and
        ``attrs['normalised']`` one line per normalisation (empty for a clean file).

    Raises
    ------
    DataError
        With a one-line message naming file, row (case) and column.

    Warns
    -----
    DataWarning
        One line per normalisation: a ``;`` or tab separator, blank lines, spaces around values.
    """
    raw = _read_rows(ACCIDENTS_CSV if path is None else path)
    values, extra, lines = _parse_table(raw, ACCIDENT_COLUMNS, OPTIONAL_ACCIDENT_COLUMNS, "case")
    ordered = [c.name for c in ACCIDENT_COLUMNS]
    ordered += [c.name for c in OPTIONAL_ACCIDENT_COLUMNS if c.name in values]
    frame = pd.DataFrame({name: values[name] for name in ordered})
    for name, cells in extra.items():
        frame[name] = cells
    frame["case"] = frame["case"].astype(np.int64)
    frame.attrs["source"] = str(raw.path)
    frame.attrs["rows"] = dict(zip(frame["case"].tolist(), lines, strict=True))
    return _normalised(frame, raw)


def load_vehicles(path=None):
    """Load and validate the vehicle table (one row per body type).

    Parameters
    ----------
    path : str or Path, optional
        CSV file; default ``data/vehicles.csv``; relative paths as in :func:`load_accidents`.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``body_type``; ``attrs['source']`` holds the path read and
        ``attrs['normalised']`` what was normalised (as in :func:`load_accidents`).
    """
    raw = _read_rows(VEHICLES_CSV if path is None else path)
    values, extra, lines = _parse_table(raw, VEHICLE_COLUMNS, (), "body_type")
    path = raw.path
    frame = pd.DataFrame({c.name: values[c.name] for c in VEHICLE_COLUMNS})
    for name, cells in extra.items():
        frame[name] = cells
    for line, (_, row) in zip(lines, frame.iterrows(), strict=True):
        where = _where(path, line, None, "cg_to_front_axle_m")
        if not row["cg_to_front_axle_m"] < row["wheelbase_m"]:
            raise DataError(f"{where}: centre of gravity must lie between the axles")
        if not row["wheelbase_m"] + row["front_overhang_m"] < row["length_m"]:
            raise DataError(
                f"{_where(path, line, None, 'length_m')}: shorter than wheelbase plus front overhang"
            )
    frame = frame.set_index("body_type")
    frame.attrs["source"] = str(path)
    return _normalised(frame, raw)


def _accident_place(accidents, case, column):
    """``file: row N (case C), column 'x'`` for a loaded accident table."""
    source = accidents.attrs.get("source", "accidents")
    return _where(source, accidents.attrs.get("rows", {}).get(case, "?"), case, column)


def require_body_types(accidents, vehicles):
    """Raise if an accident names a body type that the vehicle table lacks."""
    for column in ("striking_type", "struck_type"):
        for case, body in zip(accidents["case"], accidents[column], strict=True):
            if body not in vehicles.index:
                raise DataError(
                    f"{_accident_place(accidents, case, column)}: body type {body!r} is not in "
                    f"{vehicles.attrs.get('source', 'the vehicle table')}"
                )


def require_struck_at_rest(accidents, method):
    """Raise if a struck car was moving: ``method`` assumes it stood still."""
    moving = accidents["struck_speed_kmh"].to_numpy() != 0.0
    if moving.any():
        case = int(accidents["case"].to_numpy()[moving][0])
        speed = accidents["struck_speed_kmh"].to_numpy()[moving][0]
        raise DataError(
            f"{_accident_place(accidents, case, 'struck_speed_kmh')}: struck car moving at {speed:g} km/h; "
            f"{method} assumes it was at rest"
        )


def speed_steps_kmh(accidents):
    """The step each accident's striking speed is known to: ``speed_step_kmh``, 10 where absent. [km/h]

    The true speed lies anywhere within half a step of the reported one; a step of 0 is a measured
    speed (an event data recorder's).

    Parameters
    ----------
    accidents : pandas.DataFrame
        From :func:`load_accidents`.

    Returns
    -------
    array
        One step per accident. [km/h]
    """
    if "speed_step_kmh" not in accidents:
        return np.full(len(accidents), SPEED_STEP_KMH)
    steps = accidents["speed_step_kmh"].to_numpy(dtype=float)
    return np.where(np.isnan(steps), SPEED_STEP_KMH, steps)


DATA_ENV = "WINTER_RECON_DATA"
"""Environment variable naming the accident table the notebooks open when their ``data_path`` is None
(``make lab DATA=path`` sets it)."""


def chosen_path(data_path=None):
    """The accident table a notebook opens: ``data_path``, else ``$WINTER_RECON_DATA``, else None.

    None means the workbook's ``data/accidents.csv`` (:func:`load_accidents`). The notebooks'
    parameters cells stay plain literals (papermill); ``make lab DATA=path`` sets the variable.
    """
    if data_path is not None:
        return data_path
    return os.environ.get(DATA_ENV) or None


def pick_case(accidents, case):
    """``case`` if the table has it, else its first accident's, with a line saying so (or None).

    A notebook opened on another table (``make lab DATA=path``) keeps its stored ``case``
    parameter; this shows the table's first accident instead of failing.

    Returns
    -------
    case : int
    note : str or None
    """
    cases = [int(c) for c in accidents["case"]]
    if case in cases:
        return case, None
    source = accidents.attrs.get("source", "the table")
    return cases[0], f"case {case} is not in {source}: showing case {cases[0]}"


def masses_kg(accidents, vehicles):
    """Masses of the striking and struck cars of every accident. [kg]

    Parameters
    ----------
    accidents, vehicles : pandas.DataFrame
        From :func:`load_accidents` and :func:`load_vehicles`.

    Returns
    -------
    m1, m2 : array
        Striking and struck masses per accident. [kg]

    Raises
    ------
    DataError
        A body type the vehicle table lacks (file, row, case and column named).
    """
    require_body_types(accidents, vehicles)
    m1 = vehicles.loc[accidents["striking_type"], "mass_kg"].to_numpy(dtype=float)
    m2 = vehicles.loc[accidents["struck_type"], "mass_kg"].to_numpy(dtype=float)
    return m1, m2


RESTITUTION_TESTS_CSV = DATA_DIR / "restitution_tests.csv"

RESTITUTION_TEST_COLUMNS = (
    Column("test", "int", minimum=1, description="row number (unique)"),
    Column(
        "struck_delta_v_lo_kmh", "float", "km/h", minimum=0.0, description="struck car's velocity change, low"
    ),
    Column(
        "struck_delta_v_hi_kmh",
        "float",
        "km/h",
        minimum=0.0,
        description="struck car's velocity change, high",
    ),
    Column("e_lo", "float", "1", minimum=0.0, description="restitution, low end of the published band"),
    Column("e_hi", "float", "1", minimum=0.0, description="restitution, high end of the published band"),
)
"""The columns of ``restitution_tests.csv`` (published crash tests); text columns
``configuration`` and ``source`` follow."""


def load_restitution_tests(path=None):
    """Load published crash tests' restitution bands (``data/restitution_tests.csv``).

    Returns
    -------
    pandas.DataFrame
        One row per published band: the struck car's velocity change and the restitution,
        each as (low, high), and its ``configuration`` and ``source`` as text.

    Raises
    ------
    DataError
        A missing source, a band whose low end lies above its high end, a restitution above 1.
    """
    raw = _read_rows(RESTITUTION_TESTS_CSV if path is None else path)
    values, extra, lines = _parse_table(raw, RESTITUTION_TEST_COLUMNS, (), "test")
    frame = pd.DataFrame({c.name: values[c.name] for c in RESTITUTION_TEST_COLUMNS})
    for name in ("configuration", "source"):
        if name not in extra:
            raise DataError(f"{raw.path}: row {raw.header_line}: missing required column(s) '{name}'")
        frame[name] = [cell.strip() for cell in extra[name]]
    for line, (_, row) in zip(lines, frame.iterrows(), strict=True):
        test = int(row["test"])
        if not row["source"]:
            raise DataError(
                f"{raw.path}: row {line} (test {test}), column 'source': empty; every band needs one"
            )
        for lo, hi in (("struck_delta_v_lo_kmh", "struck_delta_v_hi_kmh"), ("e_lo", "e_hi")):
            if row[lo] > row[hi]:
                raise DataError(f"{raw.path}: row {line} (test {test}), column '{lo}': above '{hi}'")
        if row["e_hi"] > 1.0:
            raise DataError(f"{raw.path}: row {line} (test {test}), column 'e_hi': {row['e_hi']:g} above 1")
    frame["test"] = frame["test"].astype(np.int64)
    frame.attrs["source"] = str(raw.path)
    return _normalised(frame, raw)
