"""A manual grade given to the graded submission survives every regrade of that submission, through
real nbgrader and the sandbox (instructor/grade_class.py, instructor/manual_grade.py), on a copy of the
session's class of 01 (conftest `class_of_01`).

nbgrader's autograde marks a cell that has a manual score as needing manual grading again
(SaveAutoGrades), whatever submission the score was given to; grade_class.py's record step sets the
flag back for the manual grades given to the very submission it graded (same content hash as the
marker's), so that:

1. the instructor gives `partial` a manual 0.5 on test_exercise_3 (auto 0): no warning, the Canvas
   export says nothing about manual grading;
2. `grade_class.py --force`, then a due date written into term.toml (a plain run regrades, saying
   why), then a changed hidden test (regenerate.py, then a plain run: "changed since"): after each
   the manual 0.5 counts, the cell does not need manual grading, the report's status is "graded",
   the end-of-run WARNING about manual grades is not printed and the Canvas export has no
   "still need manual grading" note; `--keep` says the grade counts already;
3. `partial` resubmits: the same grade, given to the earlier submission, is reported (the WARNING,
   the cell needs manual grading, the export's note).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import nbformat
import pytest

from conftest import cell_by_id, place, read, release_path, solution_path, solved

A1 = "01_interaction_control"
STUDENT = "partial"
CELL = "test_exercise_3"
TERM = 'timezone = "Europe/Zurich"\n\n[due]\n"01_interaction_control" = "2099-01-01 00:00"\n'


def said(call, *args, **kwargs) -> tuple[object, str]:
    """(what `call` returned, what it printed)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        value = call(*args, **kwargs)
    return value, out.getvalue()


def state(root: Path) -> dict:
    """The cell's (auto, manual, needs manual grading), the submission's score and flag, the report's
    status of the student, the Canvas export's notes, the marker's time of grading."""
    from nbgrader.api import Gradebook

    from instructor.common import load_config
    from instructor.export_grades import run_export

    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        sub = gb.find_submission(A1, STUDENT)
        grade = gb.find_grade(CELL, A1, A1, STUDENT)
        cell = (grade.auto_score, grade.manual_score, bool(grade.needs_manual_grade))
        score, needs = float(sub.score), bool(sub.needs_manual_grade)
    report = {r["student"]: r for r in json.loads((root / "grading/reports/report.json").read_text())}
    marker = json.loads((root / "grading/.grade_class" / A1 / f"{STUDENT}.json").read_text())
    notes = run_export("canvas", assignments=[A1], root=root).notes
    return {"cell": cell, "score": score, "needs_manual": needs, "status": report[STUDENT]["status"],
            "notes": notes, "graded_at": marker["graded_at"], "version": marker["version"]["hash"]}


def grade(root: Path, **options) -> str:
    from instructor.grade_class import grade_class

    statuses, out = said(grade_class, [A1], [STUDENT], root=root, **options)
    assert statuses[A1][STUDENT] == "graded", out
    return out


@pytest.fixture(scope="module")
def regrades(class_of_01, tmp_path_factory):
    from graded_class import graded_copy
    from instructor.manual_grade import main as manual_grade
    from instructor.regenerate import regenerate

    root = graded_copy(class_of_01.root, tmp_path_factory.mktemp("manual-regrade") / "course")
    seen = {"before": state(root)}
    _, seen["give"] = said(manual_grade, [A1, STUDENT, CELL, "0.5"], root=root)
    seen["given"] = state(root)

    seen["force_out"] = grade(root, force=True)
    seen["force"] = state(root)

    (root / "term.toml").write_text(TERM)
    seen["term_out"] = grade(root)
    seen["term"] = state(root)

    path = solution_path(A1, root)
    nb = read(path)
    cell_by_id(nb, CELL).source += "\n# checked once more\n"
    nbformat.write(nb, str(path))
    regenerate([A1], root)
    seen["test_out"] = grade(root)
    seen["test"] = state(root)
    with pytest.raises(SystemExit) as refused:
        said(manual_grade, [A1, STUDENT, "--keep", CELL], root=root)
    seen["keep"] = str(refused.value)

    resubmission = solved(read(release_path(A1, root)), read(path))
    cell_by_id(resubmission, "answer_exercise_3").source += "\n# handed in again\n"
    place(root, STUDENT, A1, resubmission)
    seen["resubmit_out"] = grade(root)
    seen["resubmit"] = state(root)
    return seen


def test_the_manual_grade_is_given(regrades):
    before, given = regrades["before"], regrades["given"]
    assert before["cell"][:2] == (0.0, None), before
    assert given["cell"] == (0.0, 0.5, False)
    assert given["score"] == before["score"] + 0.5
    assert given["status"] == before["status"] == "graded"
    assert not [n for n in given["notes"] if "manual grading" in n], given["notes"]


@pytest.mark.parametrize("step", ["force", "term", "test"])
def test_a_regrade_of_the_same_submission_keeps_it_silently(regrades, step):
    after, given = regrades[step], regrades["given"]
    assert after["graded_at"] > given["graded_at"], f"{step}: not regraded"
    assert after["cell"] == (0.0, 0.5, False), step
    assert (after["score"], after["needs_manual"], after["status"]) == (given["score"], False, "graded"), step
    assert "WARNING: manual grades" not in regrades[f"{step}_out"], regrades[f"{step}_out"]
    assert not [n for n in after["notes"] if "manual grading" in n], after["notes"]


def test_each_regrade_said_why(regrades):
    assert "the due date or late penalty (term.toml) of 1 student(s) changed" in regrades["term_out"]
    assert f"{A1} changed since 1 student(s) were graded" in regrades["test_out"]
    assert f"{CELL} changed" in regrades["test_out"]
    assert regrades["test"]["version"] != regrades["term"]["version"]


def test_keep_says_the_grade_counts_already(regrades):
    assert regrades["keep"] == (f"--keep {CELL}: {STUDENT}'s manual grade of {CELL} was given to the graded "
                                "submission: it counts already, and regrades keep it (nothing to keep)")


def test_a_grade_given_to_an_earlier_submission_is_reported(regrades):
    out, after = regrades["resubmit_out"], regrades["resubmit"]
    warning = out[out.index("WARNING: manual grades given to an earlier submission"):]
    assert f"  {A1} {STUDENT}: {CELL}: manual 0.5 overrides auto 1.0 (given to an earlier submission)" in warning
    assert after["cell"] == (1.0, 0.5, True)
    assert after["status"] == "graded, needs manual grading"
    assert [n for n in after["notes"] if n.startswith(f"1 student(s) still need manual grading ({STUDENT})")]
