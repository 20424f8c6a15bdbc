"""Assignment 06 (hybrid force/motion control) through the real nbgrader round trip, and its notebook's facts.

The table below is read by tests/test_round_trips.py (generic round trip: full marks, zero, each wrong
submission losing exactly its cells, the messages students read; the alternatives of `COMBINED_ALTERNATIVES`
go through nbgrader in one submission). The checks themselves are unit-tested,
mistake by mistake, in tests/test_hybrid.py.
"""

from __future__ import annotations

import re

from conftest import (combined_edits, nbgrader_meta, read, release_path, solution_path,
                      with_answers, with_mistakes, solution_answers)
from course_lib import hybrid as hyb
from course_lib.keys import hybrid as keys

ASSIGNMENT = "06_hybrid_control"
POINTS = {"test_constraints": 3, "test_hybrid_errors": 2, "test_stroke_controller": 4, "test_summary_table": 2}

ERRORS_LINE = "    return s * (R_c.T @ (f - f_d)) + (1 - s) * (R_c.T @ (x - x_d))\n"
S_LINE = "        s = np.array([0.0, 1.0])                      # x: motion control, z: force control\n"

# submission -> edits of the instructor's answer cells: (answer cell, text in it, replacement)
MISTAKES = {
    # the selection inverted inside the errors: force errors on the motion axes and back
    "s_inverted": [("hybrid_errors", ERRORS_LINE, "    return (1 - s) * (R_c.T @ (f - f_d)) + s * (R_c.T @ (x - x_d))\n")],
    # desired minus measured (02's sign) instead of the objective's measured minus desired
    "errors_wrong_sign": [("hybrid_errors", ERRORS_LINE, "    return s * (R_c.T @ (f_d - f)) + (1 - s) * (R_c.T @ (x_d - x))\n")],
    # the errors along the world axes: the contact frame ignored (section 2's flat-table errors)
    "frame_ignored": [("hybrid_errors", ERRORS_LINE, "    return s * (f - f_d) + (1 - s) * (x - x_d)\n")],
    # rotated with R_c instead of its transpose
    "frame_not_transposed": [("hybrid_errors", ERRORS_LINE, "    return s * (R_c @ (f - f_d)) + (1 - s) * (R_c @ (x - x_d))\n")],
    # the selection vector marks the motion axes
    "selection_inverted": [("hybrid_errors", "    return np.array([1 if axis in force_axes else 0 for axis in axes])",
                            "    return np.array([0 if axis in force_axes else 1 for axis in axes])")],
    # force control along the stroke, motion control into the table
    "force_along_stroke": [("StrokeController", S_LINE, "        s = np.array([1.0, 0.0])\n")],
    # open loop along z: the desired force alone, the measured one never used
    "ignores_measured_force": [("StrokeController",
                                "        F_force = self.F_d + self.K_f * F_e + self.K_i * self.integral\n",
                                "        F_force = self.F_d\n")],
    # the integral over MuJoCo's 1 ms instead of the controller's period
    "hard_coded_dt": [("StrokeController", "        self.integral = self.integral + s * F_e * self.dt\n",
                       "        self.integral = self.integral + s * F_e * 0.001\n")],
    # the measured force fed back with the wrong sign: positive feedback
    "force_error_sign": [("StrokeController", "        F_e = self.F_d - state.F\n", "        F_e = state.F - self.F_d\n")],
    # the other form the course taught, full marks (issue 26.7): 01's joint-space PD, 03's form 1 without a sensor
    "summary_other_forms": [("summary_table", '"position": {"work space": "task space"', '"position": {"work space": "joint space"'),
                            ("summary_table", '"impedance": {"work space": "task space", "measured variables": both',
                             '"impedance": {"work space": "task space", "measured variables": "position"')],
    # one label wrong in each labelling: partial credit
    "partly_wrong_labels": [("natural_and_artificial",
                             '"crank rotation": {"vx": N, "vy": A,', '"crank rotation": {"vx": N, "vy": N,'),
                            ("summary_table", '"applied situations": "constrained motion"',
                             '"applied situations": "free motion"')],
    # alternative correct forms, full marks: the errors with np.where; the integral used before it is
    # updated; labels in other case and order
    "alternative_forms": [("hybrid_errors", ERRORS_LINE, "    return np.where(s == 1, (f - f_d) @ R_c, np.linalg.solve(R_c, x - x_d))\n"),
                          ("StrokeController",
                           "        self.integral = self.integral + s * F_e * self.dt\n"
                           "        F_force = self.F_d + self.K_f * F_e + self.K_i * self.integral\n",
                           "        F_force = self.F_d + self.K_f * F_e + self.K_i * self.integral\n"
                           "        self.integral = self.integral + s * F_e * self.dt\n"),
                          ("summary_table", '    both = "position, contact force"', '    both = "Contact force,  position"'),
                          ("natural_and_artificial", '    N, A = "natural", "artificial"', '    N, A = "Natural", " ARTIFICIAL"')],
}
# several typical mistakes at once, in different cells (the one wrong submission nbgrader grades, see
# conftest.round_trip_students): s inverted in the errors, force control along the stroke, a wrong label
MISTAKES["several_mistakes"] = [*MISTAKES["s_inverted"], *MISTAKES["force_along_stroke"],
                                MISTAKES["partly_wrong_labels"][0]]
