"""Assignment 07's direct calls of a student's controller: the states it is handed, the force it
returns, and the PI loops of exercise 2 called alone, in turn with a second controller and after
reset() (`pi_direct_calls`, shared by both loops; what differs between them is in `LOOPS`).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .. import checks, exercise

NAN = float("nan")

#: What the two force loops of exercise 2 tell a student: the law (`hint`), what the direct calls
#: read (`shape_hint`), the closed loop's hint, and whether the loop also runs with its foot lifted.
LOOPS = {
    "GroundForcePI": SimpleNamespace(
        hint="estimate = k (neutral - leg_length) + model.params.foot_mass * G with the neutral of "
             "the previous call, e = f_d - estimate, I += e * period, neutral = (K_p e + K_i I) / k, "
             "u = k (neutral - leg_length)",
        shape_hint="return np.array([u]); state.leg_velocity, state.F and state.ground_force are NaN "
                   "in this test: the law reads state.leg_length only.",
        closed_hint="e = f_d - estimate, estimate = k (neutral - leg_length) + foot weight, and the "
                    "integral grows by e * period.",
        lifted=False),
    "MeasuredForcePI": SimpleNamespace(
        hint="e = f_d - state.ground_force, I += e * period, neutral = (K_p e + K_i I) / k, "
             "u = k (neutral - leg_length)",
        shape_hint="return np.array([u]); state.leg_velocity is NaN in this test: the law reads "
                   "state.ground_force and state.leg_length.",
        closed_hint="e = f_d - state.ground_force, and the integral grows by e * period.",
        lifted=True),
}


def scalar(out):
    """The one force a controller (or law) returned: np.array([u]), [u], u or (u, log)."""
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]
    try:
        array = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return out
    return array.reshape(1) if array.size == 1 else array


def leg_state(t, leg_length, in_contact=None, leg_velocity=NAN, ground_force=NAN):
    """A controller's state for a direct call: what the law may read; the rest NaN. With a
    `ground_force`, F = [-ground_force] (the force on the ground, world frame) and in_contact
    follows it."""
    if in_contact is None:
        in_contact = bool(ground_force > 0) if not math.isnan(ground_force) else True
    return SimpleNamespace(t=t, q=np.array([leg_length]), dq=np.array([NAN]), x=np.array([NAN]), dx=np.array([NAN]),
                           F=np.array([-ground_force]), in_contact=in_contact, leg_length=float(leg_length),
                           leg_velocity=leg_velocity, ground_force=float(ground_force), hip_height=NAN)


def pi_law(outputs, variants):
    """A PI loop's law for `judge_force_pi`: `outputs(steps, params, update_first)`, the forces it
    commands, and `variants(steps, params)`, [(forces, message)] of its typical mistakes."""
    return SimpleNamespace(outputs=outputs, variants=variants)


def pi_label(name, f_d, K_p, K_i, k, period, foot_mass):
    """How a message names a PI controller of exercise 2 and the model it is called with."""
    return (f"{name}(f_d={f_d:.4g}, K_p={K_p:.4g}, K_i={K_i:.4g}, k={k:.4g}, period={period:g}) "
            f"with a model foot mass of {foot_mass:.4g} kg")


def pi_direct_calls(cls, name, spec, law, model, foot_mass, first, second):
    """The PI class `cls` (the notebook's `name`) called directly: alone, in turn with a second
    controller, and after reset(), each output against `law` (see `judge_force_pi`).
    `first`, `second`: (params, steps [(leg_length, ground_force)])."""
    runs = [(params, steps, [law.outputs(steps, params, o) for o in (True, False)]) for params, steps in
            (first, second)]
    calls = SimpleNamespace(cls=cls, name=name, spec=spec, law=law, model=model, foot_mass=foot_mass)
    _pi_feed(calls, [(None, *runs[0])], "")
    one, two = _pi_new(cls, name, runs[0][0]), _pi_new(cls, name, runs[1][0])
    _pi_feed(calls, [(one, *runs[0]), (two, *runs[1])], "interleaved")
    checks.call(one.reset, name=f"{name}.reset")
    _pi_feed(calls, [(one, *runs[0])], "reset")


def _pi_new(cls, name, params):
    controller = checks.call(cls, *params, name=name)
    if not callable(getattr(controller, "reset", None)):
        exercise.fail(f"{name} has no reset() method: simulate() calls it before every run.")
    checks.call(controller.reset, name=f"{name}.reset")
    return controller


def _pi_feed(calls, runs, how):
    """Feed each (controller, params, steps, candidate outputs) its steps, the controllers taking
    turns; compare every output with the law. `how`: "" (alone), "interleaved" or "reset"."""
    runs = [(_pi_new(calls.cls, calls.name, params) if c is None else c, params, steps, candidates)
            for c, params, steps, candidates in runs]
    outputs = [[] for _ in runs]
    for n in range(max(len(steps) for _, _, steps, _ in runs)):
        for out, (controller, params, steps, _) in zip(outputs, runs):
            if n < len(steps):
                state = leg_state(n * params[4], steps[n][0], ground_force=steps[n][1])
                out.append(scalar(checks.call(controller, state, calls.model, name=f"your {calls.name}")))
    for out, (_, params, steps, candidates) in zip(outputs, runs):
        _pi_compare(calls, out, candidates, steps, params, how)


def _pi_compare(calls, got, candidates, steps, params, how):
    label = pi_label(calls.name, *params, calls.foot_mass) + {
        "": "", "interleaved": ", called in turn with a second controller", "reset": ", after reset()"}[how]
    for n, value in enumerate(got):   # numbers of the right shape first
        checks.check_array(f"{label}: call {n + 1}", value, [candidates[0][n]], rtol=1e9, atol=1e9,
                           hint=calls.spec.shape_hint)
    values = np.array([float(np.ravel(v)[0]) for v in got])
    if any(np.allclose(values, c, rtol=1e-6, atol=1e-9) for c in candidates):
        return
    n = next(n for n in range(len(values))
             if not any(np.isclose(values[n], c[n], rtol=1e-6, atol=1e-9) for c in candidates))
    if how == "interleaved":
        hint = ("alone it gave the law's forces, but not in turn with a second controller: keep the neutral and "
                "the integral on the instance (self.neutral, self.integral), not in the class or the module")
    elif how == "reset":
        hint = "reset() must set the neutral and the integral back to 0"
    else:
        hint = exercise.diagnose(values, calls.law.variants(steps, params)) or calls.spec.hint
    measured = not math.isnan(steps[0][1])
    now = f"leg_length = {steps[n][0]:.5f} m" + (f", ground_force = {steps[n][1]:.4f} N" if measured else "")
    history = f"the leg lengths from reset: {[round(x, 5) for x, _ in steps[:n + 1]]}" + (
        f" m, the ground forces {[round(f, 4) for _, f in steps[:n + 1]]} N" if measured else "")
    exercise.fail(f"{label}: call {n + 1} with {now} ({history}) returned u = {values[n]:.6g} N, expected "
                  f"{candidates[0][n]:.6g} N. Hint: {hint}.")
