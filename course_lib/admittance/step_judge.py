"""Exercise 3's judge: the student's `admittance_step`, called once per period, builds a trajectory
of the target that is compared with the exact solution; a wrong one is named by the wrong
integrator its trajectory follows. The self-check (`selfchecks.check_admittance_step`) gives it the
one fixed case, the hidden test (`course_lib.keys.admittance`) random ones; both the same judge.

    judge_admittance_step(step, cases, law, refused)   cases: dicts as `fixed_step_case` makes
    integrate(step, M_d, B_d, K_d, x_r, x0, dx0, t, f)  x_c at the times t from the student's steps
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .. import checks as _checks
from .. import exercise
from .scenes import DT, X_R
from .target import own_step

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no check.
_solve = np.linalg.solve

STEP_TOLERANCE = 0.06   # of the response's size, at 1 ms; scaled with dt / 1 ms (a first-order integrator)
PROFILES = ("step", "ramp", "sinusoid")
#: what the step's own check says when it refuses the course's code (`exercise.refuse`)
STEP_TASK = "Write the step yourself, from the target's acceleration."


def describe(value):
    """A value as a message shows what came back: its type and (the start of) its repr."""
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) < 80 else text[:77] + '...'}"


def rounded(a, digits=3):
    """Numbers as a message lists them: rounded to `digits`, as (nested) lists."""
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def show(value):
    """A number (4 significant digits) or an array (4 decimals) as the step's messages show it."""
    a = np.asarray(value, dtype=float)
    return f"{float(a):.4g}" if a.ndim == 0 else str(rounded(a, 4))


def fixed_step_case(dt=DT, axes=1):
    """The self-check: a 10 N step on a 2 kg, 20 N·s/m, 100 N/m target from rest at x_r = 0, for
    0.6 s in periods of `dt` (1 ms unless given). With `axes=2` the same on two coupled axes
    (matrices near those numbers, a step of [10, -4] N, x_r = X_R): how the controller's
    self-check tries the student's own step before it accepts the law built on it."""
    t = np.arange(int(round(0.6 / dt)) + 1) * dt
    if axes == 1:
        return dict(M_d=2.0, B_d=20.0, K_d=100.0, x_r=0.0, x0=0.0, dx0=0.0, t=t, f=np.full((len(t), 1), 10.0),
                    profile="step")
    x_r = np.array(X_R)
    return dict(M_d=np.array([[2.0, 0.4], [0.4, 1.5]]), B_d=np.array([[20.0, 4.0], [4.0, 16.0]]),
                K_d=np.array([[100.0, 20.0], [20.0, 80.0]]), x_r=x_r, x0=x_r.copy(), dx0=np.zeros(2), t=t,
                f=np.tile([10.0, -4.0], (len(t), 1)), profile="step")


def _two_arrays(got, shape, name):
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        exercise.fail(f"{name} should return a pair (x_c, dx_c), the new compliant position and velocity; got "
                      f"{describe(got)}. Hint: `return x_c, dx_c`.")
    size = int(np.prod(shape)) if shape else 1
    out = []
    for value, what in zip(got, ("x_c", "dx_c")):
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.size != size:
            exercise.fail(f"{name} returned {what} = {describe(value)}; expected {size} number(s), like the "
                          f"x_c it was given (shape {shape}). Hint: keep vectors as vectors, and use matrix "
                          "products (K_d @ (x_c - x_r)).")
        out.append(a.reshape(shape))
    return out


def integrate(step, M_d, B_d, K_d, x_r, x0, dx0, t, f, name="admittance_step"):
    """x_c at the times t built by calling `step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt)` once per
    period with the force sampled at the period's start. Numbers stay numbers for one axis."""
    x_c, dx_c = x0, dx0
    out = [np.atleast_1d(np.asarray(x0, dtype=float)).copy()]
    dt = float(t[1] - t[0])
    for k in range(len(t) - 1):
        f_k = f[k] if np.ndim(x0) else float(np.asarray(f[k]).reshape(-1)[0])
        got = _checks.call(step, x_c, dx_c, f_k, x_r, M_d, B_d, K_d, dt, name=name)
        x_c, dx_c = _two_arrays(got, np.shape(x0), name)
        if not np.ndim(x0):
            x_c, dx_c = float(x_c.reshape(-1)[0]), float(dx_c.reshape(-1)[0])
        out.append(np.atleast_1d(np.asarray(x_c, dtype=float)).copy())
        if not np.all(np.isfinite(out[-1])) or np.max(np.abs(out[-1])) > 1e6:
            break
    return np.array(out)


def _step_error(step, case, law, name="admittance_step"):
    """(largest |x_c - exact|, size of the response, the trajectory, the exact one)."""
    got = integrate(step, case["M_d"], case["B_d"], case["K_d"], case["x_r"], case["x0"], case["dx0"],
                    case["t"], case["f"], name=name)
    exact = law(case["M_d"], case["B_d"], case["K_d"], case["x_r"], case["x0"], case["dx0"], case["t"], case["f"])
    size = float(np.max(np.abs(exact - np.atleast_1d(case["x_r"]))))
    if len(got) < len(exact) or not np.all(np.isfinite(got)):
        return math.inf, size, got, exact
    return float(np.max(np.abs(got - exact))), size, got, exact


