"""Assignment 05 (direct force control): its round-trip table for tests/test_round_trips.py.

Each submission is the instructor's notebook with small edits of its answer cells, the way
a student gets it wrong (or right in another way); `LOST` says which graded cells each must
lose, `MESSAGES` what the student reads there. The alternatives of `COMBINED_ALTERNATIVES` go
through nbgrader in one submission. The checks behind the cells are unit-tested
in tests/test_direct_force.py.
"""

from __future__ import annotations

from conftest import combined_edits, read, solution_path, with_mistakes
from notebook_points import points_of

ASSIGNMENT = "05_direct_force_control"
# issue 13 moved points from transcription to prediction: the law 3 -> 2, the loop 3 -> 2, the new
# prediction of where x_com settles 2, the question (now Exercise 4) 1; 7 in all, as before.
POINTS = points_of(ASSIGNMENT)     # {grade_id: points}: the notebook's metadata (an instructor may change them)
GRADED = ['test_force_to_position', 'test_DirectForceLaw', 'test_command_beyond_wall', 'test_exercise_4']

# the solution lines the edits start from
LAW_RETURN = "    return K_p * f_e + K_v * (f_e - f_e_previous) / dt\n"
OFFSET_CALL = "force_to_position(self.f_d, f, f_previous, self.K_p, self.K_v, self.dt)"
MEMORY = ("        f_previous = f if self.f_previous is None else self.f_previous\n"
          "        self.f_previous = f\n")
LAW_BODY = ("    f_e = f_d - f\n    f_e_previous = f_d - f_previous\n" + LAW_RETURN)
COMMAND_BODY = MEMORY + f"        x_e = {OFFSET_CALL}\n        return x_com_previous + x_e\n"
PREDICTION = "    return foot_into_wall + inner_loop_lead\n"
LEAD = "    inner_loop_lead = (f_d - unbalanced_weight) / K_in            # the position error pushes the rest\n"

WRONG_CHOICE = ("answer_exercise_4", 'return "b"', 'return "e"')

MISTAKES = {
    # f - f_d: positive feedback; the law fails, and the loop runs away in simulation
    "error_sign": [("force_to_position", "    f_e = f_d - f\n    f_e_previous = f_d - f_previous\n",
                    "    f_e = f - f_d\n    f_e_previous = f_previous - f_d\n")],
    # x_com = x_e: the command forgets where the robot is; and the overshoot answer
    "absolute_command": [("DirectForceLaw", "        return x_com_previous + x_e\n", "        return x_e\n"), WRONG_CHOICE],
    # the derivative over 1 ms instead of dt: the law is wrong, the 1 kHz simulation still settles
    "wrong_dt": [("force_to_position", "(f_e - f_e_previous) / dt", "(f_e - f_e_previous) / 0.001")],
    # the difference the wrong way round (a wrong-signed derivative): the integrating loop still settles
    "wrong_difference": [("force_to_position", "(f_e - f_e_previous) / dt", "(f_e_previous - f_e) / dt")],
    # no derivative term at all: the loop still settles on f_d (issue 12, class 5)
    "no_derivative": [("force_to_position", LAW_RETURN, "    return K_p * f_e\n")],
    # the law ignores the object's gains and period: the simulation with gains near them settles (class 1)
    "fixed_gains": [("DirectForceLaw", OFFSET_CALL, "force_to_position(self.f_d, f, f_previous, 2e-5, 2e-7, 0.001)")],
    "fixed_period": [("DirectForceLaw", OFFSET_CALL,
                      "force_to_position(self.f_d, f, f_previous, self.K_p, self.K_v, 0.001)")],
    # the previous force in a global: two laws mix, reset() does not forget it (class 2)
    "shared_previous": [("DirectForceLaw", "class DirectForceLaw:", "LAST_FORCE = None\n\n\nclass DirectForceLaw:"),
                        ("DirectForceLaw", MEMORY,
                         "        global LAST_FORCE\n"
                         "        f_previous = f if LAST_FORCE is None else LAST_FORCE\n"
                         "        LAST_FORCE = f\n")],
    # at the first call the previous force taken as 0: a kick the text rules out
    "first_call_zero": [("DirectForceLaw", "f_previous = f if self.f_previous is None",
                         "f_previous = 0.0 if self.f_previous is None")],
    # the course's own law as the answer (class 7): imported from the grading machine's keys (course_lib.laws has
    # none: it says the law is an exercise), or its demo class assigned
    "course_law": [("force_to_position", LAW_BODY,
                    "    from course_lib.keys.laws import direct_force_offset\n"
                    "    return direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)\n")],
    "demo_law": [("DirectForceLaw", "        return x_com_previous + x_e\n",
                  "        return x_com_previous + x_e\n\n\nDirectForceLaw = df.CommandPI\n")],
    # Exercise 3, the prediction (issue 25: the inner loop's gravity term believes another foot): the worked
    # example's answer, the weight taken as cancelled (the typical wrong one); the mismatch with the wrong sign;
    # only the wall's give (the inner loop's lead forgotten); the wall and the inner loop side by side
    "exact_model": [("command_beyond_wall", LEAD, "    inner_loop_lead = f_d / K_in\n")],
    "weight_sign": [("command_beyond_wall", LEAD, "    inner_loop_lead = (f_d + unbalanced_weight) / K_in\n")],
    "wall_only": [("command_beyond_wall", PREDICTION, "    return foot_into_wall\n")],
    "parallel_springs": [("command_beyond_wall", PREDICTION, "    return f_d / (k_w + K_in)\n")],
    # the prediction read off the course's simulation instead of worked out (class 7)
    "simulated_prediction": [("command_beyond_wall", PREDICTION,
                              "    end = df.press_summary(df.run(df.demo_law(f_d), k_w, 0.6, inner_K_p=K_in,\n"
                              "                                  model_foot_mass=model_foot_mass))\n"
                              "    return end[\"x_com\"] - df.gap()\n")],
    # the lesson's PID answer on this notebook's PD robot
    "pid_answer": [("answer_exercise_4", 'return "b"', 'return "e"')],
}
# several typical mistakes at once, in different cells (the one wrong submission nbgrader grades, see
# conftest.round_trip_students): the derivative over MuJoCo's 1 ms, the page's exact-model answer, the PID answer
MISTAKES["several_mistakes"] = [*MISTAKES["wrong_dt"], *MISTAKES["exact_model"], *MISTAKES["pid_answer"]]

