"""The report: every numbered notebook through papermill, then ``reports/``.

Papermill has no folder mode, so this one runner executes ``notebooks/NN_*.ipynb`` in order
(``python -m lib report``, ``make report``). It builds into a temporary folder beside ``reports/``
and replaces ``reports/`` only when every notebook succeeded (``make campaign``'s results carried
over); a failing notebook stops the run with the notebook and cell named, and the previous report
stays intact.

Each notebook receives ``output_dir`` (where it writes its figures as PNG and
SVG, their captions and its claim rows) and, for the full report, the
parameters in ``FULL_PARAMETERS``; the parameter values stored in the notebooks
are the fast set that nbval runs. The executed notebooks record the final
report folder as ``output_dir``, not the temporary one they were built in.

:func:`export_html` is the report's page exporter (``python -m lib html``): the
notebook's title as page title, code folded, figures and a picture of each
widget instead of scripts, so a page opens offline.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import sys
import tempfile
import time
import weakref
from pathlib import Path

from lib.data import DataError, default_mode, write_atomic
from lib.targets import (
    CAMPAIGN_LARGE_RUNS,
    CAMPAIGN_RUNS,
    CONTAMINATED_MENU_RUNS,
    CONTAMINATED_NULL_RUNS,
    MISSPECIFIED_MENU_RUNS,
    MISSPECIFIED_NULL_RUNS,
    ORACLE_TABLES,
    SBC_RUNS,
)
from lib.workbook.cache import keep_campaign
from lib.workbook.index_page import write_index
from lib.workbook.words import plain

__all__ = [
    "CASE_NOTEBOOK",
    "FULL_PARAMETERS",
    "IMAGE_TYPES",
    "KERNEL",
    "NOTEBOOK_DIR",
    "PAGE_PRIORITY",
    "REPORT_DIR",
    "ROOT",
    "TEMPLATE_DIR",
    "Table",
    "build_report",
    "case_page",
    "describe_images",
    "export_html",
    "figure_alt",
    "figure_title",
    "kernel_name",
    "numbered_notebooks",
    "print_pdf",
    "record_claims",
    "record_verdict",
    "refresh_notebooks",
    "save_figure",
    "strip_images",
    "title_of",
]

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK_DIR = ROOT / "notebooks"
REPORT_DIR = ROOT / "reports"
TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
KERNEL = "winter-recon"

CASE_NOTEBOOK = NOTEBOOK_DIR / "10_case_study.ipynb"
"""The case report (``python -m lib case --html``)."""

FULL_PARAMETERS = {
    "08_withheld_effect_check": {
        "n_runs": CAMPAIGN_RUNS,
        "n_large_runs": CAMPAIGN_LARGE_RUNS,
        "oracle_tables": ORACLE_TABLES,
        "mis_null": MISSPECIFIED_NULL_RUNS,
        "mis_menu": MISSPECIFIED_MENU_RUNS,
        "n_sbc_runs": SBC_RUNS,
        "contaminated_null": CONTAMINATED_NULL_RUNS,
        "contaminated_menu": CONTAMINATED_MENU_RUNS,
    },
}
"""Parameters of the full report where a notebook's stored (fast) set is smaller."""


def numbered_notebooks(only=None):
    """The numbered notebooks in order, optionally only those whose names start with ``only``."""
    books = sorted(NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))
    if only:
        books = [b for b in books if any(b.name.startswith(p) for p in only)]
    return books


def kernel_name():
    """The workbook's kernel if registered (``make install``), else this interpreter's."""
    from jupyter_client.kernelspec import KernelSpecManager

    return KERNEL if KERNEL in KernelSpecManager().find_kernel_specs() else "python3"


# --- what notebooks write into the report -------------------------------------------------


