"""The judges of assignment 02's controller, exercise 3 (b) and (c).

    direct_case(F_d, K_p, K_i, dt, mass_scale, lengths, qs, Fs)   a case for calling the controller directly
    reset_case(F_d_a, F_d_b, measured_a, measured_b)              a case of two controllers called in turn
    judge_pi_controller(PIForceController, case, runs, law, refused, duration=1.5)
        judge_pi_law(PIForceController, case, law, refused)   (b) called directly: the law and its mistakes
        judge_pi_runs(PIForceController, runs, duration)      (b) in simulation: the steady force on the wall
    judge_pi_reset(PIForceController, case, law)              (c) one integral per controller, reset() clears it

`law` is part (b)'s table of torques (`force_feedback.pi_law_table` of course_lib.keys, or its
recording) or part (c)'s (`force_feedback.pi_reset_table`, shown in part (c)'s messages only: part (c)
judges the controller's state against its own calls, not its law); LAW_MISTAKES names part (b)'s wrong
variants to the student.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .. import checks, exercise
from .judges import numbers
from .scenes import CONTROL_PERIOD, START, controller_state, press, wall_plant


def torques(controller, state, model, what, flatten=False):
    """One call of the student's controller; its torques as a float array of shape (2,)
    (`flatten`: two torques in another shape are fine too, for the tests of part (c))."""
    out = checks.call(controller, state, model, name=what)
    tau = out[0] if isinstance(out, tuple) else out
    try:
        tau = np.array(tau, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if flatten and tau is not None and tau.size == 2:
        tau = tau.reshape(2)
    if tau is None or tau.shape != (2,):
        shape = "" if tau is None else f" of shape {tau.shape}" + (
            ": return a flat array (np.ravel), as joint_torques should" if tau.size == 2 else "")
        exercise.fail(f"{what} should return one torque per joint, an array of shape (2,); it returned "
                      f"{type(out).__name__}{shape} for the state t = {state.t:.4g} s, F = "
                      f"{np.round(state.F, 4).tolist()} N ({tau if tau is None else tau.tolist()}).",
                      code="torques-not-shape-2")
    if not np.all(np.isfinite(tau)):
        exercise.fail(f"{what} returned non-finite torques {tau.tolist()} for ordinary measurements "
                      f"(t = {state.t:.4g} s, F = {state.F.tolist()} N): check for a division by zero "
                      f"or an uninitialised integral.", code="non-finite-torques")
    return tau


def new_controller(PIForceController, F_d, K_p, K_i, dt):
    """The student's controller with these gains and control period, reset as `simulate` does before a run."""
    controller = checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, dt=dt, name="PIForceController")
    if callable(getattr(controller, "reset", None)):
        checks.call(controller.reset, name="reset")  # as cl.simulate does before a run
    return controller


def direct_case(F_d, K_p, K_i, dt, mass_scale, lengths, qs, Fs):
    """A controller's gains and control period, a model of the wall arm whose masses (x `mass_scale`)
    and link lengths (`lengths`) are off, and the sequence of states (joint angles `qs`, measured
    forces `Fs`, one per control period) it is called with."""
    plant = wall_plant()
    model = plant.internal_model(mass_scale=mass_scale, l1=lengths[0], l2=lengths[1])
    states = [controller_state(k * dt, q, F, plant.true_model.tip_position(q)) for k, (q, F) in enumerate(zip(qs, Fs))]
    return SimpleNamespace(F_d=F_d, K_p=K_p, K_i=K_i, dt=dt, mass_scale=mass_scale, lengths=lengths,
                           model=model, plant=plant, states=states)


