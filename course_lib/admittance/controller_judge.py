"""Exercise 4's judge: the student's admittance controller of the arm, called directly with known
states and an internal model 30 % heavier than the arm (every torque against the promised law and
its typical wrong variants), then simulated under a hand's push (the yield K_d⁻¹ f, the return to
x_r, no more oscillation than the target model has).

    judge_admittance_controller(make, law_case, push_cases, law, refused, step=None, own_step_failed=False)
    law_case(args, qs, dqs, Fs)         the direct calls: the controller's arguments and the states' q, q̇, F
    states_at(model, qs, dqs, Fs, dt)   those states as the controller sees them (x, ẋ from the model,
                                        t = 0, dt, 2 dt, ...: successive periods of one run)

`law(qs, dqs, Fs, x_r, M_d, B_d, K_d, K_p, K_v, dt, mass_scale)` gives the expected torques over the
states: {"new": ..., "old": ..., <variant>: ...} (either order of stepping, and each typical
mistake that VARIANT_MESSAGES names): the recorded values in a self-check,
`course_lib.keys.admittance.controller_law_table` in a hidden test.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .. import checks as _checks
from .. import exercise
from .. import laws as _laws
from .scenes import DT, INNER_K_P, INNER_K_V, PUSH, X_R, Hand, free_arm, push_and_release
from .step_judge import describe, rounded
from .target import exact_response

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no check.
_solve = np.linalg.solve

YIELD_TOLERANCE = 0.05      # relative, on the steady yield under the push
RETURN_TOLERANCE = 0.05     # of the yield, left over 0.6 s after the release
SHAPE_TOLERANCE = 0.10      # of the yield: largest gap between the arm and the target model
MASS_SCALE = 1.3            # the internal model of the direct calls: 30 % heavier than the arm
#: what the controller's check says when it refuses the course's outer loop (`exercise.refuse`)
CONTROLLER_TASK = ("Step x_c with your admittance_step. (The inner loop course_lib.laws.position_loop_force is "
                   "welcome.)")

#: the self-check's direct calls: the joint angles, velocities and wrist forces of five states near X_R
FIXED_QS = [[0.9773827648323447, -1.9425028507659647], [1.0147384824722756, -1.9734797742759997],
            [1.0159745403715725, -1.99868576846549], [0.950181283099071, -1.9320920061172548],
            [1.0010878055990435, -1.9832094172429817]]
FIXED_DQS = [[0.0858846655960237, -0.09881073249818195], [0.23115737403546355, 0.38732239994489714],
             [0.13252593357260278, -0.2932833956386455], [0.11293673917202252, 0.35128564273920704],
             [0.15404163576844854, 0.21650438647339498]]
FIXED_FS = [[8.61330844890065, 4.221694713008199], [5.588080548567001, 9.782530085213644],
            [6.485073191497621, 6.455338837692804], [7.074110604529321, 4.87483373204112],
            [-4.335519536809763, -6.219412089239372]]

#: the typical wrong controllers (a variant of the law table each) -> what the student reads
VARIANT_MESSAGES = {
    "force_sign": "the force has the wrong sign: state.F is what the tip applies on the outside world, the force "
                  "on the robot is f_e = -state.F",
    "inner_gain": "the outer loop's stiffness is the inner loop's K_p: the target yields by K_d⁻¹ f_e, so the "
                  "step needs the target's K_d",
    "fixed_dt": "the step uses dt = 0.001 s instead of the controller's own self.dt",
    "frozen": "the compliant reference never moves: step it with the measured force every call",
    "no_feed_forward": "the inner loop's velocity term is K_v (ẋ_c − ẋ): it leaves out ẋ_c",
    "no_gravity": "the gravity torques g̃(q) = model.gravity_torques(q) are missing",
}


def states_at(model, qs, dqs, Fs, dt):
    """The states of the direct calls: joint angles `qs`, velocities `dqs`, wrist forces `Fs`, the
    tip's x and ẋ from `model` (the controller's own), out of contact, stamped t = k dt: successive
    periods of one run from t = 0, as a simulation calls the controller (one that restarts itself at
    t = 0 does so once, as in a run)."""
    return [SimpleNamespace(t=k * float(dt), q=np.asarray(q, dtype=float), dq=np.asarray(dq, dtype=float),
                            x=model.tip_position(np.asarray(q, dtype=float)),
                            dx=model.tip_velocity(np.asarray(q, dtype=float), np.asarray(dq, dtype=float)),
                            F=np.asarray(F, dtype=float), in_contact=False)
            for k, (q, dq, F) in enumerate(zip(qs, dqs, Fs))]


def law_case(args, qs, dqs, Fs, mass_scale=MASS_SCALE):
    """The direct calls of one check: the controller's arguments (x_r, M_d, B_d, K_d, K_p, K_v, dt), the
    free arm, its internal model `mass_scale` times heavier, and the states."""
    plant = free_arm()
    model = plant.internal_model(mass_scale=mass_scale)
    qs, dqs, Fs = (np.asarray(a, dtype=float) for a in (qs, dqs, Fs))
    return SimpleNamespace(args=tuple(args), qs=qs, dqs=dqs, Fs=Fs, mass_scale=float(mass_scale), plant=plant,
                           model=model, states=states_at(model, qs, dqs, Fs, args[6]))


def fixed_law_case():
    """The self-check's direct calls: coupled diagonal targets, plain-float gains, a 2 ms period."""
    args = (np.array(X_R), np.diag([1.0, 2.0]), np.diag([40.0, 60.0]), np.diag([400.0, 500.0]),
            INNER_K_P, INNER_K_V, 0.002)
    return law_case(args, FIXED_QS, FIXED_DQS, FIXED_FS)


