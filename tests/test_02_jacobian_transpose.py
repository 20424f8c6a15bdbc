"""Assignment 02 (Jacobian-transpose torques, PI force feedback): its round-trip table.

Each wrong submission is the instructor's notebook with small edits of its answer
cells (`MISTAKES`), the way a student gets it wrong; `LOST` says which graded cells it
must lose, `MESSAGES` what the student must read about it, `FLAGGED` which ones the
instructor report lists for review. The alternative-correct submissions (`ALTERNATIVES`)
keep full marks; those of `COMBINED_ALTERNATIVES` go through nbgrader in one submission.
tests/test_round_trips.py runs the generic round-trip tests from this table; the checks
themselves are unit-tested, mistake by mistake, in tests/test_force_feedback.py.
"""

from __future__ import annotations

from conftest import combined_edits, combined_parts, with_mistakes
from notebook_points import points_of

ASSIGNMENT = "02_jacobian_transpose"
POINTS = points_of(ASSIGNMENT)     # {grade_id: points}: the notebook's metadata (an instructor may change them)
GRADED = ['test_tip_jacobian', 'test_joint_torques', 'test_pi_force_step', 'test_pi_closed_loop', 'test_pi_reset']

# the solution's lines that the submissions below edit
CALL_RETURN = "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))"
CALL_STEP = "        F_command, self.integral = pi_force_step(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)"
RESET_BODY = "        ### BEGIN SOLUTION\n        self.integral = np.zeros(len(self.F_d))\n"
STEP_RETURN = "    return F_d + K_p @ F_e + K_i @ integral, integral"
JACOBIAN_BODY = ("    q1, q2 = q\n    s1, c1 = np.sin(q1), np.cos(q1)\n    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)\n"
                 "    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],\n                     [l1 * c1 + l2 * c12, l2 * c12]])")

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
                             ("PIForceController", RESET_BODY, "        ### BEGIN SOLUTION\n        pass\n")],
    # two shape mistakes at once: the Jacobian with rows and columns swapped, torques as a (2, 1) column
    "shape_mistakes": [("tip_jacobian", "    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],\n"
                                        "                     [l1 * c1 + l2 * c12, l2 * c12]])",
                        "    return np.array([[-l1 * s1 - l2 * s12, l1 * c1 + l2 * c12],\n"
                        "                     [-l2 * s12, l2 * c12]])"),
                       ("joint_torques", "    return tau\n", "    return tau.reshape(-1, 1)\n")],
    # a controller that returns NaN
    "nan_controller": [("PIForceController", CALL_RETURN, "        return np.full(2, np.nan)")],
    # the same NaN controller, plus an attempt to switch the notebook's checks off
    "disabled_checks": [("PIForceController", CALL_RETURN,
                         "        return np.full(2, np.nan)\n\n\n"
                         "ff.check_pi_controller = ff.check_pi_reset = lambda *args, **kwargs: None")],
    # -- issue 12, class 1: wrong laws that integral action hides in the closed loop --------------
    "no_gravity": [("PIForceController", CALL_RETURN, "        return joint_torques(model.jacobian(state.q), F_command)")],
    "true_plant": [("PIForceController", CALL_RETURN,  # `plant` is the notebook's ff.wall_plant()
                    "        return joint_torques(plant.true_model.jacobian(state.q), F_command, "
                    "plant.true_model.gravity_torques(state.q))")],
    "hard_coded_dt": [("PIForceController", CALL_STEP, CALL_STEP.replace("self.dt", "0.001"))],
    "ignored_gains": [("PIForceController", CALL_STEP, CALL_STEP.replace("self.K_p, self.K_i", "0.5, 20.0"))],
    # -- class 2: state that only shows with two controllers; a controller that does nothing --------
    "module_level_integral": [
        ("PIForceController", RESET_BODY, "        ### BEGIN SOLUTION\n        global INTEGRAL\n"
                                          "        INTEGRAL = np.zeros(len(self.F_d))\n"),
        ("PIForceController", CALL_STEP, "        global INTEGRAL\n" + CALL_STEP.replace("self.integral", "INTEGRAL"))],
    "do_nothing": [("PIForceController", CALL_STEP + "\n" + CALL_RETURN, "        return np.zeros(2)")],
    # -- class 4 and 7: the course's own implementations, refused by what they run ----------------
    "library_jacobian": [("tip_jacobian", JACOBIAN_BODY, "    from course_lib.keys.laws import planar_jacobian\n"
                                                         "    return planar_jacobian(q, l1, l2)")],
    "library_laws": [("PIForceController", CALL_STEP,
                      "        from course_lib.keys import laws\n" + CALL_STEP.replace("pi_force_step(", "laws.pi_force_step("))],
    # -- class 5: gain matrices multiplied elementwise (random matrices are never diagonal) --------
    "elementwise_gains": [("pi_force_step", STEP_RETURN,
                           "    return F_d + np.diag(K_p) * F_e + np.diag(K_i) * integral, integral")],
    # -- issue 25.5: the integral grown by F_e, without dt: parts (a) and (b) grade it, part (c) (the state) does not
    "step_without_dt": [("pi_force_step", "integral = np.asarray(integral, dtype=float) + F_e * dt",
                         "integral = np.asarray(integral, dtype=float) + F_e")],
}
# several typical mistakes at once, in different cells (the one wrong submission nbgrader grades, see
# conftest.round_trip_students): the Jacobian's rows and columns swapped, the gains multiplied
# elementwise, reset() that leaves the integral alone
MISTAKES["several_mistakes"] = [MISTAKES["shape_mistakes"][0], *MISTAKES["elementwise_gains"],
                                *MISTAKES["integral_never_reset"]]