#: variant of course_lib.keys.force_feedback.LAW_VARIANTS -> what the student reads
LAW_MISTAKES = {
    "no_gravity": "left out the gravity torques: tau = g~(q) + J(q)^T F_command, with g~ = "
                  "model.gravity_torques(state.q).",
    "true_model": "computed J and g~ from the real arm, not from `model`: the controller only knows its internal "
                  "model (model.jacobian(state.q), model.gravity_torques(state.q)).",
    "true_J": "computed J from the real arm (or from link lengths of its own), not from `model`: use "
              "model.jacobian(state.q).",
    "true_g": "computed g~ from the real arm, not from `model`: use model.gravity_torques(state.q).",
    "dt_1ms": "used a control period of 1 ms instead of the dt given to the constructor (self.dt): the integral "
              "grows by F_e * dt per call.",
    "default_gains": "ignored the gains K_p, K_i given to the constructor (used 0.5 and 20?): use self.K_p, self.K_i.",
    "not_transposed": "mapped F_command to joint torques with J instead of its transpose: tau = g~(q) + J(q)^T "
                      "F_command (your joint_torques of Exercise 2).",
    "sign": "has the force error the wrong way round, which turns the feedback positive: check the sign of "
            "F_e = F_d - F_tip (state.F is F_tip).",
    "no_feedforward": "left out the feedforward term: F_command = F_d + K_p F_e + K_i * integral.",
}


@exercise.check
def judge_pi_law(PIForceController, case, law, refused):
    """(b) The controller called directly on `case` (a `direct_case`) returns the torques of the
    law's table `law` ("right", either order of the integral's update); a typical mistake of the
    table is named; refused if it is or runs one of `refused`."""
    label = (f"PIForceController(F_d={numbers(case.F_d)}, K_p={case.K_p:.6g}, K_i={case.K_i:.6g}, "
             f"dt={case.dt:.6g}) called directly with a model whose masses are x {numbers(case.mass_scale)} "
             f"and link lengths {numbers(case.lengths)} m")
    controller = new_controller(PIForceController, case.F_d, case.K_p, case.K_i, case.dt)
    got = [torques(controller, state, case.model, "your controller") for state in case.states]
    exercise.refuse(label, PIForceController, refused, "Build the controller from your own joint_torques and "
                                                       "pi_force_step.")
    got = np.array(got)
    table = law(np.array([s.q for s in case.states]), np.array([s.F for s in case.states]), case.F_d, case.K_p,
                case.K_i, case.dt, np.asarray(case.mass_scale, dtype=float), np.asarray(case.lengths, dtype=float))
    if any(checks.agrees(got, right, rtol=1e-6, atol=1e-8) for right in table["right"]):
        return
    why = exercise.diagnose(got, [(wrong, why) for name, why in LAW_MISTAKES.items() for wrong in table[name]],
                            atol=1e-8)
    if why is not None:
        exercise.fail(f"{label}: your controller {why}")
    expected = table["right"][0]
    k = int(np.argmax(np.max(np.abs(got - expected), axis=1) > 1e-6 + 1e-6 * np.abs(expected).max()))
    state = case.states[k]
    history = "; ".join(f"F = {np.round(s.F, 4).tolist()}" for s in case.states[:k + 1])
    checks.check_array(
        f"{label}, call {k + 1} (t = {state.t:.6g} s, q = {np.round(state.q, 6).tolist()} rad; measured so far, "
        f"from a fresh reset: {history} N): tau", got[k], expected[k], rtol=1e-6, atol=1e-8,
        hint="tau = g~(q) + J(q)^T (F_d + K_p F_e + K_i * integral), F_e = F_d - state.F, the integral grown by "
             "F_e * self.dt per call, J and g~ from `model`.")


