"""Notebook 07 run on another table describes that table: its closing section's numbers are the run's.

The notebook is executed through papermill on a synthetic table from ``python -m lib synth`` (12
accidents, not Table 1's 18), with small run sizes; the record it writes for the report's index
(``verdict.json``, the same ``Diagnosis.to_json`` the command line prints) is the JSON the closing
section's numbers are checked against.
"""

import json

import pandas as pd
import pytest

from lib.gap.text import scoped
from lib.workbook.report import NOTEBOOK_DIR, kernel_name
from lib.workbook.words import plain
from tests.conftest import run_cli

NOTEBOOK = NOTEBOOK_DIR / "07_sim_to_real_gap.ipynb"


def _markdown_outputs(nb):
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            text = out.get("data", {}).get("text/markdown")
            if text:
                yield "".join(text)


@pytest.mark.slow
def test_notebook_07_on_a_synthetic_table_says_what_that_table_shows(tmp_path):
    import papermill

    table = tmp_path / "synth.csv"
    proc = run_cli(
        "synth",
        "--effect",
        "struck_rolling",
        "--magnitude",
        "0.8",
        "--n",
        "12",
        "--seed",
        "5",
        "--out",
        str(table),
    )
    assert proc.returncode == 0, proc.stderr
    out_dir = tmp_path / "out"
    nb = papermill.execute_notebook(
        str(NOTEBOOK),
        str(tmp_path / "07.ipynb"),
        parameters={
            "data_path": str(table),
            "n_boot": 19,
            "n_power": 2,
            "reference_samples": 300,
            "sampler_live": 100,
            "settle_tables": 2,
            "output_dir": str(out_dir),
        },
        kernel_name=kernel_name(),
        cwd=str(NOTEBOOK_DIR),
        progress_bar=False,
    )
    record = json.loads((out_dir / "verdict.json").read_text())
    found = [md for md in _markdown_outputs(nb) if "**The one answer.**" in md]
    assert len(found) == 1
    found = found[0]
    answer = record["answer"]
    said = plain(f"{scoped(answer['effect'], answer['scope'])}, probability {answer['probability']:.3f}")
    assert said in found and said in plain(record["found"][0])
    assert (
        f"log summed Bayes factor {record['statistic']:.1f}, p = {record['p_value']:.3f} "
        f"({record['n_bootstrap']} null tables" in found
    )
    assert record["n_bootstrap"] == 19
    # This table's accidents, not Table 1's: every case the text names is one of its 12.
    cases = set(pd.read_csv(table)["case"])
    assert len(cases) == 12
    assert set(record["decisive_cases"]) <= cases
    decisive = record["decisive_cases"]
    assert (
        f"the accidents whose removal changes it: {', '.join(map(str, decisive))}." in found
        if decisive
        else "no single accident's removal changes it." in found
    )
    assert "18 accidents" not in found and "of 18" not in found
