"""The course's website (`make site`, instructor/site.py), built from a fresh clone of this repository
(so only committed files count), once for the module: the student site and the instructor's
(`make site SOLUTIONS=1`), each built in one Sphinx run that executes the 7 notebooks.

- every notebook is a page, in the course's order in the navigation bar, with a search box, a link
  that downloads that notebook exactly as released, and the release's two commands to run it;
- the student site holds no line of a solution region or hidden-test region of solutions/ (the
  release's own check, tests/test_release.py's `secret_lines`), no marker, no explanation held back
  for feedback (after_grading cells), and its course.zip is the release (no keys, no solutions/);
  a LivePlot shows its figure and the note to open the notebook;
- the instructor's site holds every explanation and the worked solutions, and no hidden test;
- in headless Chromium (Debian's, driven by Playwright as in tests/test_browser.py), at a laptop's
  1366x768 and a phone's 390x844, every page of the student site: no console error, every formula
  typeset (no MathJax error), no request to any other host (every request is intercepted), every
  animation plays (its frame changes after Play), every figure inside the page's width.
"""

from __future__ import annotations

import functools
import html.parser
import json
import re
import subprocess
import sys
import threading
import time
import zipfile
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import urlparse

import nbformat
import pytest

from test_browser import browser, screenshot_on_failure  # noqa: F401 -- the fixture: Debian's Chromium, as the other browser tests drive it
from test_release import MARKERS, _cells, _git, _generic, _region_lines, must_write, secret_lines

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
ARTIFACTS = REPO / "test-artifacts" / "site"
VIEWPORTS = {"laptop": {"width": 1366, "height": 768}, "phone": {"width": 390, "height": 844}}


