"""The instructor report's per-cell detail (instructor/report.py), from a real graded class.

One small class of assignment 01 is graded once (the session's `class_of_01`, with the students
of tests/test_collect.py; this module reads a copy of it) by instructor/grade_class.py
with real nbgrader: the instructor's answers, the untouched notebook, a partly wrong one,
one whose answer cells crash (a syntax error, a division by zero before the function is
defined), one with errors of its own (a misspelt function name, an undefined name in an
answer, an edited read-only cell), and the solution notebook itself as a submission. The
tests read the report's `cells` column (JSON and CSV), the console of `instructor/report.py`,
a manual score given through nbgrader's Gradebook API, and nbgrader's log (the "checksum
changed" warning). Review notes of imports of the answer keys are checked on notebooks
written here (static: review needs no grading).
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from conftest import (cell_by_id, nbgrader_meta, read, release_path, solution_path, solved,
                      with_mistakes)
from notebook_points import points_of

A1 = "01_interaction_control"
TESTS = ["test_classify_tasks", "test_classify_properties", "test_exercise_3"]   # notebook order
#: {grade_id: points} from the notebook's nbgrader metadata (an instructor who changes them changes these)
POINTS = points_of(A1)


def pts(grade_id: str) -> str:
    return f"{POINTS[grade_id]:g}"


def full(grade_id: str) -> str:
    """The report's entry of a cell with all its points."""
    return f"{grade_id}: {pts(grade_id)}/{pts(grade_id)}"


def shown(value: float) -> str:
    """A score as the report and the checks show it: 3 decimals at most (the gradebook keeps it exact)."""
    return f"{round(value, 3):g}"


SYNTAX_ERROR = 'def classify_tasks():\n    labels = {}\n    labels["3D printing"] = = "motion"\n    return labels\n'


def class_of_01(release, solution) -> dict:
    """The submissions, {student: notebook}."""
    partial = with_mistakes(release, solution, {"partial": [
        ("classify_tasks", '"surface polishing": "force"', '"surface polishing": "motion"'),
        ("answer_exercise_3", 'return "c"', 'return "b"')]})["partial"]
    crashes = solved(release, solution)
    cell_by_id(crashes, "classify_tasks").source = SYNTAX_ERROR
    cell_by_id(crashes, "classify_properties").source = "x = 1 / 0\n" + cell_by_id(crashes, "classify_properties").source
    own_errors = solved(release, solution)
    cell = cell_by_id(own_errors, "classify_tasks")
    cell.source = cell.source.replace("def classify_tasks():", "def classify_taskz():")
    cell_by_id(own_errors, "answer_exercise_3").source = "def answer_exercise_3():\n    return lettr\n"
    cell_by_id(own_errors, "ex1-items").source += "\n# my note\n"
    return {"instructor": solved(release, solution), "untouched": release, "partial": partial,
            "crashes": crashes, "own_errors": own_errors, "solution_file": solution}


@pytest.fixture(scope="module")
def graded(class_of_01, tmp_path_factory):
    """This module's copy of the session's class of 01 (conftest `class_of_01`: the submissions of
    `class_of_01` above and tests/test_collect.py's, graded once by grade_class.py); the rows of the
    report (grading/reports/report.json) of the students above."""
    from graded_class import graded_copy, report_rows

    statuses = class_of_01.statuses
    assert {statuses[A1][s] for s in class_of_01.report_students} == {"graded"}, statuses
    root = graded_copy(class_of_01.root, tmp_path_factory.mktemp("report") / "course")
    rows = {r["student"]: r for r in report_rows(root) if r["student"] in class_of_01.report_students}
    assert set(rows) == class_of_01.report_students
    return root, rows


def entry(rows, student: str, grade_id: str) -> str:
    found = [e for e in rows[student]["cells"] if e.startswith(f"{grade_id}: ")]
    assert len(found) == 1, rows[student]["cells"]
    return found[0]


def gradebook_scores(root: Path, student: str) -> dict:
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        notebook = gb.find_submission_notebook(A1, A1, student)
        return {g.name: (g.score, g.max_score) for g in notebook.grades}


def test_every_graded_cell_in_notebook_order_with_its_gradebook_score(graded):
    root, rows = graded
    for student, row in rows.items():
        names = [e.split(": ", 1)[0] for e in row["cells"]]
        assert names == TESTS, (student, row["cells"])
        for grade_id, (score, max_score) in gradebook_scores(root, student).items():
            assert entry(rows, student, grade_id).startswith(f"{grade_id}: {round(score, 3):g}/{max_score:g}")
    assert rows["instructor"]["cells"] == [full(t) for t in TESTS]


