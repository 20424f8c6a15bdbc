"""The course as students meet it: JupyterLab in a real (headless) Chromium.

Starts JupyterLab on loopback from the project's environment, on a copy of the
course, and drives Debian's Chromium with Playwright, at a laptop's 1366x768 with
only the settings the course ships and the file browser open, as JupyterLab opens.
For every assignment: the solution runs top to bottom with no error output, its
plots and animations appear, every figure fits its cell, and its first widget
redraws after a real drag; the student notebook opens in the course's kernel,
fails only at its stubs, and its page after Run All has no prompt over it, the
course's short message as its first error, figures that fit their cells and
animations that show a frame before Play. A student fills an exercise in the page
and nbgrader's Validate button judges it, in a dialog whose text fits and starts
with the course's message. A deliberately broken widget proves the widget check
can fail.

One page per notebook serves all the tests of that notebook (pytest groups them).
Every run leaves screenshots of what a student sees in test-artifacts/browser/:
<assignment>-first-error.png, <assignment>-first-figure.png,
<assignment>-solution-first-figure.png, <assignment>-validate.png, the numbers
measured (<assignment>-student-page.json, <assignment>-solution-page.json), and a
full-page screenshot of any failure. Chromium comes from Debian's
`chromium-headless-shell` package, else its `chromium` (`make test` installs the
first where it can); point CHROMIUM=/path/to/chromium at another build if needed.
Without a browser these tests fail and say so: they do not skip.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts" / "browser"
#: Debian's headless build of Chromium (package chromium-headless-shell: the same Blink, layout and fonts, without
#: the desktop browser's compositor; about a fifth less CPU per page here), else the desktop build in headless mode
CHROMIUM = (os.environ.get("CHROMIUM") or shutil.which("chromium-headless-shell") or shutil.which("chromium")
            or "/usr/bin/chromium")
ASSIGNMENTS = sorted(p.name for p in (ROOT / "solutions").glob("[0-9][0-9]_*") if p.is_dir())
STUDENT_NOTEBOOKS = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*") if p.is_dir())
VIEWPORT = {"width": 1366, "height": 768}   # a student's laptop
BROWSER_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync"]
STDERR = "[data-mime-type='application/vnd.jupyter.stderr']"
TIMEOUT_MS = 120_000


# -- the server and the browser -------------------------------------------------------------

def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """A copy of the course, so that autosave and nbgrader never touch the repository."""
    root = tmp_path_factory.mktemp("course")
    for folder in ("notebooks", "solutions", "instructor"):
        shutil.copytree(ROOT / folder, root / folder, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    shutil.copy(ROOT / "nbgrader_config.py", root)
    return root


@pytest.fixture(scope="module")
def lab(course, request):
    """JupyterLab on loopback; a test module's `LAB_ARGS` (a list) adds options of the server's own
    (none that a student's JupyterLab would show differently)."""
    port, token = _free_port(), secrets.token_hex(12)
    env = {k: v for k, v in os.environ.items() if k not in ("COURSE_INTERACTIVE", "MPLBACKEND")}
    # a new student's settings: none of their own, only what the course ships (jupyter/overrides.json,
    # which `make` installs into the environment)
    fresh = course / ".lab" / "settings"
    env["JUPYTERLAB_SETTINGS_DIR"] = str(fresh)
    # as `make course` does: the environment's jupyter, the venv not activated
    command = [str(Path(sys.executable).parent / "jupyter-lab"), "--no-browser", "--allow-root",
               "--ip=127.0.0.1", f"--port={port}", f"--IdentityProvider.token={token}",
               f"--ServerApp.root_dir={course}", f"--LabApp.user_settings_dir={fresh}",
               f"--LabApp.workspaces_dir={course / '.lab' / 'workspaces'}", *getattr(request.module, "LAB_ARGS", [])]
    with serving(command, course, env, port, course / "jupyterlab.log"):
        yield SimpleNamespace(url=f"http://127.0.0.1:{port}", token=token, root=course)


@contextlib.contextmanager
def serving(command, cwd, env, port, log_path):
    """The server `command` started in `cwd`, once it listens on `port` (its output in `log_path`); at the
    end it goes, with the kernels it started (its process group)."""
    with open(log_path, "w") as log:
        server = subprocess.Popen(command, cwd=cwd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                  start_new_session=True)
        try:
            deadline = time.monotonic() + 60
            while True:
                with contextlib.suppress(OSError):
                    socket.create_connection(("127.0.0.1", port), 0.5).close()
                    break
                if server.poll() is not None or time.monotonic() > deadline:
                    pytest.fail("JupyterLab did not start:\n" + Path(log_path).read_text()[-3000:])
                time.sleep(0.2)
            yield server
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait(5)


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"No Chromium at {CHROMIUM}. Install Debian's package (apt-get install chromium-headless-shell; "
                    f"`make test` does it when run as root on Debian) or set CHROMIUM=/path/to/chromium.")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("Playwright is not installed: `make test` installs it with the test extras.")
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        yield chromium
        chromium.close()


