"""Assignment 03 (impedance control): the judges of Exercise 4, the impedance controller.

    judge_stiffness(impedance_controller, cases, law, refused, model, states)    the static law, steady pushes
    judge_force_step(impedance_controller, cases, law, refused, model, states)   the whole law, a force step

Both first call the student's controller directly at known states (`states`: joint offsets from
the pose of x_r and joint velocities) with an internal model that is not the arm (`model`: the
options of `plant.internal_model`) and compare its torques with
`model.gravity_torques(q) + model.jacobian(q).T @ law(x, dx, x_r, B_d, K_d)`, naming the typical
mistakes; only then do they simulate it. `law` is form 1's force: `virtual_force` in the
self-checks, `course_lib.keys.laws.impedance_force` in the hidden tests.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .. import checks, exercise, laws
from .judges import WRITE_IT, rounded
from .scenes import force_step, free_arm, predicted_deflection, promised_model, step_metrics

_inv, _solve = np.linalg.inv, np.linalg.solve

STIFFNESS_TOLERANCE = 0.05   # relative, on the measured stiffness matrix
OVERSHOOT_TOLERANCE = 3.0    # percentage points
PULL_BACK = "the spring must pull the tip back towards x_r: the virtual force is -K_d (x - x_r)."
LAW = ("τ = model.gravity_torques(q) + model.jacobian(q).T @ (-B_d @ state.dx - K_d @ (state.x - x_r)), "
       "everything from the `model` the controller is given")


def virtual_force(x, dx, x_r, B_d, K_d):
    """The force of form 1 at rest in the target's terms: -(B_d dx + K_d (x - x_r)), section 2's
    target behaviour with no inertia term (laws.target_force): the self-checks' law."""
    return -laws.target_force(x, dx, np.zeros_like(np.asarray(x, dtype=float)), x_r, 0.0, B_d, K_d)


def internal_model(plant, options):
    """The controller's internal model for the direct calls (other masses and link lengths than the
    arm: `options` of `plant.internal_model`), and how a message describes it."""
    model = plant.internal_model(**options)
    scale = np.broadcast_to(options["mass_scale"], (2,))
    what = (f"an internal model whose link masses are {rounded(scale, 3)} times the arm's and whose links are "
            f"l1 = {options['l1']:.4f} m, l2 = {options['l2']:.4f} m long")
    return model, what


def _make(impedance_controller, K_d, B_d, x_r):
    controller = checks.call(impedance_controller, np.array(K_d, dtype=float), np.array(B_d, dtype=float),
                             list(x_r), name=getattr(impedance_controller, "__name__", "impedance_controller"))
    if not callable(controller):
        exercise.fail(f"impedance_controller(K_d, B_d, x_r) should return a controller function "
                      f"controller(state, model) -> tau, got a {type(controller).__name__}. "
                      "Hint: define the controller inside and `return` it.")
    if callable(getattr(controller, "reset", None)):
        checks.call(controller.reset, name="your controller's reset")
    return controller


def _torques(controller, q, dq, model):
    x, dx = model.tip_position(q), model.jacobian(q) @ dq
    state = SimpleNamespace(t=0.0, q=q.copy(), dq=dq.copy(), x=x.copy(), dx=dx.copy(),
                            F=np.zeros(2), in_contact=False)
    out = checks.call(controller, state, model, name="your controller")
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]   # (tau, {"name": value}) logs values in simulate
    try:
        tau = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (2,):
        exercise.fail(f"your controller should return one torque per joint, an array of shape (2,); it returned "
                      f"{out!r}. Hint: model.jacobian(q).T @ force gives the two torques.")
    return tau, x, dx


def _close(got, expected):
    return checks.agrees(got, expected, rtol=1e-6, atol=1e-6)


