"""A notebook that is not a notebook, from collect to the exports, through real nbgrader and the sandbox
on a copy of the session's class of 01 (conftest `class_of_01`: its student `broken` handed in
"this is not json" and was graded once, FAILED).

- collect.py files such a file with a WARNING naming the student and the file, and names the student
  in its last line (a new student `broken2`, and `broken` again: "unchanged", still warned);
- grading records `FAILED: NotJSONError: ...` and lists it at the end of the run (exit status 1); a
  plain run does not grade the same file again (it says why, naming the student), a changed file is
  graded (broken2, collected now);
- the report's row: the status, kernel_died false (no kernel ran), a note saying what to do;
- the exports (Canvas, Moodle, grades.csv) leave the student out and say how to record 0, and record
  0 with --missing-as-zero (the Makefile's MISSING_AS_ZERO=1 passes it);
- feedback.py names the students with a submission who have no page, and why.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

A1 = "01_interaction_control"
NOT_JSON = b"this is not json"


def said(call, *args, **kwargs):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        value = call(*args, **kwargs)
    return value, out.getvalue()


def marker(root: Path, student: str) -> dict:
    return json.loads((root / "grading/.grade_class" / A1 / f"{student}.json").read_text())


def rows_of(path: Path) -> dict[str, dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def broken(class_of_01, tmp_path_factory):
    from graded_class import graded_copy, report_rows
    from instructor.collect import collect, summary
    from instructor.grade_class import grade_class

    assert class_of_01.statuses[A1]["broken"].startswith("FAILED: NotJSONError"), class_of_01.statuses
    root = graded_copy(class_of_01.root, tmp_path_factory.mktemp("broken") / "course")
    seen = {"first_graded_at": marker(root, "broken")["graded_at"]}
    inbox = tmp_path_factory.mktemp("inbox")
    for student in ("broken", "broken2"):
        (inbox / student).mkdir()
        (inbox / student / f"{A1}.ipynb").write_bytes(NOT_JSON)
    seen["collect"], _ = collect(A1, inbox, root=root)
    seen["summary"] = summary(seen["collect"], A1, root)
    seen["plain"] = said(grade_class, [A1], ["broken", "broken2"], root=root)
    seen["again"] = said(grade_class, [A1], ["broken", "broken2"], root=root)
    seen["report"] = {r["student"]: r for r in report_rows(root)}
    seen["root"] = root
    return seen


def test_collect_names_the_student_and_the_file(broken):
    from instructor.collect import BROKEN

    line = broken["collect"]["broken2"]
    assert line.startswith("collected (WARNING: 01_interaction_control.ipynb is not a notebook: not valid JSON ("), line
    assert "ask the student for the notebook again and collect with --force" in line
    assert broken["collect"]["broken"].startswith("unchanged (the same submission was collected ")
    assert "WARNING: 01_interaction_control.ipynb is not a notebook" in broken["collect"]["broken"]
    assert broken["summary"].startswith("1 collected this run (0 replaced), 1 unchanged, 0 refused, "
                                        "2 with a broken notebook (broken, broken2); ")
    assert (broken["root"] / "grading/submitted/broken2" / A1 / f"{A1}.ipynb").read_bytes() == NOT_JSON
    assert "--missing-as-zero" in BROKEN


@pytest.mark.parametrize("content, why", [
    (b"this is not json", "not a notebook: not valid JSON (Expecting value: line 1 column 1 (char 0))"),
    (b"\xff\xfe", "not a notebook: not UTF-8 text"),
    (b'{"cells": []}', "not a notebook: JSON without a notebook's nbformat and cells"),
    (b"[1, 2]", "not a notebook: JSON without a notebook's nbformat and cells"),
])
def test_what_is_not_a_notebook(content, why):
    from instructor.collect import broken_notebook

    assert broken_notebook(content) == why


def test_the_released_notebook_is_a_notebook():
    from instructor.collect import broken_notebook

    assert broken_notebook((REPO / "notebooks" / A1 / f"{A1}.ipynb").read_bytes()) == ""


def test_a_new_broken_file_is_graded_and_failed_the_same_one_is_not_graded_again(broken, class_of_01):
    statuses, out = broken["plain"]
    assert statuses[A1]["broken2"].startswith("FAILED: NotJSONError: Notebook does not appear to be JSON"), out
    assert statuses[A1]["broken"] == class_of_01.statuses[A1]["broken"]
    assert f"{A1} broken: FAILED: NotJSONError" in out
    assert "(not graded again: the submission, the tests and the deadline are those it failed with; " \
           "--force grades it again)" in out
    assert marker(broken["root"], "broken")["graded_at"] == broken["first_graded_at"]
    assert "grading 1 submission(s)" in out, out
    tail = out[out.index("2 submission(s) could not be graded (exit status 1"):]
    assert f"  {A1} broken: FAILED: NotJSONError" in tail and f"  {A1} broken2: FAILED: NotJSONError" in tail


def test_a_second_plain_run_grades_neither(broken):
    statuses, out = broken["again"]
    assert "grading " not in out, out
    assert out.count("(not graded again: ") == 2, out
    assert {s: v.split(":")[0] for s, v in statuses[A1].items()} == {"broken": "FAILED", "broken2": "FAILED"}


def test_grade_class_exits_1_and_says_who(broken):
    """The command as typed (.venv/bin/python instructor/grade_class.py NN) in the course copy."""
    done = subprocess.run([sys.executable, "instructor/grade_class.py", A1, "--student", "broken2"],
                          cwd=str(broken["root"]), capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stdout + done.stderr
    assert f"{A1} broken2: FAILED: NotJSONError" in done.stdout
    assert f"1 submission(s) could not be graded (exit status 1" in done.stdout


def test_the_report_records_it_and_says_what_to_do(broken):
    from instructor.report import FAILED_NOTE

    row = broken["report"]["broken2"]
    assert row["status"].startswith("FAILED: NotJSONError: Notebook does not appear to be JSON")
    assert row["kernel_died"] is False
    assert FAILED_NOTE in row["notes"]
    assert "--missing-as-zero" in FAILED_NOTE
    assert FAILED_NOTE not in broken["report"]["instructor"]["notes"]


@pytest.mark.parametrize("fmt", ["canvas", "moodle"])
def test_the_lms_exports_leave_it_out_and_say_how_to_record_0(broken, fmt, tmp_path):
    from instructor.export_grades import run_export

    done = run_export(fmt, to=tmp_path / "out.csv", assignments=[A1], root=broken["root"])
    ids = [r["ID"] if fmt == "canvas" else r["Identifier"].removeprefix("Participant ") for r in rows_of(done.path)]
    assert "broken" not in ids and "broken2" not in ids and "instructor" in ids
    note = next(n for n in done.notes if n.startswith("left out 2 student(s) whose grading FAILED"))
    assert "(broken, broken2)" in note and note.endswith("or record 0 for them with --missing-as-zero")


def test_canvas_records_0_when_asked(broken, tmp_path):
    """export_grades.py --format canvas --assignment NN --missing-as-zero"""
    from instructor.export_grades import run_export

    done = run_export("canvas", to=tmp_path / "out.csv", assignments=[A1], root=broken["root"], missing_as_zero=True)
    rows = {r["ID"]: r for r in rows_of(done.path)}
    assert rows["broken"][A1] == rows["broken2"][A1] == "0"
    assert float(rows["instructor"][A1]) > 0
    assert any(n.startswith("recorded 0 for 2 student(s) whose grading FAILED (broken, broken2)")
               for n in done.notes), done.notes


def test_moodle_records_0_with_the_reason(broken, tmp_path):
    from instructor.export_grades import run_export

    done = run_export("moodle", to=tmp_path / "out.csv", assignments=[A1], root=broken["root"], missing_as_zero=True)
    row = {r["Identifier"]: r for r in rows_of(done.path)}["Participant broken2"]
    assert (row["Grade"], row["Status"]) == ("0", "Submitted for grading - Graded")
    assert row["Feedback comments"] == "0 of 5 points: could not be graded"


def test_grades_csv_records_0_when_asked(broken, tmp_path):
    from instructor.export_grades import run_export

    plain = run_export(to=tmp_path / "plain.csv", assignments=[A1], root=broken["root"])
    assert any("whose grading FAILED" in n and "--missing-as-zero" in n for n in plain.notes), plain.notes
    done = run_export(to=tmp_path / "zero.csv", assignments=[A1], root=broken["root"], missing_as_zero=True)
    rows = {r["student_id"]: r for r in rows_of(done.path)}
    assert rows["broken"]["score"] == rows["broken2"]["score"] == "0.0"
    assert float(rows["instructor"]["score"]) > 0


def test_make_grades_passes_missing_as_zero():
    out = subprocess.run(["make", "-n", "-o", "setup", "grades", "FORMAT=canvas", f"A={A1}", "MISSING_AS_ZERO=1"],
                         cwd=str(REPO), capture_output=True, text=True, check=True).stdout
    assert f"instructor/export_grades.py --format canvas --assignment {A1} --missing-as-zero" in out
    plain = subprocess.run(["make", "-n", "-o", "setup", "grades", "FORMAT=canvas", f"A={A1}"],
                           cwd=str(REPO), capture_output=True, text=True, check=True).stdout
    assert "--missing-as-zero" not in plain


def test_feedback_names_who_has_no_page(broken):
    from instructor.feedback import generate_feedback, without_page

    root = broken["root"]
    assert generate_feedback(A1, ["instructor"], root=root) == []
    missing = without_page(A1, ["instructor", "broken", "broken2"], root=root)
    assert [line.split(":")[0] for line in missing] == ["broken", "broken2"]
    assert missing[0].startswith("broken: FAILED: NotJSONError")


@pytest.mark.parametrize("status, reason", [
    ("FAILED: NotJSONError: Notebook does not appear to be JSON: 'this is not json'", ""),
    ("FAILED: ValidationError: The notebook is invalid", ""),
    ("FAILED: nbgrader recorded no submission", "failed"),
    ("FAILED: nbgrader exited with status 1", "failed"),       # e.g. its worker crashed: unexplained
    ("FAILED: the kernel died (the notebook stops or kills its own process)", "failed"),
    ("FAILED: grading took longer than the limit (600 s); the worker was stopped", "failed"),
    ("FAILED: the grader process was killed (signal 9), e.g. by the student's code", "failed"),
])
def test_which_failures_a_plain_run_grades_again(status, reason):
    """A failure of the file itself waits for a change; one the machine may cause is retried."""
    from instructor.staleness import regrade_reason

    version, deadline = {"hash": "v1"}, {"due": None, "late_penalty": {}}
    marker = {"submission": "s", "status": status, "version": version, "deadline": deadline}
    assert regrade_reason(marker, "s", version, deadline) == reason
    assert regrade_reason(marker, "t", version, deadline) == "resubmitted"
    assert regrade_reason(marker, "s", {"hash": "v2"}, deadline) == (reason or "version")
    assert regrade_reason(marker, "s", version, {"due": "2099-01-01T00:00:00", "late_penalty": {}}) == \
        (reason or "deadline")