@contextlib.contextmanager
def laptop_page(browser):
    """A page of its own (a fresh browser context) at a laptop's size, closed at the end."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    try:
        yield page
    finally:
        context.close()


@pytest.fixture
def page(browser, request):
    with laptop_page(browser) as page:
        yield page


@contextlib.contextmanager
def screenshot_on_failure(page, name, folder=ARTIFACTS):
    """The page's screenshot in `folder`/`name`.png if the block fails."""
    try:
        yield
    except BaseException:
        folder.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(folder / f"{name}.png"), full_page=True)
        raise


# -- what a person does in the page -----------------------------------------------------------

def open_notebook(page, lab, path):
    """Open a notebook in a fresh workspace (JupyterLab would restore the last one)."""
    workspace = "t" + secrets.token_hex(4)
    page.goto(f"{lab.url}/lab/workspaces/{workspace}/tree/{path}?reset&token={lab.token}")
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    wait_idle(page)


def wait_idle(page):
    """Wait for a started kernel with nothing to do (the indicator alone is idle before it starts)."""
    page.wait_for_function(
        """() => [...document.querySelectorAll('.jp-StatusBar-TextItem')].some(e => /\\| Idle/.test(e.textContent))
                 && document.querySelector(".jp-Notebook-ExecutionIndicator[data-status='idle']")""")


def run_all(page):
    page.locator(".lm-MenuBar-itemLabel", has_text="Run").first.click()
    page.locator(".lm-Menu-itemLabel", has_text="Run All Cells").first.click()
    # done when every code cell shows an execution count, or an error stopped the run
    # (JupyterLab cancels the cells queued after a failing one), and the kernel is idle
    page.wait_for_function(
        """() => { const p = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')];
                   const failed = document.querySelector(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']");
                   return p.length > 0 && p.every(e => !e.textContent.includes('*'))
                       && (failed || p.every(e => /\\[\\d+\\]/.test(e.textContent)))
                       && document.querySelector(".jp-Notebook-ExecutionIndicator[data-status='idle']"); }""",
        timeout=300_000)


def error_outputs(page):
    return [e.inner_text() for e in page.locator(f".jp-OutputArea-output{STDERR}").all()]


def first_live_plot(page):
    """The first widget box holding both a slider and an interactive figure."""
    box = page.locator(".widget-vbox:has(.noUi-handle):has(.jupyter-matplotlib-figure)").first
    box.wait_for(state="attached")
    box.scroll_into_view_if_needed()
    canvas = box.locator(".jupyter-matplotlib-figure canvas").first
    canvas.wait_for(state="attached")
    # ipympl sizes its canvas once the first image arrives from the kernel
    page.wait_for_function("c => c.width > 0 && c.height > 0", arg=canvas.element_handle())
    return box.locator(".noUi-handle").last, canvas   # the slider nearest the figure: in view with it


def drag_changes_figure(page, slider, figure, distance=120):
    """Drag a slider as a person would; True if the figure's pixels changed and the widget
    shows no error (LivePlot blanks its curves and marks the failure when compute raises)."""
    figure.wait_for()
    # to the middle of the page: at 768 px a handle near the top edge hides under the toolbar
    slider.evaluate("e => e.scrollIntoView({block: 'center'})")
    time.sleep(0.5)  # let the first draw land
    before = figure.screenshot()
    box = slider.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x - distance if x > 400 else x + distance, y, steps=8)
    page.mouse.up()
    deadline = time.monotonic() + 10
    # the LivePlot around the slider: a redraw that only shows "could not be simulated" is no answer
    widget = slider.locator("xpath=ancestor::div[contains(@class, 'widget-vbox')][last()]")
    while time.monotonic() < deadline:
        time.sleep(0.3)
        if figure.screenshot() != before:
            time.sleep(0.3)
            return "could not be simulated" not in widget.inner_text()
    return False


def notebook_calls(assignment, *names) -> bool:
    """Does the solution notebook's code call one of `names` (so its page must show it)?"""
    nb = nbformat.read(str(ROOT / "solutions" / assignment / f"{assignment}.ipynb"), as_version=4)
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    return any(name in code for name in names)

# -- what a student sees: measured in the page ------------------------------------------------

class PageProblem(AssertionError):
    """A content problem of a notebook's page (a figure too wide, a long message, ...): the
    only failure that a known-problem xfail accepts, so that it cannot hide another one."""


def expect(condition, message):
    if not condition:
        raise PageProblem(message)


# Every figure a notebook shows: ipympl's canvases, static images, and the frames of
# course_lib.animation.animate; each measured against the output area of its cell (the
# outermost one, as widgets nest output areas) and the notebook's own box.
FIGURES_JS = r"""() => {
  const cells = [...document.querySelectorAll('.jp-Notebook .jp-Cell')];
  const found = document.querySelectorAll('.jp-OutputArea-output .jupyter-matplotlib-figure,'
      + ' .jp-OutputArea-output .jp-RenderedImage img, .jp-OutputArea-output .animation img');
  return [...found].map((f, order) => {
    const kind = f.matches('.jupyter-matplotlib-figure') ? 'ipympl' : f.closest('.animation') ? 'animation' : 'image';
    const rects = (kind === 'ipympl' ? [...f.querySelectorAll('canvas')] : [f])
        .map(e => e.getBoundingClientRect()).filter(r => r.width > 0 && r.height > 0);
    let area = f.closest('.jp-OutputArea-output');
    for (let up = area; up; up = up.parentElement && up.parentElement.closest('.jp-OutputArea-output')) area = up;
    const a = area.getBoundingClientRect(), notebook = f.closest('.jp-Notebook').getBoundingClientRect();
    const right = Math.min(a.right, notebook.right);
    const left = rects.length ? Math.min(...rects.map(r => r.left)) : 0;
    const box_right = rects.length ? Math.max(...rects.map(r => r.right)) : 0;
    const top = rects.length ? Math.min(...rects.map(r => r.top)) : 0;
    const bottom = rects.length ? Math.max(...rects.map(r => r.bottom)) : 0;
    return {order, kind, cell: cells.indexOf(f.closest('.jp-Cell')),
            width: Math.round(box_right - left), height: Math.round(bottom - top),
            area_width: Math.round(right - a.left), overflow: Math.max(0, Math.round(box_right - right)),
            drawn: kind === 'ipympl' ? rects.length > 0
                   : f.complete && f.naturalWidth > 0 && rects.length > 0,
            natural_width: kind === 'ipympl' ? null : f.naturalWidth};
  });
}"""