def _check_law(impedance_controller, K_d, B_d, x_r, law, refused, options, states, moving):
    """Call the controller at known states with a model that is not the arm; its torques must be
    model.gravity_torques(q) (or model.bias_torques(q, dq)) + model.jacobian(q).T @ law(...)."""
    plant = free_arm()
    model, what = internal_model(plant, options)
    true = plant.true_model
    controller = _make(impedance_controller, K_d, B_d, x_r)
    exercise.refuse("your controller", controller, refused, WRITE_IT)
    x_r = np.asarray(x_r, dtype=float)
    q_r = plant.inverse_kinematics(x_r)
    for offset, speed in zip(*states):
        q, dq = q_r + offset, (np.asarray(speed, dtype=float) if moving else np.zeros(2))
        tau, x, dx = _torques(controller, q, dq, model)
        J, g = model.jacobian(q), model.gravity_torques(q)
        F = law(x, dx, x_r, B_d, K_d)
        expected = g + J.T @ F
        if _close(tau, expected) or (moving and _close(tau, model.bias_torques(q, dq) + J.T @ F)):
            continue
        where = (f"your controller at q = {rounded(q, 4)} rad, dq = {rounded(dq, 4)} rad/s (state.x = "
                 f"{rounded(x, 4)} m, state.dx = {rounded(dx, 4)} m/s), for K_d = {rounded(K_d, 2)} N/m, "
                 f"B_d = {rounded(B_d, 2)} N·s/m, x_r = {rounded(x_r, 4)} m and {what}")
        shown = f"returned {rounded(tau, 4)} N·m, expected {rounded(expected, 4)} N·m"
        e = x - x_r
        J_true, g_true = true.jacobian(q), true.gravity_torques(q)
        variants = [   # (torques of a typical mistake, what it is, its diagnosis code for instructor/stats.py)
            (g + J.T @ (-B_d @ dx + K_d @ e), PULL_BACK, "spring-sign"),
            (J.T @ F, "it left out the gravity torques: add model.gravity_torques(q).", "no-gravity"),
            (J.T @ F - g, "it subtracts the gravity torques: add model.gravity_torques(q), the torques that hold "
                          "the arm up.", "gravity-subtracted"),
        ] + [(g_ + J_.T @ F, "it computes with the real arm's equations (course_lib's planar_* functions, a plant "
                             "of its own, ...), not with the internal model: use the `model` the controller is "
                             "given, model.jacobian(q) and model.gravity_torques(q).", "real-arm-model")
             for J_, g_ in ((J_true, g_true), (J, g_true), (J_true, g))]
        if moving:
            variants.append((g + J.T @ (-K_d @ e), "it leaves out the damping: the virtual force is "
                             "-B_d ẋ - K_d (x - x_r), with ẋ = state.dx.", "no-damping"))
        for candidate, why, code in variants:
            if _close(tau, candidate):
                exercise.fail(f"{where}: {shown}; {why}", code=code)
        # the gains it is given must matter: the same state with doubled gains
        for name, K2, B2 in (("K_d", 2 * K_d, B_d), ("B_d", K_d, 2 * B_d))[:2 if moving else 1]:
            other, _, _ = _torques(_make(impedance_controller, K2, B2, x_r), q, dq, model)
            if _close(other, tau):
                exercise.fail(f"{where}: {shown}; with {name} doubled it returns the same torques, so it ignores "
                              f"the {name} it is given: use the parameters of impedance_controller(K_d, B_d, x_r), "
                              "not numbers of your own.", code=f"ignores-{name.lower().replace('_', '-')}")
        diagonal = (np.diag(np.diag(K_d)), np.diag(np.diag(B_d)))
        for K_, B_ in ((diagonal[0], B_d), (K_d, diagonal[1]), diagonal):
            if _close(tau, g + J.T @ law(x, dx, x_r, B_, K_)):
                exercise.fail(f"{where}: {shown}; it uses only the diagonal of K_d or B_d: they are full matrices "
                              "(the axes are coupled); multiply with @, K_d @ (state.x - x_r).", code="diagonal-only")
        checks.check_array(f"{where}: torques (N·m)", tau, expected, rtol=1e-6, atol=1e-6, hint=LAW + ".")


