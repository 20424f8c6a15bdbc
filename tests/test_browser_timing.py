"""Where students wait, measured in the page: JupyterLab in headless Chromium at 1366x768 (test_browser's
server and browser), one assignment at a time.

For every assignment: Run All of the student notebook until its first exercise stops it, Validate of the
notebook finished (every answer cell holds the instructor's answer), and a drag of the first widget's slider
until its figure changes on screen (the least of three drags). The targets: 10 s, 10 s and 0.1 s on top of
what the browser costs anyway, which is measured in the same run (`overhead`): Run All and Validate of a
notebook of one cell that does nothing (`pass`), and the drag of a LivePlot whose compute only shifts a stored line (its
limits stay: the curve alone is redrawn on the saved background). Every
number lands in test-artifacts/browser/<assignment>-timing.json, the overhead in overhead-timing.json.

Heavy (a kernel, Run All and Validate per assignment), and a measurement of goals not met yet (issue 29),
so it is a benchmark: `make bench-browser` (COURSE_BROWSER_TIMING=1) runs it, `make test` leaves it out.
One assignment: `COURSE_BROWSER_TIMING=1 pytest tests/test_browser_timing.py -k 05`.
"""

from __future__ import annotations

import json
import os
import time

import nbformat
import pytest

from test_browser import (ARTIFACTS, ASSIGNMENTS, ROOT, browser, course, lab, laptop_page,  # noqa: F401 (fixtures)
                          open_notebook, press_validate, run_all, screenshot_on_failure, solution_sources,
                          wait_idle)

pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(os.environ.get("COURSE_BROWSER_TIMING") != "1",
                                 reason="a benchmark of goals not yet met: make bench-browser")]

TARGETS = {"run_all": 10.0, "validate": 10.0, "slider": 0.1}   # s, beyond the browser's own overhead
#: known misses, each a strict xfail naming what was measured (it turns red once the target is met)
SLOW = {}

# When the first widget's figure changes on screen: from the mouse's release (performance.now(), ms) to the
# animation frame after the first drawing onto one of its canvases that leaves their pixels other than they were
# at the release (ipympl paints each picture it receives with drawImage). Its pixels are read only then: a
# watcher that encoded every canvas on every animation frame (toDataURL) kept a core of the two busy and
# slowed the kernel it timed.
WATCH_JS = r"""figure => {
  window.__redrawn = null;
  const canvases = [...figure.querySelectorAll('canvas')];
  const picture = () => canvases.map(c => {
    const data = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    return new Uint32Array(data.buffer.slice(0));
  });
  const same = (a, b) => a.every((pixels, k) => pixels.length === b[k].length && pixels.every((v, i) => v === b[k][i]));
  // the browser's own drawImage, kept from the first watch: a watch that never saw a change leaves no wrapper
  const draw = window.__drawImage = window.__drawImage || CanvasRenderingContext2D.prototype.drawImage;
  let released = null, before = null;
  CanvasRenderingContext2D.prototype.drawImage = function (...args) {
    const result = draw.apply(this, args);
    if (released !== null && canvases.includes(this.canvas) && !same(picture(), before)) {
      CanvasRenderingContext2D.prototype.drawImage = draw;
      requestAnimationFrame(() => { window.__redrawn = performance.now() - released; });
    }
    return result;
  };
  // on the window, in the capture phase: before the slider's own handlers, which may stop the event
  window.addEventListener('mouseup', () => {
    released = performance.now();
    before = picture();
  }, {once: true, capture: true});
}"""


def _notebook(cells):
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell(source) for source in cells]
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return notebook


def timed_run_all(page):
    started = time.monotonic()
    run_all(page)
    return time.monotonic() - started


def timed_validate(page):
    page.keyboard.press("Control+s")
    page.wait_for_selector(".jp-mod-dirty", state="detached")
    started = time.monotonic()
    dialog = press_validate(page)
    seconds = time.monotonic() - started
    text = dialog.inner_text()
    dialog.locator("button").last.click()
    return seconds, text


def slider_seconds(page, drags=3, distance=120):
    """The least time, over `drags` drags of the first LivePlot's slider nearest its figure, from the mouse's
    release to a changed picture on its canvas (s); None if no drag redrew."""
    box = page.locator(".widget-vbox:has(.noUi-handle):has(.jupyter-matplotlib-figure)").first
    box.wait_for(state="attached")
    canvas = box.locator(".jupyter-matplotlib-figure canvas").first
    page.wait_for_function("c => c.width > 0 && c.height > 0", arg=canvas.element_handle())
    figure = box.locator(".jupyter-matplotlib-figure").first
    slider = box.locator(".noUi-handle").last
    slider.evaluate("e => e.scrollIntoView({block: 'center'})")
    time.sleep(1.0)   # the first picture lands
    seen = []
    for k in range(drags):
        figure.evaluate(WATCH_JS)
        where = slider.bounding_box()
        x, y = where["x"] + where["width"] / 2, where["y"] + where["height"] / 2
        if k == 0:
            sign = -1 if x > 400 else 1   # towards the middle, then back and forth
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + sign * distance * (1 if k % 2 == 0 else -1), y, steps=8)
        page.mouse.up()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and page.evaluate("() => window.__redrawn") is None:
            time.sleep(0.02)
        redrawn = page.evaluate("() => window.__redrawn")
        if redrawn is not None:
            seen.append(redrawn / 1000)
        wait_idle(page)
        time.sleep(0.5)
    return min(seen) if seen else None