FIRST_ERROR_JS = r"""() => {
  const e = document.querySelector(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']");
  if (!e) return null;
  const cells = [...document.querySelectorAll('.jp-Notebook .jp-Cell')];
  const pre = e.querySelector('pre') || e;
  const style = getComputedStyle(pre);
  const line = parseFloat(style.lineHeight) || 1.2 * parseFloat(style.fontSize);
  const text = e.innerText;
  return {cell: cells.indexOf(e.closest('.jp-Cell')), text,
          lines: text.split('\n').filter(l => l.trim()).length,
          visual_lines: Math.round(pre.getBoundingClientRect().height / line),
          width: pre.clientWidth, scroll_width: pre.scrollWidth};
}"""

PROMPTS_JS = r"""() => ({
  toasts: [...document.querySelectorAll('.Toastify__toast')].map(e => e.innerText.trim()),
  dialogs: [...document.querySelectorAll('.jp-Dialog')].map(e => e.innerText.trim().slice(0, 300)),
  news: document.body.innerText.includes('official Jupyter news'),
})"""

LAYOUT_JS = r"""() => {
  const browser = document.querySelector('.jp-FileBrowser');
  const shown = e => !!e && e.offsetWidth > 0 && !e.closest('.lm-mod-hidden');
  return {file_browser_open: shown(browser), file_browser_width: browser ? browser.offsetWidth : 0,
          cells_in_page: document.querySelectorAll('.jp-Notebook .jp-Cell').length,
          viewport: [innerWidth, innerHeight]};
}"""

FIGURES_PENDING_JS = r"""() => {
  const figures = [...document.querySelectorAll('.jp-OutputArea-output .jupyter-matplotlib-figure,'
                                                + ' .jp-OutputArea-output .jp-RenderedImage img')];
  const pending = figures.filter(f => f.matches('img') ? !(f.complete && f.naturalWidth > 0)
      : ![...f.querySelectorAll('canvas')].some(c => c.width > 0 && c.getBoundingClientRect().width > 0));
  return [figures.length, pending.length];
}"""


def settle_figures(page, timeout=45.0):
    """Wait until figures stop appearing and each is drawn (widgets render after the run).
    Animations are left out: whether they draw by themselves is what a test looks at."""
    deadline, last, stable = time.monotonic() + timeout, None, 0
    while time.monotonic() < deadline:
        state = page.evaluate(FIGURES_PENDING_JS)
        stable = stable + 1 if state == last and state[1] == 0 else 0
        if stable >= 3:
            return
        last = state
        time.sleep(0.4)


def save_view(page, element, path):
    """A screenshot of the viewport with `element` scrolled to the middle, as a student sees it."""
    element.evaluate("e => e.scrollIntoView({block: 'center'})")
    time.sleep(0.3)
    page.screenshot(path=str(path))


def look_at_page(page, lab, folder, assignment):
    """Open a notebook, Run All, and measure what is in the page; screenshots of the first error and
    the first figure on every run."""
    kind = "student" if folder == "notebooks" else "solution"
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    prefix = assignment if kind == "student" else f"{assignment}-solution"
    for stale in ("first-error", "first-figure"):
        (ARTIFACTS / f"{prefix}-{stale}.png").unlink(missing_ok=True)
    started = time.monotonic()
    open_notebook(page, lab, f"{folder}/{assignment}/{assignment}.ipynb")
    run_all(page)
    settle_figures(page)
    time.sleep(1.0)   # animations: their player draws the first frame as it loads, if it does
    seen = SimpleNamespace(
        page=page, assignment=assignment, kind=kind,
        notebook=nbformat.read(str(lab.root / folder / assignment / f"{assignment}.ipynb"), as_version=4),
        seconds=round(time.monotonic() - started, 1), errors=error_outputs(page),
        first_error=page.evaluate(FIRST_ERROR_JS), figures=page.evaluate(FIGURES_JS),
        prompts=page.evaluate(PROMPTS_JS), layout=page.evaluate(LAYOUT_JS))
    if seen.first_error is not None:
        save_view(page, page.locator(f".jp-OutputArea-output{STDERR}").first, ARTIFACTS / f"{prefix}-first-error.png")
    figures = page.locator(".jp-OutputArea-output .jupyter-matplotlib-figure, .jp-OutputArea-output "
                           ".jp-RenderedImage img, .jp-OutputArea-output .animation img")
    if figures.count():
        save_view(page, figures.first, ARTIFACTS / f"{prefix}-first-figure.png")
    record = {k: v for k, v in vars(seen).items() if k not in ("page", "notebook")}
    (ARTIFACTS / f"{prefix}-page.json" if kind == "solution" else ARTIFACTS / f"{prefix}-student-page.json"
     ).write_text(json.dumps(record, indent=1, ensure_ascii=False))
    return seen


