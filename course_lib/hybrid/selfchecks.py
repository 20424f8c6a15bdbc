"""Assignment 06's judges and self-checks of exercises 2 (selection vector, per-axis errors) and 3
(the stroke controller).

    judge_hybrid_errors(selection_vector, hybrid_errors, selection_cases, errors_cases, law, refused)
    check_hybrid_errors(selection_vector, hybrid_errors)     fixed cases in tilted frames, the recorded law
    judge_stroke_controller(StrokeController, plans, mass_scale, states, runs, law_table, refused)
    check_stroke_controller(StrokeController)                the fixed states and strokes, the recorded table

A judge does the judging and writes the messages; the self-check calls it with fixed
inputs and `recorded.law(...)` (the law's values recorded at those inputs), the hidden check
(course_lib.keys.hybrid) with random inputs, the law itself and the course's code to refuse.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .. import checks, exercise, recorded
from .scenes import (DEMO_TILT, FORCE_MEAN_BOUND, FORCE_PEAK_BOUND, F_PRESS, K_F, K_I, K_P, K_V, MASS_SCALE,
                     X_RMS_BOUND, run_stroke, stroke_metrics, stroke_reference, table_arm)

# -- exercise 2: the selection vector and the per-axis errors in the contact frame ----------------------------
AXIS_NAMES = ("x", "y", "z", "wx", "wy", "wz")
#: the self-check's cases: (force_axes, axes, s)
SELECTION_CASES = [(["z"], ("x", "y", "z"), [0, 0, 1]), (["x", "y"], ("x", "y", "z"), [1, 1, 0])]


def planar_frame(tilt):
    """R_c of a planar ([x, z]) surface tilted by `tilt` rad, rising towards +x: its columns are the
    tangent [cos, sin] and the normal [-sin, cos] in world coordinates."""
    c, s = np.cos(tilt), np.sin(tilt)
    return np.array([[c, -s], [s, c]])


def frame_about_z(angle):
    """R_c of a 3-D contact frame turned by `angle` rad about the world z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: the self-check's cases (x, x_d, f, f_d, s, R_c), none of them worked on the page: a planar tip pressing 10 N
#: into a surface tilted by 0.2 rad, a 3-D pen on a sheet turned by 0.5 rad about z, an untilted planar case
ERRORS_CASES = [([0.42, -0.27], [0.45, -0.25], [2.5, -9.0], [1.987, -9.801], [0, 1], planar_frame(0.2)),
                ([0.3, 0.5, 0.1], [0.32, 0.47, 0.0], [0.5, 1.0, 8.0], [0.0, 0.0, 10.0], [0, 0, 1], frame_about_z(0.5)),
                ([0.2, -0.1], [0.25, -0.12], [3.0, -12.0], [0.0, -10.0], [1, 0], np.eye(2))]
#: what of the public course is the answer of exercise 2 or 3 and refused: nothing (the demos'
#: controllers are other laws, named by the law table); the hidden checks add the keys' own code
REFUSED = {}


def shown(value):
    """A value as the messages show it: numbers rounded to 4 digits, anything else by repr."""
    a = np.asarray(value)
    return str(np.round(a.astype(float), 4).tolist()) if a.dtype.kind in "iufb" else repr(value)


def errors_variants(x, x_d, f, f_d, s, R_c, expected):
    """(value, why) of the typical wrong per-axis errors at these inputs (`exercise.diagnose`)."""
    S = np.asarray(s, dtype=float)
    R = np.asarray(R_c, dtype=float)
    X, XD, FF, FD = (np.asarray(v, dtype=float) for v in (x, x_d, f, f_d))
    df, dx = R.T @ (FF - FD), R.T @ (X - XD)
    return [
        (S * (FF - FD) + (1 - S) * (X - XD),
         "the errors are taken along the world axes: s selects axes of the contact frame, so rotate the "
         "differences into it first, R_c^T (f - f_d) and R_c^T (x - x_d) (R_c's columns are the contact axes "
         "in world coordinates)."),
        (S * (R @ (FF - FD)) + (1 - S) * (R @ (X - XD)),
         "the differences are rotated with R_c: world to contact frame is R_c^T (R_c's columns are the contact "
         "axes in world coordinates)."),
        (R.T @ (S * (FF - FD) + (1 - S) * (X - XD)),
         "the selection is applied before the rotation: rotate the differences into the contact frame, then "
         "select with s there."),
        (-expected, "the errors have the wrong sign: they are measured minus desired, f - f_d and x - x_d "
                    "(the opposite of 02's F_e = F_d - F)."),
        ((1 - S) * df + S * dx, "s is inverted: s_j = 1 selects the force error along contact axis j, "
                                "s_j = 0 the position error."),
        (-S * df + (1 - S) * dx, "the force errors have the wrong sign: f - f_d, measured minus desired."),
        (S * df - (1 - S) * dx, "the position errors have the wrong sign: x - x_d, measured minus desired."),
        (df + dx, "every axis mixes both errors: multiply the force error by s and the position error by (1 - s), "
                  "element by element."),
    ]