def figure_title(fig):
    """A figure's own title: its suptitle, else its axes' titles (``"; "`` between), else ``""``."""
    suptitle = getattr(fig, "_suptitle", None)
    if suptitle is not None and suptitle.get_text().strip():
        return " ".join(suptitle.get_text().split())
    titles = []
    for ax in fig.axes:
        for loc in ("left", "center", "right"):
            text = " ".join(ax.get_title(loc=loc).split())
            if text and text not in titles:
                titles.append(text)
    return "; ".join(titles)


_CAPTIONS = weakref.WeakKeyDictionary()
"""The caption :func:`save_figure` was given for a figure (its alternative text in the notebook)."""


def figure_alt(fig):
    """A figure's alternative text: the caption it was saved with, else its title, in plain words."""
    return plain(_CAPTIONS.get(fig) or figure_title(fig))


def _with_alt(printer):
    """IPython's printer of a figure, returning the figure's alternative text as metadata too."""

    def print_with_alt(fig, *args, **kwargs):
        data = printer(fig, *args, **kwargs)
        alt = figure_alt(fig)
        return data if data is None or not alt else (data, {"alt": alt})

    print_with_alt.with_alt_text = True
    return print_with_alt


def _describe_figures_in_kernel():
    """Make the running IPython shell give every figure it shows its alternative text.

    The inline backend shows a cell's figures after the cell ran; wrapped here, its image printers
    also return ``{"alt": ...}`` (:func:`figure_alt`) as the output's metadata, which the report's
    pages write as the image's ``alt``. Nothing happens outside IPython.
    """
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return
    from matplotlib.figure import Figure

    for mime in ("image/png", "image/svg+xml", "image/jpeg"):
        formatter = shell.display_formatter.formatters.get(mime)
        if formatter is None:
            continue
        try:
            printer = formatter.lookup_by_type(Figure)
        except KeyError:
            continue
        if not getattr(printer, "with_alt_text", False):
            formatter.for_type(Figure, _with_alt(printer))


def save_figure(fig, name, output_dir, caption=None):
    """Write ``fig`` as ``figures/<name>.png`` and ``.svg`` under ``output_dir``, and its caption.

    The caption is also the figure's alternative text where a notebook shows it (in a kernel,
    always; the files are written only when ``output_dir`` is given: not in interactive use
    and nbval). Effect identifiers in it are written in words (:func:`lib.workbook.words.plain`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    name : str
        File name without extension.
    output_dir : str or Path or None
    caption : str, optional
        The caption on the report's index; default the figure's own title
        (:func:`figure_title`), else ``name``. Stored in ``captions/<name>.json``.
    """
    if caption:
        _CAPTIONS[fig] = caption
    _describe_figures_in_kernel()
    if output_dir is None:
        return
    folder = Path(output_dir) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    for ext in ("png", "svg"):
        fig.savefig(folder / f"{name}.{ext}", dpi=120, bbox_inches="tight")
    captions = Path(output_dir) / "captions"
    captions.mkdir(exist_ok=True)
    text = figure_alt(fig) or name
    (captions / f"{name}.json").write_text(json.dumps({"figure": name, "caption": text}, indent=1))


class Table:
    """A table shown once: as HTML with an ``id`` on the page, as its text in the stored output.

    Jupyter shows ``_repr_html_``: the table in a box that scrolls sideways where it is wider than
    the page, effect identifiers in its cells and headers written in words
    (:func:`lib.workbook.words.plain`). nbval compares the text (``__repr__``: the frame as it is),
    so the numbers stay checked.

    Parameters
    ----------
    frame : pandas.DataFrame
    table_id : str
        The HTML table's ``id`` (the browser tests find it by it).
    fmt : str
        Format of the floats, e.g. ``".3f"``.
    index : bool
        Show the frame's index (e.g. a table labelled by its rows).
    """

    def __init__(self, frame, table_id, fmt=".3f", index=False):
        self.frame, self.table_id, self.fmt, self.index = frame, table_id, fmt, index

    def _format(self, value):
        return f"{value:{self.fmt}}"

    def __repr__(self):
        return self.frame.to_string(index=self.index, float_format=self._format)

    def _repr_html_(self):
        shown = self.frame.rename(columns=plain, index=plain if self.index else None)
        shown = shown.apply(lambda col: col.map(lambda v: plain(v) if isinstance(v, str) else v))
        table = shown.to_html(
            index=self.index, table_id=self.table_id, float_format=self._format, border=0, classes="wb-table"
        )
        return f'<div class="wb-table-box" style="overflow-x:auto;max-width:100%">{table}</div>'