ALTERNATIVES = {  # right in another way: full marks
    # a helper of the student's own, named like the library's law (class 4: refused by identity only)
    "own_helper_named_like_the_library": [("force_to_position", LAW_BODY,
        "    return direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)\n\n\n"
        "def direct_force_offset(f_d, f, f_previous, K_p, K_v, dt):\n"
        "    f_e, f_e_previous = f_d - f, f_d - f_previous\n"
        "    return float(np.dot([K_p, K_v / dt], [f_e, f_e - f_e_previous]))\n")],
    # the command kept as a running sum (the PI-on-the-command form), written by the student
    "command_as_running_sum": [("DirectForceLaw", COMMAND_BODY,
        "        e = self.f_d - f\n"
        "        if self.f_previous is None:\n"
        "            self.start, self.total, self.e_start = x_com_previous, 0.0, e\n"
        "        self.f_previous = f\n"
        "        self.total += e\n"
        "        return self.start + self.K_p * self.total + self.K_v * (e - self.e_start) / self.dt\n")],
    # the letter capitalised and padded (class 6: one normalisation)
    "capital_letter": [("answer_exercise_4", 'return "b"', 'return " B "')],
    # the prediction as one spring of the two in series plus the weight's share, through a helper named like
    # df.run (class 4)
    "series_spring_in_own_run": [("command_beyond_wall", PREDICTION,
        "    return run(f_d, k_w, K_in, model_foot_mass)\n\n\n"
        "def run(f_d, k_w, K_in, m_model):\n"
        "    k_series = k_w * K_in / (k_w + K_in)\n"
        "    return np.float64(f_d / k_series + (m_model - 0.1) * 9.81 / K_in)\n")],
    # the force balance on the foot solved for x_com directly, the foot's numbers from the course's constants
    "force_balance_with_constants": [("command_beyond_wall", PREDICTION,
        "    x_foot = f_d / k_w\n"
        "    push = f_d - df.FOOT_MASS * df.G0                 # what the leg pushes with: the ground's f_d minus the weight\n"
        "    return x_foot + (push + model_foot_mass * df.G0) / K_in\n")],
}
# alternatives that change different cells, in one submission for the round trip (conftest.round_trip_students), built
# from their own edits; each is still graded in-process on its own. force_balance_with_constants stays apart: it is
# another form of the prediction that series_spring_in_own_run answers, and one would hide the other
COMBINED_ALTERNATIVES = {"combined_alternatives": ["own_helper_named_like_the_library", "command_as_running_sum",
                                                   "capital_letter", "series_spring_in_own_run"]}
ALTERNATIVES.update(combined_edits(ALTERNATIVES, COMBINED_ALTERNATIVES))