@exercise.check
def judge_hybrid_errors(selection_vector, hybrid_errors, selection_cases, errors_cases, law, refused):
    """Exercise 2: `selection_vector(force_axes, axes)` on `selection_cases` ((force_axes, axes, s)),
    `hybrid_errors(x, x_d, f, f_d, s, R_c)` on `errors_cases` against `law` (keys.hybrid.contact_errors or
    its recording); `refused` ({label: object}) the course's own code, refused by identity."""
    exercise.refuse("hybrid_errors", hybrid_errors, refused,
                    "Write the per-axis errors yourself, from s, R_c, x - x_d and f - f_d.")
    for force_axes, axes, expected in selection_cases:
        where = f"selection_vector({force_axes!r}, {axes!r})"
        got = checks.call(selection_vector, force_axes, axes, name="selection_vector")
        if checks.agrees(got, [1 - e for e in expected]):
            exercise.fail(f"{where} returned {np.asarray(got).tolist()}, expected {expected}: s is inverted. s_j = 1 "
                          "marks a force-controlled axis, s_j = 0 a motion-controlled one.")
        checks.check_array(where, got, expected, hint="1 on every axis named in force_axes, 0 elsewhere, in the "
                                                      "order of axes.")
    for x, x_d, f, f_d, s, R_c in errors_cases:
        where = (f"hybrid_errors(x={shown(x)}, x_d={shown(x_d)}, f={shown(f)}, f_d={shown(f_d)}, s={shown(s)}, "
                 f"R_c={shown(R_c)})")
        got = checks.call(hybrid_errors, x, x_d, f, f_d, s, R_c, name="hybrid_errors")
        expected = law(x, x_d, f, f_d, s, R_c)
        if not checks.agrees(got, expected):
            why = exercise.diagnose(got, errors_variants(x, x_d, f, f_d, s, R_c, expected))
            if why is not None:
                exercise.fail(f"{where} returned {shown(np.asarray(got, dtype=float))}, expected {shown(expected)}: "
                              f"{why}")
        checks.check_array(where, got, expected, hint="s ⊙ R_c^T (f - f_d) + (1 - s) ⊙ R_c^T (x - x_d): rotate "
                                                      "into the contact frame, then select; one number per axis.")


@exercise.check
def check_hybrid_errors(selection_vector, hybrid_errors):
    """Exercise 2's self-check: a tilted planar surface, a turned 3-D sheet and an untilted case, against the
    recorded values of the law (the hidden test, course_lib.keys.hybrid, draws random 2-D and 3-D frames,
    plain-float lists and arrays, s as ints, an int array or a float array)."""
    law = recorded.law("hybrid.contact_errors")
    judge_hybrid_errors(selection_vector, hybrid_errors, SELECTION_CASES, ERRORS_CASES, law, REFUSED)
    print("Self-check passed: the errors in the tilted and the turned contact frames agree with the law.")


# -- exercise 3: the stroke controller -------------------------------------------------------------------
#: the self-check's two controllers of the direct calls: (F_d, K_p, K_v, K_f, K_i, dt)
LAW_PLANS = [((0.0, -10.0), 2000.0, 60.0, 0.5, 20.0, 0.002), ((0.0, -6.0), 1500.0, 40.0, 0.8, 30.0, 0.0005)]
#: the self-check's two strokes: (F_d, tilt, mass_scale, gains (K_p, K_v, K_f, K_i), dt)
SIMULATION_CASES = [((0.0, -F_PRESS), 0.0, MASS_SCALE, (K_P, K_V, K_F, K_I), 0.001),
                    ((0.0, -F_PRESS), DEMO_TILT, MASS_SCALE, (K_P, K_V, K_F, K_I), 0.002)]
#: the direct calls: (which controller, reset() before this call)
CALL_ORDER = [(0, False), (1, False), (0, False), (1, False), (0, True), (1, False), (0, False), (1, False)]