def _run(impedance_controller, K_d, B_d, x_r, force, duration, what):
    controller = _make(impedance_controller, K_d, B_d, x_r)
    return exercise.simulated(what, force_step, free_arm(), controller, x_r, force, duration=duration,
                              hint=f"if the tip ran away from x_r, {PULL_BACK}")


def _rest_pose(controller, plant, force, q_start):
    """The joint angles where the real arm, pushed by `force`, rests under the controller's torques at
    rest: tau(q) + J(q)^T force = g(q) (the statics; Newton's method from `q_start`, where a simulation
    of the push ended), or None if there is none near. The controller is called at rest (dq = 0) with
    the model `simulate` gives it, the arm's own."""
    model = plant.true_model

    def residual(q):
        tau, _, _ = _torques(controller, q, np.zeros(2), model)
        return tau + model.jacobian(q).T @ force - model.gravity_torques(q)

    q, step = np.array(q_start, dtype=float), 1e-7
    for _ in range(30):
        r = residual(q)
        slope = np.column_stack([(residual(q + step * e) - r) / step for e in np.eye(2)])
        try:
            dq = _solve(slope, -r)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(dq)) or np.max(np.abs(dq)) > 0.5:
            return None
        q = q + dq
        if np.max(np.abs(dq)) < 1e-11:
            return q
    return q if np.max(np.abs(residual(q))) < 1e-8 else None


#: the arm comes to rest if its energy about the rest pose over the last 0.2 s of the push is at most this
#: share of what it was 0.5 s earlier (an undamped arm keeps ~100 %, 2 % of the asked damping leaves ~85 %)
DRAINING = 0.95


def _comes_to_rest(traj, plant, q_rest, K_d, force, what):
    """The simulated arm is coming to rest at `q_rest`: its energy about it, 1/2 e^T K_d e + 1/2 v^T Λ v
    (e the tip's distance from where it rests, v its velocity, Λ the arm's inertia there), drains between
    0.8-1.0 s and 1.3-1.5 s of the push, or is already negligible (below 1e-6 of the push's 1/2 f^T K_d⁻¹ f)."""
    e, v = traj.x - plant.true_model.tip_position(q_rest), traj.dx
    Lambda = plant.true_model.task_space_inertia(q_rest)
    energy = 0.5 * np.einsum("ti,ij,tj->t", e, K_d, e) + 0.5 * np.einsum("ti,ij,tj->t", v, Lambda, v)
    end = traj.t[-1]
    before = float(np.mean(energy[(traj.t >= end - 0.7) & (traj.t < end - 0.5)]))
    last = float(np.mean(energy[traj.t >= end - 0.2]))
    scale = 0.5 * float(force @ _solve(K_d, force))
    if last <= 1e-6 * scale or last <= DRAINING * before:
        return
    exercise.fail(f"{what}: the arm never comes to rest: its energy about the pose where the push and the spring "
                  f"balance stayed at {1000 * before:.3g} mJ, then {1000 * last:.3g} mJ half a second later, so there "
                  f"are no steady deflections to measure the stiffness from. Hint: a spring alone oscillates for "
                  f"ever; the damping term -B_d ẋ (ẋ = state.dx) makes it settle.")