def _step_diagnosis(got, case):
    """What a wrong step most likely did, judged by which wrong integrator its trajectory `got` follows."""
    M, B, K, x_r, dt = case["M_d"], case["B_d"], case["K_d"], case["x_r"], float(case["t"][1] - case["t"][0])

    def wrong(ddx):
        def stepper(x_c, dx_c, f_e, x_r_, M_d, B_d, K_d, dt_):
            x_c, dx_c, f_e = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x_c, dx_c, f_e))
            M2, B2, K2 = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (M_d, B_d, K_d))
            a = ddx(x_c, dx_c, f_e, np.atleast_1d(np.asarray(x_r_, float)), M2, B2, K2)
            dx_new = dx_c + a * dt_
            return x_c + dx_new * dt_, dx_new
        return stepper

    def no_dt(x_c, dx_c, f_e, x_r_, M_d, B_d, K_d, dt_):
        x_c, dx_c, f_e = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x_c, dx_c, f_e))
        M2, B2, K2 = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (M_d, B_d, K_d))
        a = _solve(M2, f_e - B2 @ dx_c - K2 @ (x_c - np.atleast_1d(np.asarray(x_r_, float))))
        return x_c + dx_c + a, dx_c + a

    def fixed_dt(x_c, dx_c, f_e, x_r_, M_d, B_d, K_d, dt_):
        return own_step(x_c, dx_c, f_e, x_r_, M_d, B_d, K_d, 0.001)

    candidates = [
        (wrong(lambda x, v, f, r, M, B, K: f - B @ v - K @ (x - r)),
         "the step behaves as if M_d were 1 kg: divide by the inertia, ẍ_c = M_d⁻¹ (f_e − B_d ẋ_c − K_d (x_c − x_r)) "
         "(np.linalg.solve(M_d, ...) for a matrix)"),
        (wrong(lambda x, v, f, r, M, B, K: M @ (f - B @ v - K @ (x - r))),
         "it multiplies by M_d instead of dividing: ẍ_c = M_d⁻¹ (...), np.linalg.solve(M_d, ...)"),
        (wrong(lambda x, v, f, r, M, B, K: _solve(M, -f - B @ v - K @ (x - r))),
         "the force has the wrong sign: f_e pushes x_c along itself, ẍ_c = M_d⁻¹ (f_e − ...)"),
        (wrong(lambda x, v, f, r, M, B, K: _solve(M, f - B @ v + K @ (x - r))),
         "the spring has the wrong sign: it must pull x_c back to x_r, − K_d (x_c − x_r)"),
        (wrong(lambda x, v, f, r, M, B, K: _solve(M, f + B @ v - K @ (x - r))),
         "the damper has the wrong sign: it must slow x_c down, − B_d ẋ_c"),
        (wrong(lambda x, v, f, r, M, B, K: _solve(M, f - K @ (x - r))),
         "the damping term − B_d ẋ_c is missing"),
        (no_dt, "the step forgets the period dt: ẋ_c += ẍ_c·dt and x_c += ẋ_c·dt"),
        (fixed_dt if abs(dt - 0.001) > 1e-12 else None,
         f"the step uses dt = 0.001 s instead of the dt it is given ({dt:g} s)"),
    ]
    for candidate, why in candidates:
        if candidate is None:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                other = integrate(candidate, M, B, K, x_r, case["x0"], case["dx0"], case["t"], case["f"],
                                  name="diagnosis")
            except Exception:
                continue
        if len(other) == len(got) and np.all(np.isfinite(other)) and np.all(np.isfinite(got)):
            scale = max(float(np.max(np.abs(other - np.atleast_1d(x_r)))), 1e-9)
            if float(np.max(np.abs(got - other))) <= 0.02 * scale:
                return why
    return None


@exercise.check
def judge_admittance_step(step, cases, law, refused):
    """`step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt) -> (x_c, dx_c)` over every case (a dict of the
    target, the start, the times t and the force samples f): the trajectory built from the
    student's steps against `law` (`target.exact_response`, the exact solution of the target).
    Accepted: within STEP_TOLERANCE of the response's size (scaled with dt), any consistent
    first-order or better integrator; a missing M_d, a sign error, a missing or hard-coded dt are
    named. 0 points if `step` is, or runs, one of `refused` ({label: the course's own step})."""
    exercise.refuse("admittance_step", step, refused, STEP_TASK)
    for case in cases:
        dt = float(case["t"][1] - case["t"][0])
        error, size, got, exact = _step_error(step, case, law)
        allowed = STEP_TOLERANCE * size * max(dt / 0.001, 1.0)
        if error <= allowed:
            continue
        n = np.size(case["x_r"])
        where = (f"a {case['profile']} force on {n} ax{'is' if n == 1 else 'es'} at dt = {dt:g} s "
                 f"(M_d = {show(case['M_d'])}, B_d = {show(case['B_d'])}, K_d = {show(case['K_d'])}, "
                 f"x_r = {show(case['x_r'])}, start x_c = {show(case['x0'])}, dx_c = {show(case['dx0'])}, "
                 f"force at t = 0: {show(case['f'][0])} N, at the end: {show(case['f'][-1])} N)")
        why = _step_diagnosis(got, case)
        if math.isfinite(error):
            k = int(np.argmax(np.max(np.abs(got - exact), axis=1)))
            what = (f"at t = {case['t'][k]:.3f} s x_c was {show(got[k])} m, the exact solution {show(exact[k])} m "
                    f"(off by {error:.3g} m; accepted {allowed:.2g} m)")
        else:
            k = len(got) - 1
            what = (f"x_c ran away by t = {case['t'][k]:.3f} s, where the exact solution is {show(exact[k])} m "
                    f"(accepted: within {allowed:.2g} m of it)")
        exercise.fail(f"{len(case['t']) - 1} calls of admittance_step for {where}: {what}. "
                      + (f"Likely cause: {why}." if why else
                         "Hint: ẍ_c = M_d⁻¹ (f_e − B_d ẋ_c − K_d (x_c − x_r)), then ẋ_c += ẍ_c·dt and x_c += ẋ_c·dt."))