#: wrong laws of exercise 3 (course_lib.keys.hybrid.STROKE_VARIANTS) -> what the student reads
STROKE_MISTAKES = {
    "s_inverted": "force control along the stroke and motion control along z: s is inverted. On the table, x is "
                  "free (motion control, s_x = 0) and z is blocked (force control, s_z = 1).",
    "open_loop": "the force loop ignores the measured force: F_command,z = F_d,z alone is open loop; add K_f F_e + "
                 "K_i ∫F_e dt with F_e = F_d - F.",
    "force_sign": "the force error has the wrong sign: F_e = F_d - F (F is the force the tip applies on the table).",
    "motion_sign": "the position error has the wrong sign: the motion loop pulls with K_p (x_d - x).",
    "no_gravity": "gravity compensation is missing: add model.gravity_torques(state.q).",
    "not_transposed": "the force maps to joint torques through the transpose: tau = g + J^T F.",
    "dt_1ms": "the integral used dt = 0.001 s instead of this controller's dt = {dt!r} s (self.dt).",
    "no_damping": "the damping term K_v (dx_d - dx) of the motion loop is missing.",
    "no_feedforward": "the feed-forward F_d of the force loop is missing: F_force = F_d + K_f F_e + K_i ∫F_e dt.",
}
STROKE_LAW = ("tau = g~ + J~^T ((1 - s) F_motion + s F_force) with s = [0, 1], F_motion = K_p (x_d - x) + "
              "K_v (dx_d - dx), F_force = F_d + K_f F_e + K_i ∫F_e dt, F_e = F_d - F, g~ and J~ from model.")


def law_state(x_tip, dq, F, t):
    """A state of the arm over the (flat) table, in contact, with its tip at `x_tip` ([x, z], m), joint
    velocities `dq` (rad/s), measured force `F` (N) at time `t` (s)."""
    plant = table_arm()
    q = plant.inverse_kinematics(x_tip)
    model = plant.true_model
    return SimpleNamespace(t=t, q=np.array(q), dq=np.array(dq, float), x=model.tip_position(q),
                           dx=model.tip_velocity(q, dq), F=np.array(F, float), in_contact=True)


def lesson_law_states(count=len(CALL_ORDER)):
    """The self-check's states of the direct calls: q near the stroke's poses, small velocities, forces
    with a clear error on both axes, times inside the stroke (so x_d and dx_d are not constant)."""
    return [law_state([0.5 + 0.05 * k, -0.28 - 0.002 * k], [0.1 - 0.05 * k, -0.2], [1.0 - 0.5 * k, -7.0 - k],
                      0.6 + 0.2 * k) for k in range(count)]


def _copy(state):
    return SimpleNamespace(**{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(state).items()})


def _is_numbers(value):
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _law_calls(StrokeController, plans, mass_scale, states, law_table, refused):
    """Call two of the student's controllers directly, interleaved, with a reset() of one in between,
    with an internal model heavier or lighter than the plant; compare every torque with the law's
    (`law_table`: course_lib.keys.hybrid.stroke_law_table or its recording), the integral updated
    before or after its use."""
    plant = table_arm()
    model = plant.internal_model(mass_scale=mass_scale)   # stroke_law_table builds the same from mass_scale
    controllers, names = [], []
    for F_d, K_p, K_v, K_f, K_i, dt in plans:
        name = (f"StrokeController(stroke_reference, F_d={list(F_d)!r}, K_p={K_p!r}, K_v={K_v!r}, K_f={K_f!r}, "
                f"K_i={K_i!r}, dt={dt!r})")
        controllers.append(exercise.construct(name, StrokeController, stroke_reference, np.array(F_d), K_p, K_v,
                                              K_f, K_i, dt, refused=refused, task="Write the hybrid law yourself.",
                                              usage="controller(state, model)", call_name="StrokeController"))
        names.append(name)
    table = law_table(np.array([[*F_d, K_p, K_v, K_f, K_i, dt] for F_d, K_p, K_v, K_f, K_i, dt in plans], dtype=float),
                      np.array([s.t for s in states]), np.array([s.q for s in states]),
                      np.array([s.dq for s in states]), np.array([s.F for s in states]),
                      np.array(CALL_ORDER, dtype=float), mass_scale)
    for k, ((which, reset_first), state) in enumerate(zip(CALL_ORDER, states)):
        controller, name, dt = controllers[which], names[which], plans[which][-1]
        if reset_first and callable(getattr(controller, "reset", None)):
            checks.call(controller.reset, name=f"{name}.reset")
        got = checks.call(controller, _copy(state), model, name=f"{name}(state, model)")
        # the integral updated before its use (as 02's PI step) or after: both are the law
        if checks.agrees(got, table["right"][k]) or checks.agrees(got, table["later"][k]):
            continue
        where = (f"{name}: call {k + 1} (t = {state.t:.3f} s, q = {np.round(state.q, 4).tolist()} rad, "
                 f"dq = {np.round(state.dq, 4).tolist()} rad/s, F = {np.round(state.F, 3).tolist()} N, an "
                 f"internal model with link masses {model.params.m1:.3f} kg)")
        variants = [(table[variant][k], text.format(dt=dt)) for variant, text in STROKE_MISTAKES.items()
                    if not (variant == "dt_1ms" and dt == 0.001)]
        why = exercise.diagnose(got, variants) or STROKE_LAW
        got_shown = np.round(np.asarray(got, dtype=float), 4).tolist() if _is_numbers(got) else repr(got)
        exercise.fail(f"{where} returned {got_shown} N·m, expected {np.round(table['right'][k], 4).tolist()} N·m. "
                      f"{why}")