@exercise.check
def judge_pi_runs(PIForceController, runs, duration=1.5):
    """(b) In simulation (1 kHz), for every run (F_d, mass_scale, K_p, K_i), the steady force on the
    wall is within 2 % of F_d despite the wrong model, without oscillating (5 %)."""
    for k, (F_d, mass_scale, K_p, K_i) in enumerate(runs):
        label = (f"case {k + 1} of {len(runs)} (F_d = {np.round(F_d, 3).tolist()} N, K_p = {K_p:.6g}, "
                 f"K_i = {K_i:.6g}, model masses x {np.round(mass_scale, 4).tolist()})")
        controller = checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, name="PIForceController")
        traj = exercise.simulated(label, press, controller, mass_scale, duration,
                                  hint="if it diverges even with small gains, check the sign of F_e = F_d - F_tip: "
                                       "the wrong sign turns the feedback positive.")
        last = traj.F[traj.t >= traj.t[-1] - 0.2]
        size = float(np.linalg.norm(F_d))
        error = float(np.linalg.norm(last.mean(axis=0) - F_d)) / size
        swing = float(np.max(np.linalg.norm(last - F_d, axis=1))) / size
        if not (math.isfinite(error) and error <= 0.02 and swing <= 0.05):
            exercise.fail(
                f"{label}: over the last 0.2 s the force on the wall was {np.round(last.mean(axis=0), 3).tolist()} N "
                f"on average, {100 * error:.1f} % away from F_d (at most 2 % allowed), and up to {100 * swing:.1f} % "
                f"away at times (at most 5 %). Hint: a steady offset means the integral term is missing or "
                f"wrong; a swing means an oscillation. Compare with the open-loop run above.")


@exercise.check
def judge_pi_controller(PIForceController, case, runs, law, refused, duration=1.5):
    """(b) The controller's law called directly (`judge_pi_law`), then its force on the wall in
    simulation (`judge_pi_runs`)."""
    judge_pi_law(PIForceController, case, law, refused)
    judge_pi_runs(PIForceController, runs, duration)


def reset_case(F_d_a, F_d_b, measured_a, measured_b):
    """Part (c)'s setting: controllers A and B (desired forces `F_d_a`, `F_d_b`, the notebook's gains 0.5
    and 20, dt = 1 ms, a model 20 % heavy), fed the measured forces `measured_a`, `measured_b` one per
    call at the start pose."""
    plant = wall_plant()
    q = plant.inverse_kinematics(START)
    return SimpleNamespace(F_d_a=F_d_a, F_d_b=F_d_b, measured_a=list(measured_a), measured_b=list(measured_b),
                           mass_scale=1.2, model=plant.internal_model(mass_scale=1.2), q=q,
                           x=plant.true_model.tip_position(q), K_p=0.5, K_i=20.0, dt=CONTROL_PERIOD)


def _steps(torques):
    return torques - torques[0]


