"""A class handed in through an LMS, graded, and its grades exported back to that LMS.

For Canvas and for Moodle: a realistic download (tests/lms_fixtures.py) of assignment 01 from
four students (a correct notebook on time, the same 30 hours late, the untouched notebook, and
in Moodle one student who typed online text only) goes through the commands the instructor
guide gives, as subprocesses from the course root:

    .venv/bin/python instructor/collect.py 01_interaction_control download.zip
    .venv/bin/python instructor/grade_class.py 01_interaction_control
    .venv/bin/python instructor/export_grades.py --format canvas|moodle --assignment 01_interaction_control

with a term.toml (per_day 10 %), and the LMS file must hold exactly the LMS ids, the names the
LMS gave, and the final scores after the late penalty: 5, 4 and 0 of 5, and no row for a student
who handed in no notebook. Each course copy comes with 01 generated (tests/graded_class.py
`prepared_course`: one generate_assignment for both copies, which grade_class.py would otherwise run
in each, as it does on an instructor's fresh clone: the recipe of tests/test_instructor_guide.py
covers that).
"""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

import pytest

from conftest import read, release_path, solution_path
from graded_class import prepared_course
from lms_fixtures import canvas_zip, moodle_zip

A = "01_interaction_control"
TERM = textwrap.dedent('''
    timezone = "America/New_York"
    [late_penalty]
    method = "per_day"
    percent = 10
    [due]
    "01_interaction_control" = "2027-03-01 23:59"
''')
LMSES = ("canvas", "moodle")
ON_TIME, LATE = datetime(2027, 3, 1, 22, 0), datetime(2027, 3, 3, 5, 59)   # 30 h late: 2 started days


def run(root: Path, *args: str) -> str:
    result = subprocess.run([sys.executable, *args], cwd=root, capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, f"{' '.join(args)} failed:\n{result.stdout}\n{result.stderr}"
    return result.stdout


def download(lms: str, path: Path) -> Path:
    solved, untouched = solution_path(A), release_path(A)
    if lms == "canvas":
        return canvas_zip(path, {12345: ("doejane", solved, ON_TIME), 12346: ("roesmith", solved, LATE, True),
                                 12347: ("leejo", untouched, ON_TIME)}, assignment=A)
    return moodle_zip(path, {501: ("Érin Exâmple", solved, ON_TIME), 502: ("Bo Li", solved, LATE),
                             503: ("Ana María Ruiz", untouched, ON_TIME)}, assignment=A,
                      online_text={504: ("Kim Online", "<p>my answers are in the text box</p>", ON_TIME)})


def lms_round_trip(lms: str, root: Path) -> tuple:
    """Collect, grade and export one LMS's download in a course copy at `root` (prepared_course)."""
    (root / "term.toml").write_text(TERM)
    zipped = download(lms, root / "download.zip")
    collected = run(root, "instructor/collect.py", A, zipped.name)
    graded = run(root, "instructor/grade_class.py", A)
    exported = run(root, "instructor/export_grades.py", "--format", lms, "--assignment", A)
    with open(root / "grading" / "exports" / f"{A}_{lms}.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return lms, root, collected, graded, exported, rows


@pytest.fixture(scope="module")
def round_trips(tmp_path_factory):
    """Both LMS round trips, side by side (each course copy is its own; the commands are subprocesses)."""
    roots = {lms: prepared_course(tmp_path_factory.mktemp(lms) / "course", [A]) for lms in LMSES}
    with ThreadPoolExecutor(max_workers=len(LMSES)) as pool:
        futures = {lms: pool.submit(lms_round_trip, lms, root) for lms, root in roots.items()}
        return {lms: future.result() for lms, future in futures.items()}


@pytest.fixture(params=LMSES)
def round_trip(request, round_trips):
    return round_trips[request.param]


def test_the_solution_is_worth_five_points():
    """The expected scores below assume the solution gets all 5 points of 01 and the untouched notebook 0."""
    nb = read(solution_path(A))
    points = sum(float(c.metadata.get("nbgrader", {}).get("points", 0) or 0) for c in nb.cells)
    assert points == 5.0


def test_every_notebook_is_filed_under_the_lms_id(round_trip):
    lms, root, collected, *_ = round_trip
    ids = ["12345", "12346", "12347"] if lms == "canvas" else ["501", "502", "503"]
    for student in ids:
        assert (root / "grading" / "submitted" / student / A / f"{A}.ipynb").is_file(), collected
    assert "3 collected this run" in collected
    if lms == "moodle":
        assert not (root / "grading" / "submitted" / "504").exists()     # online text only: no notebook


def test_the_lms_file_holds_final_scores_and_only_those_who_handed_in(round_trip):
    lms, root, collected, graded, exported, rows = round_trip
    header, body = rows[0], rows[1:]
    if lms == "canvas":
        assert header == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", A]
        got = {row[1]: (row[0], row[5]) for row in body}
        assert got == {"12345": ("doejane", "5"), "12346": ("roesmith", "4"), "12347": ("leejo", "0")}
    else:
        assert header[:6] == ["Identifier", "Full name", "Email address", "Status", "Grade", "Maximum Grade"]
        got = {row[0]: (row[1], row[4], row[5]) for row in body}
        assert got == {"Participant 501": ("Érin Exâmple", "5", "5"), "Participant 502": ("Bo Li", "4", "5"),
                       "Participant 503": ("Ana María Ruiz", "0", "5")}


def test_the_report_says_who_was_late(round_trip):
    lms, root, *_ = round_trip
    late = "12346" if lms == "canvas" else "502"
    with open(root / "grading" / "reports" / "report.csv", newline="", encoding="utf-8") as f:
        report = {row["student"]: row for row in csv.DictReader(f)}
    assert report[late]["late_by"] == "1 d 6 h" and float(report[late]["final_score"]) == 4.0
    assert "EST (America/New_York)" in report[late]["due"]
    assert all(row["late_by"] == "" for student, row in report.items() if student != late)