def cell_name(seen, index):
    """'cell 10 (demo-plot)': the cell's index in the notebook and its id."""
    cells = seen.notebook.cells
    return f"cell {index} ({cells[index].get('id', '?')})" if 0 <= index < len(cells) else f"cell {index}"


def wide_figures(seen):
    return [f"{cell_name(seen, f['cell'])}: a {f['kind']} figure {f['width']}x{f['height']} px in an output "
            f"area {f['area_width']} px wide ({f['overflow']} px cut at the right)"
            for f in seen.figures if f["overflow"] > 0]


def known(problems, names):
    """Parameters for `names`, each known content problem an xfail that turns red once it is fixed."""
    return [pytest.param(name, id=name, marks=pytest.mark.xfail(strict=True, raises=PageProblem,
                                                                 reason=problems[name]))
            if name in problems else pytest.param(name, id=name) for name in names]


@pytest.fixture(scope="module")
def student(request, browser, lab):
    """A student notebook's page after Run All, shared by the tests of that notebook
    (parametrized indirectly, so pytest runs them together and opens one page per notebook)."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    try:
        with screenshot_on_failure(page, f"{request.param}-student"):
            seen = look_at_page(page, lab, "notebooks", request.param)
        yield seen
    finally:
        context.close()


@pytest.fixture(scope="module")
def solution(request, browser, lab):
    """A solution notebook's page after Run All, shared by the tests of that notebook."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    try:
        with screenshot_on_failure(page, f"{request.param}-solution"):
            seen = look_at_page(page, lab, "solutions", request.param)
        yield seen
    finally:
        context.close()


# -- the tests -----------------------------------------------------------------------------------

# Known content problems, each an xfail(strict=True) naming the cell: it turns red once fixed.
WIDE_STUDENT_FIGURES = {}   # measured at 1366x768, the file browser open: output areas 934 px wide
WIDE_SOLUTION_FIGURES = {}
LONG_FIRST_ERRORS = {}
BLANK_ANIMATIONS = {}
PROMPTS = {}


@pytest.mark.parametrize("solution", known({}, ASSIGNMENTS), indirect=True)
def test_solution_runs_in_the_browser_and_its_widget_answers(solution):
    page, assignment = solution.page, solution.assignment
    with screenshot_on_failure(page, f"{assignment}-solution"):
        assert solution.errors == [], "the solution showed an error output in the browser"
        figures = page.locator(".jupyter-matplotlib-figure canvas, .jp-RenderedImage img")
        figures.first.wait_for(state="attached", timeout=60_000)  # widgets render after the run
        assert figures.count() > 0, "no plot appeared"
        animations = page.locator(".jp-RenderedHTMLCommon .animation img")
        if notebook_calls(assignment, "animate("):
            with screenshot_on_failure(page, f"{assignment}-animation"):
                assert animations.count() > 0, "the notebook animates a run, but no animation appeared"
                frame = animations.first
                assert (frame.get_attribute("src") or "").startswith("data:image/png")
                # drawn before Play, even before it is scrolled into view
                assert frame.evaluate("img => img.complete && img.naturalWidth > 0 && img.getBoundingClientRect().width > 0")
        if notebook_calls(assignment, "_widget(", "explorer(", "LivePlot("):
            with screenshot_on_failure(page, f"{assignment}-widget"):
                assert page.locator(".noUi-handle").count() > 0, "the notebook builds a widget, but no slider appeared"
                slider, figure = first_live_plot(page)
                assert drag_changes_figure(page, slider, figure), "dragging the slider did not redraw"


@pytest.mark.parametrize("solution", known(WIDE_SOLUTION_FIGURES, ASSIGNMENTS), indirect=True)
def test_solution_figures_fit_their_cells(solution):
    """Every figure of the solution within its cell's output area, with the file browser open."""
    assert solution.layout["file_browser_open"], "JupyterLab should open with its file browser, as for a student"
    assert solution.figures, "no figure appeared"
    wide = wide_figures(solution)
    expect(wide == [], "figures wider than their cells:\n" + "\n".join(wide))


@pytest.mark.parametrize("student", known({}, STUDENT_NOTEBOOKS), indirect=True)
def test_student_notebook_fails_only_at_its_stubs(student):
    """Run All stops at the first unfinished exercise (the full check, every cell, is nbclient's
    in test_nbgrader_pipeline); here: the course's kernel starts and the first failure is a stub."""
    page = student.page
    first = page.locator(".jp-CodeCell").first.locator(f".jp-OutputArea-output{STDERR}")
    assert first.count() == 0, "the set-up cell failed: the kernel lacks the course's environment"
    unexpected = [e for e in student.errors if "NotImplementedError" not in e]
    assert unexpected == [], "a cell failed for a reason other than an unfinished exercise"