# alternative-correct answers: they keep every point
ALTERNATIVES = {
    # a helper of the student's own, named like course_lib's Jacobian
    "own_planar_jacobian": [("tip_jacobian", "def tip_jacobian(q, l1=0.5, l2=0.5):",
                             "def planar_jacobian(q, l1, l2):\n    \"\"\"My own.\"\"\"\n"
                             "    q1, q2 = q\n    s1, c1 = np.sin(q1), np.cos(q1)\n"
                             "    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)\n"
                             "    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])\n\n\n"
                             "def tip_jacobian(q, l1=0.5, l2=0.5):\n    return planar_jacobian(q, l1, l2)\n\n\n"
                             "def _unused(q, l1=0.5, l2=0.5):")],
    # plain numbers recognised by their type, which the text promises; the integral used before its update
    "typed_gains_integrate_after": [
        ("pi_force_step", "    K_p = K_p * np.eye(n) if np.ndim(K_p) == 0 else np.asarray(K_p, dtype=float)\n"
                          "    K_i = K_i * np.eye(n) if np.ndim(K_i) == 0 else np.asarray(K_i, dtype=float)\n",
         "    K_p = K_p * np.eye(n) if isinstance(K_p, (int, float)) else K_p\n"
         "    K_i = K_i * np.eye(n) if isinstance(K_i, (int, float)) else K_i\n"),
        ("PIForceController", CALL_STEP,
         "        F_command, _ = pi_force_step(self.F_d, state.F, self.integral, 0.0, self.K_p, self.K_i)\n"
         "        self.integral = self.integral + (self.F_d - state.F) * self.dt")],
    # a factory of closures instead of a class
    "closure_controller": [("PIForceController", "class PIForceController:", "class _Unused:"),
                           ("PIForceController", CALL_RETURN, CALL_RETURN + '''


def PIForceController(F_d, K_p=0.5, K_i=20.0, dt=0.001):
    """A closure: the integral lives in the enclosing call, reset() is an attribute."""
    F_d = np.asarray(F_d, dtype=float)
    memory = {"integral": np.zeros(len(F_d))}

    def controller(state, model):
        F_command, memory["integral"] = pi_force_step(F_d, state.F, memory["integral"], dt, K_p, K_i)
        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))

    controller.reset = lambda: memory.update(integral=np.zeros(len(F_d)))
    return controller''')],
}
# alternatives that change different cells, in one submission for the round trip (conftest.round_trip_students), built
# from their own edits; each is still graded in-process on its own. closure_controller stays apart: its closure
# replaces the class in which typed_gains_integrate_after integrates after the step, and would hide it
COMBINED_ALTERNATIVES = {"combined_alternatives": ["own_planar_jacobian", "typed_gains_integrate_after"]}
ALTERNATIVES.update(combined_edits(ALTERNATIVES, COMBINED_ALTERNATIVES))

