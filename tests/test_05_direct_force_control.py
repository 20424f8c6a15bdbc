"""Assignment 05 (direct force control) through the real nbgrader round trip: full marks, zero, typical mistakes.

Each wrong submission is the instructor's notebook with small edits of its solution
cells, the way a student gets it wrong; `LOST` says which graded cells each must lose.
tests/conftest.py grades them all once per test session (`grading_run`);
tests/test_nbgrader_pipeline.py checks `EXPECTED_SCORES` too.
"""

from __future__ import annotations

import pytest

from conftest import nbgrader_meta, read, solution_path, output_text, with_mistakes
from instructor.common import page_text

ASSIGNMENT = "05_direct_force_control"
POINTS = {"test_force_to_position": 3, "test_DirectForceLaw": 3, "test_exercise_3": 1}
TOTAL = sum(POINTS.values())

# the typical mistakes, as (answer cell, text in it, replacement)
ERROR_SIGN = ("force_to_position", "    f_e = f_d - f\n    f_e_previous = f_d - f_previous\n",
              "    f_e = f - f_d\n    f_e_previous = f_previous - f_d\n")
ABSOLUTE_COMMAND = ("DirectForceLaw", "        return x + x_e\n", "        return x_e\n")
WRONG_CHOICE = ("answer_exercise_3", 'return "b"', 'return "a"')
WRONG_DT = ("force_to_position", "(f_e - f_e_previous) / dt", "(f_e - f_e_previous) / 0.001")
WRONG_DIFFERENCE = ("force_to_position", "(f_e - f_e_previous) / dt", "(f_e_previous - f_e) / dt")

MISTAKES = {
    # f - f_d: positive feedback; the law and the simulation both fail
    "error_sign": [ERROR_SIGN],
    # x_com = x_e: the command forgets where the robot is (a steady offset); and the overshoot answer
    "absolute_command": [ABSOLUTE_COMMAND, WRONG_CHOICE],
    # the derivative over MuJoCo's 1 ms instead of dt: the law is wrong, the 1 kHz simulation still settles
    "wrong_dt": [WRONG_DT],
    # the difference the wrong way round: the law is wrong, the loop (integrating) still settles on f_d
    "wrong_difference": [WRONG_DIFFERENCE],
}

LOST = {  # submission -> points lost per graded cell
    "instructor": {},
    "untouched": dict(POINTS),
    "error_sign": {"test_force_to_position": 3, "test_DirectForceLaw": 3},
    "absolute_command": {"test_DirectForceLaw": 3, "test_exercise_3": 1},
    "wrong_dt": {"test_force_to_position": 3},
    "wrong_difference": {"test_force_to_position": 3},
}
EXPECTED_SCORES = {student: round(TOTAL - sum(lost.values()), 3) for student, lost in LOST.items()}

# what the student reads in the autograded cell and the feedback page of a lost cell
MESSAGES = {
    ("error_sign", "test_force_to_position"): "the force error has the wrong sign",
    ("error_sign", "test_DirectForceLaw"): "% from f_d",
    ("absolute_command", "test_DirectForceLaw"): "x_com = x_e alone forgets where the robot is",
    ("absolute_command", "test_exercise_3"): "is not the right statement",
    ("wrong_dt", "test_force_to_position"): "not by dt",
    ("wrong_difference", "test_force_to_position"): "the derivative has the wrong sign",
    ("untouched", "test_DirectForceLaw"): "NotImplementedError",
}


def submissions(release, solution):
    """The wrong submissions: the instructor's answers with the edits of MISTAKES."""
    return with_mistakes(release, solution, MISTAKES)


@pytest.fixture(scope="module")
def run(grading_run):
    return grading_run(ASSIGNMENT)


def test_points_are_those_of_the_course():
    """The law 3, the simulation 3, the question 1 (COURSE.md)."""
    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS


def test_points_per_cell_are_as_graded(run):
    assert run.max_scores == POINTS


@pytest.mark.parametrize("student", list(LOST))
def test_each_submission_loses_exactly_its_points(run, student):
    scores = run.cell_scores[student]
    expected = {cell: round(points - LOST[student].get(cell, 0), 3) for cell, points in POINTS.items()}
    assert {cell: round(float(score), 3) for cell, score in scores.items()} == expected, \
        f"{student}: {run.rows[student]}"
    assert run.total(student) == pytest.approx(EXPECTED_SCORES[student], abs=1e-3)


@pytest.mark.parametrize("student, grade_id", list(MESSAGES))
def test_students_read_what_went_wrong(run, student, grade_id):
    """The autograded cell says what is wrong, and the feedback page shows it."""
    text = output_text(run.autograded(student), grade_id)
    assert MESSAGES[(student, grade_id)] in text, text
    assert MESSAGES[(student, grade_id)] in page_text(run.feedback_html(student))
