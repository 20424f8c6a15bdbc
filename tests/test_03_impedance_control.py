"""Assignment 03 through the real nbgrader round trip: its table, and the tests only it needs.

tests/test_round_trips.py judges the table (points per cell, what each submission loses,
what the student reads, no hidden code in the feedback, who is flagged for review). Each
wrong submission is the instructor's notebook with small edits of its solution cells, the
way a student gets it wrong; the alternative ones answer right in another form the text
allows and keep full marks.
"""

from __future__ import annotations

import re

import pytest

from conftest import nbgrader_meta, read, release_path, solution_answers, solution_path, with_answers, with_mistakes

ASSIGNMENT = "03_impedance_control"
POINTS = {"test_exercise_1": 1, "test_cosine_stiffness": 1, "test_cosine_damping_phase": 1,
          "test_task_space_inertia_square": 1, "test_task_space_inertia_redundant": 1,
          "test_impedance_stiffness": 2, "test_impedance_dynamics": 2,
          "test_impedance_tf": 1, "test_crossover_frequencies": 1}
TOTAL = sum(POINTS.values())
CONTROLLER_CELLS = ["test_impedance_stiffness", "test_impedance_dynamics"]
INERTIA_CELLS = ["test_task_space_inertia_square", "test_task_space_inertia_redundant"]
RETURN_TAU = "return model.gravity_torques(state.q) + model.jacobian(state.q).T @ spring_and_damper"
SPRING_AND_DAMPER = "-B_d @ state.dx - K_d @ (state.x - x_r)"
INERTIA = "    J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)\n" \
          "    return np.linalg.inv(J @ np.linalg.solve(M, J.T))"

# submission -> edits of the instructor's answer cells: (answer cell, text in it, replacement)
MISTAKES = {
    # the typical wrong answers of the assignment:
    # the inertia seen from the tip written as J M J^T
    "lambda_J_M_JT": [("task_space_inertia", "return np.linalg.inv(J @ np.linalg.solve(M, J.T))",
                       "return J @ M @ J.T")],
    # the spring pushes the tip away from x_r: positive position feedback
    "stiffness_sign_flipped": [("impedance_controller", SPRING_AND_DAMPER, "-B_d @ state.dx + K_d @ (state.x - x_r)")],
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
    # issue 12, class 1: what a closed loop alone would not see (the simulation runs the exact model)
    # ... the gravity term left out
    "no_gravity": [("impedance_controller", RETURN_TAU, "return model.jacobian(state.q).T @ spring_and_damper")],
    # ... J and g of the true arm instead of the controller's model
    "true_plant_model": [
        ("impedance_controller", "    x_r = np.asarray(x_r, dtype=float)\n",
         "    x_r = np.asarray(x_r, dtype=float)\n    arm = imp.free_arm().true_model   # the arm's own equations\n"),
        ("impedance_controller", RETURN_TAU,
         "return arm.gravity_torques(state.q) + arm.jacobian(state.q).T @ spring_and_damper")],
    # ... a damping of its own instead of the B_d it is given (right at rest: the stiffness cell keeps its points)
    "constant_damping": [("impedance_controller", SPRING_AND_DAMPER, "-20.0 * state.dx - K_d @ (state.x - x_r)")],
    # class 5: only the diagonal of the (never diagonal) random stiffness
    "diagonal_stiffness": [("impedance_controller", SPRING_AND_DAMPER,
                            "-B_d @ state.dx - np.diag(np.diag(K_d)) @ (state.x - x_r)")],
    # class 7 (and 4): course_lib's own laws as the answers, found by identity
    "course_reference": [
        ("task_space_inertia", INERTIA, "    return cl.laws.task_space_inertia(J, M)"),
        ("impedance_controller", SPRING_AND_DAMPER, "cl.laws.impedance_force(state.x, state.dx, x_r, B_d, K_d)")],
}