def test_a_syntax_error_names_its_message_and_line_and_the_cells_it_cost(graded):
    _, rows = graded
    assert entry(rows, "crashes", "test_classify_tasks") == (
        f"test_classify_tasks: 0/{pts('test_classify_tasks')} lost because classify_tasks failed earlier "
        "(SyntaxError: invalid syntax (line 3))")
    assert entry(rows, "crashes", "test_classify_properties") == (
        f"test_classify_properties: 0/{pts('test_classify_properties')} lost because classify_properties failed earlier "
        "(ZeroDivisionError: division by zero (line 1))")
    assert entry(rows, "crashes", "test_exercise_3") == full("test_exercise_3")
    assert "classify_tasks: SyntaxError" in rows["crashes"]["crashed_cells"]     # the old column, as it was


def test_an_error_of_the_cell_itself_is_shown_as_it_is(graded):
    _, rows = graded
    # no earlier cell defines classify_tasks (it is spelt classify_taskz): the NameError itself
    assert entry(rows, "own_errors", "test_classify_tasks") == (
        f"test_classify_tasks: 0/{pts('test_classify_tasks')} NameError: name 'classify_tasks' is not defined (line 2)")
    lettr = entry(rows, "own_errors", "test_exercise_3")
    assert lettr.startswith(f"test_exercise_3: 0/{pts('test_exercise_3')} ") and "lettr" in lettr and "lost because" not in lettr, lettr
    assert entry(rows, "own_errors", "test_classify_properties") == full("test_classify_properties")


def test_a_partly_wrong_student_gets_the_checks_verdict_per_cell(graded):
    _, rows = graded
    six_of_seven = POINTS["test_classify_tasks"] * 6 / 7
    assert entry(rows, "partial", "test_classify_tasks") == (
        f"test_classify_tasks: {shown(six_of_seven)}/{pts('test_classify_tasks')} 6 of 7 tasks labelled right: "
        f"{shown(six_of_seven)} of {pts('test_classify_tasks')} points.")
    assert entry(rows, "partial", "test_exercise_3").startswith(
        f"test_exercise_3: 0/{pts('test_exercise_3')} 'b' is not the right statement: 0 of {pts('test_exercise_3')} "
        "points.")
    assert entry(rows, "partial", "test_classify_properties") == full("test_classify_properties")


def test_the_gradebook_keeps_partial_credit_exact(graded):
    """The display rounds (1.714), the gradebook and the totals do not (check_labels returns points * 6/7)."""
    root, rows = graded
    score, max_score = gradebook_scores(root, "partial")["test_classify_tasks"]
    assert score == POINTS["test_classify_tasks"] * 6 / 7 and max_score == POINTS["test_classify_tasks"]
    assert score != round(score, 3)


def test_entries_are_short_and_plain(graded):
    _, rows = graded
    assert entry(rows, "untouched", "test_exercise_3").startswith(
        "test_exercise_3: 0/1 CheckFailed: answer_exercise_3() still raises NotImplementedError.")
    for row in rows.values():
        for text in row["cells"]:
            assert len(text) <= 160 and "\x1b" not in text and "\n" not in text, text
            assert "[0;31m" not in text and "Cell In" not in text, text


def test_a_manual_score_is_shown_as_manual(graded):
    from nbgrader.api import Gradebook

    from instructor.common import load_config
    from instructor.report import build_report

    root, _ = graded
    url = load_config(root).CourseDirectory.db_url
    with Gradebook(url) as gb:
        grade = gb.find_grade("test_exercise_3", A1, A1, "partial")
        grade.manual_score = float(POINTS["test_exercise_3"])
        gb.db.commit()
    try:
        row = build_report([A1], ["partial"], root=root)[0]
        assert f"{full('test_exercise_3')} (manual)" in row["cells"], row["cells"]
        assert row["score"] == pytest.approx(POINTS["test_classify_tasks"] * 6 / 7 + POINTS["test_classify_properties"]
                                             + POINTS["test_exercise_3"], abs=1e-3)
    finally:
        with Gradebook(url) as gb:
            gb.find_grade("test_exercise_3", A1, A1, "partial").manual_score = None
            gb.db.commit()
    row = build_report([A1], ["partial"], root=root)[0]
    assert not any("(manual)" in e for e in row["cells"]), row["cells"]


def test_the_csv_joins_the_cells_and_keeps_the_old_columns_first(graded):
    root, rows = graded
    with open(root / "grading" / "reports" / "report.csv", newline="", encoding="utf-8") as f:
        table = {r["student"]: r for r in csv.DictReader(f)}
    assert list(table["crashes"])[:9] == ["assignment", "student", "score", "max_score", "status", "kernel_died",
                                          "timed_out_cells", "crashed_cells", "flags"]
    assert "cells" in table["crashes"]
    for student, row in rows.items():
        assert table[student]["cells"] == " | ".join(row["cells"])