def _measure_stiffness(impedance_controller, K_d, B_d, x_r, push):
    """Push the tip with `push` newtons along x, then along z, in simulation; the deflections where the
    pushed arm comes to rest must give back the stiffness matrix `K_d` within 5 %.

    Where it rests is the statics of the arm under the controller's torques (`_rest_pose`), found from
    where the simulated push ended, not the deflection at a fixed time: so a correct spring keeps its
    points whatever the damping (an arm damped more than B_d is still creeping at 1.5 s; the other cell
    grades the damping) and whatever the draw, as long as the arm does come to rest (`_comes_to_rest`:
    an undamped spring never does)."""
    label = f"K_d = {rounded(K_d, 1)} N/m, B_d = {rounded(B_d, 1)} N·s/m, x_r = {rounded(x_r)} m"
    plant, x_ref = free_arm(), np.asarray(x_r, dtype=float)
    columns = []
    for axis, name in ((0, "x"), (1, "z")):
        force = np.zeros(2)
        force[axis] = push
        what = f"pushing the tip with {push:g} N along {name} ({label})"
        traj, deflection = _run(impedance_controller, K_d, B_d, x_r, force, 1.5, what)
        if np.max(np.abs(deflection)) > 0.2:
            exercise.fail(f"{what}: the tip ran {np.max(np.abs(deflection)):.2f} m away from x_r instead of "
                          f"settling near K_d⁻¹ f = {rounded(1000 * _solve(K_d, force), 2)} mm. Hint: {PULL_BACK}")
        q_rest = _rest_pose(_make(impedance_controller, K_d, B_d, x_r), plant, force, traj.q[-1])
        if q_rest is None:
            exercise.fail(f"{what}: the arm has no rest pose near where the simulation ended (tip "
                          f"{rounded(1000 * deflection[-1], 3)} mm from x_r after 1.5 s): at rest your torques do not "
                          f"balance the push and gravity anywhere near. Hint: {LAW}.")
        _comes_to_rest(traj, plant, q_rest, K_d, force, what)
        columns.append(plant.true_model.tip_position(q_rest) - x_ref)
    deflections = np.array(columns).T                  # columns: the deflection at rest under each push
    if not abs(np.linalg.det(deflections)) > 1e-14:
        exercise.fail(f"under {push:g} N pushes along x and along z ({label}) the tip came to rest "
                      f"{rounded(1000 * deflections, 3)} mm from x_r (columns: per push); the stiffness cannot be "
                      "measured. Hint: K_d (x - x_r) with finite K_d must let the tip yield by K_d⁻¹ f.")
    measured = push * _inv(deflections)                # K such that K @ deflections = push * I
    scale = np.max(np.abs(K_d))
    worst = float(np.max(np.abs(measured - K_d)) / scale)
    if not worst <= STIFFNESS_TOLERANCE:
        sign = " Its sign is flipped: the spring pushes away from x_r." if np.all(np.diag(measured) < 0) else ""
        exercise.fail(f"the deflections at rest under {push:g} N pushes ({label}) give the stiffness "
                      f"{rounded(measured, 1)} N/m; expected K_d within {100 * STIFFNESS_TOLERANCE:.0f} % "
                      f"(off by {100 * worst:.1f} %).{sign} Hint: {LAW}; use matrix products (K_d @ e).")
    checks.check_array(f"measured stiffness (N/m) ({label})", measured, K_d, rtol=0, atol=STIFFNESS_TOLERANCE * scale)


@exercise.check
def judge_stiffness(impedance_controller, cases, law, refused, model, states):
    """Exercise 4, stiffness: the controller's static law at `states` (at rest) with the internal model
    `model`, for the first case's (K_d, B_d, x_r); then for every case (K_d, B_d, x_r, push) pushes along
    x and z in simulation whose deflections at rest (`_measure_stiffness`) must give back K_d within 5 %."""
    _check_law(impedance_controller, *cases[0][:3], law, refused, model, states, moving=False)
    for K_d, B_d, x_r, push in cases:
        _measure_stiffness(impedance_controller, K_d, B_d, x_r, push)