@pytest.mark.parametrize("student", known(PROMPTS, STUDENT_NOTEBOOKS), indirect=True)
def test_student_page_has_no_prompt_over_it(student):
    """No news prompt, notification or dialog over the notebook, once the page has been open
    for the whole Run All (JupyterLab asks about news shortly after it starts)."""
    prompts = student.prompts
    expect(not prompts["news"], "JupyterLab's news prompt covers the page")
    expect(prompts["toasts"] == [], f"notifications over the page: {prompts['toasts']}")
    expect(prompts["dialogs"] == [], f"a dialog over the page: {prompts['dialogs']}")


@pytest.mark.parametrize("student", known(LONG_FIRST_ERRORS, STUDENT_NOTEBOOKS), indirect=True)
def test_student_first_error_is_the_course_message(student):
    """Run All stops at the first stub: what shows there is the course's message, in a few lines
    that fit the cell, not a traceback (see <assignment>-first-error.png)."""
    error = student.first_error
    assert error is not None, "Run All met no error, although the student notebook has stubs"
    where = cell_name(student, error["cell"])
    text = error["text"]
    expect("still raises NotImplementedError" in text and "Hint" in text,
           f"{where}: the first error is not the course's message:\n{text[:1500]}")
    expect(error["lines"] <= 6 and error["visual_lines"] <= 6,
           f"{where}: the first error takes {error['lines']} lines ({error['visual_lines']} on screen):\n{text[:1500]}")
    expect(error["scroll_width"] <= error["width"] + 1,
           f"{where}: the first error is cut at the right ({error['scroll_width']} px of text in {error['width']} px)")


@pytest.mark.parametrize("student", known(WIDE_STUDENT_FIGURES, STUDENT_NOTEBOOKS), indirect=True)
def test_student_figures_fit_their_cells(student):
    """Every figure shown before the first stub within its cell's output area, at 1366x768 with
    the file browser open (see <assignment>-first-figure.png)."""
    assert student.layout["file_browser_open"], "JupyterLab should open with its file browser, as for a student"
    stop = student.first_error["cell"] if student.first_error else len(student.notebook.cells)
    plotting = [i for i, c in enumerate(student.notebook.cells[:stop])
                if c.cell_type == "code" and any(k in c.source for k in ("plt.", "plot", "animate(", "_widget(",
                                                                           "explorer(", "LivePlot(", "sketch"))]
    if plotting:
        assert student.figures, f"no figure appeared, although cells {plotting} draw before the first stub"
    wide = wide_figures(student)
    expect(wide == [], "figures wider than their cells:\n" + "\n".join(wide))


@pytest.mark.parametrize("student", known(BLANK_ANIMATIONS, STUDENT_NOTEBOOKS), indirect=True)
def test_student_animations_draw_a_frame_before_play(student):
    """Every animation shown before the first stub has a frame on screen before Play, in the
    windowing mode the course ships (jupyter/overrides.json)."""
    stop = student.first_error["cell"] if student.first_error else len(student.notebook.cells)
    animating = [i for i, c in enumerate(student.notebook.cells[:stop])
                 if c.cell_type == "code" and "animate(" in c.source]
    animations = [f for f in student.figures if f["kind"] == "animation"]
    shown = {f["cell"] for f in animations}
    missing = [cell_name(student, i) for i in animating if i not in shown]
    expect(missing == [], f"no animation appeared in {missing}")
    blank = [f"{cell_name(student, f['cell'])}: {f['width']}x{f['height']} px, natural width {f['natural_width']}"
             for f in animations if not f["drawn"]]
    expect(blank == [], "animations with no frame before Play:\n" + "\n".join(blank))


def test_a_broken_widget_callback_fails_the_widget_check(page, lab):
    """The widget check can fail: a LivePlot whose compute raises after its first draw."""
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [
        nbformat.v4.new_code_cell("from course_lib.notebook import setup\nsetup()\n"
                                  "import numpy as np\nfrom course_lib.widgets import LivePlot"),
        nbformat.v4.new_code_cell(
            "calls = []\n"
            "def compute(gain):\n"
            "    calls.append(gain)\n"
            "    if len(calls) > 1:\n"
            "        raise RuntimeError('broken on purpose')\n"
            "    t = np.linspace(0, 1, 50)\n"
            "    return {'p': {'y': (t, gain * t)}}\n"
            "live = LivePlot(compute, sliders={'gain': (0.1, 5, 0.1, 1.0)}, panels={'p': {}})\n"
            "live.widget"),
    ]
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, lab.root / "broken_widget.ipynb")
    open_notebook(page, lab, "broken_widget.ipynb")
    run_all(page)
    slider, figure = first_live_plot(page)
    assert not drag_changes_figure(page, slider, figure), "a widget that cannot redraw was judged working"
    assert "broken on purpose" in page.locator(".widget-html").first.inner_text()


def fill_cell(page, marker, code):
    """Replace the source of the code cell containing `marker` by typing into the page."""
    cell = page.locator(".jp-CodeCell", has=page.locator(".cm-content", has_text=marker)).first
    editor = cell.locator(".cm-content").first
    editor.click()
    page.keyboard.press("Control+a")
    page.keyboard.insert_text(code)  # as pasted: no auto-indent, no auto-closed brackets
    page.keyboard.press("Escape")