# right in another form the text allows: full marks
ALTERNATIVES = {
    "alternative_forms": {
        "answer_exercise_1": 'def answer_exercise_1():\n    return "C"\n',
        "cosine_impedance": "def cosine_impedance(A, omega, m_d):\n    return [A + m_d * omega**2, 0, 0]\n",
        "task_space_inertia": "def task_space_inertia(J, M):\n    return np.linalg.inv(J @ np.linalg.inv(M) @ J.T)\n",
        "impedance_controller": '''def impedance_force(x, dx, x_r, B_d, K_d):
    """My own helper (course_lib.laws has one of the same name)."""
    return -B_d @ dx - K_d @ (x - x_r)


class impedance_controller:
    def __init__(self, K_d, B_d, x_r):
        self.K_d, self.B_d, self.x_r = K_d, B_d, np.array(x_r)

    def __call__(self, state, model):
        force = impedance_force(state.x, state.dx, self.x_r, self.B_d, self.K_d)
        tau = model.bias_torques(state.q, state.dq) + model.jacobian(state.q).T @ force
        return tau, {"force": force}
''',
        "impedance_tf": '''def impedance_tf(m_d, b_d, k_d):
    s = control.tf("s")
    return m_d * s**2 + b_d * s + k_d


def crossover_frequencies(m_d, b_d, k_d):
    return [k_d / b_d, b_d / m_d]
''',
    },
    "alternative_forms_2": {
        "answer_exercise_1": 'def answer_exercise_1():\n    return " (c) "\n',
        "task_space_inertia": '''def task_space_inertia(J, M):
    J = np.atleast_2d(J)
    return np.linalg.solve(J @ np.linalg.solve(M, J.T), np.eye(J.shape[0]))
''',
        "impedance_controller": '''def impedance_torques(model, q, dq, K_d, B_d, x_r):
    """My own helper (course_lib.laws has an impedance_torques too)."""
    J = model.jacobian(q)
    x, dx = model.tip_position(q), J @ dq
    return model.gravity_torques(q) + J.T @ (-K_d @ (x - x_r) - B_d @ dx)


def impedance_controller(K_d, B_d, x_r):
    x_r = np.array(x_r)
    return lambda state, model: impedance_torques(model, state.q, state.dq, K_d, B_d, x_r)
''',
    },
}

LOST = {  # submission -> graded cells it must lose
    "instructor": [],
    "untouched": list(POINTS),
    "lambda_J_M_JT": INERTIA_CELLS,                          # 2 points
    "stiffness_sign_flipped": CONTROLLER_CELLS,              # 4 points
    "k_d_minus": ["test_cosine_stiffness"],                  # 1 point: b_d = 0 and phi = 0 are still right
    "other_mistakes": ["test_exercise_1", "test_task_space_inertia_redundant",
                       "test_impedance_tf", "test_crossover_frequencies"],
    "no_gravity": CONTROLLER_CELLS,
    "true_plant_model": CONTROLLER_CELLS,
    "constant_damping": ["test_impedance_dynamics"],
    "diagonal_stiffness": CONTROLLER_CELLS,
    "course_reference": INERTIA_CELLS + CONTROLLER_CELLS,
    "alternative_forms": [],
    "alternative_forms_2": [],
}
# none is flagged for review: refusing course_lib's own laws is a check's plain "no points"
# (instructor/review.py's static scan does not see `cl.laws.task_space_inertia` either)
FLAGGED: set[str] = set()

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
    ("no_gravity", "test_impedance_stiffness"): "it left out the gravity torques",
    ("no_gravity", "test_impedance_dynamics"): "it left out the gravity torques",
    ("true_plant_model", "test_impedance_stiffness"): "not with the internal model",
    ("true_plant_model", "test_impedance_dynamics"): "not with the internal model",
    ("constant_damping", "test_impedance_dynamics"): "it ignores the B_d it is given",
    ("diagonal_stiffness", "test_impedance_stiffness"): "it uses only the diagonal of K_d",
    ("course_reference", "test_task_space_inertia_square"): "uses course_lib's own course_lib.laws.task_space_inertia",
    ("course_reference", "test_impedance_stiffness"): "uses course_lib's own course_lib.laws.impedance_force",
    ("untouched", "test_impedance_stiffness"): "impedance_controller() still raises NotImplementedError",
    ("untouched", "test_impedance_tf"): "impedance_tf() still raises NotImplementedError",
}