@exercise.check
def judge_stroke_controller(StrokeController, plans, mass_scale, states, runs, law_table, refused):
    """Exercise 3: `StrokeController(reference, F_d, K_p, K_v, K_f, K_i, dt)`, motion along x and force
    along z.

    First its law, called directly: one controller per row of `plans` ((F_d, K_p, K_v, K_f, K_i, dt)),
    interleaved over `states` as CALL_ORDER says, a reset() in between, an internal model of masses x
    `mass_scale`, against `law_table` (keys.hybrid.stroke_law_table or its recording). Then one table
    stroke in simulation per row of `runs` ((F_d, tilt, mass_scale, (K_p, K_v, K_f, K_i), dt)): over
    the stroke x must track with an RMS error below 3 mm, and F_z stay within 5 % of F_d,z on average
    and 25 % at every instant. `refused` ({label: object}): the course's own code, by identity."""
    exercise.refuse("StrokeController", StrokeController, refused, "Write the hybrid law yourself.")
    _law_calls(StrokeController, plans, mass_scale, states, law_table, refused)
    for k, (F_d, tilt, scale, (K_p, K_v, K_f, K_i), dt) in enumerate(runs):
        label = (f"run {k + 1} of {len(runs)} (F_d = {list(F_d)!r} N, table tilt {tilt:+.4f} rad, internal model "
                 f"masses x {scale:.3f}, K_p = {K_p!r}, K_v = {K_v!r}, K_f = {K_f!r}, K_i = {K_i!r}, dt = {dt} s)")
        controller = checks.call(StrokeController, stroke_reference, np.array(F_d), K_p, K_v, K_f, K_i, dt,
                                 name="StrokeController")
        traj = exercise.simulated(label, run_stroke, controller, tilt=tilt, mass_scale=scale, control_rate=1.0 / dt)
        m = stroke_metrics(traj, F_d)
        f = abs(F_d[1])
        problems = []
        if not m["x_rms"] <= X_RMS_BOUND:
            problems.append(f"x tracked the stroke with an RMS error of {1000 * m['x_rms']:.2f} mm (at most "
                            f"{1000 * X_RMS_BOUND:g} mm)")
        if not m["force_mean_error"] <= FORCE_MEAN_BOUND * f:
            problems.append(f"F_z was {m['force_mean_error']:.2f} N from F_d,z on average (at most "
                            f"{FORCE_MEAN_BOUND * f:.2f} N, 5 %)")
        if not m["force_peak_error"] <= FORCE_PEAK_BOUND * f:
            problems.append(f"F_z was up to {m['force_peak_error']:.2f} N from F_d,z (at most "
                            f"{FORCE_PEAK_BOUND * f:.2f} N, 25 %)")
        if problems:
            exercise.fail(f"{label}: over the stroke " + "; ".join(problems) + ". Hint: motion control along x "
                          "(s_x = 0), force control along z (s_z = 1) with the measured force fed back.")


@exercise.check
def check_stroke_controller(StrokeController):
    """Exercise 3's self-check: the law on the fixed states with a 20 % heavy model (the recorded
    torques of course_lib.keys.hybrid.stroke_law_table), then a flat and a 0.03 rad stroke with
    F_d = [0, -10] N (the hidden test, course_lib.keys.hybrid, draws states, gains, F_d, tilt and
    model error)."""
    judge_stroke_controller(StrokeController, LAW_PLANS, MASS_SCALE, lesson_law_states(), SIMULATION_CASES,
                            recorded.law("hybrid.stroke_law_table"), REFUSED)
    print("Self-check passed: your law matches the course's on fixed states, and the stroke on a flat and a "
          "tilted table stays within the bounds.")