@exercise.check
def judge_pi_reset(PIForceController, case, law):
    """(c) Every controller keeps its own integral, and `reset()` clears it.

    Judged on the controller's own behaviour, not on its law, so that a mistake of the law that
    Exercise 2 or parts (a) and (b) grade (the update order, J or J^T, the sign of F_e, a missing
    dt, the gains, ...) costs nothing here. Two controllers A and B of `case` (a `reset_case`) are
    called in turn, A, B, A, B, ..., with the same joint angles and changing measured forces:

    1. each one's torques are those a fresh controller gives when called alone with the same
       measurements (else the integral is shared between controllers);
    2. they depend on the earlier measurements: at some call they differ from what a fresh
       controller gives for that measurement alone (else there is no integral: torques that never
       change, or a law without state);
    3. after A.reset(), A's measurements again give the same torques as the first time.

    `law`'s table ("A", "B": the PI law's torques over the same calls) only shows in the messages
    what the law would give.
    """
    q, x, model, K_p, K_i, dt = case.q, case.x, case.model, case.K_p, case.K_i, case.dt
    F_d_a, F_d_b, measured_a, measured_b = case.F_d_a, case.F_d_b, case.measured_a, case.measured_b
    states = {"A": [controller_state(k * dt, q, F, x) for k, F in enumerate(measured_a)],
              "B": [controller_state(k * dt, q, F, x) for k, F in enumerate(measured_b)]}
    desired = {"A": F_d_a, "B": F_d_b}
    first = checks.call(PIForceController, F_d_a.copy(), K_p=K_p, K_i=K_i, dt=dt, name="PIForceController")
    if not callable(getattr(first, "reset", None)):
        exercise.fail("PIForceController has no reset() method. simulate() calls it before every run to start the "
                      "integral from zero.", code="no-reset-method")
    second = new_controller(PIForceController, F_d_b, K_p, K_i, dt)
    checks.call(first.reset, name="reset")
    got = {"A": [], "B": []}
    for state_a, state_b in zip(states["A"], states["B"]):
        got["A"].append(torques(first, state_a, model, "your controller", flatten=True))
        got["B"].append(torques(second, state_b, model, "your controller", flatten=True))
    got = {name: np.array(values) for name, values in got.items()}
    setting = f"K_p = {K_p:g}, K_i = {K_i:g}, dt = {dt:g} s, q = {np.round(q, 6).tolist()} rad at every call"

    def run_alone(name):
        controller = new_controller(PIForceController, desired[name], K_p, K_i, dt)
        return np.array([torques(controller, state, model, "your controller", flatten=True)
                         for state in states[name]])

    alone = {name: run_alone(name) for name in ("A", "B")}
    for name in ("A", "B"):
        if not checks.agrees(got[name], alone[name], rtol=1e-6, atol=1e-8):
            exercise.fail(
                f"Two controllers, A (F_d = {numbers(F_d_a)} N) and B (F_d = {numbers(F_d_b)} N), called in turn "
                f"({setting}): {name}'s torques {np.round(got[name], 4).tolist()} N·m were not those {name} gives "
                f"called alone with the same measurements, {np.round(alone[name], 4).tolist()} N·m: {name} was "
                f"steered by the other one's force errors too, so the integral is shared between controllers "
                f"(kept at module or class level?). Keep it on the instance: self.integral = ... in reset(), and "
                f"self.integral = self.integral + ... in __call__.", code="integral-shared-between-controllers")
    table = law(q, np.array(measured_a), np.array(measured_b), F_d_a, F_d_b, K_p, K_i, dt, case.mass_scale)
    for name in ("A", "B"):
        fresh = [run_once(PIForceController, desired[name], K_p, K_i, dt, state, model) for state in states[name]]
        if any(not checks.agrees(alone[name][k], fresh[k], rtol=1e-6, atol=1e-8) for k in range(1, len(fresh))):
            continue
        exercise.fail(
            f"Controller {name} (F_d = {numbers(desired[name])} N, {setting}), fed the measured forces "
            f"{np.round([s.F for s in states[name]], 4).tolist()} N one per call after reset(), returned at every "
            f"call the torques a fresh controller returns for that one measurement: they do not depend on the force "
            f"errors before, so the controller keeps no integral. From call to call its torques should change as "
            f"the integral grows by F_e * dt: the PI law's change from the first call is J^T (K_p (F_e[k] - F_e[0]) "
            f"+ K_i (integral[k] - integral[0])) = {np.round(_steps(table[name]), 4).tolist()} N·m, yours "
            f"{np.round(_steps(alone[name]), 4).tolist()} N·m. Hint: the integral is state: keep it on self, grow it "
            f"at every call and let the torques use it.", code="keeps-no-integral")
    checks.call(first.reset, name="reset")
    again = np.array([torques(first, state, model, "your controller", flatten=True) for state in states["A"]])
    if not checks.agrees(again, got["A"], rtol=1e-6, atol=1e-8):
        exercise.fail(
            f"After reset(), controller A (F_d = {numbers(F_d_a)} N, {setting}) gave torques "
            f"{np.round(again, 4).tolist()} N·m for the same measurements, not {np.round(got['A'], 4).tolist()} as "
            f"the first time: reset() does not clear the integral, so a second simulation starts wound up with the "
            f"error of the first. Set the integral back to zero in reset().", code="reset-keeps-integral")


def run_once(PIForceController, F_d, K_p, K_i, dt, state, model):
    """The torques of a fresh (reset) controller called once, with `state`."""
    return torques(new_controller(PIForceController, F_d, K_p, K_i, dt), state, model, "your controller",
                   flatten=True)