def record_claims(output_dir, notebook, rows):
    """Store the paper's claims beside the measured counterparts for the index page.

    ``rows``: dicts with ``claim, figure, paper, measured, verdict`` (``agree``,
    ``differ`` or ``partly``).
    """
    if output_dir is None:
        return
    for row in rows:
        missing = {"claim", "figure", "paper", "measured", "verdict"} - set(row)
        if missing:
            raise ValueError(f"claim row lacks {sorted(missing)}")
    folder = Path(output_dir) / "claims"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{notebook}.json").write_text(json.dumps({"notebook": notebook, "rows": rows}, indent=1))


def record_verdict(output_dir, verdict):
    """Store the sim-to-real verdict on the real accidents for the index page."""
    if output_dir is None:
        return
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    (Path(output_dir) / "verdict.json").write_text(json.dumps(verdict, indent=1))


# --- running ------------------------------------------------------------------------------


def _declared_parameters(path):
    import papermill

    return set(papermill.inspect_notebook(str(path)))


# Pages open offline: no widget scripts, so a widget's picture (WithStill) stands in for its view.
PAGE_PRIORITY = [
    "text/html",
    "text/markdown",
    "image/svg+xml",
    "text/latex",
    "image/png",
    "image/jpeg",
    "text/plain",
]


def title_of(nb, default):
    """The notebook's first markdown heading (``default`` if it has none)."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("#"):
                    return line.lstrip("#").strip()
    return default


IMAGE_TYPES = ("image/png", "image/svg+xml", "image/jpeg")


def describe_images(nb):
    """Give every image output its alternative text, in place; returns ``nb``.

    A figure a kernel showed carries its title as ``alt`` (:func:`save_figure`); an image without
    one is described by the section it is in (``a figure of the section "..."``), never left to
    nbconvert's "No description has been provided for this image".
    """
    section = title_of(nb, "this notebook")
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            heads = [line.lstrip("#").strip() for line in cell.source.splitlines() if line.startswith("#")]
            section = heads[-1] if heads else section
            continue
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            for mime in IMAGE_TYPES:
                if mime not in data:
                    continue
                meta = output.setdefault("metadata", {}).setdefault(mime, {})
                if not meta.get("alt"):
                    meta["alt"] = output["metadata"].get("alt") or f"a figure of the section “{section}”"
    return nb


def export_html(nb, html_path, title=None, hide_code=False, index_link=None):
    """Write an executed notebook as the report's HTML page.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        Not changed (its images are described on a copy: :func:`describe_images`).
    html_path : str or Path
        Written atomically (a temporary file beside it, then renamed).
    title : str, optional
        The page's title; default the notebook's first heading (:func:`title_of`).
    hide_code : bool
        Leave every code cell's input and its prompts out of the page (the case report: a page
        to sign has no code); by default the code is folded, a click shows it.
    index_link : bool, optional
        The "report index" link at the top; default only where ``index.html`` stands beside the
        page (a page built alone has no index to link to).
    """
    from nbconvert import HTMLExporter
    from traitlets.config import Config

    html_path = Path(html_path)
    config = Config({"NbConvertBase": {"display_data_priority": PAGE_PRIORITY}})
    exporter = HTMLExporter(
        config=config,
        template_name="workbook",
        extra_template_basedirs=[str(TEMPLATE_DIR)],
        exclude_input=hide_code,
        exclude_input_prompt=hide_code,
        exclude_output_prompt=hide_code,
    )
    title = title or title_of(nb, html_path.stem)
    if index_link is None:
        index_link = (html_path.parent / "index.html").exists()
    resources = {"metadata": {"name": title}, "wb_index_link": bool(index_link)}
    nb = describe_images(copy.deepcopy(nb))
    body, _ = exporter.from_notebook_node(nb, resources=resources)
    write_atomic(html_path, body)  # never half a page


CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
)
"""Headless Chromium's flags that work here (as the browser tests run it)."""


