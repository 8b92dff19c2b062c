"""Reading what spreadsheets write (lib.csvfiles, through the loaders of lib.data): what is obviously
meant is read and said, the rest refused naming the column."""

import json
import os
import warnings

import pytest

from lib.data import DataError, DataWarning, load_accidents, load_vehicles
from tests.conftest import GOOD_ROW, HEADER, ROOT, run_cli, write


def test_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (HEADER + "\n" + GOOD_ROW + "\n").encode())
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # nothing to say: no value changed
        table = load_accidents(path)
    assert table["case"].tolist() == [1] and table.attrs["normalised"] == []


def test_utf16_is_refused_with_the_fix(tmp_path):
    path = tmp_path / "u16.csv"
    path.write_bytes((HEADER + "\n" + GOOD_ROW + "\n").encode("utf-16"))
    with pytest.raises(DataError, match="UTF-16 text; save it as CSV UTF-8"):
        load_accidents(path)


@pytest.mark.parametrize("separator,name", [(";", "';'"), ("\t", "tabs")])
def test_semicolon_or_tab_separated_file_is_read_and_said(tmp_path, separator, name):
    text = (HEADER + "\n" + GOOD_ROW + "\n").replace(",", separator)
    path = write(tmp_path, text)
    with pytest.warns(DataWarning) as caught:
        table = load_accidents(path)
    assert table.loc[0, "braking_distance_m"] == 16.2 and table.loc[0, "surface"] == "icy"
    (message,) = [str(w.message) for w in caught]
    assert message == f"{path}: read as separated by {name} (the schema's separator is ',')"
    assert table.attrs["normalised"] == [message]


REFUSED_COMMAS = [
    # (name, text, the whole message after "<path>: ")
    (
        "';' file with a decimal comma",
        (HEADER + "\n" + GOOD_ROW + "\n").replace(",", ";").replace("16.2", "16,2"),
        "row 2 (case 1), column 'braking_distance_m': '16,2' is not a number (a decimal comma? use a point)",
    ),
    (
        "unquoted decimal comma",
        HEADER + "\n" + GOOD_ROW.replace(",0.5,", ",0,5,") + "\n",
        "row 2 (case 1): 10 fields, the header has 9; column 'striking_post_impact_m' ('0,5') "
        "looks split by a decimal comma: quote it or use a point",
    ),
    (
        "extra field, no decimal comma",
        HEADER + "\n" + GOOD_ROW + ",x\n",
        "row 2 (case 1): 10 fields, the header has 9",
    ),
]


@pytest.mark.parametrize("name,text,message", REFUSED_COMMAS, ids=[r[0] for r in REFUSED_COMMAS])
def test_decimal_commas_are_refused_naming_the_column(tmp_path, name, text, message):
    path = write(tmp_path, text)
    with pytest.raises(DataError) as info, warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # the ';' separator is said too
        load_accidents(path)
    assert str(info.value) == f"{path}: {message}"


def test_ambiguous_decimal_comma_names_every_candidate(tmp_path):
    # "30,16,2": 30.16 km/h and 2 m, or 30 km/h and 16.2 m; both fit the rules, so both are named.
    path = write(tmp_path, HEADER + "\n" + GOOD_ROW.replace("16.2", "16,2") + "\n")
    with pytest.raises(DataError) as info:
        load_accidents(path)
    message = str(info.value)
    assert "\n" not in message and "row 2 (case 1)" in message
    assert "'striking_speed_kmh' ('30,16') or 'braking_distance_m' ('16,2')" in message


def test_blank_lines_and_spaces_are_normalised_and_said(tmp_path):
    rows = [GOOD_ROW.replace("icy", "icy "), "", GOOD_ROW.replace("1,", "2,", 1).replace(",0.8", ", 0.8")]
    path = write(tmp_path, HEADER + "\n" + "\n".join(rows) + "\n")
    with pytest.warns(DataWarning) as caught:
        table = load_accidents(path)
    assert table["surface"].tolist() == ["icy", "icy"] and table["struck_post_impact_m"].tolist() == [
        0.8,
        0.8,
    ]
    messages = [str(w.message) for w in caught]
    assert messages == [
        f"{path}: row 3: blank line skipped",
        f"{path}: row 2 (case 1), column 'surface': spaces around 'icy ' removed (and in 1 more cell)",
    ]
    assert table.attrs["normalised"] == messages
    assert table.attrs["rows"] == {1: 2, 2: 4}  # rows stay the file's lines


