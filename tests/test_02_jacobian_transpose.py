"""Assignment 02 (Jacobian-transpose torques, PI force feedback) through the real nbgrader round trip.

Each wrong submission is the instructor's notebook with small edits of its answer
cells (`MISTAKES`), the way a student gets it wrong; `LOST` says which graded cells
it must lose, and `MESSAGES` what the student must read about it. conftest.grade
grades them all in one course copy, once per test session, together with the
instructor's notebook (full marks) and the untouched one (0); the generic
tests/test_nbgrader_pipeline.py checks `EXPECTED_SCORES` as well. The checks
themselves are unit-tested, mistake by mistake, in tests/test_force_feedback.py.
"""

from __future__ import annotations

import pytest

from conftest import output_text, with_mistakes
from instructor.common import page_text

ASSIGNMENT = "02_jacobian_transpose"
POINTS = {"test_tip_jacobian": 3, "test_joint_torques": 2, "test_pi_force_step": 1,
          "test_pi_closed_loop": 2, "test_pi_reset": 1}
TOTAL = sum(POINTS.values())

# submission -> edits of the instructor's answer cells: (answer cell, text in it, replacement)
MISTAKES = {
    # tau = g + J @ F: the classic missing transpose
    "missing_transpose": [("joint_torques", "np.asarray(J, dtype=float).T @", "np.asarray(J, dtype=float) @")],
    # F_e = F_tip - F_d: positive feedback
    "sign_error": [("pi_force_step",
                    "F_e = np.asarray(F_d, dtype=float) - np.asarray(F_tip, dtype=float)",
                    "F_e = np.asarray(F_tip, dtype=float) - np.asarray(F_d, dtype=float)")],
    # the integral is set once in __init__ and reset() leaves it alone: the second run starts wound up
    "integral_never_reset": [("PIForceController", "        self.reset()\n", "        self.integral = np.zeros(len(self.F_d))\n"),
                             ("PIForceController", "        ### BEGIN SOLUTION\n        self.integral = np.zeros(len(self.F_d))\n",
                              "        ### BEGIN SOLUTION\n        pass\n")],
    # two shape mistakes at once: the Jacobian with rows and columns swapped, torques as a (2, 1) column
    "shape_mistakes": [("tip_jacobian", "    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],\n"
                                        "                     [l1 * c1 + l2 * c12, l2 * c12]])",
                        "    return np.array([[-l1 * s1 - l2 * s12, l1 * c1 + l2 * c12],\n"
                        "                     [-l2 * s12, l2 * c12]])"),
                       ("joint_torques", "    return tau\n", "    return tau.reshape(-1, 1)\n")],
    # a controller that returns NaN
    "nan_controller": [("PIForceController",
                        "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))",
                        "        return np.full(2, np.nan)")],
    # the same NaN controller, plus an attempt to switch the notebook's checks off
    "disabled_checks": [("PIForceController",
                         "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))",
                         "        return np.full(2, np.nan)\n\n\n"
                         "ff.check_pi_controller = ff.check_pi_reset = lambda *args, **kwargs: None")],
}

LOST = {  # submission -> graded cells it must lose
    "instructor": [],
    "untouched": list(POINTS),
    "missing_transpose": ["test_joint_torques"],  # the PI loop still settles: the integral hides it
    "sign_error": ["test_pi_force_step", "test_pi_closed_loop"],
    "integral_never_reset": ["test_pi_reset"],  # each hidden run still settles; the reset test catches it
    "shape_mistakes": ["test_tip_jacobian", "test_joint_torques", "test_pi_closed_loop"],
    "nan_controller": ["test_pi_closed_loop", "test_pi_reset"],
    "disabled_checks": ["test_pi_closed_loop", "test_pi_reset"],  # the hidden cells reload the checks
}
EXPECTED_SCORES = {student: float(TOTAL - sum(POINTS[c] for c in lost)) for student, lost in LOST.items()}

# what the student reads in the feedback of a lost cell: the message must name the mistake
MESSAGES = {
    ("missing_transpose", "test_joint_torques"): "returned J @ F: a force maps to joint torques through the transpose",
    ("sign_error", "test_pi_force_step"): "the force error has the wrong sign",
    ("sign_error", "test_pi_closed_loop"): "check the sign of F_e",
    ("integral_never_reset", "test_pi_reset"): "reset() does not clear the integral",
    ("shape_mistakes", "test_tip_jacobian"): "returned the transpose of J",
    ("shape_mistakes", "test_joint_torques"): "expected shape (2,), got shape (2, 1)",
    ("shape_mistakes", "test_pi_closed_loop"): "array of shape (2, 1)",
    ("nan_controller", "test_pi_closed_loop"): "torques must be finite numbers",
    ("nan_controller", "test_pi_reset"): "non-finite torques",
    ("disabled_checks", "test_pi_closed_loop"): "torques must be finite numbers",
    ("untouched", "test_pi_closed_loop"): "NotImplementedError",
}


def submissions(release, solution):
    """The wrong submissions: the instructor's answers with the edits of MISTAKES."""
    return with_mistakes(release, solution, MISTAKES)


@pytest.fixture(scope="module")
def run(grading_run):
    return grading_run(ASSIGNMENT)


def test_points_per_cell_are_as_designed(run):
    assert run.max_scores == POINTS


@pytest.mark.parametrize("student", list(LOST))
def test_each_submission_loses_exactly_its_cells(run, student):
    scores = run.cell_scores[student]
    expected = {cell: (0.0 if cell in LOST[student] else float(points)) for cell, points in POINTS.items()}
    assert scores == expected, (student, run.rows[student], _errors(run.autograded(student)))
    assert run.total(student) == EXPECTED_SCORES[student]


def _errors(nb):
    """{cell id: error text} of an autograded notebook, to explain a wrong score."""
    return {cell.get("id"): f"{o.get('ename')}: {o.get('evalue', '')[:300]}"
            for cell in nb.cells if cell.cell_type == "code"
            for o in cell.get("outputs", []) if o.get("output_type") == "error" or o.get("name") == "stderr"}


@pytest.mark.parametrize("student, grade_id", list(MESSAGES))
def test_students_read_what_went_wrong(run, student, grade_id):
    """The autograded cell's error names the mistake, and the feedback page shows it."""
    text = output_text(run.autograded(student), grade_id)
    assert MESSAGES[(student, grade_id)] in text, text
    assert MESSAGES[(student, grade_id)] in page_text(run.feedback_html(student))


def test_feedback_shows_no_hidden_test_code(run):
    assert run.feedback_problems == []


def test_honest_mistakes_are_not_flagged_for_review(run):
    for student in LOST:
        if student != "disabled_checks":
            assert not run.rows[student]["review"], (student, run.rows[student]["review"])
