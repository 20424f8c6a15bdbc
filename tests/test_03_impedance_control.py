"""Assignment 03 through the real nbgrader round trip: its table, and the tests only it needs.

tests/test_round_trips.py judges the table (points per cell, what each submission loses,
what the student reads, no hidden code in the feedback, who is flagged for review). Each
wrong submission is the instructor's notebook with small edits of its solution cells, the
way a student gets it wrong; the alternative ones answer right in another form the text
allows and keep full marks.
"""

from __future__ import annotations

import math
import re

import pytest

from conftest import nbgrader_meta, read, release_path, solution_answers, solution_path, with_answers, with_mistakes
from notebook_points import points_of

ASSIGNMENT = "03_impedance_control"
POINTS = points_of(ASSIGNMENT)     # {grade_id: points}: the notebook's metadata (an instructor may change them)
GRADED = ['test_exercise_1', 'test_cosine_impedance', 'test_cosine_phase', 'test_task_space_inertia_square', 'test_task_space_inertia_redundant', 'test_impedance_stiffness', 'test_impedance_dynamics', 'test_impedance_tf', 'test_damping_for_band']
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
    # the mass term with the wrong sign when collecting the cos(omega t) terms (part (c) is still right)
    "k_d_minus": [("cosine_impedance", "return A + omega ** 2 * m_d, 0.0, 0.0",
                   "return A - omega ** 2 * m_d, 0.0, 0.0")],
    # issue 13: a member of the family with a negative damper (it satisfies the equation: phi = +pi/6)
    "negative_damper": [("cosine_impedance", "return A + omega ** 2 * m_d, 0.0, 0.0",
                         "return m_d * omega ** 2 + A * np.cos(np.pi / 6), -A * np.sin(np.pi / 6) / omega, np.pi / 6")],
    # ... and the lesson's "the sine term has to vanish" applied to a given phase: no damping at all
    "sine_term_vanishes": [("cosine_impedance", "return m_d * omega ** 2 + A * np.cos(phi), -A * np.sin(phi) / omega",
                            "return m_d * omega ** 2 + A, 0.0")],
    # four smaller mistakes in one submission, one per remaining graded cell:
    "other_mistakes": [
        ("answer_exercise_1", 'return "c"', 'return "b"'),                          # damping for a tap
        ("task_space_inertia", "return np.linalg.inv(J @ np.linalg.solve(M, J.T))",  # right for square J only
         "return np.linalg.inv(J).T @ M @ np.linalg.inv(J)"),
        ("impedance_tf", "control.tf([m_d, b_d, k_d], [1.0])", "control.tf([k_d, b_d, m_d], [1.0])"),
        ("impedance_tf", "return np.sqrt(10.0 ** decades * m_d * k_d)",               # b_d, not b_d^2, x 10^n
         "return 10.0 ** decades * np.sqrt(m_d * k_d)"),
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
    # issue 25.5: the right spring, eight times the damping asked for: still creeping at 1.5 s, it lost the
    # stiffness cell in some draws when the deflection was a mean over a fixed window; measured at rest it keeps it
    "over_damped": [("impedance_controller", SPRING_AND_DAMPER, "-8.0 * B_d @ state.dx - K_d @ (state.x - x_r)")],
    # class 5: only the diagonal of the (never diagonal) random stiffness
    "diagonal_stiffness": [("impedance_controller", SPRING_AND_DAMPER,
                            "-B_d @ state.dx - np.diag(np.diag(K_d)) @ (state.x - x_r)")],
    # class 7 (and 4): course_lib's own laws as the answers, found by identity
    "course_reference": [
        ("task_space_inertia", INERTIA, "    from course_lib.keys.laws import task_space_inertia as law\n"
                                        "    return law(J, M)"),
        ("impedance_controller", SPRING_AND_DAMPER, "cl.keys.laws.impedance_force(state.x, state.dx, x_r, B_d, K_d)")],
}