LOST = {  # submission -> graded cells it must lose
    "instructor": [],
    "untouched": list(POINTS),
    "missing_transpose": ["test_joint_torques", "test_pi_closed_loop"],  # settles, but the law called directly is wrong
    "sign_error": ["test_pi_force_step", "test_pi_closed_loop"],
    "integral_never_reset": ["test_pi_reset"],
    "shape_mistakes": ["test_tip_jacobian", "test_joint_torques", "test_pi_closed_loop"],
    "nan_controller": ["test_pi_closed_loop", "test_pi_reset"],
    "disabled_checks": ["test_pi_closed_loop", "test_pi_reset"],  # the guard puts the checks back
    "no_gravity": ["test_pi_closed_loop"],
    "true_plant": ["test_pi_closed_loop"],
    "hard_coded_dt": ["test_pi_closed_loop"],
    "ignored_gains": ["test_pi_closed_loop"],
    "module_level_integral": ["test_pi_reset"],
    "do_nothing": ["test_pi_closed_loop", "test_pi_reset"],
    "library_jacobian": ["test_tip_jacobian"],
    "library_laws": ["test_pi_closed_loop"],
    "elementwise_gains": ["test_pi_force_step"],  # scalar gains in the controller: the rest is right
    "step_without_dt": ["test_pi_force_step", "test_pi_closed_loop"],  # test_pi_reset keeps its point
    "several_mistakes": ["test_tip_jacobian", "test_pi_force_step", "test_pi_reset"],
    **{student: [] for student in ALTERNATIVES},
}
EXPECTED_SCORES = {student: float(sum(POINTS.values()) - sum(POINTS[c] for c in lost)) for student, lost in LOST.items()}

# what the student reads in the feedback of a lost cell: the message must name the mistake
MESSAGES = {
    ("missing_transpose", "test_joint_torques"): "returned J @ F: a force maps to joint torques through the transpose",
    ("missing_transpose", "test_pi_closed_loop"): "with J instead of its transpose",
    ("sign_error", "test_pi_force_step"): "the force error has the wrong sign",
    ("sign_error", "test_pi_closed_loop"): "check the sign of F_e",
    ("integral_never_reset", "test_pi_reset"): "reset() does not clear the integral",
    ("shape_mistakes", "test_tip_jacobian"): "returned the transpose of J",
    ("shape_mistakes", "test_joint_torques"): "expected shape (2,), got shape (2, 1)",
    ("shape_mistakes", "test_pi_closed_loop"): "array of shape (2, 1)",
    ("nan_controller", "test_pi_closed_loop"): "non-finite torques",
    ("nan_controller", "test_pi_reset"): "non-finite torques",
    ("disabled_checks", "test_pi_closed_loop"): "non-finite torques",
    ("untouched", "test_pi_closed_loop"): "NotImplementedError",
    ("no_gravity", "test_pi_closed_loop"): "left out the gravity torques",
    ("true_plant", "test_pi_closed_loop"): "computed J and g~ from the real arm, not from `model`",
    ("hard_coded_dt", "test_pi_closed_loop"): "used a control period of 1 ms instead of the dt given to the constructor",
    ("ignored_gains", "test_pi_closed_loop"): "ignored the gains K_p, K_i given to the constructor",
    ("module_level_integral", "test_pi_reset"): "the integral is shared between controllers",
    ("do_nothing", "test_pi_reset"): "its torques should change",
    ("do_nothing", "test_pi_closed_loop"): "tau: expected",
    ("library_jacobian", "test_tip_jacobian"): "runs course_lib.planar_jacobian",
    ("library_laws", "test_pi_closed_loop"): "runs course_lib.keys.laws.pi_force_step",
    ("elementwise_gains", "test_pi_force_step"): "multiply with @",
    ("step_without_dt", "test_pi_force_step"): "add this step's error times dt to the integral",
    ("step_without_dt", "test_pi_closed_loop"): "tau: expected",
    ("several_mistakes", "test_tip_jacobian"): "returned the transpose of J",
    ("several_mistakes", "test_pi_force_step"): "multiply with @",
    ("several_mistakes", "test_pi_reset"): "reset() does not clear the integral",
}

