"""The report as a reader opens it: headless Chromium on a fast build of reports/.

Needs Debian's ``chromium`` (``tests/setup_browser.sh`` installs it; ``.ci/run``
runs that first). The report is built with each notebook's fast parameters
into a temporary folder and served on loopback (``WORKBOOK_TEST_REPORT=reports``: test a report
already built by ``make report-fast`` instead). The explorer is also measured
live in JupyterLab (Chrome DevTools Protocol over tornado's websocket client),
at a 1280x720 window.
"""

import base64
import functools
import html.parser
import http.server
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

import nbformat
import pytest
from tornado.ioloop import IOLoop
from tornado.websocket import websocket_connect

from lib.gap.model import effects
from lib.workbook import index_page
from lib.workbook.report import kernel_name, numbered_notebooks
from lib.workbook.words import effect_id_pattern

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (tests/setup_browser.sh)"),
]


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    """Static files on loopback; a browser closing a connection early is not an error here."""

    def log_message(self, *args):
        pass

    def handle(self):
        try:
            super().handle()
        except (BrokenPipeError, ConnectionResetError):
            pass


@pytest.fixture(scope="module")
def served_report(tmp_path_factory):
    built = os.environ.get("WORKBOOK_TEST_REPORT")  # a report already built with --fast: test that one
    if built:
        yield from serve(Path(built).resolve())
        return
    out = tmp_path_factory.mktemp("report") / "reports"
    # Without pytest's variable the kernels capture their output as under `make report` (ipykernel
    # leaves its file descriptors alone under pytest), so a progress bar would show as it would there.
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_CURRENT_TEST"}
    proc = subprocess.run(
        [sys.executable, "-m", "lib", "report", "--fast", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=2400,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "report: " in proc.stdout and (out / "index.html").exists()
    yield from serve(out)


def serve(out):
    """``(folder, its URL)`` while the folder is served on loopback."""
    handler = functools.partial(QuietHandler, directory=str(out))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield out, f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()


def dump_dom(url, tmp_path, width=1280, height=900):
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    proc = subprocess.run(
        [
            CHROMIUM,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            "--virtual-time-budget=10000",
            "--dump-dom",
            url,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


class Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.images, self.body, self.claim_rows = [], [], {}, 0
        self.title, self.link_texts, self.captions = None, {}, []
        self._in = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        if tag == "body":
            self.body = attrs
        if tag == "tr" and "claim" in attrs.get("class", "").split():
            self.claim_rows += 1
        if self._in is None and (tag in ("title", "figcaption") or (tag == "a" and attrs.get("href"))):
            self._in, self._text, self._href = tag, "", attrs.get("href")

    def handle_data(self, data):
        if self._in:
            self._text += data

    def handle_endtag(self, tag):
        if tag != self._in:
            return
        if tag == "title":
            self.title = self._text.strip()
        elif tag == "figcaption":
            self.captions.append(" ".join(self._text.split()))
        elif tag == "a":
            self.link_texts[self._href] = self._text.strip()  # the last link: the index's notebook list
        self._in = None

    def image_widths(self):
        return [int(w) for w in self.body["data-image-widths"].split(",") if w]


def parse(text):
    page = Page()
    page.feed(text)
    return page


def check_links(base, page):
    for href in page.links:
        if href.startswith("#"):
            continue
        url = urllib.parse.urljoin(base, href)
        assert url.startswith(base), f"link leaves the report: {href}"
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200, href


def test_index_loads_every_image_has_a_row_per_claim_and_working_links(served_report, tmp_path):
    out, base = served_report
    page = parse(dump_dom(base + "index.html", tmp_path))
    assert int(page.body["data-images"]) >= 10
    assert page.body["data-broken-images"] == "0"
    claims = sum(len(json.loads(p.read_text())["rows"]) for p in (out / "claims").glob("*.json"))
    assert claims >= 6 and page.claim_rows == claims
    assert any(h.endswith(".html") and h != "index.html" for h in page.links)
    check_links(base, page)


def test_index_shows_the_posterior_with_the_credible_set_and_the_power(served_report, tmp_path):
    out, base = served_report
    text = dump_dom(base + "index.html", tmp_path)
    assert 'id="posterior"' in text and 'id="phase-posterior"' in text
    rows = re.findall(
        r'<tr class="model" data-effect="(\w+)" data-posterior="([0-9.]+)"><td>([^<]+)</td>'
        r"<td>[^<]+</td><td>(yes)?</td>",
        text,
    )
    verdict = json.loads((out / "verdict.json").read_text())
    assert {r[0] for r in rows} == set(verdict["posterior"]) and len(rows) == 6
    assert sum(float(r[1]) for r in rows) == pytest.approx(1.0, abs=1e-3)
    assert [r[0] for r in rows if r[3]] == sorted(
        verdict["credible_set"], key=lambda k: -verdict["posterior"][k]
    )
    assert {r[2] for r in rows} == {effects.display_name(r[0]) for r in rows}  # named in words


def test_index_shows_the_verdict_the_anomalous_accidents_and_the_crash_test_check(served_report, tmp_path):
    out, base = served_report
    text = dump_dom(base + "index.html", tmp_path)
    verdict = json.loads((out / "verdict.json").read_text())
    assert f"Verdict: <b>{verdict['verdict']}</b>" in text and 'id="robust-verdict"' in text
    cases = re.findall(r'<tr class="anomalous"><td>(\d+)</td>', text)
    assert [int(c) for c in cases] == [a["case"] for a in verdict["anomalous_cases"]]
    assert 'id="external-check"' in text and "SAE 931842" in text


def test_a_notebook_page_renders_its_figures_with_code_folded(served_report, tmp_path):
    out, base = served_report
    text = dump_dom(base + "03_friction_pre_impact.html", tmp_path)
    page = parse(text)
    assert int(page.body["data-images"]) >= 2 and page.body["data-broken-images"] == "0"
    assert "<details" in text and "wb-code" in text  # code hidden by default, can be shown
    check_links(base, page)


# --- titles, folds, figures, the folder it records -------------------------------------------


def pages_of(base, tmp_path):
    index = parse(dump_dom(base + "index.html", tmp_path))
    return index, {h: t for h, t in index.link_texts.items() if re.fullmatch(r"\d\d_\w+\.html", h)}


def test_every_page_has_its_notebooks_title(served_report, tmp_path):
    out, base = served_report
    _, pages = pages_of(base, tmp_path)
    assert len(pages) == 10
    for href, link_text in pages.items():
        page = parse(dump_dom(base + href, tmp_path))
        assert page.title == link_text and page.title.startswith(href[:2] + " · "), (href, page.title)


def test_the_campaign_claims_say_what_is_covered_and_of_how_many_runs(served_report):
    out, _ = served_report
    rows = json.loads((out / "claims" / "08_withheld_effect_check.json").read_text())["rows"]
    measured = rows[0]["measured"]
    assert re.search(r"\d+ blind runs: false alarms [\d.]+% of \d+ null tables", measured), measured
    assert re.search(r"credible set held the withheld effect in \d+% of \d+ runs", measured), measured
    assert re.search(r"false alarms \d+/\d+, flagged \d+, misfit alarm \d+%", rows[1]["measured"])


def test_index_figures_are_shown_readable_with_their_titles_as_captions(served_report, tmp_path):
    out, base = served_report
    index, _ = pages_of(base, tmp_path)
    recorded = {p.stem: json.loads(p.read_text())["caption"] for p in (out / "captions").glob("*.json")}
    assert len(recorded) == len(list((out / "figures").glob("*.png"))) >= 15
    widths = index.image_widths()
    assert len(widths) == len(recorded) and min(widths) >= 600, widths  # at a 1280 px window
    shown = {c.rsplit(" (", 1)[0] for c in index.captions}
    assert shown == set(recorded.values())
    assert "Fig. 2: friction of the striking car in the pre-impact phase" in shown
    assert sum(caption != name for name, caption in recorded.items()) == len(recorded)  # no file names


def test_notebook_page_figures_are_readable(served_report, tmp_path):
    out, base = served_report
    page = parse(dump_dom(base + "03_friction_pre_impact.html", tmp_path))
    assert page.image_widths() and min(page.image_widths()) >= 600


def test_no_empty_folds_and_one_parameters_fold(served_report, tmp_path):
    out, base = served_report
    text = dump_dom(base + "09_explorer.html", tmp_path)
    folds = re.findall(r'<details class="wb-code[^"]*"><summary>(.*?)</summary>(.*?)</details>', text, re.S)
    assert folds[0][0] == "parameters (set for this run: output_dir)"
    assert all(summary == "code" for summary, _ in folds[1:])
    for _, body in folds:
        assert re.sub(r"<[^>]+>", "", body).strip(), "an empty fold"
    assert text.count("# Parameters") == 1 and "# Parameters" in folds[0][1]
    assert f'"{out}"' in folds[0][1]  # the final folder, not the build folder


def test_the_explorer_page_shows_a_picture_where_the_widget_was(served_report, tmp_path):
    out, base = served_report
    text = dump_dom(base + "09_explorer.html", tmp_path)
    cells = text.split('class="jp-Cell jp-CodeCell')
    (widget_cell,) = [
        c for c in cells if re.search(r"panel</span><span class=\"o\">\.</span><span class=\"n\">show", c)
    ]
    output = widget_cell[widget_cell.index("jp-Cell-outputWrapper") :]
    assert re.search(r'<img [^>]*src="data:image/png;base64,', output)
    page = parse(text)
    assert page.body["data-broken-images"] == "0"


def test_the_case_report_has_its_interval_table_and_trajectory_and_is_linked(served_report, tmp_path):
    out, base = served_report
    index, pages = pages_of(base, tmp_path)
    assert pages["10_case_study.html"].startswith("10 · Case study")
    text = dump_dom(base + "10_case_study.html", tmp_path)
    page = parse(text)
    assert page.body["data-broken-images"] == "0" and int(page.body["data-images"]) >= 2
    table = re.search(r'<table[^>]*id="case-intervals".*?</table>', text, re.S)
    assert table, "the interval table"
    rows = re.findall(r"<tr>(.*?)</tr>", table.group(0), re.S)  # the header row has a style
    assert len(rows) == 6  # six outputs of the one answer asked for (its direction of evidence)
    assert all(len(re.findall(r"<td>", r)) == 9 for r in rows)  # quantity, unit, point, TM and TARM 3 each
    # The trajectory: the cell that draws it shows its picture on the page, and the index shows it.
    cells = text.split('class="jp-Cell jp-CodeCell')
    (cell,) = [c for c in cells if 'plots</span><span class="o">.</span><span class="n">trajectory' in c]
    assert re.search(r'<img [^>]*src="data:image/png;base64,', cell[cell.index("jp-Cell-outputWrapper") :])
    assert any(c.startswith("Case 8: top view") for c in index.captions), index.captions
    assert (out / "figures" / "10_trajectory.png").exists() and (out / "figures" / "10_tornado.png").exists()


def test_report_records_its_final_folder_and_is_readable(served_report):
    out, _ = served_report
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # not mkdtemp's 700
    for path in out.rglob("*"):
        want = (0o777 if path.is_dir() else 0o666) & ~umask
        assert path.stat().st_mode & 0o777 == want, path
        if path.suffix in (".ipynb", ".html", ".json"):
            assert ".reports-build-" not in path.read_text(), path
    nb = nbformat.read(out / "09_explorer.ipynb", as_version=4)
    (injected,) = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert f'output_dir = "{out}"' in injected.source


# --- the report as a first-time reader meets it ------------------------------------------------

PAGES = [f"{book.stem}.html" for book in numbered_notebooks()]

# Pages whose notebooks other engineers are bringing to these rules (the suite stays green until
# they have): {(check, page): what still fails there, and whose it is}.
OWNED_ELSEWHERE = {}


def owned(check, pages):
    """``pages`` as parameters, the ones another engineer still owes for ``check`` marked xfail."""
    marked = []
    for page in pages:
        why = OWNED_ELSEWHERE.get((check, page))
        marks = [pytest.mark.xfail(reason=why, strict=False)] if why else []
        marked.append(pytest.param(page, marks=marks, id=page))
    return marked


@pytest.fixture(scope="module")
def measured(served_report, tmp_path_factory):
    """Every page (and the index) as the browser laid it out at 1280 and at 800 px: ``{(page, w)}``."""
    _, base = served_report
    folder = tmp_path_factory.mktemp("dom")
    cache = {}

    def at(page, width):
        if (page, width) not in cache:
            cache[(page, width)] = parse(dump_dom(base + page, folder, width=width, height=900))
        return cache[(page, width)]

    return at


def reader_text(markup):
    """What a reader reads on a page: its text and images' alternative text, without code or JSON.

    Code is the folded cell inputs and ``<code>`` spans (an identifier named as such); JSON and
    scripts are never shown.
    """
    from bs4 import BeautifulSoup

    soup = BeautifulSoup(markup, "html.parser")
    for tag in soup.select("script, style, details.wb-code, code"):
        tag.decompose()
    alts = [img.get("alt") or "" for img in soup.find_all("img")]
    return "\n".join([soup.get_text(" "), *alts])


WHAT_WE_FOUND = [
    "The baseline does not fit the 18 accidents (its misfit p = 0.025), and the most probable "
    "explanation, restitution_speed, does not repair it: the primary answer is that the misfit "
    "is unexplained, and it rests on cases 2 and 8.",
    "Sensitivity check, with an allowance for outlying accidents: cases 2, 8 and 13 come out as "
    "outliers and the rest fit with no effect (misfit p = 0.150).",
    "Sensitivity check, without case 2 or without cases 2 and 8: nothing is named.",
    "The restitution law's decay, 0.193 s/m [0.171, 0.199], lies at the top of its range of 0 to "
    "0.2 s/m, and its e0 = 0.50 at the top of 0 to 0.5.",
]
"""Sentences of the length and kind the diagnosis records as ``found`` (notebook 07)."""


def test_index_opens_with_what_we_found_in_the_first_screen(served_report, tmp_path):
    out, _ = served_report
    build = tmp_path / "build"
    for folder in ("claims", "captions", "figures"):
        if (out / folder).exists():
            shutil.copytree(out / folder, build / folder)
    verdict_path = out / "verdict.json"
    verdict = json.loads(verdict_path.read_text()) if verdict_path.exists() else {"summary": "No summary."}
    (build / "verdict.json").write_text(json.dumps({**verdict, "found": WHAT_WE_FOUND}))
    pages = [(p[:-5], p[:-5], p, p[:-5] + ".ipynb") for p in PAGES]
    index_page.write_index(build, pages, fast=True)
    text = dump_dom((build / "index.html").as_uri(), tmp_path, width=1280, height=900)
    page = parse(text)
    top, bottom, width, height = (int(v) for v in page.body["data-found"].split(","))
    assert width == 1280 and height <= 900  # the window's 900 px less the browser's own bars
    assert bottom <= height, f"the box ends at {bottom} px, below the first screen of {height} px"
    assert top < text.index('id="claims"') and text.index('id="found"') < text.index('id="claims"')
    box = re.search(r'<section id="found">(.*?)</section>', text, re.S).group(1)
    shown = [" ".join(re.sub(r"<[^>]+>", "", li).split()) for li in re.findall(r"<li>(.*?)</li>", box, re.S)]
    assert len(shown) == len(WHAT_WE_FOUND) and shown[0].startswith("The baseline does not fit")
    assert "restitution falls with speed" in shown[0] and not effect_id_pattern().search(box)


def test_index_says_what_was_found_on_the_real_run_too(served_report, measured):
    out, _ = served_report
    page = measured("index.html", 1280)
    top, bottom, _, height = (int(v) for v in page.body["data-found"].split(","))
    assert bottom <= height, (top, bottom)
    text = (out / "index.html").read_text()
    box = re.search(r'<section id="found">(.*?)</section>', text, re.S).group(1)
    verdict_path = out / "verdict.json"
    if verdict_path.exists():  # the diagnosis' own sentences, or its summary's first ones
        assert len(re.findall(r"<li>", box)) >= 2
    assert 'id="glossary"' in text and all(f"<dt>{term}</dt>" in text for term in ("baseline", "yardstick"))


@pytest.mark.parametrize("page", owned("progress", PAGES))
def test_no_page_shows_progress_bars_or_stderr(measured, served_report, page):
    out, _ = served_report
    dom = measured(page, 1280)
    assert dom.body["data-stderr-outputs"] == "0", f"{page}: stderr outputs"
    assert dom.body["data-progress-outputs"] == "0", f"{page}: progress-bar text"
    text = (out / page).read_text()
    assert not re.search(r'<div[^>]*data-mime-type="application/vnd.jupyter.stderr"', text) and not re.search(
        r"\d+%\|[#\s]*\|", text
    )


@pytest.mark.parametrize("page", owned("images", ["index.html", *PAGES]))
def test_every_image_is_600px_wide_at_1280_with_its_title_as_alt_text(measured, page):
    dom = measured(page, 1280)
    widths = dom.image_widths()
    alts = json.loads(dom.body["data-image-alts"])
    assert len(widths) == len(alts) == int(dom.body["data-images"])
    assert not widths or min(widths) >= 600, f"{page}: image widths {widths}"
    for alt in alts:
        assert alt and alt.strip(), f"{page}: an image without alternative text"
        assert alt != "No description has been provided for this image", page
        assert not alt.startswith("a figure of the section"), f"{page}: a figure without a title: {alt}"


@pytest.mark.parametrize("page", owned("readable", ["index.html", *PAGES]))
def test_every_image_is_shown_at_a_readable_scale_at_800(measured, page):
    # A notebook's figure is drawn at 100 dpi, the index's at 120: at 800 px each is shown at no
    # less than 60 % of its 100-dpi size (a 10 pt label stays 8 px or more).
    dom = measured(page, 800)
    shown = dom.image_widths()
    natural = [int(w) for w in dom.body["data-image-natural-widths"].split(",") if w]
    dpi = 120 if page == "index.html" else 100
    small = [(s, n) for s, n in zip(shown, natural, strict=True) if s < 0.6 * n * 100 / dpi]
    assert not small, f"{page}: shown at / own width {small}"


@pytest.mark.parametrize("page", owned("overflow", ["index.html", *PAGES]))
def test_nothing_is_wider_than_its_box_at_800(measured, page):
    dom = measured(page, 800)
    assert dom.body["data-overflow-count"] == "0", json.loads(dom.body["data-overflow"])
    assert json.loads(dom.body["data-wrapped-text-tables"]) == [], f"{page}: text tables that wrap"


@pytest.mark.parametrize("page", owned("words", ["index.html", *PAGES]))
def test_pages_say_no_issue_numbers_and_name_effects_in_words(served_report, page):
    out, _ = served_report
    text = reader_text((out / page).read_text())
    issues = re.findall(r".{0,40}\bissues? \d.{0,20}", text, re.I)
    assert not issues, f"{page}: {issues}"
    ids = [m.group(0) for m in effect_id_pattern().finditer(text)]
    context = [text[max(m.start() - 30, 0) : m.end() + 10] for m in effect_id_pattern().finditer(text)]
    assert not ids, f"{page}: effect identifiers outside code: {context[:5]}"


def test_the_page_checks_can_fail():
    # The reader's text keeps what a page says and drops its code; the patterns find what they must.
    markup = (
        '<p>named struck_rolling (issue 4)</p><details class="wb-code"><pre>lockup_delay</pre></details>'
        '<code>speed_bias</code><img alt="restitution_speed law">'
    )
    text = reader_text(markup)
    assert [m.group(0) for m in effect_id_pattern().finditer(text)] == ["struck_rolling", "restitution_speed"]
    assert re.search(r"\bissues? \d", text)


# --- the explorer live in JupyterLab at a 1280x720 window ----------------------------------------

PANEL_NOTEBOOK = """from lib import data, tarm
from lib.workbook.panel import Explorer
accidents, vehicles = data.load_accidents(), data.load_vehicles()
panel = Explorer(accidents, vehicles, fits=tarm.reconstruct(accidents, vehicles), case=2)
panel.load("TM")  # clamps e = 1.12: the notes line is shown
panel.show()"""

MEASURE = """(() => {
  const panel = document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden) .widget-vbox');
  if (!panel) return null;
  panel.scrollIntoView({block: 'start'});
  const box = e => {
    const b = e.getBoundingClientRect();
    return {top: b.top, bottom: b.bottom, width: b.width};
  };
  const cut = e => e.scrollWidth > e.clientWidth + 1;
  return {
    panel: box(panel),
    image: box(panel.querySelector('img')),
    toolbar: box(document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-NotebookPanel-toolbar')),
    statusbar: box(document.querySelector('#jp-main-statusbar')),
    tracks: [...panel.querySelectorAll('.widget-hslider .slider-container')].map(e => box(e).width),
    labelsCut: [...panel.querySelectorAll('.widget-label')].filter(cut).map(e => e.textContent),
    buttonsCut: [...panel.querySelectorAll('.widget-button')].filter(cut).map(e => e.textContent),
    rowsScroll: [...panel.querySelectorAll('.widget-hbox, .widget-vbox')].filter(cut).length,
    notes: panel.innerText.includes('restitution e 1.120 is outside'),
  };
})()"""


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DevTools:
    """Headless Chromium driven over the DevTools Protocol (one page)."""

    def __init__(self, tmp_path, width, height):
        self.log = tmp_path / "chromium.log"
        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={tmp_path / 'cdp-profile'}",
                f"--window-size={width},{height}",
                "--remote-debugging-port=0",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=self.log.open("w"),
        )
        self.n = 0

    async def connect(self):
        for _ in range(200):
            found = re.search(r"DevTools listening on ws://127.0.0.1:(\d+)/", self.log.read_text())
            if found:
                break
            time.sleep(0.05)
        targets = json.load(
            urllib.request.urlopen(f"http://127.0.0.1:{found.group(1)}/json/list", timeout=10)
        )
        (page,) = [t for t in targets if t["type"] == "page"]
        self.ws = await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=100_000_000)

    async def call(self, method, **params):
        self.n += 1
        self.ws.write_message(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            message = json.loads(await self.ws.read_message())
            if message.get("id") == self.n:
                return message.get("result", {})

    async def js(self, expression):
        result = await self.call(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        return result["result"].get("value")

    async def wait_for(self, expression, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if await self.js(expression):
                return True
            time.sleep(0.5)
        return False

    def close(self):
        self.proc.terminate()
        self.proc.wait(timeout=30)


@pytest.fixture()
def jupyterlab(tmp_path):
    """JupyterLab on loopback, with its own settings, on a folder holding the panel's notebook."""
    folder = tmp_path / "nb"
    folder.mkdir()
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(PANEL_NOTEBOOK)]
    nb.metadata["kernelspec"] = {"name": kernel_name(), "display_name": "workbook", "language": "python"}
    nbformat.write(nb, folder / "panel.ipynb")
    env = dict(os.environ)
    for name in (
        "JUPYTER_CONFIG_DIR",
        "JUPYTER_DATA_DIR",
        "JUPYTERLAB_SETTINGS_DIR",
        "JUPYTERLAB_WORKSPACES_DIR",
    ):
        env[name] = str(tmp_path / name.lower())
    port = free_port()
    args = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        f"--port={port}",
        "--ServerApp.token=",
        "--ServerApp.password=",
        f"--notebook-dir={folder}",
    ]
    if os.geteuid() == 0:
        args.append("--allow-root")
    server = subprocess.Popen(
        args, env=env, stdout=subprocess.DEVNULL, stderr=(tmp_path / "lab.log").open("w")
    )
    try:
        for _ in range(120):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status", timeout=2)
                break
            except OSError:
                time.sleep(0.5)
        yield f"http://127.0.0.1:{port}/lab/tree/panel.ipynb?reset"
    finally:
        server.terminate()
        server.wait(timeout=60)


def test_the_explorer_fits_a_1280x720_window_in_jupyterlab(jupyterlab, tmp_path):
    async def run():
        browser = DevTools(tmp_path, 1280, 720)
        try:
            await browser.connect()
            await browser.call("Page.navigate", url=jupyterlab)
            visible = ".jp-NotebookPanel:not(.lm-mod-hidden)"
            assert await browser.wait_for(f"!!document.querySelector('{visible} .jp-CodeCell')", 120)
            time.sleep(2)
            # Run the cell: Shift+Enter in the notebook (command mode, its first cell selected).
            await browser.js(f"document.querySelector('{visible} .jp-Notebook').focus()")
            for kind in ("keyDown", "keyUp"):
                await browser.call(
                    "Input.dispatchKeyEvent",
                    type=kind,
                    key="Enter",
                    code="Enter",
                    windowsVirtualKeyCode=13,
                    modifiers=8,
                )
            assert await browser.wait_for(f"!!document.querySelector('{visible} .widget-vbox img[src]')", 240)
            time.sleep(1)
            layout = await browser.js(MEASURE)
            shot = await browser.call("Page.captureScreenshot", format="png")
            (tmp_path / "jupyterlab.png").write_bytes(base64.b64decode(shot["data"]))
            return layout
        finally:
            browser.close()

    m = IOLoop.current().run_sync(run, timeout=600)
    assert m is not None
    # Equal, usable tracks (they were 42-125 px), nothing cut, no row scrolling sideways.
    assert len(m["tracks"]) == 8 and max(m["tracks"]) - min(m["tracks"]) < 1 and min(m["tracks"]) >= 180, m[
        "tracks"
    ]
    assert m["labelsCut"] == [] and m["buttonsCut"] == [] and m["rowsScroll"] == 0, m
    assert m["notes"]  # the clamp of case 2's restitution is said
    # Scrolled to its top, the whole panel, figure and speed plot included, is above the status bar.
    assert m["panel"]["top"] <= m["toolbar"]["bottom"] + 20
    assert m["image"]["bottom"] <= m["statusbar"]["top"], m


# --- the case report built alone (python -m lib case --html --pdf) -------------------------------


@pytest.fixture(scope="module")
def case_page_alone(tmp_path_factory):
    folder = tmp_path_factory.mktemp("case")
    page, pdf = folder / "case8.html", folder / "case8.pdf"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "lib",
            "case",
            "--case",
            "8",
            "--test-skid",
            "20",
            "40",
            "--but-for-limit",
            "40",
            "--reaction-time",
            "1.0",
            "1.5",
            "--samples",
            "2000",
            "--json",
            "--html",
            str(page),
            "--pdf",
            str(pdf),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=1200,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return page, pdf, json.loads(proc.stdout)


def test_the_case_page_built_alone_has_no_code_its_run_header_and_valid_links(case_page_alone, tmp_path):
    page, _, out = case_page_alone
    text = dump_dom(page.as_uri(), tmp_path)
    parsed = parse(text)
    # Every code cell without its input (a Markdown cell's rendered text sits in a jp-InputArea too),
    # no prompt element, no "In [5]" (the stylesheet names the classes: element classes are read)
    classes = re.findall(r'<div class="([^"]*)"', text)
    code_cells = [c.split() for c in classes if "jp-CodeCell" in c.split()]
    assert code_cells and all("jp-mod-noInput" in c for c in code_cells)
    assert not any("jp-InputPrompt" in c.split() for c in classes)
    assert not re.search(r"In&nbsp;\[\d+\]|In \[\d+\]:", text)
    assert not re.search(r"<details[^>]*wb-code", text) and "import matplotlib" not in text  # no code, folded
    assert (
        "Case report: accident 8" in text and out["run"]["input_hash"] in text and out["run"]["date"] in text
    )
    assert parsed.body["data-broken-images"] == "0" and int(parsed.body["data-images"]) >= 3
    assert "index.html" not in parsed.links  # no link to a report index that is not there
    for href in parsed.links:
        if href.startswith("#"):
            continue
        target = urllib.parse.urljoin(page.as_uri(), href)
        assert target.startswith("file:") and Path(urllib.parse.urlparse(target).path).exists(), href


def test_the_case_pdf_opens_and_its_first_page_shows_the_run_header(case_page_alone):
    from pypdf import PdfReader

    _, pdf, out = case_page_alone
    reader = PdfReader(str(pdf))
    assert len(reader.pages) >= 2
    first = " ".join(reader.pages[0].extract_text().split())
    assert "Case report: accident 8" in first
    assert out["run"]["input_hash"] in first and out["run"]["version"] in first
