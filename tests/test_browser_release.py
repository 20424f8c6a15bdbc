"""The student release in JupyterLab, with exactly the settings it ships, at a laptop's 1366x768.

A release is built from this working tree; its own `course.py` stamps the notebooks and installs the
course's JupyterLab settings (jupyter/) under a prefix of their own, and JupyterLab is started with
the arguments `course.py` starts it with. Then, as a new student:

- the start command lands on assignment 01 (the address JupyterLab prints, and `/`);
- of nbgrader only Validate shows: no Nbgrader menu, no formgrader, no assignment or course list;
- no notebook shows the unsaved mark after it is opened and its kernel has started (the notebooks
  opened one after the other in one page, as a student goes on to the next assignment);
- the page asks no host but the local server, also while 01 (answered from the instructor's
  solutions) runs its animations.

Screenshots: test-artifacts/browser/release-*.png.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import secrets
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import nbformat
import pytest

from conftest import solved
from test_browser import (ARTIFACTS, _free_port, browser, laptop_page, run_all,  # noqa: F401
                          serving, wait_idle)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from instructor import release  # noqa: E402

pytestmark = pytest.mark.browser


def _course_module(folder: Path):
    spec = importlib.util.spec_from_file_location("released_course", folder / "course.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """(release folder, its course.py module, JupyterLab's address, token, the server's log)."""
    base = tmp_path_factory.mktemp("release")
    out = release.build(base / "course")
    course = _course_module(out)
    prefix = base / "prefix"
    course.install_settings(prefix)
    course.stamp_notebooks(Path(sys.executable), out / "notebooks")
    # worked: 01 answered with the instructor's solutions, to run its animations
    first = out / "notebooks" / "01_interaction_control" / "01_interaction_control.ipynb"
    worked = solved(nbformat.read(str(first), as_version=4),
                    nbformat.read(str(ROOT / "solutions" / first.parent.name / first.name), as_version=4))
    nbformat.write(worked, str(first.with_name("worked.ipynb")))
    course.stamp_notebooks(Path(sys.executable), out / "notebooks")

    port, token = _free_port(), secrets.token_hex(12)
    env = {k: v for k, v in os.environ.items() if k not in ("COURSE_INTERACTIVE", "MPLBACKEND")}
    env["JUPYTER_CONFIG_PATH"] = str(prefix / "etc" / "jupyter")     # labconfig/ and jupyter_server_config.d/
    command = course.lab_command(Path(sys.executable)) + [
        "--no-browser", "--ip=127.0.0.1", f"--port={port}", f"--IdentityProvider.token={token}",
        f"--LabApp.app_settings_dir={prefix / 'share' / 'jupyter' / 'lab' / 'settings'}",
        f"--LabApp.user_settings_dir={base / 'user-settings'}", f"--LabApp.workspaces_dir={base / 'workspaces'}"]
    if "--allow-root" not in command and hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")
    log_path = base / "jupyterlab.log"
    with serving(command, out, env, port, log_path):
        yield out, course, f"http://127.0.0.1:{port}", token, log_path


@pytest.fixture(scope="module")
def student_page(browser, shipped):  # noqa: F811 -- the fixture imported from test_browser
    """One page of a new student, with every request it makes recorded."""
    out, course, url, token, log = shipped
    with laptop_page(browser) as page:
        page.requests = []
        page.on("request", lambda request: page.requests.append(request.url))
        yield page


def _shot(page, name):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(Exception):
        page.screenshot(path=str(ARTIFACTS / f"release-{name}.png"))


#: the tab of the document shown in the main area
CURRENT_TAB = ".lm-DockPanel-tabBar .lm-TabBar-tab.lm-mod-current"


def _first_notebook(course) -> str:
    return course.FIRST


def test_the_start_command_lands_on_01(student_page, shipped):
    out, course, url, token, log = shipped
    first = _first_notebook(course)
    assert first.startswith("01_"), first
    printed = [line for line in log.read_text().splitlines() if "http://127.0.0.1" in line]
    assert printed and all(f"/lab/tree/{first}" in line for line in printed), printed
    student_page.goto(f"{url}/?token={token}")
    student_page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    _shot(student_page, "start")
    assert f"/lab/tree/{first}" in student_page.url, student_page.url
    current = student_page.locator(CURRENT_TAB).inner_text()
    assert Path(first).name in current, f"the page opened {current!r}, not {first}"


def test_of_nbgrader_only_validate_shows(student_page, shipped):
    out, course, url, token, log = shipped
    student_page.goto(f"{url}/lab/workspaces/menus/tree/{_first_notebook(course)}?reset&token={token}")
    student_page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    wait_idle(student_page)
    menus = student_page.locator(".lm-MenuBar-itemLabel").all_inner_texts()
    assert menus and "Nbgrader" not in menus, menus
    assert student_page.locator("#jp-mainmenu-nbgrader").count() == 0
    toolbar = student_page.locator(".jp-NotebookPanel-toolbar").inner_text()
    assert "Validate" in toolbar, toolbar
    for panel in ("formgrader", "assignments", "courses", "create_assignment"):
        response = student_page.request.get(f"{url}/{panel}?token={token}")
        assert response.status == 404, (panel, response.status)


def open_from_path(page, path: str) -> None:
    """Open a notebook as a student does in a JupyterLab page already loaded: File > Open from Path..."""
    page.locator(".lm-MenuBar-itemLabel", has_text="File").first.click()
    page.locator(".lm-Menu-itemLabel", has_text="Open from Path").first.click()
    dialog = page.locator(".jp-Dialog")
    dialog.locator("input").fill(path)
    dialog.locator(".jp-Dialog-button.jp-mod-accept").click()
    dialog.wait_for(state="detached")


@pytest.mark.parametrize("assignment", sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*")))
def test_a_notebook_opened_is_not_changed(student_page, shipped, assignment):
    """Each notebook opened in turn in one page (the first one loads JupyterLab, the others come through
    File > Open from Path, as a student opens the next assignment); the notebooks opened before stay open,
    and none of them may show the unsaved mark."""
    out, course, url, token, log = shipped
    path = f"{assignment}/{assignment}.ipynb"
    if student_page.locator(".lm-MenuBar-itemLabel").count() == 0:      # no JupyterLab in the page yet
        student_page.goto(f"{url}/lab/workspaces/opened/tree/{path}?reset&token={token}")
    else:
        open_from_path(student_page, path)
    student_page.wait_for_function("([selector, name]) => document.querySelector(selector)?.innerText.includes(name)",
                                   arg=[CURRENT_TAB, f"{assignment}.ipynb"])
    student_page.locator(".jp-NotebookPanel .jp-Cell").locator("visible=true").first.wait_for()   # its cells shown
    wait_idle(student_page)               # the status bar: the current notebook's kernel
    time.sleep(2.0)                       # the kernel's language_info arrives after idle
    dirty = student_page.locator(".lm-TabBar-tab.jp-mod-dirty").all_inner_texts()
    if dirty:
        _shot(student_page, f"{assignment}-unsaved")
    assert dirty == [], f"opening {assignment}: these notebooks show the unsaved mark: {dirty}"


def test_the_page_asks_no_other_host_also_while_01_animates(student_page, shipped):
    out, course, url, token, log = shipped
    student_page.goto(f"{url}/lab/workspaces/worked/tree/01_interaction_control/worked.ipynb?reset&token={token}")
    student_page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    wait_idle(student_page)
    run_all(student_page)
    errors = student_page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']").count()
    assert errors == 0, "the worked 01 did not run cleanly"
    animations = student_page.locator(".jp-OutputArea-output .animation").count()
    _shot(student_page, "worked-01")
    assert animations > 0, "01's animations did not draw"
    local = urlparse(url).netloc
    hosts = sorted({urlparse(u).netloc for u in student_page.requests if urlparse(u).scheme in ("http", "https", "ws", "wss")})
    assert len(student_page.requests) > 50, len(student_page.requests)     # the recording works
    assert hosts == [local], f"requests to other hosts: {[h for h in hosts if h != local]}"