# alternatives that coexist in one notebook (in the summary table, summary_other_forms relabels two rows,
# alternative_forms rewrites the label `both` that the other rows share), in one submission for the round trip
# (conftest.round_trip_students), built from their own edits; each is still graded in-process on its own.
# closure_controller stays apart: its closure replaces the class in which alternative_forms integrates after the
# step, and would hide it
COMBINED_ALTERNATIVES = {"combined_alternatives": ["alternative_forms", "summary_other_forms"]}
MISTAKES.update(combined_edits(MISTAKES, COMBINED_ALTERNATIVES))

LOST = {  # submission -> points lost per graded cell
    "instructor": {},
    "untouched": dict(POINTS),
    "s_inverted": {"test_hybrid_errors": 2},
    "errors_wrong_sign": {"test_hybrid_errors": 2},
    "frame_ignored": {"test_hybrid_errors": 2},
    "frame_not_transposed": {"test_hybrid_errors": 2},
    "selection_inverted": {"test_hybrid_errors": 2},
    "force_along_stroke": {"test_stroke_controller": 4},
    "ignores_measured_force": {"test_stroke_controller": 4},
    "hard_coded_dt": {"test_stroke_controller": 4},
    "force_error_sign": {"test_stroke_controller": 4},
    "partly_wrong_labels": {"test_constraints": round(3 - 3 * 35 / 36, 3), "test_summary_table": round(2 - 2 * 15 / 16, 3)},
    "several_mistakes": {"test_hybrid_errors": 2, "test_stroke_controller": 4, "test_constraints": round(3 - 3 * 35 / 36, 3)},
    "closure_controller": {},
    "summary_other_forms": {},
    "alternative_forms": {},
    "combined_alternatives": {},
}
EXPECTED_SCORES = {student: round(sum(POINTS.values()) - sum(lost.values()), 3) for student, lost in LOST.items()}