def _force_step_response(impedance_controller, K_d, B_d, x_r, force):
    """Apply a force step to the tip; along the force, overshoot and settling time must
    match the promised model `Λ(q_r) ẍ + B_d ẋ + K_d (x - x_r) = f` (python-control).

    The settling time (2 % band) may lie anywhere between the model's settling times
    for a 4 % and a 1 % band (plus 30 ms): a small model mismatch must not flip a
    local peak in or out of the band.
    """
    direction = force / np.linalg.norm(force)
    plant = free_arm()
    Lambda = plant.true_model.task_space_inertia(plant.inverse_kinematics(x_r))
    model = promised_model(Lambda, B_d, K_d)
    t_model = np.arange(0.0, 6.0, 0.001)
    y_model = predicted_deflection(model, force, t_model) @ direction
    final = float(direction @ _solve(K_d, force))
    want = step_metrics(t_model, y_model, final)
    slowest = step_metrics(t_model, y_model, final, band=0.01)["settling_time"]
    fastest = step_metrics(t_model, y_model, final, band=0.04)["settling_time"]
    duration = float(min(max(1.0, slowest + 0.5), 5.0))
    label = (f"a {rounded(force, 2)} N force step with K_d = {rounded(K_d, 1)} N/m, B_d = {rounded(B_d, 1)} N·s/m "
             f"and x_r = {rounded(x_r)} m")
    traj, deflection = _run(impedance_controller, K_d, B_d, x_r, force, duration, label)
    if np.max(np.abs(deflection)) > 0.2:
        exercise.fail(f"after {label} the tip ran {np.max(np.abs(deflection)):.2f} m away from x_r instead of "
                      f"settling near K_d⁻¹ f = {rounded(1000 * _solve(K_d, force), 2)} mm. Hint: {PULL_BACK}")
    got = step_metrics(traj.t, deflection @ direction)
    if not abs(got["final"] - final) <= 0.1 * abs(final):
        exercise.fail(f"after {label} the tip settled {1000 * got['final']:.2f} mm along the force, the promised "
                      f"model {1000 * final:.2f} mm (K_d⁻¹ f). Hint: {PULL_BACK} Compensate gravity with "
                      "model.gravity_torques(q).")
    problems = []
    if not abs(got["overshoot"] - want["overshoot"]) <= OVERSHOOT_TOLERANCE:
        problems.append(f"overshoot {got['overshoot']:.1f} % (the model predicts {want['overshoot']:.1f} %, "
                        f"± {OVERSHOOT_TOLERANCE:g} points)")
    if not fastest - 0.03 <= got["settling_time"] <= slowest + 0.03:
        shown = "never settled" if math.isnan(got["settling_time"]) else f"{got['settling_time']:.3f} s"
        problems.append(f"settling time (2 % band) {shown} (the model predicts {want['settling_time']:.3f} s; "
                        f"accepted {max(fastest - 0.03, 0):.3f} to {slowest + 0.03:.3f} s)")
    if problems:
        exercise.fail(f"after {label}, the tip's response is not the promised mass-spring-damper "
                      f"Λ ẍ + B_d ẋ + K_d (x - x_r) = f: " + "; ".join(problems) + ". "
                      "Hint: the damping term -B_d ẋ uses the tip velocity state.dx; too much or too little "
                      "damping changes the overshoot.")
    checks.check_array(f"overshoot (%) after {label}", got["overshoot"], want["overshoot"], rtol=0,
                       atol=OVERSHOOT_TOLERANCE)


@exercise.check
def judge_force_step(impedance_controller, cases, law, refused, model, states):
    """Exercise 4, dynamics: the controller's whole law (spring, damper, gravity) at moving `states` with
    the internal model `model`, for the first case's (K_d, B_d, x_r); then for every case
    (K_d, B_d, x_r, force) a force step whose overshoot and settling time along the force must match
    the promised model."""
    _check_law(impedance_controller, *cases[0][:3], law, refused, model, states, moving=True)
    for K_d, B_d, x_r, force in cases:
        _force_step_response(impedance_controller, np.asarray(K_d, float), np.asarray(B_d, float), x_r,
                             np.asarray(force, float))
