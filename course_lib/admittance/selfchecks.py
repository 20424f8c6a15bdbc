"""Assignment 04's visible self-checks (fixed inputs, what the notebook's test cells call
as `adm.check_<exercise>(answer)`) and the judges of Exercises 5 and 6. The judges of Exercises 3 and
4 are in step_judge.py and controller_judge.py; the hidden tests, which call the same judges with
random cases and the laws themselves, are in `course_lib.keys.admittance` (the grading package).

    check_outer_loop_role(answer)                        Exercise 1: the letter's form only
    check_larger_damping(answer)                         Exercise 2: the letter's form only
    check_admittance_step(step)                          Exercise 3: a 10 N step on 2 kg at 1 ms
    check_admittance_controller(make, step=None)         Exercise 4: five direct calls, one push
    check_admittance_tf(make_tf, design)                 Exercise 5: Y(s) of the example, one target to design
    check_steady_force(answer)                           Exercise 6: one wall, inner loop and target

The laws that are answers (the controller's torques over the direct calls, the steady force)
come from the recorded values (`course_lib.recorded`), never from the grading package. An answer
that is, or runs, the course's own step or controller is refused by identity (COURSE_STEPS,
COURSE_OUTER_LOOPS; the hidden tests add the grading package's own).
"""

from __future__ import annotations

import math

import numpy as np

from .. import checks as _checks
from .. import exercise
from .. import recorded as _recorded
from .controller_judge import fixed_law_case, fixed_push_case, judge_admittance_controller
from .scenes import AdmittanceArm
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
#: Exercise 5's self-check: (a) the example target and four frequencies (rad/s); (b) a target to design:
#: a compliance (m/N) and the two corners asked for (rad/s)
FIXED_TF_CASES = [(1.0, 40.0, 400.0, np.array([0.3, 3.0, 30.0, 300.0]))]
FIXED_DESIGN_CASES = [(0.002, 5.0, 50.0)]
#: Exercise 6's self-check: (k_wall, K_p, K_d, gap) in N/m, N/m, N/m, m (a case no section prints)
FIXED_FORCE_CASES = [(20000.0, 30000.0, 600.0, 0.01)]
FORCE_TOLERANCE = 1e-3      # relative, on the steady force


def _three_numbers(got, call):
    try:
        values = np.array(got, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)) or not np.all(values > 0):
        exercise.fail(f"{call} should return three positive numbers (M_d, B_d, K_d) in kg, N·s/m, N/m, got "
                      f"{describe(got)}. Hint: `return M_d, B_d, K_d`.")
    return values


def judge_target_design(design, cases):
    """`design(compliance, w_spring_damper, w_damper_mass)` returns (M_d, B_d, K_d) whose |Y| is
    `compliance` (m/N) at low frequency and whose spring-damper and damper-mass corners are where
    asked (rad/s): judged on what the returned target does (its asymptotes), for each of `cases`."""
    for compliance, w_1, w_2 in cases:
        call = (f"target_for(compliance={compliance!r} m/N, w_spring_damper={w_1!r} rad/s, "
                f"w_damper_mass={w_2!r} rad/s)")
        M_d, B_d, K_d = _three_numbers(_checks.call(design, compliance, w_1, w_2, name="target_for"), call)
        low, corners = 1.0 / K_d, np.array([K_d / B_d, B_d / M_d])
        if np.allclose([low, *corners], [compliance, w_1, w_2], rtol=1e-6, atol=0):
            continue
        if np.isclose(low, compliance, rtol=1e-6) and np.allclose(corners, [w_2, w_1], rtol=1e-6):
            why = " The two corners come out swapped: which two asymptotes meet at the lower one?"
        elif not np.isclose(low, compliance, rtol=1e-6) and np.isclose(K_d, compliance, rtol=1e-6):
            why = " K_d is a stiffness (N/m): the compliance asked for is metres per newton."
        else:
            why = (" Hint: |Y| follows 1/K_d, then 1/(B_d ω), then 1/(M_d ω²); each corner is where two of them "
                   "meet. Fix K_d from the low-frequency level first, then B_d, then M_d.")
        exercise.fail(f"{call} returned M_d = {M_d:.6g} kg, B_d = {B_d:.6g} N·s/m, K_d = {K_d:.6g} N/m: that "
                      f"target's |Y| is {low:.6g} m/N at low frequency and its corners are at {corners[0]:.6g} and "
                      f"{corners[1]:.6g} rad/s, not the {compliance!r} m/N, {w_1!r} and {w_2!r} rad/s asked for.{why}")


@exercise.check
def judge_admittance_tf(make_tf, design, cases, design_cases, refused):
    """(a) `make_tf(M_d, B_d, K_d)` is Y(s) = 1/(M_d s² + B_d s + K_d) (a continuous control.TransferFunction),
    compared at each case's frequencies (M_d, B_d, K_d, omega); (b) `design` meets each of `design_cases`
    (`judge_target_design`). 0 points for an answer in `refused`."""
    exercise.refuse("target_for", design, refused, "Read the target off the asymptotes of |Y| yourself.")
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
    judge_target_design(design, design_cases)


@exercise.check
def judge_steady_force(answer, cases, law, refused, variants=None):
    """`answer(k_wall, K_p, K_d, gap)` is the steady force (N) of the admittance controller pressing on a
    wall, `law(k_wall, K_p, K_d, gap)` within FORCE_TOLERANCE for every case; `variants(k_wall, K_p, K_d,
    gap)`, {what the student reads: the force a typical mistake gives} (the hidden test's), names the
    mistake. 0 points for an answer in `refused`."""
    exercise.refuse("steady_force", answer, refused, "Combine the stiffnesses yourself.")
    for k_wall, K_p, K_d, gap in cases:
        call = f"steady_force(k_wall={k_wall!r} N/m, K_p={K_p!r} N/m, K_d={K_d!r} N/m, gap={gap!r} m)"
        got = _checks.call(answer, k_wall, K_p, K_d, gap, name="steady_force")
        try:
            value = float(np.asarray(got, dtype=float).reshape(()))
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            exercise.fail(f"{call} returned {describe(got)}; expected one number, the force in N.")
        expected = float(law(k_wall, K_p, K_d, gap))
        mistakes = {} if variants is None else variants(k_wall, K_p, K_d, gap)   # (asked always: recorded so)
        if math.isclose(value, expected, rel_tol=FORCE_TOLERANCE):
            continue
        why = exercise.diagnose(value, [(v, text) for text, v in mistakes.items()], rtol=FORCE_TOLERANCE, atol=0)
        exercise.fail(f"{call} returned {value:.6g} N, expected {expected:.6g} N (within "
                      f"{100 * FORCE_TOLERANCE:.1f} %). " + (f"Likely cause: {why}." if why else
                      "Hint: at rest every spring between x_r and the wall carries the same force; how far does "
                      "each of them give way?"))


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
def check_admittance_tf(make_tf, design):
    """Exercise 5: (a) Y(s) of the example target at four frequencies; (b) a target designed for a
    compliance of 2 mm/N and corners at 5 and 50 rad/s, judged on its asymptotes."""
    judge_admittance_tf(make_tf, design, FIXED_TF_CASES, FIXED_DESIGN_CASES, {})


@exercise.check
def check_steady_force(answer):
    """Exercise 6: the steady force on one fixed wall, inner loop and target (recorded, with the forces of
    the typical mistakes there)."""
    judge_steady_force(answer, FIXED_FORCE_CASES, _recorded.law("admittance.steady_force"), {},
                       variants=_recorded.law("admittance.steady_force_variants"))