# what the student reads in the autograded cell and the feedback page of a lost cell
MESSAGES = {
    ("s_inverted", "test_hybrid_errors"): "s is inverted",
    ("errors_wrong_sign", "test_hybrid_errors"): "the errors have the wrong sign",
    ("frame_ignored", "test_hybrid_errors"): "the errors are taken along the world axes",
    ("frame_not_transposed", "test_hybrid_errors"): "world to contact frame is R_c^T",
    ("selection_inverted", "test_hybrid_errors"): "s is inverted",
    ("force_along_stroke", "test_stroke_controller"): "force control along the stroke",
    ("ignores_measured_force", "test_stroke_controller"): "ignores the measured force",
    ("hard_coded_dt", "test_stroke_controller"): "instead of this controller's dt",
    ("force_error_sign", "test_stroke_controller"): "the force error has the wrong sign",
    ("partly_wrong_labels", "test_constraints"): "Look again at: 'crank rotation: vy'",
    ("partly_wrong_labels", "test_summary_table"): "15 of 16 cells labelled right",
    ("several_mistakes", "test_hybrid_errors"): "s is inverted",
    ("several_mistakes", "test_stroke_controller"): "force control along the stroke",
    ("several_mistakes", "test_constraints"): "Look again at: 'crank rotation: vy'",
    ("untouched", "test_stroke_controller"): "NotImplementedError",
}

CLOSURE = '''
def StrokeController(reference, F_d, K_p, K_v, K_f, K_i, dt):
    """A closure instead of a class, its own PI step, the position loop from course_lib.laws (the floor's laws are allowed)."""
    from course_lib import laws
    memory = {"integral": np.zeros(2)}

    def controller(state, model):
        x_d, dx_d = reference(state.t)
        F_motion = laws.position_loop_force(x_d, state.x, state.dx, K_p, K_v, dx_d)
        F_e = np.asarray(F_d) - state.F
        memory["integral"] = memory["integral"] + F_e * dt
        F_force = F_d + laws.apply_gain(K_f, F_e) + laws.apply_gain(K_i, memory["integral"])
        F = np.array([F_motion[0], F_force[1]])
        return model.gravity_torques(state.q) + np.linalg.solve(np.linalg.inv(model.jacobian(state.q).T), F)

    controller.reset = lambda: memory.update(integral=np.zeros(2))
    return controller
'''


def submissions(release, solution):
    """The wrong and alternative submissions: MISTAKES's edits, and a closure-based controller."""
    out = with_mistakes(release, solution, MISTAKES)
    answers = solution_answers(solution)
    answers["StrokeController"] = CLOSURE
    out["closure_controller"] = with_answers(release, answers)
    return out


# --- the notebook itself -------------------------------------------------------------------------
def _cells():
    return read(solution_path(ASSIGNMENT)).cells


def test_points_are_those_of_the_course():
    """Constraints 3, errors 2, controller 4, summary 2 (COURSE.md and issue 15): 11 points."""
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"] for c in _cells() if nbgrader_meta(c).get("grade")}
    assert points == POINTS and sum(points.values()) == 11
    assert "11 points" in _cells()[0].source


def test_answer_keys_are_those_of_course_md():
    """The instructor's answers equal the keys, which are COURSE.md's tables written out."""
    namespace = {"np": __import__("numpy")}
    for cell in _cells():
        if nbgrader_meta(cell).get("grade_id") in ("natural_and_artificial", "summary_table"):
            exec(cell.source, namespace)
    assert namespace["natural_and_artificial"]() == keys.CONSTRAINT_KEY
    assert namespace["summary_table"]() == {scheme: {column: label[0] if isinstance(label, tuple) else label
                                                     for column, label in row.items()}
                                            for scheme, row in keys.SUMMARY_KEY.items()}
    course = {  # COURSE.md section 06, as written there
        "sliding on a flat surface": ("ż, ωx, ωy, fx, fy, μz", "ẋ, ẏ, ωz, fz, μx, μy"),
        "peg in a hole": ("ẋ, ẏ, ωx, ωy, fz, μz", "ż, ωz, fx, fy, μx, μy"),
        "crank rotation": ("ẋ, ż, ωx, ωy, fy, μz", "ẏ, ωz, fx, fz, μx, μy"),
    }
    names = {"ẋ": "vx", "ẏ": "vy", "ż": "vz", "ωx": "wx", "ωy": "wy", "ωz": "wz", "fx": "fx", "fy": "fy",
             "fz": "fz", "μx": "mx", "μy": "my", "μz": "mz"}
    for task, (natural, artificial) in course.items():
        for label, components in (("natural", natural), ("artificial", artificial)):
            for component in components.split(", "):
                assert keys.CONSTRAINT_KEY[task][names[component]] == label, (task, component)


