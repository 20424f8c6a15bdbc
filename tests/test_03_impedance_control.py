"""Assignment 03 through the real nbgrader round trip: full marks, zero, and typical mistakes.

Each wrong submission is the instructor's notebook with small edits of its solution
cells, the way a student gets it wrong; `LOST` says which graded cells it must lose.
tests/conftest.py grades all of them in one course copy (`grading_run`), once per
test session; tests/test_nbgrader_pipeline.py checks `EXPECTED_SCORES` too.
"""

from __future__ import annotations

import pytest

from conftest import nbgrader_meta, read, release_path, solution_path, output_text, with_mistakes
from instructor.common import page_text

ASSIGNMENT = "03_impedance_control"
POINTS = {"test_exercise_1": 1, "test_cosine_stiffness": 1, "test_cosine_damping_phase": 1,
          "test_task_space_inertia_square": 1, "test_task_space_inertia_redundant": 1,
          "test_impedance_stiffness": 2, "test_impedance_dynamics": 2,
          "test_impedance_tf": 1, "test_crossover_frequencies": 1}
TOTAL = sum(POINTS.values())

# submission -> edits of the instructor's answer cells: (answer cell, text in it, replacement)
MISTAKES = {
    # the three typical wrong answers of the assignment, one submission each:
    # the inertia seen from the tip written as J M J^T
    "lambda_J_M_JT": [("task_space_inertia", "return np.linalg.inv(J @ np.linalg.solve(M, J.T))",
                       "return J @ M @ J.T")],
    # the spring pushes the tip away from x_r: positive position feedback
    "stiffness_sign_flipped": [("impedance_controller", "-B_d @ state.dx - K_d @ (state.x - x_r)",
                                "-B_d @ state.dx + K_d @ (state.x - x_r)")],
    # the mass term with the wrong sign when collecting the cos(omega t) terms
    "k_d_minus": [("cosine_impedance", "return A + omega ** 2 * m_d, 0.0, 0.0",
                   "return A - omega ** 2 * m_d, 0.0, 0.0")],
    # four smaller mistakes in one submission, one per remaining graded cell:
    "other_mistakes": [
        ("answer_exercise_1", 'return "c"', 'return "b"'),                          # damping for a tap
        ("task_space_inertia", "return np.linalg.inv(J @ np.linalg.solve(M, J.T))",  # right for square J only
         "return np.linalg.inv(J).T @ M @ np.linalg.inv(J)"),
        ("impedance_tf", "control.tf([m_d, b_d, k_d], [1.0])", "control.tf([k_d, b_d, m_d], [1.0])"),
        ("impedance_tf", "return k_d / b_d, b_d / m_d", "return b_d / k_d, m_d / b_d"),
    ],
}

LOST = {  # submission -> graded cells it must lose
    "instructor": [],
    "untouched": list(POINTS),
    "lambda_J_M_JT": ["test_task_space_inertia_square", "test_task_space_inertia_redundant"],   # 2 points
    "stiffness_sign_flipped": ["test_impedance_stiffness", "test_impedance_dynamics"],          # 4 points
    "k_d_minus": ["test_cosine_stiffness"],                  # 1 point: b_d = 0 and phi = 0 are still right
    "other_mistakes": ["test_exercise_1", "test_task_space_inertia_redundant",
                       "test_impedance_tf", "test_crossover_frequencies"],
}
EXPECTED_SCORES = {student: float(TOTAL - sum(POINTS[c] for c in lost)) for student, lost in LOST.items()}