@pytest.fixture(scope="module")
def overhead(browser, lab):
    """What the browser costs with nothing to compute, measured in this run."""
    (lab.root / "timing").mkdir(exist_ok=True)
    nbformat.write(_notebook(["pass"]), lab.root / "timing" / "empty.ipynb")   # (an empty cell never runs)
    nbformat.write(_notebook([
        "from course_lib.notebook import setup\nsetup()\nimport numpy as np\nfrom course_lib.widgets import LivePlot",
        # the stored line moves along the time axis: its limits stay, so the kernel redraws the curve alone on
        # the saved background (the least any widget's move costs), not the whole figure
        "t = np.linspace(0, 2, 1000)\n"
        "live = LivePlot(lambda phase: {'p': {'y': (t, np.sin(5 * t + phase))}},\n"
        "                sliders={'phase': (0.1, 5, 0.1, 1.0)},\n"
        "                panels={'p': dict(xlabel='time (s)', ylabel='y (m)')}, figsize=(9.0, 4.0))\n"
        "live.widget"]), lab.root / "timing" / "stored_line.ipynb")
    with laptop_page(browser) as page:
        open_notebook(page, lab, "timing/empty.ipynb")
        measured = {"run_all": timed_run_all(page), "validate": timed_validate(page)[0]}
        open_notebook(page, lab, "timing/stored_line.ipynb")
        run_all(page)
        measured["slider"] = slider_seconds(page)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "overhead-timing.json").write_text(json.dumps(measured, indent=1))
    assert measured["slider"] is not None, "the stored-line widget never redrew: the drag does not reach the slider"
    return measured


def finished(lab, assignment):
    """The student notebook with every answer cell holding the instructor's answer, beside the original."""
    answers = solution_sources(assignment)
    notebook = nbformat.read(str(lab.root / "notebooks" / assignment / f"{assignment}.ipynb"), as_version=4)
    for cell in notebook.cells:
        grade_id = cell.metadata.get("nbgrader", {}).get("grade_id")
        if cell.cell_type == "code" and grade_id in answers:
            cell.source = answers[grade_id]
    path = f"notebooks/{assignment}/{assignment}_finished.ipynb"
    nbformat.write(notebook, str(lab.root / path))
    return path


def _params():
    return [pytest.param(a, id=a, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=SLOW[a]))
            if a in SLOW else pytest.param(a, id=a) for a in ASSIGNMENTS]


@pytest.mark.parametrize("assignment", _params())
def test_students_wait_at_most_the_targets(browser, lab, overhead, assignment):
    """Run All to the first exercise within 10 s, Validate of the finished notebook within 10 s, a slider's
    redraw within 0.1 s, each beyond the overhead measured in this run."""
    measured = {}
    with laptop_page(browser) as page, screenshot_on_failure(page, f"{assignment}-timing"):
        open_notebook(page, lab, f"notebooks/{assignment}/{assignment}.ipynb")
        measured["run_all"] = timed_run_all(page)
        open_notebook(page, lab, finished(lab, assignment))
        measured["validate"], report = timed_validate(page)
        run_all(page)   # the finished notebook's widgets (06's needs the student's controller)
        time.sleep(2.0)
        widget = page.locator(".widget-vbox:has(.noUi-handle):has(.jupyter-matplotlib-figure)").count() > 0
        if widget:
            measured["slider"] = slider_seconds(page)
    measured["overhead"] = overhead
    (ARTIFACTS / f"{assignment}-timing.json").write_text(json.dumps(measured, indent=1))
    assert "Traceback" not in report, report[:2000]
    slow = [f"{what}: {measured[what]:.2f} s, {measured[what] - overhead[what]:.2f} s beyond the browser's "
            f"{overhead[what]:.2f} s (target {target:g} s)"
            for what, target in TARGETS.items()
            if measured.get(what) is not None and measured[what] - overhead[what] > target]
    if widget:
        assert measured["slider"] is not None, "dragging the slider never changed its figure"
    assert slow == [], f"{assignment} is slow: " + "; ".join(slow)