def test_the_student_notebook_gives_templates_and_vocabularies_not_keys():
    release = read(release_path(ASSIGNMENT))
    text = "\n".join(c.source for c in release.cells)
    assert '"crank rotation": {"vx": ..., "vy": ...' in text and '"hybrid": {"work space": ...' in text
    assert "hyb.TASKS" in text and "hyb.COLUMNS" in text
    assert "keys" not in text


def test_every_number_the_notebook_states_is_the_modules():
    """The numbers in the notebook's prose are hyb.STATED's, which tests/test_hybrid.py recomputes."""
    prose = "\n".join(c.source for c in _cells() if c.cell_type == "markdown")
    s = hyb.STATED
    for phrase in (f"about **{s['motion_only_force_tilted']:.0f} N**", f"**{s['hybrid_force_tilted']:.0f} N**",
                   f"$k_s = {s['series_stiffness']:.0f}$ N/m", f"\\approx {s['surface_rise']:.0f}$ mm",
                   f"**{s['compliance_sink']:.0f} mm below**", f"= {s['friction_force_x']:.0f}$ N",
                   f"grows from\n{s['x_rms_flat']:.1f} mm to about **{s['x_rms_friction']:.1f} mm**",
                   f"RMS\n{s['x_rms_flat']:.2f} mm with the exact model, {s['x_rms_heavy']:.2f} mm with the heavy",
                   f"the tip presses **{s['open_loop_force_exact']:.0f} N**",
                   f"only about **{s['open_loop_force_heavy']:.1f} N**",
                   f"presses **{s['hybrid_force_heavy']:.0f} N** on average with the heavy model too",
                   f"the open loop pressed {s['open_loop_force_heavy']:.1f} N there; the course's own controller "
                   f"presses {s['hybrid_force_heavy']:.0f} N",
                   f"({s['motion_only_force_tilted']:.0f} N up the slope, lifted off down it)",
                   f"the **{s['friction_force_mean']:.0f} N**", "(0 N)", "7 mm",
                   f"faster than {hyb.SLIDING_SPEED:g} m/s", f"$3\\text{{ N}} / K_p = {s['friction_lag_estimate']:.1f}$ mm",
                   f"(**{s['friction_lag']:.1f} mm** measured)", "keeps its contact in every sample",
                   f"drops from **{s['free_axis_force_world']:.2f} N** to **{s['free_axis_force_frame']:.2f} N**",
                   f"from {s['x_rms_tilted_world']:.2f} mm to\n{s['x_rms_tilted_frame']:.2f} mm RMS, close to the flat table's "
                   f"{s['x_rms_flat']:.2f} mm", f"{s['approach_lift'] / 10:.0f} cm above the table",
                   f"$K_d = {s['approach_damping']:.0f}$ N·s/m", f"near **{s['approach_peak_undamped']:.0f} N**, "
                   f"{s['approach_peak_undamped'] / hyb.F_PRESS:.0f} times the 10 N",
                   f"near **{s['approach_peak_damped']:.0f} N**", "loses contact once"):
        assert phrase in prose, phrase
    depth = 1000 * hyb.F_PRESS / hyb.series_stiffness()
    assert round(depth) == 7
    assert f"{hyb.DEMO_TILT:g} rad" in prose and f"{hyb.DEMO_FRICTION:g}" in prose


