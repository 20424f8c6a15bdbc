"""Assignment 04 (admittance control): its round-trip table and the tests particular to it.

Each wrong submission is the instructor's notebook with small edits of its answer cells, the way
a student gets it wrong; `LOST` says which graded cells each must lose. The alternative-correct
submissions (another integrator, a closure with the course's inner loop, Y as 1/Z, the series
stiffness written another way; a controller that starts over when a run begins at t = 0) keep full
marks. tests/test_round_trips.py runs the table.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import nbgrader_meta, read, release_path, solution_path, with_mistakes

ASSIGNMENT = "04_admittance_control"
POINTS = {"test_exercise_1": 1, "test_exercise_2": 1, "test_admittance_step": 3,
          "test_AdmittanceController": 3, "test_admittance_tf": 1, "test_choose_controller": 1}
TOTAL = sum(POINTS.values())

STEP_ACCELERATION = "    ddx_c = np.linalg.solve(M_d, f_e - B_d @ dx_c - K_d @ (x_c - x_r))\n"
STEP_UPDATE = "    dx_c = dx_c + ddx_c * dt\n    x_c = x_c + dx_c * dt\n"
FORCE = "        f_e = -np.asarray(state.F, dtype=float)      # the force on the robot\n"
OUTER_GAINS = "self.M_d, self.B_d, self.K_d, self.dt)"
CHOICE = "    k_contact = 1.0 / (1.0 / k_wall + 1.0 / K_p)     # wall and inner loop in series\n"

ALTERNATIVE_STEP = '''def admittance_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    """Explicit Euler this time, with an inverse instead of solve."""
    x_c, dx_c, f_e, x_r = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x_c, dx_c, f_e, x_r))
    M_d, B_d, K_d = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (M_d, B_d, K_d))
    acceleration = np.linalg.inv(M_d) @ (f_e - B_d @ dx_c - K_d @ (x_c - x_r))
    return x_c + dx_c * dt, dx_c + acceleration * dt
'''
ALTERNATIVE_CONTROLLER = '''def AdmittanceController(x_r, M_d, B_d, K_d, K_p, K_v, dt):
    """A closure instead of a class, with the course's inner loop."""
    memory = {"x_c": np.array(x_r, dtype=float), "dx_c": np.zeros(2)}

    def controller(state, model):
        memory["x_c"], memory["dx_c"] = admittance_step(memory["x_c"], memory["dx_c"], -state.F, x_r,
                                                        M_d, B_d, K_d, dt)
        push = cl.laws.position_loop_force(memory["x_c"], state.x, state.dx, K_p, K_v, memory["dx_c"])
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ push

    return controller