# what the student reads in the feedback of a lost cell (the visible self-check fails first
# where it can): the message must name the mistake
MESSAGES = {
    ("lambda_J_M_JT", "test_task_space_inertia_square"): "task_space_inertia(J, M) of the arm at its home pose",
    ("lambda_J_M_JT", "test_task_space_inertia_redundant"): "task_space_inertia(J, M) for a",
    ("stiffness_sign_flipped", "test_impedance_stiffness"): "the spring must pull the tip back towards x_r",
    ("stiffness_sign_flipped", "test_impedance_dynamics"): "the spring must pull the tip back towards x_r",
    ("k_d_minus", "test_cosine_stiffness"): "for m_d = 0.01 kg the lesson finds k_d = 3 N/m",
    ("other_mistakes", "test_exercise_1"): "'b' is not the right statement",
    ("other_mistakes", "test_task_space_inertia_redundant"): "task_space_inertia raised LinAlgError",
    ("other_mistakes", "test_impedance_tf"): "Z(j w) = k_d - m_d w^2 + j b_d w",
    ("other_mistakes", "test_crossover_frequencies"): "set two asymptotes equal and solve for omega",
    ("untouched", "test_impedance_stiffness"): "impedance_controller() still raises NotImplementedError",
    ("untouched", "test_impedance_tf"): "impedance_tf() still raises NotImplementedError",
}


def submissions(release, solution):
    """The wrong submissions: the instructor's answers with the edits of MISTAKES."""
    return with_mistakes(release, solution, MISTAKES)


@pytest.fixture(scope="module")
def run(grading_run):
    return grading_run(ASSIGNMENT)


# --- the notebook itself -------------------------------------------------------------------
def test_points_are_those_of_the_course():
    """COURSE.md: 1 + 2 + 2 + 4 + 2 points."""
    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS
    assert TOTAL == 11


def test_answer_keys_are_those_of_the_lesson():
    """The instructor's answers give the lesson's numbers: k_d = 2 + 100 m_d, b_d = 0, phi = 0; increase M_d."""
    import numpy as np

    solution = read(solution_path(ASSIGNMENT))
    namespace = {"np": np, "control": __import__("control")}
    for cell in solution.cells:
        if nbgrader_meta(cell).get("solution") or nbgrader_meta(cell).get("grade_id") == "ex1-options":
            exec(cell.source, namespace)
    assert "M_d" in namespace["EXERCISE_1_OPTIONS"][namespace["answer_exercise_1"]()]
    for m_d in (0.0, 0.01, 0.02):
        assert namespace["cosine_impedance"](2.0, 10.0, m_d) == pytest.approx((2 + 100 * m_d, 0.0, 0.0))
    assert namespace["crossover_frequencies"](1.0, 40.0, 400.0) == pytest.approx((10.0, 40.0))


def test_student_notebook_keeps_the_statements_and_stubs():
    release = read(release_path(ASSIGNMENT))
    stubs = {nbgrader_meta(c)["grade_id"]: c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    assert set(stubs) == {"answer_exercise_1", "cosine_impedance", "task_space_inertia",
                          "impedance_controller", "impedance_tf"}
    assert "def impedance_controller(K_d, B_d, x_r):" in stubs["impedance_controller"]
    assert stubs["impedance_tf"].count("raise NotImplementedError()") == 2   # two functions to write


# --- grading --------------------------------------------------------------------------------
def test_points_per_cell_are_as_designed(run):
    assert run.max_scores == POINTS


@pytest.mark.parametrize("student", list(LOST))
def test_each_submission_loses_exactly_its_cells(run, student):
    scores = run.cell_scores[student]
    expected = {cell: (0.0 if cell in LOST[student] else float(points)) for cell, points in POINTS.items()}
    assert scores == expected, f"{student}: {run.rows[student]}"
    assert run.total(student) == EXPECTED_SCORES[student]
    assert not run.rows[student]["review"], run.rows[student]["review"]


@pytest.mark.parametrize("student, grade_id", list(MESSAGES))
def test_students_read_what_went_wrong(run, student, grade_id):
    """The autograded cell's error names the mistake, and the feedback page shows it."""
    text = output_text(run.autograded(student), grade_id)
    assert MESSAGES[(student, grade_id)] in text, text
    assert MESSAGES[(student, grade_id)] in page_text(run.feedback_html(student))
