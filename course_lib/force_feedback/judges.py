"""The judges of assignment 02's exercises 1, 2 and 3 (a): they decide and word every message.

A judge takes the answer, the cases to try and the law to compare with; the self-checks
(`selfchecks.py`) hand it the notebook's inputs and the recorded law, the hidden checks
(`course_lib.keys.force_feedback`) random inputs and the law itself. `refused` ({label:
object}) is the course's code that the answer must not be or run (`exercise.refuse`).

    judge_tip_jacobian(tip_jacobian, cases, law, refused)   cases: (q, l1, l2); law: the Jacobian
    judge_joint_torques(joint_torques, cases, law, refused) cases: (J, F, g or None); law(J, F, g)
    judge_pi_step(pi_force_step, cases, law, refused)       cases: (F_d, F_tip, integral, dt, K_p, K_i)

The controller's judges (exercise 3 (b) and (c)) are in `controller_judges.py`.
"""

from __future__ import annotations

import numpy as np

from .. import checks, exercise
from ..arm import planar_arm


def numbers(value):
    """A gain or vector as plain numbers for a message, so the failing case can be rerun."""
    return f"{value:.6g}" if isinstance(value, (int, float)) else str(np.round(np.asarray(value, float), 6).tolist())


def mujoco_tip_jacobian(q, l1, l2):
    """MuJoCo's Jacobian of the tip [x, z] of the arm with these link lengths at q: what the
    answers of Exercise 1 are compared with (no answer key: the simulator's own)."""
    return planar_arm(l1=l1, l2=l2).true_model.jacobian(q)


# -- Exercise 1: the Jacobian -----------------------------------------------------------------
@exercise.check
def judge_tip_jacobian(tip_jacobian, cases, law, refused):
    """`tip_jacobian(q, l1, l2)` is `law(q, l1, l2)` at every case (q, l1, l2); refused if it is or
    runs one of `refused`; a transposed J is named."""
    for q, l1, l2 in cases:
        expected = law(q, l1, l2)
        where = f"tip_jacobian(q={np.round(q, 4).tolist()}, l1={l1:.4f}, l2={l2:.4f})"
        got, ran = exercise.watched_call(tip_jacobian, refused, q.copy(), l1, l2, name="tip_jacobian")
        exercise.refuse(where, tip_jacobian, refused, "This exercise asks you to write the Jacobian from the "
                                                      "forward kinematics yourself (np.sin and np.cos of q1 and "
                                                      "q1 + q2).", ran=ran)
        exercise.expect(where, got, expected, [(expected.T, "returned the transpose of J: rows must be the task "
                                                            "directions (x, z), columns the joints (q1, q2), so "
                                                            "that tip velocity = J @ dq.")],
                        hint="row 0 is dx/dq, row 1 is dz/dq; column j is the derivative by q_j.")


# -- Exercise 2: joint torques ---------------------------------------------------------------
@exercise.check
def judge_joint_torques(joint_torques, cases, law, refused):
    """`joint_torques(J, F)` or `joint_torques(J, F, g)` (g None: not passed) is `law(J, F, g)` at every
    case; J @ F, a forgotten g and a J of the wrong orientation are named."""
    for J, F, g in cases:
        n, m = J.shape
        expected = law(J, F, g)
        args = (J.copy(), F.copy()) if g is None else (J.copy(), F.copy(), g.copy())
        where = f"joint_torques(J={np.round(J, 4).tolist()}, F={np.round(F, 4).tolist()}" + \
                ("" if g is None else f", g={np.round(g, 4).tolist()}") + ")"
        try:
            got = checks.call(joint_torques, *args, name="joint_torques")
        except AssertionError as failure:
            if "NotImplementedError" in str(failure):
                raise
            exercise.fail(f"{failure} With J of shape ({n}, {m}) ({n} task directions, {m} joints), F has {n} "
                          f"entries and tau = g + J^T F has {m}: did you multiply by J instead of J.T? "
                          f"(inputs: {where})")
        exercise.refuse(where, joint_torques, refused, "Write tau = g + J^T F yourself.")
        variants = []
        if n == m:
            variants.append((J @ F + (0.0 if g is None else g), "returned J @ F: a force maps to joint torques "
                                                                "through the transpose, tau = g + J.T @ F."))
        variants += [] if g is None else [(law(J, F, None), "left out the gravity torques g: tau = g + J^T F.")]
        exercise.expect(where, got, expected, variants,
                        hint=f"expected one torque per joint, a flat array of {m} numbers.")


# -- Exercise 3 (a): one step of the PI law ----------------------------------------------------
@exercise.check
def judge_pi_step(pi_force_step, cases, law, refused):
    """`pi_force_step(F_d, F_tip, integral, dt, K_p, K_i)` returns `(F_command, new_integral)` as
    `law` does (either order of updating and using the integral), at every case; the gains are
    handed over in the form the case has them (plain floats, or matrices: fresh copies)."""
    for F_d, F_tip, integral, dt, K_p, K_i in cases:
        command, new = law(F_d, F_tip, integral, dt, K_p, K_i)
        command_before = law(F_d, F_tip, integral, 0.0, K_p, K_i)[0]
        where = (f"pi_force_step(F_d={np.round(F_d, 4).tolist()}, F_tip={np.round(F_tip, 4).tolist()}, "
                 f"integral={np.round(integral, 4).tolist()}, dt={dt:.6g}, K_p={numbers(K_p)}, K_i={numbers(K_i)})")
        given = [K if isinstance(K, float) else np.array(K) for K in (K_p, K_i)]  # fresh copies, same form
        out = checks.call(pi_force_step, F_d.copy(), F_tip.copy(), integral.copy(), dt, *given, name="pi_force_step")
        exercise.refuse(where, pi_force_step, refused, "Write the PI step yourself.")
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            exercise.fail(f"{where} should return two arrays, (F_command, new_integral); got "
                          f"{type(out).__name__}. Hint: end with `return F_command, integral`.", code="not-two-arrays")
        got_command, got_new = out
        flipped, flipped_new = law(F_d, 2 * F_d - F_tip, integral, dt, K_p, K_i)
        if checks.agrees(got_command, flipped) or (checks.agrees(got_new, flipped_new)
                                                   and not checks.agrees(got_new, new)):
            exercise.fail(f"{where}: the force error has the wrong sign. It is F_e = F_d - F_tip, positive when "
                          f"the tip presses less than desired, so the command grows.", code="force-error-sign")
        if np.ndim(K_p) and not checks.agrees(got_command, command) and checks.agrees(
                got_command, F_d + np.diag(K_p) * (F_d - F_tip) + np.diag(K_i) * new):
            exercise.fail(f"{where}: with gain matrices, multiply with @ (K_p @ F_e), not elementwise.",
                          code="elementwise-gains")
        if not checks.agrees(got_new, new) and checks.agrees(got_new, integral + (F_d - F_tip)):
            exercise.fail(f"{where}, new_integral: it grew by F_e = F_d - F_tip, not by F_e * dt. Hint: add this "
                          f"step's error times dt to the integral: integral + F_e * dt.", code="integral-without-dt")
        checks.check_array(f"{where}, new_integral", got_new, new, rtol=1e-6, atol=1e-9,
                           hint="add this step's error times dt to the integral: integral + F_e * dt.")
        if not checks.agrees(got_command, command_before):  # either order of update and use is fine
            checks.check_array(f"{where}, F_command", got_command, command, rtol=1e-6, atol=1e-9,
                               hint="F_command = F_d + K_p F_e + K_i * integral; a plain-number gain k "
                                    "means k times the identity, a matrix multiplies with @.")
