"""Assignment 04 (admittance control): its round-trip table and the tests particular to it.

Each wrong submission is the instructor's notebook with small edits of its answer cells, the way
a student gets it wrong; `LOST` says which graded cells each must lose. The alternative-correct
submissions (another integrator, a closure with the course's inner loop, Y as 1/Z, the design and
the series compliance written another way, the force as an array; a controller that starts over when a run begins at t = 0) keep full
marks. tests/test_round_trips.py runs the table.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import nbgrader_meta, read, release_path, solution_path, with_mistakes
from notebook_points import point_statements, points_of

ASSIGNMENT = "04_admittance_control"
#: {grade_id: points}, the notebook's nbgrader metadata (the issue's: 1 + 1, 3, 3, 1, 1 = 10)
POINTS = points_of(ASSIGNMENT)
TOTAL = sum(POINTS.values())
GRADED = ["test_exercise_1", "test_exercise_2", "test_admittance_step", "test_AdmittanceController",
          "test_admittance_tf", "test_steady_force"]

STEP_ACCELERATION = "    ddx_c = np.linalg.solve(M_d, f_e - B_d @ dx_c - K_d @ (x_c - x_r))\n"
STEP_UPDATE = "    dx_c = dx_c + ddx_c * dt\n    x_c = x_c + dx_c * dt\n"
FORCE = "        f_e = -np.asarray(state.F, dtype=float)      # the force on the robot\n"
OUTER_GAINS = "self.M_d, self.B_d, self.K_d, self.dt)"
SERIES = "    compliance = 1.0 / K_d + 1.0 / K_p + 1.0 / k_wall     # the target, the inner loop and the wall in series\n"
DESIGN = "    B_d = K_d / w_spring_damper              # 1/K_d = 1/(B_d w) at the first corner\n"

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
    # the named wrong answers, one submission each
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
        ("steady_force", SERIES, "    compliance = 1.0 / K_d                # the target's spring alone\n"),
    ],
    # Exercise 5 (b) with the corners read the wrong way round, Exercise 6 without the inner loop's give
    "design_corners_swapped": [("admittance_tf", DESIGN, "    B_d = K_d / w_damper_mass\n"),
                               ("admittance_tf", "    M_d = B_d / w_damper_mass ", "    M_d = B_d / w_spring_damper ")],
    "force_without_inner_loop": [("steady_force", SERIES, "    compliance = 1.0 / K_d + 1.0 / k_wall\n")],
}

LOST = {
    "instructor": [],
    "untouched": list(POINTS),
    "step_missing_M_d": ["test_admittance_step", "test_AdmittanceController"],
    "force_sign_flipped": ["test_AdmittanceController"],
    "yield_with_inner_gain": ["test_AdmittanceController"],
    "step_missing_dt": ["test_admittance_step", "test_AdmittanceController"],
    "other_mistakes": ["test_exercise_1", "test_exercise_2", "test_admittance_tf", "test_steady_force"],
    "design_corners_swapped": ["test_admittance_tf"],
    "force_without_inner_loop": ["test_steady_force"],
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
    ("other_mistakes", "test_steady_force"): "the target's spring alone",
    ("design_corners_swapped", "test_admittance_tf"): "corners come out swapped",
    ("force_without_inner_loop", "test_steady_force"): "the inner loop's own give",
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
            ("admittance_tf", DESIGN, "    B_d = 1.0 / (compliance * w_spring_damper)\n"),
            ("steady_force", SERIES, "    compliance = (K_p * k_wall + K_d * k_wall + K_d * K_p) / (K_d * K_p * k_wall)\n"),
            ("steady_force", "    return gap / compliance", "    return np.array([gap / compliance])"),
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


def test_the_graded_cells_and_the_points_the_text_states():
    """The six graded cells of the issue, in order (two questions, the step, the controller, Y(s), the
    prediction); the points the text states (the title's and the introduction's total, each exercise's,
    each hidden test's comment) are those of the metadata, whatever the instructor set them to."""
    assert list(POINTS) == GRADED
    statements = point_statements(read(solution_path(ASSIGNMENT)))
    assert [s for s in statements if s.stated != s.expected] == []
    assert sum(s.what == "the assignment" for s in statements) == 2 and TOTAL == sum(POINTS.values())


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
    rng = np.random.default_rng(0)
    for case in keys.design_cases(rng):
        assert namespace["target_for"](*case) == pytest.approx(keys.target_for(*case), rel=1e-12)
    for case in keys.force_cases(rng) + adm.FIXED_FORCE_CASES:
        assert namespace["steady_force"](*case) == pytest.approx(keys.steady_force(*case), rel=1e-12)


def test_student_notebook_keeps_the_statements_and_stubs():
    release = read(release_path(ASSIGNMENT))
    stubs = {nbgrader_meta(c)["grade_id"]: c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    assert set(stubs) == {"answer_exercise_1", "answer_exercise_2", "admittance_step", "AdmittanceController",
                          "admittance_tf", "steady_force"}
    assert "def reset(self):" in stubs["AdmittanceController"]          # given: only __call__ is to write
    assert stubs["admittance_tf"].count("raise NotImplementedError()") == 2


def test_previous_and_next_links():
    title = read(solution_path(ASSIGNMENT)).cells[0].source
    assert "../03_impedance_control/03_impedance_control.ipynb" in title
    assert "../05_direct_force_control/05_direct_force_control.ipynb" in title


#: what the student notebook must not state: each graded answer's key, its formula or its self-check number
#: (the table tests/test_stated_answers.py holds for 04)
STATED = [
    ("test_exercise_1", r'return\s*"b"'),
    ("test_exercise_2", r'return\s*"d"'),
    ("test_admittance_tf", r"K_d\s*=\s*1(\.0)?\s*/\s*compliance"),
    ("test_admittance_tf", r"B_d\s*=\s*K_d\s*/\s*w_spring_damper"),
    ("test_admittance_tf", r"M_d\s*=\s*B_d\s*/\s*w_damper_mass"),
    ("test_admittance_tf", r"M_d\s*=\s*2(\.0)?\s*kg|B_d\s*=\s*100(\.0)?\s*N·s/m|K_d\s*=\s*500(\.0)?\s*N/m"),
    ("test_steady_force", r"1(\.0)?\s*/\s*K_d\s*\+\s*1(\.0)?\s*/\s*K_p\s*\+\s*1(\.0)?\s*/\s*k_w"),
    ("test_steady_force", r"\\frac\{1\}\{K_d\}\s*\+\s*\\frac\{1\}\{K_p\}"),
    ("test_steady_force", r"5\.71\d*\s*N"),
]


def test_the_student_notebook_states_no_answer():
    """No key, key formula or self-check answer of STATED in the student notebook (text and code)."""
    import re

    release = read(release_path(ASSIGNMENT))
    text = "\n".join(c.source for c in release.cells)
    for exercise, pattern in STATED:
        assert not re.search(pattern, text), (exercise, pattern, re.search(pattern, text).group(0))
    solution = "\n".join(c.source for c in read(solution_path(ASSIGNMENT)).cells)
    for exercise, pattern in STATED[2:5] + STATED[6:7]:           # the key formulas are in the instructor's answers
        assert re.search(pattern, solution), (exercise, pattern)
    from course_lib.keys import admittance as keys
    assert f"{keys.steady_force(*__import__('course_lib').admittance.FIXED_FORCE_CASES[0]):.2f}" == "5.71"
    assert keys.target_for(0.002, 5.0, 50.0) == pytest.approx((2.0, 100.0, 500.0))