def submissions(release, solution):
    """The wrong submissions (the instructor's answers with the edits of MISTAKES) and the alternative ones."""
    out = with_mistakes(release, solution, MISTAKES)
    for student, answers in ALTERNATIVES.items():
        out[student] = with_answers(release, {**solution_answers(solution), **answers})
    return out


# --- the notebook itself -------------------------------------------------------------------
def test_points_are_those_of_the_course():
    """COURSE.md: 1 + 2 + 2 + 4 + 2 points."""
    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS
    assert TOTAL == 11


def test_answer_keys_are_those_of_the_lesson():
    """The instructor's answers give the lesson's numbers and the keys': k_d = 2 + 100 m_d, b_d = 0,
    phi = 0; increase M_d; crossovers k_d/b_d and b_d/m_d."""
    import numpy as np

    from course_lib import impedance as imp
    from course_lib.keys import impedance as keys

    solution = read(solution_path(ASSIGNMENT))
    namespace = {"np": np, "control": __import__("control"), "imp": imp}
    for cell in solution.cells:
        if nbgrader_meta(cell).get("solution") or nbgrader_meta(cell).get("grade_id") == "ex1-options":
            exec(cell.source, namespace)
    assert namespace["answer_exercise_1"]() == keys.EXERCISE_1
    assert "M_d" in imp.EXERCISE_1_OPTIONS[keys.EXERCISE_1]
    for m_d in (0.0, 0.01, 0.02):
        assert namespace["cosine_impedance"](2.0, 10.0, m_d) == pytest.approx((2 + 100 * m_d, 0.0, 0.0))
        assert keys.cosine_impedance(2.0, 10.0, m_d) == pytest.approx((2 + 100 * m_d, 0.0, 0.0))
    assert namespace["crossover_frequencies"](1.0, 40.0, 400.0) == pytest.approx((10.0, 40.0))
    assert keys.crossover_frequencies(1.0, 40.0, 400.0) == pytest.approx((10.0, 40.0))


def test_student_notebook_keeps_the_statements_and_stubs():
    release = read(release_path(ASSIGNMENT))
    stubs = {nbgrader_meta(c)["grade_id"]: c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    assert set(stubs) == {"answer_exercise_1", "cosine_impedance", "task_space_inertia",
                          "impedance_controller", "impedance_tf"}
    assert "def impedance_controller(K_d, B_d, x_r):" in stubs["impedance_controller"]
    assert stubs["impedance_tf"].count("raise NotImplementedError()") == 2   # two functions to write


def test_every_graded_cell_is_one_check_of_the_module():
    """Issue 11: the notebook imports `imp` once; each graded cell calls imp.check_<exercise>(answer)
    visibly and imp.check_<exercise>(answer, rng=random_generator()) in a hidden region of at most
    5 code lines."""
    solution = read(solution_path(ASSIGNMENT))
    code = [c.source for c in solution.cells if c.cell_type == "code"]
    assert sum(s.count("from course_lib import impedance as imp") for s in code) == 1
    assert "from course_lib import impedance as imp" in code[0]
    assert not any("cl.impedance" in s or "import course_lib.impedance" in s for s in code)
    for cell in solution.cells:
        if not nbgrader_meta(cell).get("grade"):
            continue
        visible, hidden = cell.source.split("### BEGIN HIDDEN TESTS")
        hidden = hidden.split("### END HIDDEN TESTS")[0]
        lines = [l for l in hidden.splitlines() if l.strip() and not l.strip().startswith("#")]
        assert len(lines) <= 5, (nbgrader_meta(cell)["grade_id"], lines)
        assert lines[0] == "from course_lib.checks import random_generator"
        assert re.fullmatch(r"imp\.check_\w+\(\w+, rng=random_generator\(\)\)", lines[1]), lines
        assert re.search(r"^imp\.check_\w+\(\w+\)$", visible, re.M), visible