def test_demos_before_the_exercise_run_other_laws_and_yours_runs_after_it():
    """Issue 17: before exercise 3 the demos run the open-loop-force and the motion-only controllers;
    the student's StrokeController runs only after its self-check, in cells that say so while it is
    unfinished (the release's notebook run checks they fail only at the stubs)."""
    cells = read(release_path(ASSIGNMENT)).cells
    ids = [c.id for c in cells]
    exercise = ids.index("test_stroke_controller")
    before = "\n".join(c.source for c in cells[:exercise] if c.cell_type == "code")
    assert "hyb.open_loop_force_controller()" in before and "hyb.tilt_comparison(tilt)" in before
    assert "hybrid_controller" not in "\n".join(c.source for c in cells) and "keys" not in before
    users = [k for k, c in enumerate(cells) if c.cell_type == "code" and k != ids.index("StrokeController")
             and "StrokeController" in c.source and not c.source.lstrip().startswith("# Self-check")]
    assert users and min(users) > exercise, [ids[k] for k in users]
    first = cells[min(users)].source
    assert "except (NameError, NotImplementedError, cl.SimulationError)" in first
    assert all("if yours is not None" in cells[k].source for k in users[1:]), [ids[k] for k in users]


def test_every_mention_of_the_lesson_is_gone():
    """Issue 26.8: students have only the course; the notebook never leans on "the lesson"."""
    for path in (solution_path(ASSIGNMENT), release_path(ASSIGNMENT)):
        text = "\n".join(c.source for c in read(path).cells)
        assert not re.search(r"\blesson\b", text, flags=re.I), re.findall(r".{40}\blesson\b.{40}", text, flags=re.I)


def test_neighbours_are_linked():
    title = _cells()[0].source
    assert "../05_direct_force_control/05_direct_force_control.ipynb" in title
    assert "../07_monopod/07_monopod.ipynb" in title


def test_no_plot_is_wider_than_the_page():
    for cell in _cells():
        for size in re.findall(r"figsize=\(([\d.]+), ([\d.]+)\)", cell.source):
            assert float(size[0]) <= 9.5 and float(size[1]) <= 6.5, (cell.id, size)


def _formulas(text):
    """Every formula of a markdown text, $$...$$ and $...$, read as a renderer does: outside a formula a
    backtick opens a code span (whose $ are no maths), inside one it is part of the formula."""
    out, k = [], 0
    while k < len(text):
        if text[k] == "`":
            end = text.find("`", k + 1)
            k = len(text) if end < 0 else end + 1
        elif text.startswith("$$", k):
            end = text.find("$$", k + 2)
            assert end >= 0, f"an unclosed $$ in {text[k:k + 60]!r}"
            out.append(text[k + 2:end])
            k = end + 2
        elif text[k] == "$":
            end = text.find("$", k + 1)
            assert end >= 0, f"an unclosed $ in {text[k:k + 60]!r}"
            out.append(text[k + 1:end])
            k = end + 1
        else:
            k += 1
    return out


def _text_arguments(formula):
    """The arguments of every \\text{...} in a formula (braces balanced)."""
    out, start = [], 0
    while (k := formula.find("\\text{", start)) >= 0:
        depth, j = 1, k + len("\\text{")
        while depth and j < len(formula):
            depth += {"{": 1, "}": -1}.get(formula[j], 0)
            j += 1
        out.append(formula[k + len("\\text{"):j - 1])
        start = j
    return out


def test_every_formula_can_render():
    """Issue 26.9: no code in a formula (a backticked name inside \\text{} renders as red raw LaTeX: "'_' allowed
    only in math mode"), no math-only character inside \\text{}, balanced braces, and every $ closed; in the
    instructor's notebook and the student's."""
    for path in (solution_path(ASSIGNMENT), release_path(ASSIGNMENT)):
        for cell in read(path).cells:
            if cell.cell_type != "markdown":
                continue
            for formula in _formulas(cell.source):
                assert "`" not in formula, (cell.id, formula)
                assert formula.count("{") == formula.count("}"), (cell.id, formula)
                for argument in _text_arguments(formula):
                    assert not re.search(r"[_^`\\&#%]", argument), (cell.id, argument)