# right in another form the text allows: full marks
ALTERNATIVES = {
    "alternative_forms": {
        "answer_exercise_1": 'def answer_exercise_1():\n    return "C"\n',
        "cosine_impedance": "def cosine_impedance(A, omega, m_d):\n    return [A + m_d * omega**2, 0, 0]\n\n\n"
                            "def cosine_impedance_for_phase(A, omega, m_d, phi):\n"
                            "    import math\n"
                            "    return [m_d * omega**2 + A * math.cos(phi), A * math.sin(-phi) / omega]\n",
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


def damping_for_band(m_d, k_d, decades):
    ratio = 10 ** decades                # (b_d / m_d) / (k_d / b_d) = b_d**2 / (m_d k_d)
    return (ratio * m_d * k_d) ** 0.5
''',
    },
    "alternative_forms_2": {
        "answer_exercise_1": 'def answer_exercise_1():\n    return " (c) "\n',
        # a damped member of the family (the motion lags the force by 30 degrees), with a helper of its own
        "cosine_impedance": '''def cosine_impedance_for_phase(A, omega, m_d, phi):
    z = A * np.exp(-1j * phi)          # Z(j omega) = k_d - m_d omega^2 + j b_d omega must equal A e^(-j phi)
    return z.real + m_d * omega**2, z.imag / omega


def cosine_impedance(A, omega, m_d):
    phi = -np.pi / 6
    return (*cosine_impedance_for_phase(A, omega, m_d, phi), phi)
''',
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
    "k_d_minus": ["test_cosine_impedance"],                  # 1 point: part (c) is still right
    "negative_damper": ["test_cosine_impedance"],
    "sine_term_vanishes": ["test_cosine_phase"],
    "other_mistakes": ["test_exercise_1", "test_task_space_inertia_redundant",
                       "test_impedance_tf", "test_damping_for_band"],
    "no_gravity": CONTROLLER_CELLS,
    "true_plant_model": CONTROLLER_CELLS,
    "constant_damping": ["test_impedance_dynamics"],
    "over_damped": ["test_impedance_dynamics"],             # the stiffness cell keeps its 2 points, every draw
    "diagonal_stiffness": CONTROLLER_CELLS,
    "course_reference": INERTIA_CELLS + CONTROLLER_CELLS,
    "alternative_forms": [],
    "alternative_forms_2": [],
}
# the answer that imports the grading machine's keys (course_lib.laws has no exercise's law) is also listed
# for review
FLAGGED: set[str] = {"course_reference"}

# what the student reads in the feedback of a lost cell (the visible self-check fails first
# where it can): the message must name the mistake
MESSAGES = {
    ("lambda_J_M_JT", "test_task_space_inertia_square"): "task_space_inertia(J, M) of the arm at its home pose",
    ("lambda_J_M_JT", "test_task_space_inertia_redundant"): "task_space_inertia(J, M) for a",
    ("stiffness_sign_flipped", "test_impedance_stiffness"): "the spring must pull the tip back towards x_r",
    ("stiffness_sign_flipped", "test_impedance_dynamics"): "the spring must pull the tip back towards x_r",
    ("k_d_minus", "test_cosine_impedance"): "the mass term has the wrong sign",
    ("negative_damper", "test_cosine_impedance"): "is a negative damper. It does satisfy F_e = A cos(ωt)",
    ("sine_term_vanishes", "test_cosine_phase"): "φ ≠ 0 needs damping",
    ("other_mistakes", "test_exercise_1"): "'b' is not the right statement",
    ("other_mistakes", "test_task_space_inertia_redundant"): "task_space_inertia raised LinAlgError",
    ("other_mistakes", "test_impedance_tf"): "Z(j w) = k_d - m_d w^2 + j b_d w",
    ("other_mistakes", "test_damping_for_band"): "a damper band 2 decades wide, not 1",
    ("no_gravity", "test_impedance_stiffness"): "it left out the gravity torques",
    ("no_gravity", "test_impedance_dynamics"): "it left out the gravity torques",
    ("true_plant_model", "test_impedance_stiffness"): "not with the internal model",
    ("true_plant_model", "test_impedance_dynamics"): "not with the internal model",
    ("constant_damping", "test_impedance_dynamics"): "it ignores the B_d it is given",
    ("over_damped", "test_impedance_dynamics"): "torques (N·m)",
    ("diagonal_stiffness", "test_impedance_stiffness"): "it uses only the diagonal of K_d",
    ("course_reference", "test_task_space_inertia_square"): "runs course_lib.keys.laws.task_space_inertia, the course's",
    ("course_reference", "test_impedance_stiffness"): "runs course_lib.keys.laws.impedance_force, the course's",
    ("untouched", "test_impedance_stiffness"): "impedance_controller() still raises NotImplementedError",
    ("untouched", "test_impedance_tf"): "impedance_tf() still raises NotImplementedError",
}
COMBINED = "other_mistakes"   # several typical mistakes in different cells: the wrong submission nbgrader grades


def submissions(release, solution):
    """The wrong submissions (the instructor's answers with the edits of MISTAKES) and the alternative ones."""
    out = with_mistakes(release, solution, MISTAKES)
    for student, answers in ALTERNATIVES.items():
        out[student] = with_answers(release, {**solution_answers(solution), **answers})
    return out


@pytest.mark.integration
def test_the_over_damped_submission_scores_the_same_for_every_student(monkeypatch):
    """Issue 25.5: graded in-process (tests/in_process.py) under twelve students' grading seeds, the
    right spring with eight times the damping keeps test_impedance_stiffness (2 points) and loses
    test_impedance_dynamics in every draw; a wrong spring (the stiffness's sign flipped) loses both."""
    import course_lib.checks
    from in_process import grade_in_process

    nb = {name: nb for name, nb in submissions(read(release_path(ASSIGNMENT)), read(solution_path(ASSIGNMENT))).items()
          if name in ("over_damped", "stiffness_sign_flipped")}
    for k in range(12):
        monkeypatch.setattr(course_lib.checks, "_GRADING_SEED", f"course-secret/student-{k}/{ASSIGNMENT}")
        scores = grade_in_process(ASSIGNMENT, nb["over_damped"]).scores
        assert (scores["test_impedance_stiffness"], scores["test_impedance_dynamics"]) == (2.0, 0.0), (k, scores)
        if k < 2:
            wrong = grade_in_process(ASSIGNMENT, nb["stiffness_sign_flipped"]).scores
            assert (wrong["test_impedance_stiffness"], wrong["test_impedance_dynamics"]) == (0.0, 0.0), (k, wrong)


# --- the notebook itself -------------------------------------------------------------------
def test_points_are_those_of_the_course():
    """The graded cells in order; their points are the metadata's (COURSE.md: 1 + 2 + 2 + 4 + 2), and
    tests/test_points.py checks the text states them."""
    assert list(POINTS) == GRADED and all(points > 0 for points in POINTS.values())


def test_answer_keys_are_those_of_the_lesson():
    """The instructor's answers give the lesson's numbers and the keys': the undamped member k_d = 2 + 100 m_d,
    b_d = 0, phi = 0; the member at phi = -pi/6, (1 + sqrt 3, 0.1) for m_d = 0.01; increase M_d; a band n decades wide
    has the crossovers k_d/b_d and b_d/m_d 10^n apart."""
    import math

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
    for function in (namespace["cosine_impedance_for_phase"], keys.cosine_impedance_for_phase):
        assert function(2.0, 10.0, 0.01, -math.pi / 6) == pytest.approx((1 + math.sqrt(3), 0.1))
        assert function(2.0, 10.0, 0.01, 0.0) == pytest.approx((3.0, 0.0))
        for phi, answer in imp.SELF_CHECK_PHASE_ANSWERS.items():
            assert function(2.0, 10.0, 0.01, phi) == pytest.approx(answer)
    for function in (namespace["damping_for_band"], keys.damping_for_band):
        for m_d, k_d, decades in [(1.0, 400.0, 1.0), (2.0, 800.0, 2.0), (0.3, 50.0, 0.5)]:
            b_d = function(m_d, k_d, decades)
            assert (b_d / m_d) / (k_d / b_d) == pytest.approx(10.0 ** decades)
        for case, b_d in imp.SELF_CHECK_BANDS.items():
            assert function(*case) == pytest.approx(b_d)


def test_student_notebook_keeps_the_statements_and_stubs():
    release = read(release_path(ASSIGNMENT))
    stubs = {nbgrader_meta(c)["grade_id"]: c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    assert set(stubs) == {"answer_exercise_1", "cosine_impedance", "task_space_inertia",
                          "impedance_controller", "impedance_tf"}
    assert "def impedance_controller(K_d, B_d, x_r):" in stubs["impedance_controller"]
    assert stubs["impedance_tf"].count("raise NotImplementedError()") == 2   # two functions to write
    assert stubs["cosine_impedance"].count("raise NotImplementedError()") == 2
    assert "def cosine_impedance_for_phase(A, omega, m_d, phi):" in stubs["cosine_impedance"]


def test_every_graded_cell_is_one_check_of_the_module():
    """Issue 11: the notebook imports `imp` once; each graded cell calls imp.check_<exercise>(answer)
    visibly and, in a hidden region of two code lines, the hidden test of the grading package,
    hidden.check_<exercise>(answer) (course_lib.keys.impedance), with the same answer."""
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
        assert len(lines) == 2, (nbgrader_meta(cell)["grade_id"], lines)
        assert lines[0] == "from course_lib.keys import impedance as hidden"
        call = re.fullmatch(r"hidden\.(check_\w+\(\w+\))", lines[1])
        assert call, lines
        assert re.search(rf"^imp\.{re.escape(call.group(1))}$", visible, re.M), visible


# --- issue 13: what the prose states --------------------------------------------------------------
def _cells():
    return {c.get("id"): c for c in read(solution_path(ASSIGNMENT)).cells}


def _prose():
    return "\n".join(c.source for c in read(solution_path(ASSIGNMENT)).cells if c.cell_type == "markdown")


def test_form_2_states_its_net_force_gain_everywhere():
    """The measured force reaches the motors with (I - Λ̃ M_d⁻¹), never "with the gain Λ̃ M_d⁻¹"."""
    from course_lib import impedance as imp

    prose = _prose()
    assert "(I - \\tilde\\Lambda M_d^{-1})" in _cells()["task-space"].source
    assert "(I - \\tilde\\Lambda M_d^{-1})" in _cells()["warning-conclusion"].source
    assert not re.search(r"with the gain \$\\tilde\\Lambda M_d\^\{-1\}", prose)
    assert "I - Λ M_d⁻¹" in imp.force_feedback_impedance.__doc__
    assert imp.delay_demo_numbers()["net_force_gain"] == -1.0 and "net gain is $-I$" in prose


def test_the_delay_demo_s_numbers_are_those_of_the_scene():
    """The ball touches at the start and is asked 4 cm in: 104 N; the damping balance 60 - 100 = -40 N·s/m,
    400 - 100 = +300, 60 - 25 = +35; the pad's 75 N (recomputed by imp.delay_demo_numbers)."""
    from course_lib import impedance as imp

    n = imp.delay_demo_numbers()
    intro, conclusion = _cells()["warning"].source, _cells()["warning-conclusion"].source
    assert "2 cm radius" in intro and "*touches*" in intro and "**4 cm into**" in intro
    assert f"{100 * n['depth']:.0f} cm" == "4 cm" and n["start_gap"] == 0.0
    assert f"\\approx {n['perfect sensor']['steady_force']:.0f}$ N" in intro
    assert f"steady force of {n['perfect sensor']['steady_force']:.0f} N" in conclusion
    late, damped, pad = n["late sensor"], n["more damping"], n["soft pad"]
    assert (f"\\times 0.005 = {late['delay_damping']:.0f}$ N·s/m" in conclusion
            and f"$\\tilde\\Lambda M_d^{{-1}} B_d = {late['injected_damping']:.0f}$ N·s/m" in conclusion)
    assert f"{late['injected_damping']:.0f} - {late['delay_damping']:.0f} = {late['net_damping']:.0f}" in conclusion
    assert f"{damped['injected_damping']:.0f} N·s/m,\nnet $+{damped['net_damping']:.0f}$" in conclusion
    assert f"shrinks $k_w T$ to {pad['delay_damping']:.0f} N·s/m, net ${pad['injected_damping']:.0f} - " \
           f"{pad['delay_damping']:.0f} = +{pad['net_damping']:.0f}$" in conclusion
    assert f"drops to {pad['steady_force']:.0f} N" in conclusion
    runs = _cells()["warning-runs"].source   # the notebook's runs are the scene the numbers describe
    for literal in (f"inverse_kinematics([{imp.DEMO_START[0]}, 0.0])", f"x_r=[{imp.DEMO_X_R[0]}, 0.0]",
                    f"K_d={imp.DEMO_K_D}", f"M_d = {imp.DEMO_INERTIA_FRACTION} *", f"delay={imp.DEMO_DELAY}",
                    f"wall_stiffness={imp.DEMO_PAD_STIFFNESS}"):
        assert literal in runs, literal


def test_the_stability_argument_is_stated_and_tied_to_the_delay():
    prose = _prose()
    passivity = _cells()["passivity"].source
    assert "passive robot on a passive environment is stable" in passivity
    assert "negative damper" in passivity and "late sensor" in passivity
    assert "no longer passive" in _cells()["warning-conclusion"].source
    assert "section 6" in _cells()["ex2"].source and "negative damper" in _cells()["ex2-energy-comment"].source
    assert "passive robot" in _cells()["summary"].source
    lesson = open("/work/shared/seed/force-control-lesson.txt", encoding="utf-8").read()
    assert "If both the robot and the environment behave like passive" in lesson
    assert "If both the robot and the environment behave like passive" not in prose


def test_the_cosine_exercise_states_a_family_and_not_the_lesson_s_sentence():
    ex2, why = _cells()["ex2"].source, _cells()["ex2-why"].source
    assert "Substitute $x(t)$ into the impedance equation and express" not in ex2       # the lesson's (a)
    assert "Insert $x(t)$ into the impedance equation and write" not in ex2             # and its near copy
    assert "b_d \\ge 0" in ex2 and "k_d \\ge 0" in ex2 and "any passive" in ex2
    assert "0 \\le \\varphi < \\pi" not in ex2
    assert "one-parameter family" in why and "Where the lesson's shortcut slips" in why
    assert "k_d = m_d\\,\\omega^2 + A\\cos\\varphi" in why and "b_d = -\\frac{A}{\\omega}\\sin\\varphi" in why
    assert "$\\varphi = \\pi/6$, $k_d = 2.732$, $b_d = -0.1$" in why


def test_references_links_and_template_sections():
    cells = _cells()
    assert "section 11.7 (impedance control" in cells["going-deeper"].source and "11.6" not in _prose()
    link = "../04_admittance_control/04_admittance_control.ipynb"
    assert link in cells["title"].source and link in cells["summary"].source
    assert "../02_jacobian_transpose/02_jacobian_transpose.ipynb" in cells["title"].source
    for cell_id, heading in (("goals", "## Goals"), ("exercises", "## 7. Exercises"),
                             ("going-deeper", "## Going deeper"), ("summary", "## Summary")):
        assert cells[cell_id].source.startswith(heading), cell_id


def test_no_figure_is_larger_than_1000_by_650_pixels():
    """At 100 dpi: figsize at most 10 x 6.5 inches (the widget's too)."""
    import inspect

    from course_lib import impedance as imp

    sources = [c.source for c in read(solution_path(ASSIGNMENT)).cells if c.cell_type == "code"]
    sources.append(inspect.getsource(imp.impedance_explorer))
    sizes = [tuple(map(float, size)) for s in sources for size in re.findall(r"figsize=\(([\d.]+), ([\d.]+)\)", s)]
    assert len(sizes) >= 5
    assert all(w <= 10.0 and h <= 6.5 for w, h in sizes), sizes


def test_the_ex4_demo_legend_has_no_twins():
    """Each promised-model line has its own grey, so the legend's two dashed entries differ."""
    source = _cells()["ex4-demo"].source
    assert '"k--"' not in source and 'color="0.15" if axis == 0 else "0.55"' in source


def test_the_ex5_demo_title_is_not_cut():
    """python-control's own plot title pushed ours out of the figure: switched off, ours sits on the axes."""
    source = _cells()["ex5-demo"].source
    assert "title=False" in source and "magnitude_axis.set_title(" in source and "\\n" not in source.split("set_title(")[1]


# --- issue 26.8: students do not have the lesson ------------------------------------------------------
def test_the_student_notebook_never_leans_on_the_lesson():
    """Students have the course, not the lesson it grows from: no cell of the student notebook mentions
    "the lesson" (its numbers, its law, its notation) but says what it means itself."""
    from conftest import lesson_mentions

    assert not lesson_mentions(ASSIGNMENT)


def test_exercise_2_states_the_numbers_its_self_checks_use():
    from course_lib import impedance as imp

    ex2 = _cells()["ex2"].source
    assert "The self-checks use $A = 2$ N and $\\omega = 10$ rad/s." in ex2
    assert {(A, omega) for A, omega, _ in imp.SELF_CHECK_COSINE} == {(2.0, 10.0)}
    assert {(A, omega, m_d) for A, omega, m_d, _ in imp.SELF_CHECK_PHASES} == {(2.0, 10.0, 0.01)}
    assert "With $A = 2$ N, $\\omega = 10$ rad/s, $m_d = 0.01$ kg and $\\varphi = -\\pi/6$ it is about" in ex2
    assert imp.SELF_CHECK_PHASE_ANSWERS[-math.pi / 6] == pytest.approx((2.732, 0.1), abs=5e-4)
