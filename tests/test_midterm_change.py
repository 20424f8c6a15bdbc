"""A test changed mid-term: what the graders do, through real nbgrader and grade_class.py on a
copy of the course (assignment 02, three students).

1. right (the instructor's answers), partial (no gravity term: test_pi_closed_loop lost) and
   blank (the notebook as released) are graded: 9, 7 and 0 of 9.
2. The instructor raises test_pi_reset's points 1 -> 2 in solutions/02 and does not
   regenerate: grade_class.py and autograde.py refuse, naming the change and what to run;
   nothing is graded.
3. After regenerate.py, a plain grade_class.py run regrades everyone and says why
   ("changed since 3 student(s) were graded (max score 9 -> 10; test_pi_reset changed)"):
   10, 8 and 0 of 10. Another plain run skips everyone. Nothing flags the instructor's
   change as something a student's grading changed (the markers' `tampered`).
4. Markers written before versions were recorded (no "version") count as stale: those
   students are regraded, with a message; the others are not.
5. An extension in term.toml for one student changes that student's deadline: only that
   student is regraded, with a message.

And the rules themselves (staleness.regrade_reason, describe_change) on hand-made markers.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from conftest import read, release_path, solution_path, solved, with_mistakes
from graded_class import prepared_course

A2 = "02_jacobian_transpose"
STUDENTS = ("blank", "partial", "right")
NO_GRAVITY = [("PIForceController",
               "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))",
               "        return joint_torques(model.jacobian(state.q), F_command)")]
TERM = 'timezone = "Europe/Zurich"\n\n[due]\n"02_jacobian_transpose" = "2099-01-01 00:00"\n'
EXTENSION = '\n[extensions."02_jacobian_transpose"]\nright = "2099-01-03 00:00"\n'
REFUSAL = (f"solutions/{A2} changed since it was generated (max score 9 -> 10; test_pi_reset changed): run "
           f".venv/bin/python instructor/regenerate.py {A2} (and commit notebooks/{A2}), then grade again")


def run(root: Path, script: str, *args: str) -> subprocess.CompletedProcess:
    """An instructor command as typed from the course root: .venv/bin/python instructor/<script> ..."""
    return subprocess.run([sys.executable, f"instructor/{script}", *args], cwd=str(root), capture_output=True,
                          text=True, timeout=1800)


def markers(root: Path) -> dict:
    return {s: json.loads((root / "grading" / ".grade_class" / A2 / f"{s}.json").read_text()) for s in STUDENTS}


def scores(root: Path) -> dict:
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        return {s: (gb.find_submission(A2, s).score, gb.find_submission(A2, s).max_score) for s in STUDENTS}


def set_points(root: Path, grade_id: str, points: int) -> None:
    path = solution_path(A2, root)
    nb = read(path)
    for cell in nb.cells:
        meta = cell.metadata.get("nbgrader", {})
        if meta.get("grade_id") == grade_id:
            meta["points"] = points
    nbformat.write(nb, str(path))


def refusal_of(call) -> str:
    try:
        call()
    except SystemExit as exc:
        return str(exc)
    return "(no refusal)"


@pytest.fixture(scope="module")
def midterm(tmp_path_factory):
    from instructor.autograde import autograde_all
    from instructor.grade_class import grade_class
    root = prepared_course(tmp_path_factory.mktemp("midterm") / "course", [A2])
    (root / "term.toml").write_text(TERM)
    release, solution = read(release_path(A2, root)), read(solution_path(A2, root))
    for student, nb in (("blank", release), ("partial", with_mistakes(release, solution, {"p": NO_GRAVITY})["p"]),
                        ("right", solved(release, solution))):
        dest = root / "grading" / "submitted" / student / A2
        dest.mkdir(parents=True)
        nbformat.write(nb, str(dest / f"{A2}.ipynb"))
    seen = {"root": root}
    # 1. graded against the first version
    seen["first"] = grade_class([A2], root=root, quiet=True)
    seen["first_scores"], seen["first_markers"] = scores(root), markers(root)
    # 2. a test's points changed in solutions/, not regenerated
    set_points(root, "test_pi_reset", 2)
    seen["refused"] = refusal_of(lambda: grade_class([A2], root=root, quiet=True))
    seen["refused_serial"] = refusal_of(lambda: autograde_all(A2, root=root))
    seen["refused_cli"] = run(root, "grade_class.py", A2)
    seen["after_refusal"] = markers(root)
    # 3. regenerated: a plain re-run
    seen["regenerate"] = run(root, "regenerate.py", A2)
    seen["rerun"] = run(root, "grade_class.py", A2)
    seen["rerun_scores"], seen["rerun_markers"] = scores(root), markers(root)
    seen["again"] = grade_class([A2], root=root, quiet=True)
    seen["again_markers"] = markers(root)
    # 4. markers from before versions were recorded
    for student in ("blank", "right"):
        path = root / "grading" / ".grade_class" / A2 / f"{student}.json"
        old = json.loads(path.read_text())
        path.write_text(json.dumps({k: v for k, v in old.items() if k != "version"}))
    seen["unversioned"] = run(root, "grade_class.py", A2)
    seen["unversioned_markers"] = markers(root)
    # 5. an extension for one student
    (root / "term.toml").write_text(TERM + EXTENSION)
    seen["extension"] = run(root, "grade_class.py", A2)
    seen["extension_markers"] = markers(root)
    return seen


def graded_at(marks: dict) -> dict:
    return {s: m["graded_at"] for s, m in marks.items()}


def test_first_grading_records_the_version(midterm):
    assert midterm["first"][A2] == {s: "graded" for s in STUDENTS}, midterm["first"]
    assert midterm["first_scores"] == {"blank": (0, 9), "partial": (7, 9), "right": (9, 9)}
    for mark in midterm["first_markers"].values():
        assert mark["version"]["max_score"] == 9
        assert set(mark["version"]["cells"]) >= {"test_pi_reset", "test_pi_closed_loop", "PIForceController"}


def test_changed_solutions_without_regenerating_are_refused(midterm):
    assert midterm["refused"] == REFUSAL
    assert midterm["refused_serial"] == REFUSAL
    cli = midterm["refused_cli"]
    assert cli.returncode == 1 and cli.stderr.strip().endswith(REFUSAL), cli.stderr
    assert "grading" not in cli.stdout
    assert graded_at(midterm["after_refusal"]) == graded_at(midterm["first_markers"])   # nothing graded


def test_after_regenerating_a_plain_rerun_regrades_everyone_against_the_new_version(midterm):
    assert midterm["regenerate"].returncode == 0, midterm["regenerate"].stderr
    rerun = midterm["rerun"]
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert (f"{A2} changed since 3 student(s) were graded (max score 9 -> 10; test_pi_reset changed): "
            "regrading them") in rerun.stdout, rerun.stdout
    assert "grading 3 submission(s)" in rerun.stdout
    assert midterm["rerun_scores"] == {"blank": (0, 10), "partial": (8, 10), "right": (10, 10)}
    for mark in midterm["rerun_markers"].values():
        assert mark["version"]["max_score"] == 10 and mark["score"] is not None and mark["max_score"] == 10
        assert mark["tampered"] == [] and mark["history"] == []      # the same submission, not a resubmission
    assert midterm["again"][A2] == {s: "graded" for s in STUDENTS}
    assert graded_at(midterm["again_markers"]) == graded_at(midterm["rerun_markers"])    # all skipped


def test_markers_without_a_version_are_regraded(midterm):
    out = midterm["unversioned"].stdout
    assert (f"{A2}: 2 student(s) were graded before the markers recorded which version of the assignment "
            "(tests, points) they were graded against: regrading them") in out, out
    before, after = graded_at(midterm["again_markers"]), graded_at(midterm["unversioned_markers"])
    assert after["partial"] == before["partial"]
    assert after["blank"] > before["blank"] and after["right"] > before["right"]
    assert all(m["version"]["max_score"] == 10 for m in midterm["unversioned_markers"].values())


def test_a_changed_deadline_regrades_that_student(midterm):
    out = midterm["extension"].stdout
    assert (f"{A2}: the due date or late penalty (term.toml) of 1 student(s) changed since they were graded: "
            "regrading them") in out, out
    before, after = graded_at(midterm["unversioned_markers"]), graded_at(midterm["extension_markers"])
    assert after["right"] > before["right"]
    assert {s: after[s] for s in ("blank", "partial")} == {s: before[s] for s in ("blank", "partial")}
    assert midterm["extension_markers"]["right"]["deadline"]["due"] == "2099-01-02T23:00:00"      # UTC
    assert midterm["extension_markers"]["partial"]["deadline"]["due"] == "2098-12-31T23:00:00"


# --- the rules on hand-made markers ---------------------------------------------------------------
V1 = {"hash": "a", "max_score": 9.0, "cells": {"test_a": "1", "test_b": "2"}}
V2 = {"hash": "b", "max_score": 10.0, "cells": {"test_a": "1", "test_b": "3", "test_c": "4"}}
DUE = {"due": None, "late_penalty": {"penalty_method": "none"}}


@pytest.mark.parametrize("marker, reason", [
    (None, "new"),
    ({"submission": "", "status": "FAILED: unsafe student id"}, "new"),
    ({"submission": "other", "status": "graded", "version": V2, "deadline": DUE}, "resubmitted"),
    ({"submission": "s", "status": "FAILED: the kernel died", "version": V2, "deadline": DUE}, "failed"),
    ({"submission": "s", "status": "graded"}, "unversioned"),
    ({"submission": "s", "status": "graded", "version": V1, "deadline": DUE}, "version"),
    ({"submission": "s", "status": "graded", "version": V2, "deadline": {**DUE, "due": "2099-01-01T00:00:00"}},
     "deadline"),
    ({"submission": "s", "status": "graded", "version": V2, "deadline": DUE}, ""),
])
def test_regrade_reason(marker, reason):
    from instructor.staleness import is_up_to_date, regrade_reason

    assert regrade_reason(marker, "s", V2, DUE) == reason
    assert is_up_to_date(marker, "s", V2, DUE) == (reason == "")


def test_without_a_version_only_the_submission_counts():
    from instructor.staleness import is_up_to_date

    assert is_up_to_date({"submission": "s", "status": "graded"}, "s")
    assert not is_up_to_date({"submission": "s", "status": "graded"}, "t")


def test_describe_change():
    from instructor.staleness import describe_change

    assert describe_change(V1, V2) == "max score 9 -> 10; test_b changed; test_c added"
    assert describe_change(V2, V1) == "max score 10 -> 9; test_b changed; test_c removed"
    assert describe_change(V1, {**V1, "hash": "c", "cells": {"test_a": "9", "test_b": "2"}}) == \
        "max score 9; test_a changed"
