"""The formgrader (`make formgrader`: instructor/formgrader.py), started by its documented command in a
copy of the session's graded class of 01 (conftest `class_of_01`, with its FAILED student `broken`,
who handed in "this is not json"), read over HTTP, stopped:

- it serves the course's own gradebook (nbgrader_config.py read: the graded students and their
  scores as the gradebook holds them);
- the manual-grading list of the notebook (formgrader's "Manual grading": api/submitted_notebooks)
  lists every student whose notebook nbgrader graded; `broken` is not in it (nbgrader recorded no
  notebook of a file it could not read: there is nothing to grade by hand), but the submissions list
  (api/submissions) shows `broken` as submitted, with no score;
- its log has no "CRITICAL" line and no "Unwritable directory" (its exchange is grading/exchange/);
- `make -n formgrader` runs that command.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from conftest import REPO

A1 = "01_interaction_control"
TOKEN = "formgrader-test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get(port: int, path: str):
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}", headers={"Authorization": f"token {TOKEN}"})
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read().decode())


@pytest.fixture(scope="module")
def served(class_of_01, tmp_path_factory):
    from graded_class import graded_copy

    root = graded_copy(class_of_01.root, tmp_path_factory.mktemp("formgrader") / "course")
    port, log = free_port(), root / "formgrader.log"
    with open(log, "w") as out:
        server = subprocess.Popen([sys.executable, "instructor/formgrader.py", "--port", str(port), "--no-browser",
                                   "--token", TOKEN], cwd=str(root), stdout=out, stderr=subprocess.STDOUT,
                                  start_new_session=True)
    seen = {"root": root, "statuses": class_of_01.statuses[A1]}
    try:
        deadline = time.monotonic() + 300
        while True:
            try:
                get(port, "/formgrader/api/status")
                break
            except (urllib.error.URLError, ConnectionError, OSError):
                assert server.poll() is None, log.read_text()[-3000:]
                assert time.monotonic() < deadline, log.read_text()[-3000:]
                time.sleep(1)
        seen["submissions"] = {s["student"]: s for s in get(port, f"/formgrader/api/submissions/{A1}")}
        seen["manual"] = {s["student"]: s for s in get(port, f"/formgrader/api/submitted_notebooks/{A1}/{A1}")}
        seen["assignments"] = get(port, "/formgrader/api/assignments")
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()
    seen["returncode"] = server.returncode
    seen["log"] = log.read_text()
    return seen


def test_it_serves_the_course_gradebook(served):
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    graded = sorted(s for s, status in served["statuses"].items() if not status.startswith("FAILED"))
    assert sorted(served["manual"]) == graded, served["manual"]
    with Gradebook(load_config(served["root"]).CourseDirectory.db_url) as gb:
        for student in graded:
            assert served["manual"][student]["score"] == pytest.approx(gb.find_submission(A1, student).score)
    assert A1 in [a["name"] for a in served["assignments"]]


def test_a_failed_student_is_listed_as_submitted_not_for_manual_grading(served):
    assert served["statuses"]["broken"].startswith("FAILED: NotJSONError")
    assert "broken" not in served["manual"]
    broken = served["submissions"]["broken"]
    assert broken["submitted"] is True and not broken.get("score"), broken


def test_its_log_has_no_exchange_errors(served):
    assert "CRITICAL" not in served["log"] and "Unwritable directory" not in served["log"], served["log"][-3000:]
    assert (served["root"] / "grading" / "exchange").is_dir()


def test_make_formgrader_runs_it():
    out = subprocess.run(["make", "-n", "-o", "setup", "-o", "sandbox", "formgrader"], cwd=str(REPO),
                         capture_output=True, text=True, check=True).stdout
    assert "instructor/formgrader.py" in out