def print_pdf(html_path, pdf_path):
    """The page ``html_path`` printed to ``pdf_path`` by headless Chromium (``tests/setup_browser.sh``).

    Raises
    ------
    DataError
        No Chromium on the path, or it failed: nothing written.
    """
    import shutil
    import subprocess

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise DataError(
            f"{pdf_path}: not written: no chromium on the path (tests/setup_browser.sh installs it)"
        )
    pdf_path = Path(pdf_path)
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder) / "page.pdf"
        proc = subprocess.run(
            [
                chromium,
                *CHROMIUM_FLAGS,
                f"--user-data-dir={Path(folder) / 'profile'}",
                "--no-pdf-header-footer",
                f"--print-to-pdf={tmp}",
                Path(html_path).resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        if proc.returncode != 0 or not tmp.exists() or tmp.stat().st_size == 0:
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            raise DataError(f"{pdf_path}: not written: chromium failed ({last})")
        pdf_path.parent.mkdir(parents=True, exist_ok=True)
        beside = pdf_path.with_name(f".{pdf_path.name}.part")
        shutil.copyfile(tmp, beside)
        os.chmod(beside, default_mode())
        os.replace(beside, pdf_path)  # never half a file
    return pdf_path


def case_page(params, out):
    """Run the case report (notebook 10) with ``params`` and write it as one self-contained page.

    Parameters
    ----------
    params : dict
        The notebook's parameters (``case``, ``data_path``, ``friction``, ...); its figures go
        into the page only (``output_dir`` None).
    out : str or Path
        The page to write (atomically, when the notebook succeeded): no code, the run's header,
        a link to the report index only where one stands beside it.

    Returns
    -------
    Path

    Raises
    ------
    DataError
        The notebook failed: the cell and the error named, nothing written.
    """
    import papermill
    from papermill.exceptions import PapermillExecutionError

    out = Path(out)
    with tempfile.TemporaryDirectory() as folder:
        executed = Path(folder) / CASE_NOTEBOOK.name
        try:
            nb = papermill.execute_notebook(
                str(CASE_NOTEBOOK),
                str(executed),
                parameters={**params, "output_dir": None},
                kernel_name=kernel_name(),
                cwd=str(NOTEBOOK_DIR),
                progress_bar=False,
                log_output=False,
            )
        except PapermillExecutionError as exc:
            raise DataError(
                f"{out}: not written: the case report failed in cell {exc.cell_index}: {exc.ename}: "
                f"{exc.evalue.splitlines()[0] if exc.evalue else ''}"
            ) from None
        export_html(nb, out, hide_code=True)
    return out


def _record_final_folder(nb, params, out, kernel):
    """Make the executed notebook name the report folder it ends up in, not the build folder.

    The notebook ran with ``output_dir`` = ``build`` (it writes there); what it records (the
    injected parameters cell, papermill's metadata) names ``out``, so re-running it writes there.
    """
    from papermill.translators import translate_parameters

    final = {k: (str(out) if k == "output_dir" else v) for k, v in params.items()}
    for cell in nb.cells:
        if "injected-parameters" in cell.metadata.get("tags", []):
            cell.source = translate_parameters(kernel, "python", final, "Parameters")
    meta = nb.metadata.get("papermill", {})
    if "parameters" in meta:
        meta["parameters"] = final
    if meta.get("output_path"):
        meta["output_path"] = str(out / Path(meta["output_path"]).name)
    return nb


def _readable(folder):
    """Give the build folder (``mkdtemp`` makes it 700) the mode of any generated folder."""
    os.chmod(folder, default_mode(directory=True))


def build_report(fast=False, out=None, only=None):
    """Execute the notebooks and write the report; returns a process exit status."""
    import nbformat
    import papermill
    from papermill.exceptions import PapermillExecutionError

    out = Path(out) if out is not None else REPORT_DIR
    books = numbered_notebooks(only)
    if not books:
        print("report: no numbered notebooks found", file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    _readable(build := Path(tempfile.mkdtemp(prefix=".reports-build-", dir=out.parent)))
    kernel = kernel_name()
    print(f"report: {len(books)} notebooks, kernel {kernel}, building in {build}", flush=True)
    pages = []
    started = time.perf_counter()
    for number, book in enumerate(books, start=1):
        t0 = time.perf_counter()
        print(f"[{number}/{len(books)}] {book.name} ...", flush=True)
        declared = _declared_parameters(book)
        params = {"output_dir": str(build)} if "output_dir" in declared else {}
        if not fast:
            params.update({k: v for k, v in FULL_PARAMETERS.get(book.stem, {}).items() if k in declared})
        executed = build / book.name
        try:
            nb = papermill.execute_notebook(
                str(book),
                str(executed),
                parameters=params,
                kernel_name=kernel,
                cwd=str(NOTEBOOK_DIR),
                progress_bar=False,
                log_output=False,
            )
        except PapermillExecutionError as exc:
            failed = out.parent / ".reports-failed"
            shutil.rmtree(failed, ignore_errors=True)
            build.rename(failed)
            print(
                f"report failed: {book.relative_to(ROOT)}, cell {exc.cell_index} "
                f"(execution count {exc.exec_count}): {exc.ename}: {exc.evalue}\n"
                f"  the executed notebook is in {failed / book.name}; "
                f"the previous report in {out} is unchanged",
                file=sys.stderr,
            )
            return 1
        nb = _record_final_folder(nb, params, out.resolve(), kernel)
        nbformat.write(nb, str(executed))
        page, title = build / f"{book.stem}.html", title_of(nb, book.stem)
        export_html(nb, page, title, index_link=True)
        pages.append((book.stem, title, page.name, executed.name))
        print(f"[{number}/{len(books)}] {book.name} done in {time.perf_counter() - t0:.1f} s", flush=True)
    write_index(build, pages, fast=fast)
    keep_campaign(out, build)
    # Swap in the new report only now that every notebook succeeded.
    old = out.parent / ".reports-old"
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        out.rename(old)
    build.rename(out)
    shutil.rmtree(old, ignore_errors=True)
    print(f"report: {out / 'index.html'} ({time.perf_counter() - started:.0f} s)", flush=True)
    return 0


# --- stored outputs -----------------------------------------------------------------------


def strip_images(nb):
    """The stored-output policy: keep text outputs, drop image payloads (nbval skips them)."""
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        cell.metadata.pop("execution", None)
        for output in cell.get("outputs", []):
            data = output.get("data")
            if data:
                for key in [k for k in data if k.startswith("image/")]:
                    del data[key]
            meta = output.get("metadata")
            if meta:  # an image's own metadata (its size, its alternative text) goes with it
                for key in [k for k in meta if k.startswith("image/")]:
                    del meta[key]
    return nb


def refresh_notebooks(only=None):
    """Re-execute notebooks in place with their stored parameters; keep text outputs only."""
    import nbformat
    from nbclient import NotebookClient

    kernel = kernel_name()
    for book in numbered_notebooks(only):
        t0 = time.perf_counter()
        nb = nbformat.read(str(book), as_version=4)
        NotebookClient(
            nb, kernel_name=kernel, timeout=1800, resources={"metadata": {"path": str(NOTEBOOK_DIR)}}
        ).execute()
        nb.metadata["kernelspec"] = {
            "name": KERNEL,
            "display_name": f"Python 3.11 ({KERNEL})",
            "language": "python",
        }
        nbformat.write(strip_images(nb), str(book))
        print(f"refreshed {book.name} in {time.perf_counter() - t0:.1f} s", flush=True)
    return 0