@pytest.fixture(scope="module")
def sites(tmp_path_factory):
    """The student site and the instructor's, built in a fresh clone; their build times (s) in `seconds`."""
    base = tmp_path_factory.mktemp("site")
    clone = base / "clone"
    _git("clone", "--quiet", str(REPO), str(clone), cwd=base)
    built, seconds, running = {}, {}, {}
    started = time.perf_counter()
    for name, flags in (("student", []), ("instructor", ["--solutions"])):    # the two builds side by side
        built[name] = base / name
        running[name] = subprocess.Popen([sys.executable, "instructor/site.py", "--out", str(built[name]), *flags],
                                         cwd=clone, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for name, process in running.items():
        output, _ = process.communicate(timeout=3600)
        seconds[name] = time.perf_counter() - started
        assert process.returncode == 0, f"make site ({name}) failed:\n{output}"
        print(output.strip())
    print(f"site build times: {json.dumps({k: round(v) for k, v in seconds.items()})} s")
    return SimpleNamespace(clone=clone, seconds=seconds, **built)


def _assignments(clone: Path) -> list[str]:
    return sorted(p.parent.name for p in clone.glob("notebooks/[0-9][0-9]_*/*.ipynb"))


def _page(site: Path, assignment: str) -> Path:
    return site / "notebooks" / assignment / f"{assignment}.html"


class _Text(html.parser.HTMLParser):
    """The text of a page as it reads, line by line (code blocks keep their lines); scripts and styles left out."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.parts, self._skip = [], 0

    def handle_starttag(self, tag, attrs):
        if tag in ("script", "style"):
            self._skip += 1
        elif tag in ("p", "div", "br", "li", "tr", "pre", "h1", "h2", "h3", "h4", "td", "th"):
            self.parts.append("\n")

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self._skip -= 1

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)


def page_text(path: Path) -> str:
    parser = _Text()
    parser.feed(path.read_text(encoding="utf-8"))
    return "".join(parser.parts)


def _words(text: str, markdown: bool = False) -> str:
    """Text reduced to its words, for comparing markdown (`markdown`) with the page it became."""
    if markdown:
        text = re.sub(r"<[^>\n]+>", " ", text)                   # raw HTML in markdown
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)   # links: their text
    return " ".join(re.findall(r"[A-Za-z0-9]+", text))


def _site_files(site: Path):
    return sorted(p for p in site.rglob("*") if p.is_file() and p.suffix in (".html", ".ipynb", ".txt", ".js", ".json")
                  and "_static" not in p.parts)


def explanations(clone: Path) -> list[str]:
    """The after_grading cells of solutions/, as words (their first 25, enough to be unique)."""
    found = []
    for notebook in sorted(clone.glob("solutions/[0-9][0-9]_*/*.ipynb")):
        for cell in nbformat.read(str(notebook), as_version=4).cells:
            if isinstance(cell.metadata.get("course"), dict) and cell.metadata["course"].get("after_grading"):
                found.append(" ".join(_words(cell.source, markdown=True).split()[:25]))
    return found


# --- what the pages hold -------------------------------------------------------------------

def test_every_notebook_is_a_page_in_course_order_with_its_download_and_how_to_run_it(sites):
    clone, site = sites.clone, sites.student
    assignments = _assignments(clone)
    assert len(assignments) == 7
    index = (site / "index.html").read_text(encoding="utf-8")
    nav = re.findall(r'href="notebooks/(\d\d_\w+)/\1\.html"', index)
    assert list(dict.fromkeys(nav)) == assignments, nav
    assert (site / "search.html").is_file() and (site / "searchindex.js").is_file()
    assert 'action="search.html"' in index or "search.html" in index
    readme = (clone / "instructor" / "release_files" / "README.md").read_text(encoding="utf-8")
    commands = re.search(r"## Two commands.*?```\w*\n(.*?)```", readme, re.S).group(1)
    for assignment in assignments:
        page = _page(site, assignment).read_text(encoding="utf-8")
        link = f"../../_sources/notebooks/{assignment}/{assignment}.ipynb"
        assert f'href="{link}"' in page, f"{assignment}: no download link {link}"
        downloaded = (_page(site, assignment).parent / link).resolve()
        released = nbformat.read(str(downloaded), as_version=4)
        committed = nbformat.read(str(clone / "notebooks" / assignment / f"{assignment}.ipynb"), as_version=4)
        assert released.cells[:-1] == committed.cells, f"{assignment}: the download is not the released notebook"
        assert 'href="../../course.zip"' in page, assignment
        for line in commands.splitlines():
            command = line.split("#")[0].strip()
            assert f"<code>{command}</code>" in page, f"{assignment}: the page does not say {command!r}"
        assert "cell_output" in page and "data:image/png" in page or "<img" in page, f"{assignment}: no figure"
    with zipfile.ZipFile(site / "course.zip") as archive:
        names = archive.namelist()
    assert "course/course.py" in names and "course/notebooks/01_interaction_control/01_interaction_control.ipynb" in names
    assert not [n for n in names if "/keys/" in n or "solutions/" in n or "instructor/" in n]


def test_the_student_site_holds_no_answer_and_no_explanation(sites):
    clone, site = sites.clone, sites.student
    secret = secret_lines(clone)
    assert len(secret) > 100, "the solution regions were not found"
    found = []
    for path in _site_files(site):
        text = page_text(path) if path.suffix == ".html" else path.read_text(encoding="utf-8", errors="replace")
        where = path.relative_to(site)
        found += [f"{where}: marker {m}" for m in MARKERS if m in text]
        found += [f"{where}: {line.strip()!r}" for line in text.splitlines() if line.strip() in secret]
    assert not found, "the student site holds answers:\n" + "\n".join(found)
    kept = explanations(clone)
    assert len(kept) >= 7, "the explanations were not found"
    words = {path: _words(page_text(path)) for path in site.rglob("*.html")}
    shown = [(e, str(p.relative_to(site))) for e in kept for p, w in words.items() if e in w]
    assert not shown, f"the student site holds explanations given after grading: {shown}"


def test_a_widget_shows_its_figure_and_the_note_to_open_the_notebook(sites):
    pages = {a: _page(sites.student, a).read_text(encoding="utf-8") for a in _assignments(sites.clone)}
    with_widget = [a for a, page in pages.items() if "course-static-widget" in page]
    assert "05_direct_force_control" in with_widget, with_widget
    for assignment in with_widget:
        page = pages[assignment]
        assert "Open the notebook to move the sliders" in page
        note = page.index("course-static-widget")
        assert page.rfind("<img", 0, note) > page.rfind("cell_output", 0, note), f"{assignment}: no figure above the note"
    # no widget view (its JavaScript would come from a CDN, and no kernel moves it)
    assert not any("application/vnd.jupyter.widget-view" in page for page in pages.values())


def _hidden_only_lines(clone: Path) -> set[str]:
    """Lines of the hidden-test regions that appear nowhere else in solutions/ or notebooks/."""
    hidden, elsewhere = set(), set()
    for notebook in sorted(clone.glob("solutions/[0-9][0-9]_*/*.ipynb")):
        hidden |= _region_lines(notebook, "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")
        for cell in _cells(notebook):
            source = re.sub(r"### BEGIN HIDDEN TESTS.*?### END HIDDEN TESTS", "", "".join(cell["source"]), flags=re.S)
            elsewhere |= {line.strip() for line in source.splitlines()}
    names = must_write(clone)
    return {line for line in hidden - elsewhere if not _generic(line, names)}


def test_the_instructor_site_holds_solutions_and_explanations_and_no_hidden_test(sites):
    clone, site = sites.clone, sites.instructor
    words = " ".join(_words(page_text(p)) for p in site.rglob("*.html"))
    missing = [e for e in explanations(clone) if e not in words]
    assert not missing, f"explanations missing from the instructor's site: {missing}"
    lines = {line.strip() for p in site.rglob("notebooks/*/*.html") for line in page_text(p).splitlines()}
    solution = set()
    for notebook in sorted(clone.glob("solutions/[0-9][0-9]_*/*.ipynb")):
        solution |= _region_lines(notebook, "BEGIN SOLUTION", "END SOLUTION")
    assert len(solution & lines) > 0.9 * len(solution), sorted(solution - lines)[:20]
    hidden = _hidden_only_lines(clone)
    assert len(hidden) > 20, "the hidden-test regions were not found"
    leaked = sorted(hidden & {line.strip() for p in _site_files(site)
                              for line in (page_text(p) if p.suffix == ".html" else p.read_text(errors="replace")).splitlines()})
    assert not leaked, f"the instructor's site holds hidden tests: {leaked[:20]}"
    assert not [p for p in _site_files(site) if "BEGIN HIDDEN TESTS" in p.read_text(errors="replace")]
    assert not (site / "course.zip").exists()


def test_the_build_time_is_reasonable(sites):
    """Each site executes 7 notebooks once (a few minutes on a loaded 2-core machine)."""
    assert all(seconds < 1200 for seconds in sites.seconds.values()), sites.seconds


# --- in a browser ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def served(sites):
    """The student site on a local HTTP server: its address."""
    handler = functools.partial(_QuietHandler, directory=str(sites.student))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


class _QuietHandler(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


#: MathJax 3 on a page, once it has typeset: Sphinx's formulas (span.math / div.math), how many became a
#: typeset formula (mjx-container), MathJax's error nodes and undefined macros (noundefined draws them as
#: red mtext), and formulas left as TeX
MATH_JS = r"""async () => {
  const math = [...document.querySelectorAll('span.math.notranslate, div.math.notranslate')];
  if (!math.length) return {formulas: 0};
  if (!window.MathJax || !MathJax.startup || !MathJax.startup.promise) return {formulas: math.length, loaded: false};
  await MathJax.startup.promise;
  const errors = [...document.querySelectorAll('mjx-merror')].map(e => e.getAttribute('data-mjx-error') || e.textContent);
  for (const e of document.querySelectorAll('mjx-container mjx-mtext'))
    if (/red/.test(e.getAttribute('style') || '') && !e.closest('mjx-merror')) errors.push('undefined: ' + e.textContent);
  return {formulas: math.length, loaded: true, typeset: document.querySelectorAll('mjx-container').length, errors,
          untypeset: math.filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 80))};
}"""

FIGURES_JS = r"""() => {
  const width = document.documentElement.clientWidth;
  return [...document.querySelectorAll('.cell_output img, .animation img')].map(img => {
    const r = img.getBoundingClientRect();
    return {src: (img.getAttribute('src') || '').slice(0, 40), left: r.left, right: r.right, width: r.width,
            loaded: img.complete && img.naturalWidth > 0, page: width};
  });
}"""


def _pages(site: Path) -> list[str]:
    return ["index.html", "search.html"] + [str(_page(site, a).relative_to(site)) for a in _assignments_of(site)]


def _assignments_of(site: Path) -> list[str]:
    return sorted(p.name for p in (site / "notebooks").iterdir() if p.is_dir())


@pytest.mark.browser
@pytest.mark.parametrize("screen", sorted(VIEWPORTS))
def test_every_page_works_offline_in_a_browser(browser, served, sites, screen):
    local = urlparse(served).netloc
    context = browser.new_context(viewport=VIEWPORTS[screen])
    foreign, problems = [], []

    def route(request_route):
        url = urlparse(request_route.request.url)
        if url.scheme in ("http", "https", "ws", "wss") and url.netloc != local:
            foreign.append(request_route.request.url)
            request_route.abort()
        else:
            request_route.continue_()

    context.route("**/*", route)
    try:
        for path in _pages(sites.student):
            page = context.new_page()
            page.set_default_timeout(120_000)
            errors = []
            page.on("console", lambda message, errors=errors: message.type == "error" and errors.append(message.text))
            page.on("pageerror", lambda error, errors=errors: errors.append(str(error)))
            name, known = f"{screen}-{path.replace('/', '_')}", len(problems)
            with screenshot_on_failure(page, name, ARTIFACTS):
                page.goto(f"{served}/{path}", wait_until="load")
                math = page.evaluate(MATH_JS)
                if path.startswith("notebooks/") and not math["formulas"]:
                    problems.append(f"{path}: no formula found")
                if math["formulas"] and not math["loaded"]:
                    problems.append(f"{path}: MathJax did not load")
                elif math["formulas"]:
                    if math["errors"] or math["untypeset"]:
                        problems.append(f"{path}: formulas not typeset: {math['errors'] + math['untypeset']}")
                    if path.startswith("notebooks/") and not math["typeset"]:
                        problems.append(f"{path}: no formula typeset")
                problems += _animation_problems(page, path)
                page.wait_for_timeout(300)
                for figure in page.evaluate(FIGURES_JS):
                    if not figure["loaded"] or figure["left"] < -1 or figure["right"] > figure["page"] + 1:
                        problems.append(f"{path}: a figure outside the page ({figure['page']} px wide): {figure}")
                if path.startswith("notebooks/") and not page.locator(".cell_output img").count():
                    problems.append(f"{path}: no figure")
                if errors:
                    problems.append(f"{path}: console errors {errors}")
                if len(problems) > known:    # this page's: a screenshot of it
                    ARTIFACTS.mkdir(parents=True, exist_ok=True)
                    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
            page.close()
        assert not foreign, f"requests to other hosts: {sorted(set(foreign))}"
        assert not problems, "\n".join(problems)
    finally:
        context.close()


def _animation_problems(page, path) -> list[str]:
    problems = []
    players = page.locator(".animation")
    if path.startswith("notebooks/01_") and not players.count():
        problems.append(f"{path}: no animation")
    for k in range(players.count()):
        player = players.nth(k)
        player.scroll_into_view_if_needed()
        frame = player.locator("img").first
        before = frame.get_attribute("src")
        player.locator("button[title='Play']").click()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and frame.get_attribute("src") == before:
            page.wait_for_timeout(100)
        if frame.get_attribute("src") == before:
            problems.append(f"{path}: animation {k + 1} does not play (its frame did not change after Play)")
        player.locator("button[title='Pause']").click()
    return problems