def test_normalisation_can_be_made_a_refusal(tmp_path):
    path = write(tmp_path, HEADER + "\n" + GOOD_ROW + "\n\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        with pytest.raises(DataWarning, match="row 3: blank line skipped"):
            load_accidents(path)


def test_relative_path_is_read_from_the_workbook_folder_when_absent_here(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT / "notebooks")  # where papermill --cwd notebooks runs a notebook
    table = load_accidents("data/accidents.csv")
    assert table.attrs["source"] == str(ROOT / "data" / "accidents.csv") and len(table) == 18
    assert load_vehicles("data/vehicles.csv").attrs["source"] == str(ROOT / "data" / "vehicles.csv")
    # A file that exists relative to the working folder wins.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    write(tmp_path / "data", HEADER + "\n" + GOOD_ROW + "\n", "accidents.csv")
    assert len(load_accidents("data/accidents.csv")) == 1
    with pytest.raises(DataError) as info:
        load_accidents("data/nope.csv")
    assert str(info.value) == (
        f"data/nope.csv: file not found (looked for in {tmp_path} and in the workbook folder {ROOT})"
    )


def test_cli_reads_a_spreadsheet_file_and_says_what_it_normalised(tmp_path):
    path = tmp_path / "excel.csv"
    text = (HEADER + "\n" + GOOD_ROW.replace("icy", "icy ") + "\n\n").replace(",", ";")
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    proc = run_cli("traditional", "--data", str(path), "--json")  # run_cli sets PYTHONWARNINGS=ignore
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)[0]["case"] == 1
    assert proc.stderr.splitlines() == [
        f"warning: {path}: read as separated by ';' (the schema's separator is ',')",
        f"warning: {path}: row 3: blank line skipped",
        f"warning: {path}: row 2 (case 1), column 'surface': spaces around 'icy ' removed",
    ]


@pytest.mark.parametrize(
    "name,text,fragment",
    [
        (
            "decimal comma",
            HEADER + "\n" + GOOD_ROW.replace(",0.5,", ",0,5,") + "\n",
            "'striking_post_impact_m'",
        ),
        ("quoted comma", HEADER + "\n" + GOOD_ROW.replace(",0.5,", ',"0,5",') + "\n", "a decimal comma?"),
    ],
)
def test_cli_decimal_comma_exits_2_with_one_line_naming_the_column(tmp_path, name, text, fragment):
    path = write(tmp_path, text)
    proc = run_cli("traditional", "--data", str(path))
    assert proc.returncode == 2 and proc.stdout == ""
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"error: {path}: row 2 (case 1)") and fragment in line, line


def test_cli_relative_data_path_from_another_folder(tmp_path):
    proc = run_cli("traditional", "--data", "data/accidents.csv", "--json", cwd=ROOT / "notebooks")
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)) == 18
    proc = run_cli("traditional", "--data", "data/nope.csv", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"error: data/nope.csv: file not found (looked for in {tmp_path} and in the workbook folder {ROOT})"
    )


def test_write_atomic_gives_the_mode_of_a_new_file(tmp_path):
    from lib.data import write_atomic

    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "out.csv", "x\n")
    finally:
        os.umask(old)
    assert (tmp_path / "out.csv").stat().st_mode & 0o777 == 0o644  # mkstemp alone gives 600


def test_a_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary_file(tmp_path):
    from lib.data import write_atomic

    target = tmp_path / "entry.joblib"
    write_atomic(target, b"old")
    with pytest.raises(TypeError):
        write_atomic(target, 12)  # neither str nor bytes: the write itself fails, as on a full disk
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry.joblib"]