LOST = {  # submission -> graded cells it loses (whole cells)
    "instructor": [],
    "untouched": list(POINTS),
    "error_sign": ["test_force_to_position", "test_DirectForceLaw"],
    "absolute_command": ["test_DirectForceLaw", "test_exercise_4"],
    "exact_model": ["test_command_beyond_wall"],
    "weight_sign": ["test_command_beyond_wall"],
    "wall_only": ["test_command_beyond_wall"],
    "parallel_springs": ["test_command_beyond_wall"],
    "simulated_prediction": ["test_command_beyond_wall"],
    "pid_answer": ["test_exercise_4"],
    "wrong_dt": ["test_force_to_position"],
    "wrong_difference": ["test_force_to_position"],
    "no_derivative": ["test_force_to_position"],
    "fixed_gains": ["test_DirectForceLaw"],
    "fixed_period": ["test_DirectForceLaw"],
    "shared_previous": ["test_DirectForceLaw"],
    "first_call_zero": ["test_DirectForceLaw"],
    "course_law": ["test_force_to_position"],
    "demo_law": ["test_DirectForceLaw"],
    "several_mistakes": ["test_force_to_position", "test_command_beyond_wall", "test_exercise_4"],
    **{student: [] for student in ALTERNATIVES},
}

# what the student reads in the autograded cell and the feedback page of a lost cell
MESSAGES = {
    ("error_sign", "test_force_to_position"): "the force error has the wrong sign",
    ("error_sign", "test_DirectForceLaw"): "f_e = f_d - f",
    ("absolute_command", "test_DirectForceLaw"): "x_com = x_e alone forgets the command the robot holds",
    ("absolute_command", "test_exercise_4"): "is not the right statement",
    ("exact_model", "test_command_beyond_wall"): "gravity term cancelled the foot's weight exactly",
    # (the visible self-check fails first; it judges by the simulation, without the answer key)
    ("weight_sign", "test_command_beyond_wall"): "ends with x_com 0.00295186 m beyond the unloaded surface",
    ("wall_only", "test_command_beyond_wall"): "only how far the yielding wall lets the foot in",
    ("parallel_springs", "test_command_beyond_wall"): "ends with x_com 0.00295186 m beyond the unloaded surface",
    ("simulated_prediction", "test_command_beyond_wall"): "runs the course's simulation",
    ("pid_answer", "test_exercise_4"): "is not the right statement",
    ("wrong_dt", "test_force_to_position"): "not by dt",
    ("wrong_difference", "test_force_to_position"): "the derivative has the wrong sign",
    ("no_derivative", "test_force_to_position"): "the derivative term K_v (f_e - f_e_previous) / dt is missing",
    ("fixed_gains", "test_DirectForceLaw"): "the default gains",
    ("fixed_period", "test_DirectForceLaw"): "dt = 0.001 s instead of this object's dt",
    ("shared_previous", "test_DirectForceLaw"): "the other DirectForceLaw object",
    ("first_call_zero", "test_DirectForceLaw"): "at the first call",
    ("course_law", "test_force_to_position"): "course's own course_lib.keys.laws.direct_force_offset",
    ("demo_law", "test_DirectForceLaw"): "the course's demo law",
    ("several_mistakes", "test_force_to_position"): "not by dt",
    ("several_mistakes", "test_command_beyond_wall"): "gravity term cancelled the foot's weight exactly",
    ("several_mistakes", "test_exercise_4"): "is not the right statement",
    ("untouched", "test_DirectForceLaw"): "NotImplementedError",
}

FLAGGED = {"course_law"}   # it imports the answer keys


def submissions(release, solution):
    """The wrong and the alternative-correct submissions: the instructor's answers, edited."""
    return with_mistakes(release, solution, {**MISTAKES, **ALTERNATIVES})


def test_points_are_those_of_the_course():
    """The graded cells in order: the law, the simulation, the prediction, the question (issue 13). Their points
    are the metadata's (COURSE.md: 2, 2, 2, 1); tests/test_points.py checks the text states them."""
    assert list(POINTS) == GRADED and all(points > 0 for points in POINTS.values())


def test_the_notebook_no_longer_calls_a_lagging_foot_the_commanded_position():
    """Issue 13: the foot is 2 mm from its command in the plot, so the text must not say it is there."""
    text = "".join("".join(c.source) for c in read(solution_path(ASSIGNMENT)).cells if c.cell_type == "markdown")
    assert "ideal position-controlled robot is there" not in text
    assert "x_\\text{com}[n] = x_\\text{com}[n-1] + x_e[n]" in text
    assert "The lesson vs this notebook" in text


def test_every_mistake_and_alternative_has_its_row():
    assert set(MISTAKES) | set(ALTERNATIVES) | {"instructor", "untouched"} == set(LOST)
    assert all(LOST[student] for student in MISTAKES)
    assert all((student, cell) in MESSAGES for student in MISTAKES for cell in LOST[student])