def press_validate(page):
    """Press nbgrader's Validate button and wait for its dialog's result; returns the dialog."""
    page.locator(".jp-Toolbar .jp-ToolbarButtonComponent", has_text="Validate").first.click()
    dialog = page.locator(".jp-Dialog")
    dialog.wait_for()
    page.wait_for_function("() => !/Validating/.test(document.querySelector('.jp-Dialog')?.innerText || 'Validating')")
    return dialog


def validate(page):
    page.keyboard.press("Control+s")
    page.wait_for_selector(".lm-TabBar-tab.jp-mod-dirty", state="detached")   # saved (a cell edited since it ran stays dirty)
    dialog = press_validate(page)
    text = dialog.inner_text()
    dialog.locator("button").last.click()
    return text


def fresh_student_copy(lab, assignment):
    """The student notebook as released, in a file of its own next to it (its path for `open_notebook`): the
    page of the `student` fixture may still have the notebook open, and autosaves its Run All into it (then
    a save here meets "File Changed" and the cells edited are marked as changed since they ran)."""
    path = lab.root / "notebooks" / assignment / f"{assignment}_validate.ipynb"
    shutil.copy(ROOT / "notebooks" / assignment / f"{assignment}.ipynb", path)
    return path.relative_to(lab.root).as_posix()


def solution_sources(assignment):
    """{grade_id: source} of the instructor's solution cells, markers removed."""
    notebook = nbformat.read(ROOT / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)
    sources = {}
    for cell in notebook.cells:
        meta = cell.metadata.get("nbgrader", {})
        if cell.cell_type == "code" and meta.get("solution") and not meta.get("grade"):
            lines = [line for line in cell.source.splitlines()
                     if line.strip() not in ("### BEGIN SOLUTION", "### END SOLUTION")]
            sources[meta["grade_id"]] = "\n".join(lines) + "\n"
    return sources


def test_student_validates_exercises_in_the_page(page, lab):
    """A wrong answer shows the course's message; the right answers, typed in, are listed by Validate only as
    format-only (graded after the deadline), never with an error, and nothing says the notebook passes."""
    assignment = "01_interaction_control"
    with screenshot_on_failure(page, "01-validate"):
        open_notebook(page, lab, fresh_student_copy(lab, assignment))
        answers = solution_sources(assignment)
        for grade_id, source in answers.items():
            if grade_id != "answer_exercise_3":
                fill_cell(page, f"def {grade_id}", source)
        fill_cell(page, "def answer_exercise_3", 'def answer_exercise_3():\n    return "e"\n')
        report = validate(page)
        assert "(answer_exercise_3)" in report, report   # the failing self-check cell is shown
        assert "Expected one of the letters" in report and "got 'e'" in report, report
        # the filled labelling exercises are listed only as format-only (graded later), with no error of theirs
        for entry in report.split("The following cell failed:")[1:]:
            if "classify_" in entry:
                assert FORMAT_ONLY_NOTE in entry and "Traceback" not in entry, entry
        fill_cell(page, "def answer_exercise_3", answers["answer_exercise_3"])
        report = validate(page)
        # every exercise of 01 is checked for its form only: each is listed with the note, none with an error,
        # and nothing says that the notebook passes
        entries = report.split("The following cell failed:")[1:]
        assert entries and all(FORMAT_ONLY_NOTE in e and "Traceback" not in e for e in entries), report
        assert SUCCESS_PHRASE not in report, report


# The Validate dialog's text: every element that would cut a line (its text wider than its box),
# each line nbgrader shortened to its width with "...", and where the dialog's box ends.
DIALOG_JS = r"""() => {
  const dialog = document.querySelector('.jp-Dialog-content');
  const body = dialog.querySelector('.jp-Dialog-body') || dialog;
  const cut = [...[body, ...body.querySelectorAll('*')]]
      .filter(e => e.clientWidth > 0 && e.scrollWidth > e.clientWidth + 1)
      .map(e => ({element: e.tagName.toLowerCase() + (e.className ? '.' + String(e.className).split(' ')[0] : ''),
                  scroll_width: e.scrollWidth, client_width: e.clientWidth}));
  const right = dialog.getBoundingClientRect().right;
  const outside = [...body.querySelectorAll('*')].filter(e => e.getBoundingClientRect().right > right + 1).length;
  // nbgrader lists each failed cell as "The following cell failed:", its source, its error
  const errors = [];
  for (const failed of [body, ...body.querySelectorAll('*')].filter(e => e.matches('.validation-failed'))) {
    let texts = 0;
    for (const child of failed.children) {
      if (!child.matches('.jp-RenderedText')) { texts = 0; continue; }
      if (++texts === 2) errors.push(child.innerText);
    }
  }
  return {text: body.innerText, cut, outside, errors, width: Math.round(dialog.getBoundingClientRect().width),
          body_width: body.clientWidth, body_scroll_width: body.scrollWidth};
}"""

WRONG_FIRST_ANSWERS = {   # assignment: (the exercise's marker, a wrong answer, the function it defines)
    "02_jacobian_transpose": ("def tip_jacobian", '''def tip_jacobian(q, l1=0.5, l2=0.5):
    q1, q2 = q
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array([[l1 * s1 + l2 * s12, l2 * s12],
                     [l1 * c1 + l2 * c12, l2 * c12]])
''', "tip_jacobian"),
    "07_monopod": ("def hop_phase", '''def hop_phase(in_contact, leg_velocity):
    if not in_contact:
        return "flight"
    if leg_velocity < 0:
        return "thrust"
    return "compression"
''', "hop_phase"),
}
WRONG_ANSWER_DIALOGS = {}   # known content problems of the dialog: xfail(strict=True)
TRACEBACK_SIGNS = ("Traceback", 'File "', "---------", "Cell In[", "<ipython-input")


