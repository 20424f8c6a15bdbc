"""Assignment 04's visible self-checks (the lesson's fixed inputs, what the notebook's test cells call
as `adm.check_<exercise>(answer)`) and the judges of Exercises 5 and 6. The judges of Exercises 3 and
4 are in step_judge.py and controller_judge.py; the hidden tests, which call the same judges with
random cases and the laws themselves, are in `course_lib.keys.admittance` (the grading package).

    check_outer_loop_role(answer)                        Exercise 1: the letter's form only
    check_larger_damping(answer)                         Exercise 2: the letter's form only
    check_admittance_step(step)                          Exercise 3: a 10 N step on 2 kg at 1 ms
    check_admittance_controller(make, step=None)         Exercise 4: five direct calls, one push
    check_admittance_tf(make_tf, corners)                Exercise 5: the example target
    check_choose_controller(choose)                      Exercise 6: the form of the answers only

The laws that are answers (the controller's torques over the direct calls, the corner frequencies)
come from the recorded values (`course_lib.recorded`), never from the grading package. An answer
that is, or runs, the course's own step or controller is refused by identity (COURSE_STEPS,
COURSE_OUTER_LOOPS; the hidden tests add the grading package's own).
"""

from __future__ import annotations

import numpy as np

from .. import checks as _checks
from .. import exercise
from .. import recorded as _recorded
from .controller_judge import fixed_law_case, fixed_push_case, judge_admittance_controller
from .scenes import INNER_K_P, K_STAR, SOFT_WALL, STIFF_WALL, AdmittanceArm
from .step_judge import describe, fixed_step_case, judge_admittance_step, rounded
from .target import exact_response, own_step, semi_implicit_map


# -- Exercises 1 and 2: multiple choice ---------------------------------------------------------------------
OUTER_LOOP_OPTIONS = {
    "a": "it computes the joint torques that resist the external force",
    "b": "it reads the measured external force and turns it into a change of the motion the robot is asked "
         "to make (the compliant reference x_c)",
    "c": "it makes the tip follow its reference as accurately as possible",
    "d": "it measures the joint velocities and compensates the Coriolis and centrifugal terms",
}
LARGER_DAMPING_OPTIONS = {
    "a": "the robot becomes more compliant: it yields further under the same steady push",
    "b": "the robot oscillates more after a push",
    "c": "the robot becomes unstable",
    "d": "the robot resists motion more and comes back to its reference more slowly (it still comes back, "
         "since k_d > 0)",
}

# -- what the checks refuse (by identity): the course's own outer step and controller ------------------------
#: Exercise 3: the course's own steps, {what the student reads: the object} (the message joins the
#: labels of all an answer runs with "and": adm.own_step runs adm.semi_implicit_map)
COURSE_STEPS = {"the course's own step adm.own_step": own_step, "adm.semi_implicit_map": semi_implicit_map}
#: Exercise 4: the course's own outer loop (the inner loop course_lib.laws.position_loop_force is welcome)
COURSE_OUTER_LOOPS = {"the course's own outer loop adm.AdmittanceArm": AdmittanceArm, "adm.own_step": own_step,
                      "adm.semi_implicit_map": semi_implicit_map}

# -- Exercises 5 and 6 ------------------------------------------------------------------------------------------
CONTROLLERS = ("admittance", "impedance")
#: Exercise 5's self-check: the example target and four frequencies (rad/s)
FIXED_TF_CASES = [(1.0, 40.0, 400.0, np.array([0.3, 3.0, 30.0, 300.0]))]
#: Exercise 6's self-check: the soft and the stiff wall of section 5.2, the example's inner loop
FIXED_PREDICTION_CASES = [(SOFT_WALL, INNER_K_P), (STIFF_WALL, INNER_K_P)]