def fixed_push_case():
    """The self-check's push: the example target at X_R, the hand's PUSH from 0.05 to 0.75 s."""
    return np.array(X_R), np.eye(2), 40.0 * np.eye(2), 400.0 * np.eye(2), Hand(PUSH, 0.05, 0.75)


def controller_name(x_r, M_d, B_d, K_d, K_p, K_v, dt):
    """How a message names the student's controller with these arguments."""
    return (f"AdmittanceController(x_r={rounded(x_r)}, M_d={rounded(M_d)}, B_d={rounded(B_d, 1)}, "
            f"K_d={rounded(K_d, 1)}, K_p={K_p!r}, K_v={K_v!r}, dt={dt!r})")


def _torques(controller, state, model, name):
    out = _checks.call(controller, state, model, name=name)
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]
    try:
        tau = np.array(out, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (2,) or not np.all(np.isfinite(tau)):
        exercise.fail(f"{name} returned {describe(out)}; expected 2 finite joint torques (N·m). Hint: "
                      "return model.gravity_torques(q) + model.jacobian(q).T @ F.")
    return tau


def _make_controller(make, args, name):
    controller = _checks.call(make, *args, name=name)
    if not callable(controller):
        exercise.fail(f"{name} should make a controller you can call as controller(state, model), got "
                      f"{describe(controller)}.")
    if callable(getattr(controller, "reset", None)):
        _checks.call(controller.reset, name=f"{name}.reset")
    return controller


def _with_own_step(step, args, states, model, order):
    """The promised law over the states with the student's own outer step (when it passed Exercise 3):
    x_c stepped by `step` each call, the inner loop on the new x_c ("new") or the last one ("old")."""
    x_r, M_d, B_d, K_d, K_p, K_v, dt = args
    x_c, dx_c = np.array(x_r, dtype=float), np.zeros(2)
    out = []
    for state in states:
        f_e = -np.asarray(state.F, dtype=float)
        old = x_c.copy(), dx_c.copy()
        stepped = _checks.call(step, x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt, name="admittance_step")
        x_c, dx_c = (np.asarray(a, dtype=float).reshape(2) for a in stepped)
        used = (x_c, dx_c) if order == "new" else old
        F = _laws.position_loop_force(used[0], state.x, state.dx, K_p, K_v, used[1])
        out.append(model.gravity_torques(state.q) + model.jacobian(state.q).T @ F)
    return np.array(out)


@exercise.check
def judge_law_calls(make, case, law, step=None, own_step_failed=False):
    """The controller called directly on the case's states: each torque the promised law (`law`'s
    "new" or "old", or the law with `step`, the student's own outer step), else its mistake named."""
    args, model, plant = case.args, case.model, case.plant
    name = controller_name(*args)
    controller = _make_controller(make, args, name)
    table = law(case.qs, case.dqs, case.Fs, *args, case.mass_scale)
    accepted = [np.asarray(table["new"]), np.asarray(table["old"])]
    if step is not None:
        accepted += [_with_own_step(step, args, case.states, model, order) for order in ("new", "old")]
    history = []
    for k, state in enumerate(case.states):
        history.append(f"x = {rounded(state.x, 4)}, F = {rounded(state.F, 2)}")
        got = _torques(controller, SimpleNamespace(**vars(state)), model, f"{name}(state, model)")
        expected = [a[k] for a in accepted]
        if any(np.allclose(got, e, rtol=1e-6, atol=1e-6) for e in expected):
            continue
        true_gravity = expected[0] - model.gravity_torques(state.q) + plant.true_model.gravity_torques(state.q)
        variants = [(np.asarray(table[v])[k], text) for v, text in VARIANT_MESSAGES.items()]
        variants.append((true_gravity, "gravity comes from the true robot, not from the controller's model: use "
                                       "model.gravity_torques"))
        why = exercise.diagnose(got, variants, rtol=1e-6, atol=1e-6)
        note = (" Your admittance_step does not pass Exercise 3's check, so your controller's x_c cannot follow "
                "the target: fix the step first." if own_step_failed and why is None else "")
        exercise.fail(
            f"{name}, called {k + 1} time(s) with states {'; '.join(history)} (each F the wrist sensor's reading, "
            f"the model 30 % heavier than the arm): it returned τ = {rounded(got, 4)} N·m, expected "
            f"{rounded(expected[0], 4)} N·m. " + (f"Likely cause: {why}." if why else
                                                  "Hint: each call, f_e = -state.F; (x_c, ẋ_c) = admittance_step(..., "
                                                  "self.dt); F = K_p (x_c − x) + K_v (ẋ_c − ẋ); τ = "
                                                  "model.gravity_torques(q) + model.jacobian(q).T @ F.") + note)


@exercise.check
def judge_push(make, case, index):
    """Run `index`: the controller for the case (x_r, M_d, B_d, K_d, hand) simulated under the hand's
    push: the steady yield within YIELD_TOLERANCE of K_d⁻¹ f, the return to x_r after the release, and
    no more oscillation or lag than the target model has (SHAPE_TOLERANCE)."""
    x_r, M_d, B_d, K_d, hand = case
    K_p, K_v = INNER_K_P, INNER_K_V
    name = controller_name(x_r, M_d, B_d, K_d, K_p, K_v, DT)
    where = f"run {index}: {name} with a hand pushing {rounded(hand.force, 2)} N from 0.05 to 0.75 s"
    controller = _make_controller(make, (x_r, M_d, B_d, K_d, K_p, K_v, DT), name)
    traj = exercise.simulated(where, push_and_release, controller, hand=hand, x_r=x_r, duration=1.4,
                              hint="the outer loop must yield along the push (f_e = -state.F) and its spring pull "
                                   "x_c back to x_r.")
    deflection = traj.x - x_r
    target = _solve(K_d, hand.force)
    size = float(np.linalg.norm(target))
    steady = deflection[(traj.t >= 0.6) & (traj.t < 0.75)].mean(axis=0)
    if not np.linalg.norm(steady - target) <= YIELD_TOLERANCE * size:
        along = float(steady @ target) / size
        hint = (" The tip moved against the push: f_e = -state.F." if along < 0 else
                " It yields far too little, as if the outer loop's stiffness were the inner loop's K_p: the "
                "step needs K_d." if abs(along) < 0.2 * size else "")
        exercise.fail(f"{where}: under the push the tip settled {rounded(1000 * steady, 2)} mm from x_r, expected the "
                      f"target's yield K_d⁻¹ f = {rounded(1000 * target, 2)} mm within {100 * YIELD_TOLERANCE:.0f} %."
                      f"{hint}")
    end = deflection[traj.t >= 1.35].mean(axis=0)
    if not np.linalg.norm(end) <= RETURN_TOLERANCE * size:
        exercise.fail(f"{where}: 0.6 s after the hand let go the tip was still {rounded(1000 * end, 2)} mm from x_r "
                      f"(a yield of {1000 * size:.2f} mm; at most {100 * RETURN_TOLERANCE:.0f} % of it may remain). "
                      "Hint: the spring − K_d (x_c − x_r) must bring x_c back to x_r once f_e is gone.")
    predicted = exact_response(M_d, B_d, K_d, x_r, x_r, np.zeros(2), traj.t, traj.hand) - x_r
    gap = np.linalg.norm(deflection - predicted, axis=1)
    if not gap.max() <= SHAPE_TOLERANCE * size:
        k = int(np.argmax(gap))
        exercise.fail(f"{where}: at t = {traj.t[k]:.3f} s the tip was {rounded(1000 * deflection[k], 2)} mm from x_r, "
                      f"the target model {rounded(1000 * predicted[k], 2)} mm (apart by {1000 * gap[k]:.2f} mm, at "
                      f"most {100 * SHAPE_TOLERANCE:.0f} % of the {1000 * size:.2f} mm yield): the response "
                      "oscillates or lags beyond what M_d ẍ_c + B_d ẋ_c + K_d (x_c − x_r) = f_e does. Hint: check "
                      "M_d and the damper in your step.")


@exercise.check
def judge_admittance_controller(make, law_case, push_cases, law, refused, step=None, own_step_failed=False):
    """`make(x_r, M_d, B_d, K_d, K_p, K_v, dt)` makes the admittance controller of the arm (a class or a
    factory of a closure). 0 points if it is, or runs, one of `refused` (the course's own outer loop);
    then `judge_law_calls` on `law_case` with `law`, and `judge_push` on each of `push_cases`.
    `step`: the student's own step, accepted in the law when it passed Exercise 3; `own_step_failed`:
    it did not, which a failed law call then says."""
    exercise.refuse("AdmittanceController", make, refused, CONTROLLER_TASK)
    judge_law_calls(make, law_case, law, step, own_step_failed)
    for index, case in enumerate(push_cases, start=1):
        judge_push(make, case, index)