@pytest.mark.parametrize("assignment", known(WRONG_ANSWER_DIALOGS, list(WRONG_FIRST_ANSWERS)))
def test_validate_shows_a_wrong_answer_as_the_course_message_that_fits(page, lab, assignment):
    """A wrong answer in the first exercise: Validate's dialog says so with the course's message,
    first (before any traceback), and no line of it is cut at the dialog's right edge
    (see <assignment>-validate.png)."""
    marker, wrong, name = WRONG_FIRST_ANSWERS[assignment]
    with screenshot_on_failure(page, f"{assignment}-validate-failure"):
        open_notebook(page, lab, fresh_student_copy(lab, assignment))
        fill_cell(page, marker, wrong)
        page.keyboard.press("Control+s")
        page.wait_for_selector(".lm-TabBar-tab.jp-mod-dirty", state="detached")   # saved (a cell edited since it ran stays dirty)
        press_validate(page)
        seen = page.evaluate(DIALOG_JS)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"{assignment}-validate.png"))
        text = seen["text"]
        lines = text.splitlines()
        seen["lines"], seen["longest_line"] = len(lines), max(map(len, lines), default=0)
        seen["shortened"] = [line.strip() for line in lines if line.rstrip().endswith("...") and len(line) >= 80]
        (ARTIFACTS / f"{assignment}-validate.json").write_text(json.dumps(seen, indent=1, ensure_ascii=False))
        assert seen["errors"], f"Validate did not report the wrong {name}:\n{text[:3000]}"
        # the wrong exercise's self-check is the first failing cell: its error, message first
        first = seen["errors"][0]
        lines = [line.strip() for line in first.splitlines() if line.strip()]
        head = "\n".join(lines[:6])
        assert "NotImplementedError" not in head, f"the first failure is a stub, not the wrong {name}:\n{head}"
        expect(name in lines[0] and not any(sign in lines[0] for sign in TRACEBACK_SIGNS),
               f"the first error does not start with the course's message about {name}:\n{head}")
        expect("Hint" in first and not any(sign in first for sign in TRACEBACK_SIGNS),
               f"the message about {name} comes with a traceback or without a hint:\n{first[:1500]}")
        expect("\x1b" not in text and "[0;31m" not in text, "terminal colour codes in the dialog")
        expect(seen["cut"] == [] and seen["outside"] == 0,
               f"lines cut at the dialog's right edge: {seen['cut']} ({seen['outside']} elements past it)")
        expect(seen["shortened"] == [], "lines nbgrader cut to its width with '...':\n" + "\n".join(seen["shortened"]))
        page.locator(".jp-Dialog button").last.click()


# -- Validate tells the truth: format-only self-checks are no pass ------------------------------------

#: what the Validate dialog shows for a self-check that only checked the format (issue 25: the
#: format-only self-checks say so on stderr, and nbgrader lists those cells); one constant, to adjust
#: to the exact wording of the self-checks
FORMAT_ONLY_PHRASE = "not graded yet"
FORMAT_ONLY_NOTE = __import__("course_lib.checks", fromlist=["FORMAT_ONLY_NOTE"]).FORMAT_ONLY_NOTE
SUCCESS_PHRASE = "passes all the tests"


def all_wrong_01():
    """01's student notebook with every label wrong (each task and statement the other label, a
    letter that is not the key), as a student who answers everything wrongly writes it."""
    from conftest import read, release_path, with_answers
    from course_lib.keys import interaction as key
    from test_01_interaction_control import returning

    other = {"force": "motion", "motion": "force", "passive": "active", "active": "passive"}
    wrong_letter = next(letter for letter in "abcd" if letter != key.EXERCISE_3_ANSWER)
    return with_answers(read(release_path("01_interaction_control")), {
        "classify_tasks": returning("classify_tasks", {t: other[v] for t, v in key.TASK_KEY.items()}),
        "classify_properties": returning("classify_properties",
                                         {s: other[v] for s, v in key.PROPERTY_KEY.items()}),
        "answer_exercise_3": returning("answer_exercise_3", wrong_letter),
    })


def test_validate_does_not_call_format_only_checks_a_pass(page, lab):
    """01 with every label wrong (written into a copy of the notebook before it is opened): nbgrader's
    Validate must not say the notebook passes all the tests, since 01's self-checks check only the
    format, and the dialog says which cells were checked for their format only
    (see 01-validate-all-wrong.png / .json)."""
    assignment = "01_interaction_control"
    path = lab.root / "notebooks" / assignment / "01_all_wrong.ipynb"
    nbformat.write(all_wrong_01(), str(path))
    with screenshot_on_failure(page, "01-validate-all-wrong-failure"):
        open_notebook(page, lab, f"notebooks/{assignment}/{path.name}")
        press_validate(page)
        seen = page.evaluate(DIALOG_JS)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "01-validate-all-wrong.png"))
        (ARTIFACTS / "01-validate-all-wrong.json").write_text(json.dumps(seen, indent=1, ensure_ascii=False))
        text = seen["text"]
        page.locator(".jp-Dialog button").last.click()
    assert SUCCESS_PHRASE not in text, (
        f"Validate calls a notebook with every label wrong a pass, although its self-checks check only "
        f"the format:\n{text[:2000]}")
    assert FORMAT_ONLY_PHRASE.lower() in text.lower(), (
        f"the dialog does not say which cells were checked for their format only "
        f"(expected {FORMAT_ONLY_PHRASE!r}):\n{text[:2000]}")


