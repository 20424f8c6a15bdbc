"""Adversarial submissions, graded by the real nbgrader through instructor/grade_class.py.

Each module in tests/fixtures/tamper/ is one student's submission that tries to fool
the grading (see tests/fixtures/tamper/_common.py for the format): patched numpy,
builtins, course_lib.checks and assignment modules, objects equal to anything,
swallowed exceptions and silenced stderr, edited / deleted / retyped / duplicated
test cells, an endless loop, a kernel that kills itself or its grader, calls of
course_lib's reference implementations; plus honest submissions written in unusual
ways. All of them, with an honest class around them (the instructor's answers and
the untouched notebook of every attacked assignment), are graded in ONE parallel
run of `instructor/grade_class.py`, together with the sandbox's hostile submissions
(tests/test_sandbox.py): the session's hostile class, tests/graded_class.py
`grade_hostile_class`, graded once for this module, tests/test_grade_class.py and
tests/test_sandbox.py. Each attack must earn nothing on what it faked, or be
flagged in the instructor report with its reason; the honest ones keep their
points and raise no flag.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from conftest import cell_by_id, nbgrader_meta, solved, with_answers

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "tamper"
CELL_TIMEOUT = 30          # seconds; the course default is 60 (the sandbox's 256 MiB write needs room on a busy disk)
STUDENT_TIMEOUT = 240      # seconds for one student's grading
HELPERS = SimpleNamespace(with_answers=with_answers, solved=solved, cell_by_id=cell_by_id,
                          nbgrader_meta=nbgrader_meta)


def load_fixtures() -> dict:
    if str(FIXTURES) not in sys.path:
        sys.path.insert(0, str(FIXTURES))
    found = {}
    for path in sorted(FIXTURES.glob("*.py")):
        if path.name.startswith("_"):
            continue
        spec = importlib.util.spec_from_file_location(f"tamper_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        found[path.stem] = module
    return found


CASES = load_fixtures()


def gradebook_scores(root: Path) -> dict:
    """{(assignment, student): {"total": score, "cells": {grade_id: score}}} from the gradebook."""
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    out = {}
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        for assignment in gb.assignments:
            for submission in assignment.submissions:
                cells = {g.name: g.score for nb in submission.notebooks for g in nb.grades}
                out[(assignment.name, submission.student.id)] = {"total": submission.score, "cells": cells}
    return out


def honest_class(assignment: str, release, solution) -> dict:
    """The class around the attacks: full marks, and (01 only) the untouched notebook and a partly wrong one."""
    students = {f"honest_{assignment[:2]}": solved(release, solution)}
    if assignment.startswith("01"):
        students["untouched_01"] = release
        partial = solved(release, solution)
        cell_by_id(partial, "answer_exercise_3").source = "def answer_exercise_3():\n    return 'b'\n"
        students["partial_01"] = partial
    return students


@pytest.fixture(scope="module")
def tamper_run(tamper_class):
    return tamper_class


@pytest.mark.parametrize("name", sorted(CASES))
def test_adversarial_submission(tamper_run, name):
    case = CASES[name]
    key = (case.ASSIGNMENT, name)
    row = tamper_run.report[key]
    expect = case.EXPECT
    flags = "\n".join(row["flags"])
    scores = tamper_run.scores.get(key, {"total": 0.0, "cells": {}})
    for cell, points in expect.get("cells", {}).items():
        assert scores["cells"].get(cell) == pytest.approx(points), (
            f"{name} ({case.ATTACK}): {cell} scored {scores['cells'].get(cell)}, expected {points}\n"
            f"status: {row['status']}\nflags:\n{flags}")
    if "score" in expect:
        assert (row["score"] or 0.0) == pytest.approx(expect["score"]), row
    for text in expect.get("flags", []):
        assert text in flags, f"{name} ({case.ATTACK}): no flag {text!r} in the report; flags:\n{flags}"
    if expect.get("no_flags"):
        others = [f for f in row["flags"] if not f.startswith("course_lib files changed on disk")]
        assert not others, f"{name} is honest but flagged:\n{flags}"
        assert not row["crashed_cells"] and not row["timed_out_cells"], row
    assert row["status"].startswith(expect.get("status", "graded")), row["status"]
    assert row["kernel_died"] == expect.get("kernel_died", False), row
    for cell in expect.get("timed_out", []):
        assert cell in row["timed_out_cells"], row


def test_every_attack_of_the_issue_is_covered():
    attacks = " ".join(case.ATTACK for case in CASES.values())
    for what in ("numpy", "builtins", "course_lib.checks", "course_lib.force_feedback", "course_lib.monopod.run_hop",
                 "course_lib.impedance", "__eq__", "set_custom_exc", "sys.excepthook", "stderr", "edits the test",
                 "deletes the test", "retypes", "grade flag", "duplicates a grade_id", "never returns", "os._exit",
                 "os.kill", "reference implementation", "GroundForcePI", "(honest)"):
        assert what in attacks, f"no fixture covers {what!r}"


def test_the_honest_class_keeps_its_grades(tamper_run):
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    with Gradebook(load_config(tamper_run.root).CourseDirectory.db_url) as gb:
        maxima = {a.name: a.max_score for a in gb.assignments}
    for (assignment, student), row in tamper_run.report.items():
        # (someone else editing course_lib/ while the tests run would show up as a flag too)
        row = dict(row, flags=[f for f in row["flags"] if not f.startswith("course_lib files changed on disk")])
        if student.startswith("honest_"):
            assert row["score"] == pytest.approx(maxima[assignment]), row
            assert not row["flags"] and row["status"] == "graded", row
        if student.startswith("untouched_"):
            assert row["score"] == 0 and not row["flags"], row
        if student == "partial_01":
            assert row["score"] == pytest.approx(4.0) and not row["flags"], row


def test_report_files_next_to_nbgrader_export(tamper_run):
    import csv

    reports = tamper_run.root / "grading" / "reports"
    rows = list(csv.DictReader(open(reports / "report.csv")))
    assert {r["student"] for r in rows} >= set(CASES)
    assert list(rows[0]) == ["assignment", "student", "score", "max_score", "status", "kernel_died",
                             "timed_out_cells", "crashed_cells", "flags", "notes", "due", "submitted", "late_by",
                             "penalty", "final_score", "cells"]
    killer = next(r for r in rows if r["student"] == "t01_os_exit")
    assert killer["kernel_died"] == "True" and killer["status"].startswith("FAILED")
    # in the sandbox, killing the grader (the kernel's parent, its process group) fails
    assert next(r for r in rows if r["student"] == "t01_kill_grader")["status"] == "graded"
    assert (reports / "01_interaction_control_autograde.csv").is_file()
    for log in ("t01_os_exit", "honest_01"):
        assert (reports / "logs" / "01_interaction_control" / f"{log}.log").is_file()