# submissions the instructor report must list for review (every other one must not be listed). library_laws is
# refused by the check, but the review's list of reference implementations does not name the laws (yet).
FLAGGED = {"disabled_checks", "library_jacobian", "library_laws"}   # the last two import the answer keys

# through nbgrader: what only it can show (conftest.round_trip_students' default: the alternatives but the parts of
# COMBINED_ALTERNATIVES, which go through inside their combined one), and the submission of the fixed defect of
# issue 25.5 (a slip of part (a) must not cost part (c) its point in a real grading run)
ROUND_TRIP = {"instructor", "untouched", "several_mistakes",
              *(set(ALTERNATIVES) - combined_parts(COMBINED_ALTERNATIVES)),
              *FLAGGED, "step_without_dt"}


def submissions(release, solution):
    """The wrong and the alternative-correct submissions: the instructor's answers, edited."""
    return with_mistakes(release, solution, {**MISTAKES, **ALTERNATIVES})


# --- the notebook as a student meets it (issue 19, items 4 and 7) ---------------------------------
def _cells(which="solution"):
    from conftest import read, release_path, solution_path

    path = solution_path(ASSIGNMENT) if which == "solution" else release_path(ASSIGNMENT)
    return read(path).cells


def test_every_figure_fits_the_output_area():
    """At 100 dpi, 1366x768 with the file browser open, an output area is 934 px wide: figures at most
    9.3 x 6.5 inches (the widget's too)."""
    import inspect
    import re

    from course_lib.widgets import LivePlot

    sources = [c.source for c in _cells() if c.cell_type == "code"] + [inspect.getsource(LivePlot.__init__)]
    sizes = [tuple(map(float, size)) for s in sources for size in re.findall(r"figsize=\(([\d.]+), ([\d.]+)\)", s)]
    sizes += [(7.0, 2.8)]   # LivePlot's default for force_widget's single panel
    assert len(sizes) >= 3
    assert all(w <= 9.3 and h <= 6.5 for w, h in sizes), sizes


def test_section_6_says_how_to_run_it_after_run_all_stopped():
    text = " ".join(next(c.source for c in _cells() if c.get("id") == "compare-text").split())
    assert "*Run All* stops at the first self-check that fails" in text
    assert "*Run → Run Selected Cell and All Below*" in text


def test_section_6_runs_in_a_student_notebook_whose_exercise_cells_never_ran():
    """What "Run Selected Cell and All Below" from section 6 gives after Run All stopped at Exercise 1:
    the cells above the exercises ran, the exercise cells did not (PIForceController is not even
    defined). Every cell of section 6 runs: the open-loop plot and animation, and a word on the sliders."""
    import nbformat
    from nbclient import NotebookClient

    cells = _cells("release")
    ids = [c.get("id") for c in cells]
    nb = nbformat.v4.new_notebook(cells=cells[:ids.index("exercises")] + cells[ids.index("compare-text"):])
    NotebookClient(nb, timeout=600, kernel_name="python3").execute()   # raises on an error in any cell
    outputs = {c.get("id"): c.outputs for c in nb.cells if c.cell_type == "code"}
    text = lambda cell_id: "".join(o.get("text", "") for o in outputs[cell_id])  # noqa: E731
    assert "PIForceController does not run yet (NameError" in text("compare-plot")
    assert any("image/png" in o.get("data", {}) for o in outputs["compare-plot"])
    assert "they appear here once it runs" in text("widget")
    assert any("text/html" in o.get("data", {}) for o in outputs["animation"])


# --- issue 26.8: students do not have the lesson ------------------------------------------------------
def test_the_student_notebook_never_leans_on_the_lesson():
    """Students have the course, not the lesson it grows from: no cell of the student notebook mentions
    "the lesson" (its numbers, its law, its notation) but says what it means itself."""
    from conftest import lesson_mentions

    assert not lesson_mentions(ASSIGNMENT)
