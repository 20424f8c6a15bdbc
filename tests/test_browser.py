"""The course as students meet it: JupyterLab in a real (headless) Chromium.

Starts JupyterLab on loopback from the project's environment, on a copy of the
course, and drives Debian's Chromium with Playwright. For every assignment: the
solution runs top to bottom with no error output, its plots and animations
appear, and its first widget redraws after a real drag; the student notebook opens
in the course's kernel and fails only at its stubs; a student fills an exercise in
the page and nbgrader's Validate button judges it. A deliberately broken widget
proves the widget check can fail.

Screenshots of failures land in test-artifacts/browser/. Chromium comes from
Debian's `chromium` package (`make test` installs it where it can); point
CHROMIUM=/path/to/chromium at another build if needed. Without a browser these
tests fail and say so: they do not skip.
"""

from __future__ import annotations

import contextlib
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
CHROMIUM = os.environ.get("CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
ASSIGNMENTS = sorted(p.name for p in (ROOT / "solutions").glob("[0-9][0-9]_*") if p.is_dir())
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
def lab(course):
    port, token = _free_port(), secrets.token_hex(12)
    log = open(course / "jupyterlab.log", "w")
    env = {k: v for k, v in os.environ.items() if k not in ("COURSE_INTERACTIVE", "MPLBACKEND")}
    # a new student's settings: none of their own, only what the course ships (jupyter/overrides.json,
    # which `make` installs into the environment)
    fresh = course / ".lab" / "settings"
    env["JUPYTERLAB_SETTINGS_DIR"] = str(fresh)
    # as `make course` does: the environment's jupyter, the venv not activated
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "jupyter-lab"), "--no-browser", "--allow-root",
         "--ip=127.0.0.1", f"--port={port}", f"--IdentityProvider.token={token}",
         f"--ServerApp.root_dir={course}", f"--LabApp.user_settings_dir={fresh}",
         f"--LabApp.workspaces_dir={course / '.lab' / 'workspaces'}"],
        cwd=course, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            with contextlib.suppress(OSError):
                socket.create_connection(("127.0.0.1", port), 0.5).close()
                break
            if server.poll() is not None or time.monotonic() > deadline:
                pytest.fail("JupyterLab did not start:\n" + (course / "jupyterlab.log").read_text()[-3000:])
            time.sleep(0.2)
        yield SimpleNamespace(url=f"http://127.0.0.1:{port}", token=token, root=course)
    finally:  # the server, and the kernels it started, go with their process group
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(5)
        log.close()


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"No Chromium at {CHROMIUM}. Install Debian's package (apt-get install chromium; "
                    f"`make test` does it when run as root on Debian) or set CHROMIUM=/path/to/chromium.")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("Playwright is not installed: `make test` installs it with the test extras.")
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser, request):
    context = browser.new_context(viewport={"width": 1366, "height": 768})   # a student's laptop
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    yield page
    context.close()


@contextlib.contextmanager
def screenshot_on_failure(page, name):
    try:
        yield
    except BaseException:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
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
    return box.locator(".noUi-handle").first, canvas


def drag_changes_figure(page, slider, figure, distance=120):
    """Drag a slider as a person would; True if the figure's pixels changed."""
    slider.scroll_into_view_if_needed()
    figure.wait_for()
    time.sleep(0.5)  # let the first draw land
    before = figure.screenshot()
    box = slider.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x - distance if x > 400 else x + distance, y, steps=8)
    page.mouse.up()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        time.sleep(0.3)
        if figure.screenshot() != before:
            return True
    return False


def notebook_calls(assignment, *names) -> bool:
    """Does the solution notebook's code call one of `names` (so its page must show it)?"""
    nb = nbformat.read(str(ROOT / "solutions" / assignment / f"{assignment}.ipynb"), as_version=4)
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    return any(name in code for name in names)


# -- the tests -----------------------------------------------------------------------------------

@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_solution_runs_in_the_browser_and_its_widget_answers(page, lab, assignment):
    with screenshot_on_failure(page, f"{assignment}-solution"):
        open_notebook(page, lab, f"solutions/{assignment}/{assignment}.ipynb")
        run_all(page)
        assert error_outputs(page) == [], "the solution showed an error output in the browser"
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


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_student_notebook_fails_only_at_its_stubs(page, lab, assignment):
    """Run All stops at the first unfinished exercise (the full check, every cell, is nbclient's
    in test_nbgrader_pipeline); here: the course's kernel starts and the first failure is a stub."""
    with screenshot_on_failure(page, f"{assignment}-student"):
        open_notebook(page, lab, f"notebooks/{assignment}/{assignment}.ipynb")
        run_all(page)
        errors = error_outputs(page)
        first = page.locator(".jp-CodeCell").first.locator(f".jp-OutputArea-output{STDERR}")
        assert first.count() == 0, "the set-up cell failed: the kernel lacks the course's environment"
        unexpected = [e for e in errors if "NotImplementedError" not in e]
        assert unexpected == [], "a cell failed for a reason other than an unfinished exercise"
        assert page.get_by_text("official Jupyter news").count() == 0, "JupyterLab's news prompt covers the page"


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


def validate(page):
    page.keyboard.press("Control+s")
    page.wait_for_selector(".jp-mod-dirty", state="detached")
    page.locator(".jp-Toolbar .jp-ToolbarButtonComponent", has_text="Validate").first.click()
    dialog = page.locator(".jp-Dialog")
    dialog.wait_for()
    page.wait_for_function("() => !/Validating/.test(document.querySelector('.jp-Dialog')?.innerText || 'Validating')")
    text = dialog.inner_text()
    dialog.locator("button").last.click()
    return text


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
    """A wrong answer shows the course's message; the right answers, typed in, pass Validate."""
    assignment = "01_interaction_control"
    with screenshot_on_failure(page, "01-validate"):
        open_notebook(page, lab, f"notebooks/{assignment}/{assignment}.ipynb")
        answers = solution_sources(assignment)
        for grade_id, source in answers.items():
            if grade_id != "answer_exercise_3":
                fill_cell(page, f"def {grade_id}", source)
        fill_cell(page, "def answer_exercise_3", 'def answer_exercise_3():\n    return "e"\n')
        report = validate(page)
        assert "check_choice_format(answer_exercise_3" in report, report
        assert "Expected one of the letters" in report and "got 'e'" in report, report
        assert "classify_tasks" not in report.split("failed", 1)[-1], "the filled exercises should pass"
        fill_cell(page, "def answer_exercise_3", answers["answer_exercise_3"])
        report = validate(page)
        assert "passes all the tests" in report or "Success" in report, report
