"""Partial credit stays exact from the check to the LMS: course_lib.checks.check_labels returns
points x share right unrounded (its message rounds, to 3 decimals), nbgrader stores the number the
hidden-test cell shows as its result (utils.determine_grade reads the execute_result's text/plain:
Python's repr, every digit), and the exports rescale the exact total, rounding only what they write.

The case: 6 of 7 tasks of 01's test_classify_tasks right, the rest of 01 right. Exact, the score is
points * 6/7 + the rest; out of 100 that is 94.29 (with 2 points of 5), where the score rounded to 3
decimals first (1.714) would upload 94.28.
"""

from __future__ import annotations

import csv
from pathlib import Path

import nbformat
import pytest

from notebook_points import points_of

A1 = "01_interaction_control"
KEY = {f"task {i}": ("force" if i % 2 else "motion") for i in range(7)}
VOCAB = ("force", "motion")


@pytest.fixture(autouse=True)
def _not_autograding(monkeypatch):
    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)


def six_of_seven(points: float, capsys) -> tuple[float, str]:
    from course_lib import checks

    answers = dict(KEY, **{"task 0": "force"})          # one wrong
    score = checks.check_labels(answers, KEY, VOCAB, points=points, what="task")
    return score, capsys.readouterr().out


def test_check_labels_returns_the_exact_share_and_says_it_rounded(capsys):
    score, out = six_of_seven(2, capsys)
    assert score == 2 * 6 / 7 and type(score) is float
    assert "6 of 7 tasks labelled right: 1.714 of 2 points." in out


def test_nbgrader_stores_every_digit_the_cell_returns(capsys):
    from nbgrader.utils import determine_grade

    score, _ = six_of_seven(2, capsys)
    cell = nbformat.v4.new_code_cell("check_labels(...)", metadata={"nbgrader": {
        "grade": True, "solution": False, "grade_id": "t", "points": 2, "locked": True}})
    cell.outputs = [nbformat.v4.new_output("execute_result", data={"text/plain": repr(score)}, execution_count=1)]
    assert determine_grade(cell) == (score, 2.0)


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """01 generated in a course copy; student 7 has 6 of 7 tasks right and every other cell right."""
    from nbgrader.api import Gradebook

    from graded_class import prepared_course
    from instructor.common import load_config

    root = prepared_course(tmp_path_factory.mktemp("partial") / "course", [A1])
    points = points_of(A1, root)
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        gb.update_or_create_student("7", last_name="Doe, Jane")
        gb.update_or_create_submission(A1, "7", timestamp="2027-03-01 09:30:00 UTC")
        for name, value in points.items():
            grade = gb.find_grade(name, A1, A1, "7")
            grade.auto_score = value * 6 / 7 if name == "test_classify_tasks" else value
            grade.needs_manual_grade = False
        gb.db.commit()
        score = gb.find_submission(A1, "7").score
    return root, points, score


def expected(points: dict, rounded: bool) -> str:
    part = points["test_classify_tasks"] * 6 / 7
    part = round(part, 3) if rounded else part
    total = part + sum(v for k, v in points.items() if k != "test_classify_tasks")
    return f"{round(total / sum(points.values()) * 100, 2):.2f}".rstrip("0").rstrip(".")


def test_the_gradebook_total_is_exact(course):
    _, points, score = course
    assert score == pytest.approx(points["test_classify_tasks"] * 6 / 7 + sum(points.values())
                                  - points["test_classify_tasks"], abs=1e-12)


@pytest.mark.parametrize("fmt", ["canvas", "moodle"])
def test_the_lms_files_rescale_the_exact_score(course, fmt, tmp_path):
    from instructor.export_grades import run_export

    root, points, _ = course
    done = run_export(fmt, to=tmp_path / "out.csv", assignments=[A1], out_of=100, root=root)
    with open(done.path, newline="", encoding="utf-8") as f:
        row = next(csv.DictReader(f))
    grade = row[A1] if fmt == "canvas" else row["Grade"]
    assert grade == expected(points, rounded=False)
    if points == {"test_classify_tasks": 2, "test_classify_properties": 2, "test_exercise_3": 1}:
        assert (grade, expected(points, rounded=True)) == ("94.29", "94.28")    # the case rounding got wrong