'''

MISTAKES = {
    # the issue's named wrong answers, one submission each
    "step_missing_M_d": [("admittance_step", STEP_ACCELERATION,
                          "    ddx_c = f_e - B_d @ dx_c - K_d @ (x_c - x_r)\n")],
    "force_sign_flipped": [("AdmittanceController", FORCE, "        f_e = np.asarray(state.F, dtype=float)\n")],
    "yield_with_inner_gain": [("AdmittanceController", OUTER_GAINS, "self.M_d, self.B_d, self.K_p * np.eye(2), self.dt)")],
    # more: the step without its period; four smaller mistakes, one per one-point cell
    "step_missing_dt": [("admittance_step", STEP_UPDATE, "    dx_c = dx_c + ddx_c\n    x_c = x_c + dx_c\n")],
    "other_mistakes": [
        ("answer_exercise_1", 'return "b"', 'return "c"'),                  # the inner loop's job
        ("answer_exercise_2", 'return "d"', 'return "a"'),                  # damping taken for compliance
        ("admittance_tf", "control.tf([1.0], [M_d, B_d, K_d])", "control.tf([M_d, B_d, K_d], [1.0])"),   # Z(s)
        ("choose_controller", CHOICE, "    k_contact = k_wall                 # the wall alone\n"),
    ],
}

LOST = {
    "instructor": [],
    "untouched": list(POINTS),
    "step_missing_M_d": ["test_admittance_step", "test_AdmittanceController"],
    "force_sign_flipped": ["test_AdmittanceController"],
    "yield_with_inner_gain": ["test_AdmittanceController"],
    "step_missing_dt": ["test_admittance_step", "test_AdmittanceController"],
    "other_mistakes": ["test_exercise_1", "test_exercise_2", "test_admittance_tf", "test_choose_controller"],
    "alternatives": [],
    "restarts_at_zero": [],
}

MESSAGES = {
    ("step_missing_M_d", "test_admittance_step"): "as if M_d were 1 kg",
    ("step_missing_M_d", "test_AdmittanceController"): "does not pass Exercise 3",
    ("force_sign_flipped", "test_AdmittanceController"): "the force has the wrong sign",
    ("yield_with_inner_gain", "test_AdmittanceController"): "the outer loop's stiffness is the inner loop's K_p",
    ("step_missing_dt", "test_admittance_step"): "forgets the period dt",
    ("other_mistakes", "test_exercise_1"): "'c' is not the right statement",
    ("other_mistakes", "test_admittance_tf"): "That is Z(s), the impedance",
    ("other_mistakes", "test_choose_controller"): "not the right choice for these numbers",
    ("untouched", "test_AdmittanceController"): "NotImplementedError",
}
COMBINED = "other_mistakes"   # several typical mistakes in different cells: the wrong submission nbgrader grades


def submissions(release, solution):
    """The wrong submissions of MISTAKES, and the alternative-correct submissions."""
    out = with_mistakes(release, solution, MISTAKES)
    answers = {nbgrader_meta(c)["grade_id"]: c.source for c in solution.cells if nbgrader_meta(c).get("solution")}
    alternatives = {
        "alternatives": [
            ("admittance_step", answers["admittance_step"], ALTERNATIVE_STEP),
            ("AdmittanceController", answers["AdmittanceController"], ALTERNATIVE_CONTROLLER),
            ("admittance_tf", "control.tf([1.0], [M_d, B_d, K_d])", "1 / control.tf([M_d, B_d, K_d], [1])"),
            ("choose_controller", CHOICE, "    k_contact = K_p * k_wall / (K_p + k_wall)\n"),
            ("choose_controller", 'return "admittance" if', 'return "ADMITTANCE" if'),
        ],
    }
    # a controller that restarts itself at the first period of a run (t = 0): what a simulation does
    alternatives["restarts_at_zero"] = [
        ("AdmittanceController", FORCE, "        if state.t == 0.0:                           # a run begins: start over\n"
                                        "            self.reset()\n" + FORCE)]
    out.update(with_mistakes(release, solution, alternatives))
    return out


# --- tests particular to this assignment ------------------------------------------------------------
def _solution_namespace():
    import control

    import course_lib as cl
    from course_lib import admittance as adm

    namespace = {"np": np, "control": control, "cl": cl, "adm": adm}
    for cell in read(solution_path(ASSIGNMENT)).cells:
        if nbgrader_meta(cell).get("solution"):
            exec(cell.source, namespace)
    return namespace


def test_points_are_those_of_the_issue():
    """Two questions 1 + 1, the step 3, the controller 3, Y(s) 1, the prediction 1: 10 points."""
    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS and TOTAL == 10


def test_answer_keys_are_those_of_course_md():
    """The outer loop interprets the force and adjusts the motion; a much larger b_d resists motion and returns
    more slowly (still returns)."""
    from course_lib import admittance as adm
    from course_lib.keys import admittance as keys

    namespace = _solution_namespace()
    assert namespace["answer_exercise_1"]() == keys.OUTER_LOOP_ROLE
    assert namespace["answer_exercise_2"]() == keys.LARGER_DAMPING
    role = adm.OUTER_LOOP_OPTIONS[keys.OUTER_LOOP_ROLE]
    assert "external force" in role and "motion" in role
    damping = adm.LARGER_DAMPING_OPTIONS[keys.LARGER_DAMPING]
    assert "resists motion more" in damping and "more slowly" in damping and "still comes back" in damping
    distractors = " ".join(v for k, v in adm.OUTER_LOOP_OPTIONS.items() if k != keys.OUTER_LOOP_ROLE)
    assert "torques" in distractors and "accurately" in distractors and "Coriolis" in distractors
    distractors = " ".join(v for k, v in adm.LARGER_DAMPING_OPTIONS.items() if k != keys.LARGER_DAMPING)
    assert "compliant" in distractors and "oscillates" in distractors and "unstable" in distractors


def test_the_instructor_answers_agree_with_the_keys():
    from course_lib import admittance as adm
    from course_lib.keys import admittance as keys

    namespace = _solution_namespace()
    assert namespace["corner_frequencies"](1.0, 40.0, 400.0) == pytest.approx(keys.corner_frequencies(1.0, 40.0, 400.0))
    rng = np.random.default_rng(0)
    for k_wall, K_p in keys.prediction_cases(rng):
        assert namespace["choose_controller"](k_wall, K_p) == keys.choose_controller(k_wall, K_p, adm.K_STAR)


def test_student_notebook_keeps_the_statements_and_stubs():
    release = read(release_path(ASSIGNMENT))
    stubs = {nbgrader_meta(c)["grade_id"]: c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    assert set(stubs) == {"answer_exercise_1", "answer_exercise_2", "admittance_step", "AdmittanceController",
                          "admittance_tf", "choose_controller"}
    assert "def reset(self):" in stubs["AdmittanceController"]          # given: only __call__ is to write
    assert stubs["admittance_tf"].count("raise NotImplementedError()") == 2


def test_previous_and_next_links():
    title = read(solution_path(ASSIGNMENT)).cells[0].source
    assert "../03_impedance_control/03_impedance_control.ipynb" in title
    assert "../05_direct_force_control/05_direct_force_control.ipynb" in title