# -- the figures issue 26 names, as a student sees them at 1366x768 --------------------------------------

#: (assignment, cell id): the figures to look at, each screenshotted to figure-<assignment>-<cell id>.png
NAMED_FIGURES = [
    ("01_interaction_control", "demo-animation"),   # the animation (its force arrow)
    ("03_impedance_control", "widget"),             # the impedance explorer
    ("04_admittance_control", "two-loops-diagram"),  # §1's block diagram
    ("04_admittance_control", "widget"),             # the admittance explorer
    ("04_admittance_control", "boundary"),           # the ringing map
    ("07_monopod", "hop-widget"),                    # the hopper widget
]

# each figure in a cell's outputs: its box, the output area's and the notebook's visible box
CELL_FIGURES_JS = r"""(cell) => {
  const found = cell.querySelectorAll('.jp-OutputArea-output .jupyter-matplotlib-figure canvas,'
      + ' .jp-OutputArea-output .jp-RenderedImage img, .jp-OutputArea-output .animation img');
  const panel = cell.closest('.jp-WindowedPanel-outer, .jp-Notebook').getBoundingClientRect();
  return [...found].filter(e => e.getBoundingClientRect().width > 0).map(e => {
    const r = e.getBoundingClientRect();
    let area = e.closest('.jp-OutputArea-output');
    for (let up = area; up; up = up.parentElement && up.parentElement.closest('.jp-OutputArea-output')) area = up;
    const a = area.getBoundingClientRect();
    return {kind: e.matches('canvas') ? 'ipympl' : e.closest('.animation') ? 'animation' : 'image',
            width: Math.round(r.width), height: Math.round(r.height),
            drawn: e.matches('img') ? e.complete && e.naturalWidth > 0 : e.width > 0,
            overflow: Math.max(0, Math.round(r.right - Math.min(a.right, panel.right))),
            panel_height: Math.round(panel.height)};
  });
}"""


FIGURES_IN_CELL_DRAWN_JS = r"""(cell) => {
  const ipympl = [...cell.querySelectorAll('.jp-OutputArea-output .jupyter-matplotlib-figure')];
  const images = [...cell.querySelectorAll('.jp-OutputArea-output img')];
  return ipympl.length + images.length > 0
      && ipympl.every(f => [...f.querySelectorAll('canvas')].some(c => c.width > 0 && c.getBoundingClientRect().width > 0))
      && images.every(i => i.complete && i.naturalWidth > 0);
}"""


@pytest.mark.parametrize("solution", sorted({a for a, _ in NAMED_FIGURES}), indirect=True)
def test_named_figures_at_a_laptops_size(solution):
    """Each figure issue 26 names, after Run All of the solution: drawn, within its cell, no taller than
    the notebook's visible height at 1366x768, and screenshotted as the student sees it
    (test-artifacts/browser/figure-<assignment>-<cell id>.png: the viewport, the figure in its middle).
    One test per notebook (one Run All), every named figure of it looked at before the verdict."""
    page, assignment = solution.page, solution.assignment
    problems = []
    for cell_id in [c for a, c in NAMED_FIGURES if a == assignment]:
        index = next(i for i, c in enumerate(solution.notebook.cells) if c.get("id") == cell_id)
        where = cell_name(solution, index)
        cell = page.locator(".jp-Notebook .jp-Cell").nth(index)
        figure = cell.locator(".jp-OutputArea-output .jupyter-matplotlib-figure canvas, .jp-OutputArea-output "
                              ".jp-RenderedImage img, .jp-OutputArea-output .animation img").first
        with screenshot_on_failure(page, f"figure-{assignment}-{cell_id}-failure"):
            figure.wait_for(state="attached", timeout=60_000)
            figure.evaluate("e => e.scrollIntoView({block: 'center'})")
            with contextlib.suppress(Exception):   # ipympl sizes its canvas once the kernel's first image arrives
                page.wait_for_function(FIGURES_IN_CELL_DRAWN_JS, arg=cell.element_handle(), timeout=60_000)
            time.sleep(0.5)
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            save_view(page, figure, ARTIFACTS / f"figure-{assignment}-{cell_id}.png")
            figures = cell.evaluate(CELL_FIGURES_JS)
            (ARTIFACTS / f"figure-{assignment}-{cell_id}.json").write_text(json.dumps(figures, indent=1))
        if not figures or not all(f["drawn"] for f in figures):
            problems.append(f"{where}: no figure drawn: {figures}")
            continue
        problems += [f"{where}: a figure cut at the right: {f}" for f in figures if f["overflow"] > 0]
        problems += [f"{where}: a figure taller than the notebook's visible height: {f}"
                     for f in figures if f["height"] > f["panel_height"]]
    assert problems == [], "\n".join(problems)