@exercise.check
def judge_admittance_tf(make_tf, corners, cases, law, refused):
    """`make_tf(M_d, B_d, K_d)` is Y(s) = 1/(M_d s² + B_d s + K_d) (a continuous control.TransferFunction),
    compared at each case's frequencies (M_d, B_d, K_d, omega); `corners(M_d, B_d, K_d)` its corner
    frequencies, compared with `law(M_d, B_d, K_d)` (rad/s). 0 points for an answer in `refused`."""
    exercise.refuse("corner_frequencies", corners, refused, "Set the asymptotes of |Y| equal yourself.")
    for M_d, B_d, K_d, omega in cases:
        name = f"admittance_tf({M_d!r}, {B_d!r}, {K_d!r})"
        got = exercise.transfer_function_values(name, make_tf, (M_d, B_d, K_d), omega, call_name="admittance_tf")
        expected = np.array([1.0 / complex(K_d - M_d * w * w, B_d * w) for w in omega.tolist()])
        if not np.allclose(got, expected, rtol=1e-6, atol=0):
            inverse = np.array([complex(K_d - M_d * w * w, B_d * w) for w in omega.tolist()])
            hint = (" That is Z(s), the impedance: the admittance is its inverse, numerator [1] and denominator "
                    "[M_d, B_d, K_d]." if np.allclose(got, inverse, rtol=1e-6) else
                    " Hint: Y(jω) = 1 / (K_d − M_d ω² + j B_d ω).")
            exercise.fail(f"{name} at ω = {rounded(omega, 2)} rad/s: |Y| = {rounded(np.abs(got), 8)} m/N, expected "
                          f"{rounded(np.abs(expected), 8)} m/N.{hint}")
        got_corners = _checks.call(corners, M_d, B_d, K_d, name="corner_frequencies")
        try:
            values = np.array(got_corners, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            values = np.zeros(0)
        if values.shape != (2,):
            exercise.fail(f"corner_frequencies({M_d!r}, {B_d!r}, {K_d!r}) should return two numbers (rad/s), got "
                          f"{describe(got_corners)}. Hint: `return w_spring_damper, w_damper_mass`.")
        _checks.check_array(f"corner_frequencies({M_d!r}, {B_d!r}, {K_d!r}) (rad/s)", values,
                            np.asarray(law(M_d, B_d, K_d), dtype=float),
                            rtol=1e-6, hint="set two asymptotes of |Y| equal: 1/K_d = 1/(B_d ω), and "
                                            "1/(B_d ω) = 1/(M_d ω²); the spring-damper corner first.")


@exercise.check
def judge_choose_controller(choose, cases, law, refused):
    """`choose(k_wall, K_p)` answers "admittance" or "impedance" for every (k_wall, K_p) of `cases`; with
    `law` (the hidden test: `law(k_wall, K_p, K_STAR)` the right word) every answer must be right, without
    it (the self-check) only its form is judged. 0 points for an answer in `refused`."""
    exercise.refuse("choose_controller", choose, refused, "Decide from the two stiffnesses yourself.")
    for k_wall, K_p in cases:
        got = _checks.call(choose, k_wall, K_p, name="choose_controller")
        plain = _checks.normalize(got) if isinstance(got, str) else None
        if plain not in CONTROLLERS:
            exercise.fail(f"choose_controller(k_wall={k_wall!r}, K_p={K_p!r}) returned {describe(got)}; expected "
                          "\"admittance\" or \"impedance\".")
        if law is not None and plain != law(k_wall, K_p, K_STAR):
            exercise.fail(f"choose_controller(k_wall={k_wall!r} N/m, K_p={K_p!r} N/m) returned {plain!r}, which is "
                          "not the right choice for these numbers. Hint: what stiffness does the outer loop feel "
                          "through the contact, the wall and the inner position loop one behind the other?")
    if law is None:
        print("Format OK: your function answers \"admittance\" or \"impedance\". Whether it chooses right is "
              "checked by the hidden tests.")
        exercise.graded_later()


# -- the self-checks ------------------------------------------------------------------------------------------
@exercise.check
def check_outer_loop_role(answer):
    """Exercise 1: the letter's form only (whether it is right, the hidden test says)."""
    return exercise.choice(answer, OUTER_LOOP_OPTIONS)


@exercise.check
def check_larger_damping(answer):
    """Exercise 2: the letter's form only (whether it is right, the hidden test says)."""
    return exercise.choice(answer, LARGER_DAMPING_OPTIONS)


@exercise.check
def check_admittance_step(step):
    """Exercise 3: `step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt) -> (x_c, dx_c)` on one fixed case (1 axis,
    plain numbers, a 10 N step on 2 kg at 1 ms) against the exact solution (`judge_admittance_step`)."""
    judge_admittance_step(step, [fixed_step_case()], exact_response, COURSE_STEPS)


def passes_own_step(step):
    """True if the student's `step` passes Exercise 3's judge on the self-check's case at 1 and 2 ms and
    on two coupled axes: only then does Exercise 4's self-check accept a law built on it."""
    try:
        judge_admittance_step(step, [fixed_step_case(), fixed_step_case(0.002), fixed_step_case(axes=2)],
                              exact_response, COURSE_STEPS)
    except AssertionError:
        return False
    return True


@exercise.check
def check_admittance_controller(make, step=None):
    """Exercise 4: `make(x_r, M_d, B_d, K_d, K_p, K_v, dt)` makes the admittance controller of the arm.
    Called directly at five fixed states (period 2 ms, coupled diagonal targets, a model 30 % heavier),
    every torque the recorded law; then one simulated push and its release (`judge_admittance_controller`).
    `step`, the student's own admittance_step, is accepted in the law if it passes `passes_own_step`."""
    own_step_failed = False
    if step is not None and not passes_own_step(step):
        step, own_step_failed = None, True
    judge_admittance_controller(make, fixed_law_case(), [fixed_push_case()],
                                _recorded.law("admittance.controller_law_table"), COURSE_OUTER_LOOPS,
                                step=step, own_step_failed=own_step_failed)


@exercise.check
def check_admittance_tf(make_tf, corners):
    """Exercise 5: Y(s) of the example target at four frequencies, and its corners (recorded)."""
    judge_admittance_tf(make_tf, corners, FIXED_TF_CASES, _recorded.law("admittance.corner_frequencies"), {})


@exercise.check
def check_choose_controller(choose):
    """Exercise 6: the answers' form for the soft and the stiff wall (whether they are right, the
    hidden test says)."""
    judge_choose_controller(choose, FIXED_PREDICTION_CASES, None, {})
