"""Lateness from a source that can be trusted (instructor/submission_times.py, collect.py --times).

Canvas's download stamps every zip entry with the moment the zip was built, so its times say nothing
about lateness. Unit tests: the three times-file formats and their errors, the "looks like a
download" warning, Canvas's LATE mark standing in. Then a Canvas class of 01 whose entries all carry
the zip's build time (after the due date), collected and graded by the real commands (nbgrader, the
sandbox): without a times file the LATE-marked student alone loses the penalty and the report says
why; with Canvas's API answer (--times) each student's real lateness counts. Each of those two course
copies comes with 01 generated (tests/graded_class.py `prepared_course`: one generate_assignment, made
once per session, instead of grade_class.py's in each copy).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from datetime import datetime, timedelta, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

import pytest

from conftest import read, release_path, solution_path, solved
from graded_class import prepared_course
from lms_fixtures import canvas_zip

from instructor.submission_times import (TimesError, download_warning, late_mark_time, read_times, settle)
from instructor.term import Term

ZURICH = ZoneInfo("Europe/Zurich")
A = "01_interaction_control"
DUE = datetime(2027, 3, 1, 23, 59, tzinfo=ZURICH)


# --- the times files ---------------------------------------------------------------------------------
def test_canvas_api_json_gives_each_user_s_submitted_at(tmp_path):
    path = tmp_path / "subs.json"
    path.write_text(json.dumps([{"user_id": 12345, "submitted_at": "2027-03-01T22:10:00Z", "late": False},
                                {"user_id": 12346, "submitted_at": None},                  # never submitted
                                {"user_id": 12347, "submitted_at": "2027-03-03T08:00:00Z", "late": True}]))
    assert read_times(path, ZURICH) == {"12345": datetime(2027, 3, 1, 22, 10, tzinfo=timezone.utc),
                                        "12347": datetime(2027, 3, 3, 8, 0, tzinfo=timezone.utc)}


def test_moodle_grading_worksheet_gives_last_modified_submission(tmp_path):
    path = tmp_path / "worksheet.csv"
    path.write_text('\ufeffIdentifier,"Full name","Email address",Status,Grade,"Last modified (submission)"\n'
                    '"Participant 501","Érin Exâmple",e@x.org,"Submitted for grading",,"Monday, 1 March 2027, 11:58 PM"\n'
                    '"Participant 502","Bo Chen",b@x.org,"No submission",,-\n', encoding="utf-8")
    assert read_times(path, ZURICH) == {"501": datetime(2027, 3, 1, 23, 58, tzinfo=ZURICH)}


def test_a_plain_csv_reads_times_with_or_without_an_offset(tmp_path):
    path = tmp_path / "times.csv"
    path.write_text("student_id,submitted_at\nalice,2027-03-01T23:00:00\nbob,2027-03-02T10:00:00+00:00\n")
    assert read_times(path, ZURICH) == {"alice": datetime(2027, 3, 1, 23, 0, tzinfo=ZURICH),
                                        "bob": datetime(2027, 3, 2, 10, 0, tzinfo=timezone.utc)}


@pytest.mark.parametrize("name, text, message", [
    ("t.csv", "who,when\na,b\n", "the columns are ['when', 'who']; expected Moodle's grading worksheet"),
    ("t.csv", "student_id,submitted_at\nalice,yesterday\n", "t.csv line 2: 'yesterday' is not a time"),
    ("t.json", "{not json", "not JSON"),
    ("t.json", '{"user_id": 1}', "expected a list of Canvas submissions with user_id and submitted_at"),
])
def test_a_times_file_that_cannot_be_used_is_named(tmp_path, name, text, message):
    (tmp_path / name).write_text(text)
    with pytest.raises(TimesError, match=__import__("re").escape(message)):
        read_times(tmp_path / name, ZURICH)
    with pytest.raises(TimesError, match="no such file"):
        read_times(tmp_path / "missing.csv", ZURICH)


# --- which time counts ----------------------------------------------------------------------------------
def test_zip_times_that_look_like_a_download_are_named():
    built = datetime(2027, 3, 4, 10, 14, tzinfo=ZURICH)
    assert "about the same time (2027-03-04 10:14)" in download_warning([built, built + timedelta(seconds=40)], DUE)
    later = [DUE + timedelta(hours=3), DUE + timedelta(days=2)]
    assert "every zip entry is after the due date" in download_warning(later, DUE)
    uploads = [DUE - timedelta(hours=5), DUE + timedelta(hours=2)]
    assert download_warning(uploads, DUE) == ""
    assert download_warning([built], None) == ""              # one entry, no due date: nothing to tell


def test_canvas_s_late_mark_stands_in_for_a_build_time():
    term = Term(timezone=ZURICH, penalty_method="per_day", percent=10, grace_minutes=5, due={A: DUE},
                extensions={A: {"ext": DUE + timedelta(days=3)}})
    built = DUE + timedelta(days=2)
    students = {s: {"notebooks": [Path(f"/x/{s}.ipynb")], "times": {f"/x/{s}.ipynb": built}, "late": late,
                    "extras": []} for s, late in (("ontime", False), ("late", True), ("ext", True))}
    note = settle(students, "canvas", term, A, None)
    assert "lateness from Canvas's LATE mark instead" in note and "--times" in note
    assert students["ontime"]["times"] == {}
    assert students["late"]["times"] == {"/x/late.ipynb": DUE + timedelta(minutes=5, seconds=1)}
    assert students["ext"]["times"] == {"/x/ext.ipynb": DUE + timedelta(days=3, minutes=5, seconds=1)}
    assert late_mark_time(True, None, 5) is None


def test_a_times_file_wins_and_a_missing_student_keeps_the_zip_time():
    term = Term(timezone=ZURICH, due={A: DUE})
    built = DUE + timedelta(days=2)
    students = {s: {"notebooks": [Path(f"/x/{s}.ipynb")], "times": {f"/x/{s}.ipynb": built}, "late": False,
                    "extras": []} for s in ("a", "b")}
    note = settle(students, "canvas", term, A, {"a": DUE - timedelta(hours=1)}, "subs.json")
    assert note == "note: submission times from subs.json (the times file), not from the zip"
    assert students["a"]["times"] == {"/x/a.ipynb": DUE - timedelta(hours=1)}
    assert students["b"]["times"] == {"/x/b.ipynb": built}
    assert students["b"]["extras"] == ["not in the times file: the zip's time kept"]


def test_moodle_build_times_are_kept_with_a_warning():
    term = Term(timezone=ZURICH, due={A: DUE})
    built = DUE + timedelta(days=1)
    students = {"501": {"notebooks": [Path("/x/a")], "times": {"/x/a": built}, "late": False, "extras": []}}
    note = settle(students, "moodle", term, A, None)
    assert "lateness will be wrong" in note and "grading worksheet" in note
    assert students["501"]["times"] == {"/x/a": built}


# --- a Canvas class, collected and graded by the real commands ---------------------------------------------
TERM = f'''
    timezone = "Europe/Zurich"
    [late_penalty]
    method = "per_day"
    percent = 10
    [due]
    "{A}" = "2027-03-01 23:59"
'''
BUILT = datetime(2027, 3, 4, 10, 14, 0)          # when the instructor downloaded: after the due date
#: Canvas's own times (its API): 12345 on time, 12346 30 h late (2 started days), 12347 on time
API = [{"user_id": 12345, "submitted_at": "2027-03-01T21:00:00Z"},
       {"user_id": 12346, "submitted_at": "2027-03-03T04:59:00Z"},
       {"user_id": 12347, "submitted_at": "2027-03-01T22:50:00Z"}]


def _graded(tmp_path: Path, *times_args: str) -> tuple[dict, str, float]:
    """({student: (score, penalty)}, collect.s output, max score) of the Canvas class collected with `times_args`."""
    from nbgrader.api import Gradebook

    root = prepared_course(tmp_path / "course", [A])
    (root / "term.toml").write_text(textwrap.dedent(TERM), encoding="utf-8")
    notebook = solved(read(release_path(A, root)), read(solution_path(A, root)))
    archive = canvas_zip(tmp_path / "canvas.zip", {12345: ("doejane", notebook, BUILT),
                                                   12346: ("roesmith", notebook, BUILT, True),   # LATE
                                                   12347: ("leejo", notebook, BUILT)}, assignment=A)
    collected = subprocess.run([sys.executable, "instructor/collect.py", A, str(archive), *times_args], cwd=root,
                               capture_output=True, text=True, timeout=600)
    assert collected.returncode == 0, collected.stdout + collected.stderr
    graded = subprocess.run([sys.executable, "instructor/grade_class.py", A], cwd=root, capture_output=True,
                            text=True, timeout=1800)
    assert graded.returncode == 0, graded.stdout[-3000:] + graded.stderr[-3000:]
    with Gradebook("sqlite:///" + str(root / "grading" / "gradebook.db")) as gb:
        scores = {s: (gb.find_submission(A, s).score, gb.find_submission(A, s).late_submission_penalty)
                  for s in ("12345", "12346", "12347")}
        top = gb.find_assignment(A).max_score
    return scores, collected.stdout, top


@pytest.mark.integration
def test_a_canvas_zip_stamped_at_its_build_time_takes_lateness_from_the_late_mark(tmp_path):
    scores, printed, top = _graded(tmp_path)
    assert "submission times" in printed and "the time the LMS built the zip" in printed \
        and "Canvas's LATE mark instead" in printed, printed
    # built three days after the due date: by the zip's times everyone would lose 30 %
    assert scores["12345"] == (top, 0.0) and scores["12347"] == (top, 0.0)
    assert scores["12346"] == (top, pytest.approx(0.1 * top))        # just past the due date: one started day


@pytest.mark.integration
def test_canvas_s_own_times_give_each_student_s_real_lateness(tmp_path):
    times = tmp_path / "submissions.json"
    times.write_text(json.dumps(API))
    scores, printed, top = _graded(tmp_path, "--times", str(times))
    assert "submission times from submissions.json" in printed, printed
    assert scores["12345"] == (top, 0.0) and scores["12347"] == (top, 0.0)
    assert scores["12346"] == (top, pytest.approx(0.2 * top))        # 30 h late: two started days