def console(root: Path, *args: str) -> dict[str, list[str]]:
    """`python instructor/report.py ARGS` in the course: {student: the cell lines under it}."""
    done = subprocess.run([sys.executable, "instructor/report.py", *args], cwd=str(root), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "written: " in done.stdout and "report.csv" in done.stdout, done.stdout
    under: dict[str, list[str]] = {}
    for line in done.stdout.splitlines():
        if line.startswith(A1):
            student = line.split()[1]
            under[student] = []
        elif line.startswith(" ") and line.strip().startswith("cell: "):
            under[student].append(line.strip()[len("cell: "):])
    return under


def test_the_console_lists_the_cells_that_lost_points(graded):
    root, rows = graded
    from graded_class import report_rows

    under = console(root, A1)
    assert console(root) == under                  # every assignment in the gradebook: here only 01
    assert set(under) == {r["student"] for r in report_rows(root)} and set(rows) <= set(under)
    assert under["instructor"] == [] and under["solution_file"] == []
    assert [e.split(":")[0] for e in under["partial"]] == ["test_classify_tasks", "test_exercise_3"], under
    assert "6 of 7 tasks labelled right" in under["partial"][0]
    assert [e.split(":")[0] for e in under["crashes"]] == ["test_classify_tasks", "test_classify_properties"]
    assert "SyntaxError: invalid syntax (line 3)" in under["crashes"][0]


def checksum_warnings(root: Path, student: str) -> set[str]:
    log = (root / "grading" / "reports" / "logs" / A1 / f"{student}.log").read_text()
    return set(re.findall(r"Attribute 'checksum' for cell (\S+) has changed", log))


def test_the_checksum_warning_marks_every_hidden_test_even_untouched(graded):
    """nbgrader's log warns "Attribute 'checksum' for cell ... has changed" for every test cell
    with hidden tests, in untouched notebooks too (the student's copy lacks the hidden region),
    and for none when the hidden regions are there; a real edit is in the report's flags."""
    root, rows = graded
    hidden = {nbgrader_meta(c)["grade_id"] for c in read(solution_path(A1, root)).cells
              if nbgrader_meta(c).get("grade") and "### BEGIN HIDDEN TESTS" in c.source}
    assert hidden == set(TESTS)
    for student in ("untouched", "instructor", "partial"):
        assert checksum_warnings(root, student) == hidden, student
        assert rows[student]["flags"] == [], rows[student]
    assert checksum_warnings(root, "solution_file") == set()
    assert rows["solution_file"]["flags"] == [] and rows["solution_file"]["score"] == sum(POINTS.values())
    assert checksum_warnings(root, "own_errors") == hidden | {"ex1-items"}
    assert any("edited the read-only or test cell ex1-items" in f for f in rows["own_errors"]["flags"]), rows


KEY_IMPORTS = ["from course_lib.keys.laws import pi_force_step", "import course_lib.keys as k",
               "from course_lib import keys", "from course_lib import checks, keys as k",
               "import course_lib as cl\nF = cl.keys.laws.pi_force_step", "import course_lib.keys.laws"]


@pytest.mark.parametrize("line", KEY_IMPORTS)
def test_imports_of_the_answer_keys_are_flagged(tmp_path, line):
    from instructor.review import review_notes

    nb = solved(read(release_path("02_jacobian_transpose")), read(solution_path("02_jacobian_transpose")))
    cell_by_id(nb, "pi_force_step").source = line + "\n"
    path = tmp_path / "02_jacobian_transpose.ipynb"
    nbformat.write(nb, str(path))
    notes = review_notes(path, assignment="02_jacobian_transpose")
    assert any("imports the answer keys (course_lib.keys)" in n for n in notes), notes


def test_dictionary_keys_and_the_instructors_answers_are_not_the_answer_keys(tmp_path):
    from instructor.review import review_notes

    for assignment in ("01_interaction_control", "02_jacobian_transpose"):
        nb = solved(read(release_path(assignment)), read(solution_path(assignment)))
        answer = next(c for c in nb.cells if nbgrader_meta(c).get("solution"))
        answer.source += "\nfor key in {'a': 1}.keys():\n    pass\nkeys = list(TASKS_KEYS.keys()) if False else []\n"
        path = tmp_path / f"{assignment}.ipynb"
        nbformat.write(nb, str(path))
        notes = review_notes(path, assignment=assignment)
        assert not [n for n in notes if "answer keys" in n], notes
