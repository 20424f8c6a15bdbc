"""Assignment 03 (impedance control): scenarios, the model a controller promises, checks.

    import course_lib.impedance as imp
    plant = imp.free_arm()                              # the arm, no wall
    model = imp.promised_model(Lambda, B_d, K_d)         # Λ ẍ + B_d ẋ + K_d (x - x_r) = f_ext
    traj, deflection = imp.force_step(plant, controller, x_r, force=[5, 0])
    imp.step_metrics(traj.t, deflection @ direction)     # overshoot (%), settling time (s)

What an impedance controller promises is a linear mass-spring-damper in task space;
python-control simulates that promise (`promised_model`, `predicted_deflection`) and
measures its step response (`step_metrics`), so the hidden tests compare a student's
controller in MuJoCo against it. `force_feedback_impedance` is the variant with a
force sensor that shapes the apparent inertia (used to show what a sensor delay does
against a stiff wall), and `impedance_explorer` is the notebook's widget.

The checks at the bottom are the hidden tests of the notebook: they raise
AssertionError with a message for students (expected, got, hint) and return None.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np

from . import checks as _checks
from .arm import planar_arm
from .robot import as_vector
from .sim import SimulationError, simulate

# Captured at import (the notebook's first cell): a student's cell that replaces
# course_lib.simulate or control.step_info does not change what the checks run.
_simulate, _step_info, _ss = simulate, control.step_info, control.ss
_forced_response, _frequency_response = control.forced_response, control.frequency_response
_TransferFunction = control.TransferFunction
_inv, _solve = np.linalg.inv, np.linalg.solve

WALL_X = 0.6              # m, face of the wall of the delay demo
WALL_STIFFNESS = 20000.0  # N/m, a stiff wall (steel-like compared with the arm's 10^2-10^3 N/m)


# -- scenarios ------------------------------------------------------------------------
def free_arm(**parameters):
    """The 2-link arm in free space (no wall), for the force-step experiments."""
    return planar_arm(environment="none", **parameters)


def stiff_wall_arm(stiffness=WALL_STIFFNESS, wall_x=WALL_X, **parameters):
    """The arm in front of a stiff wall with no damping of its own (the delay demo)."""
    return planar_arm(environment="wall", wall_x=wall_x, stiffness=stiffness, damping=0.0, **parameters)


def force_step(plant, controller, x_r, force, duration=1.5, start=0.0, **simulate_options):
    """Hold the tip at `x_r`, push it with a constant `force` (N, applied TO the tip,
    task space [x, z]) from `start` seconds on; return `(traj, deflection)`.

    The arm starts at rest at `x_r`; `deflection` is `traj.x - x_r`, one row per step.
    """
    x_r = as_vector("x_r", x_r, 2)
    force = as_vector("force", force, 2)
    zero = np.zeros(2)
    push = force if start <= 0 else (lambda t: force if t >= start else zero)
    traj = _simulate(plant, controller, duration, q0=plant.inverse_kinematics(x_r),
                     external_force=push, progress=False, **simulate_options)
    return traj, traj.x - x_r


# -- what an impedance controller promises ---------------------------------------------
def promised_model(M, B_d, K_d):
    """The target `M ẍ + B_d ẋ + K_d (x - x_r) = f_ext` as a python-control state-space
    system: inputs the external force (N), outputs the deflection `x - x_r` (m).

    `M`, `B_d`, `K_d` are n×n matrices (or numbers for one axis). With the law of
    Exercise 4 the inertia `M` is the arm's own task-space inertia `Λ(q)`.
    """
    M, B_d, K_d = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M, B_d, K_d))
    n = M.shape[0]
    zero, eye = np.zeros((n, n)), np.eye(n)
    A = np.block([[zero, eye], [-_solve(M, K_d), -_solve(M, B_d)]])
    B = np.vstack([zero, _inv(M)])
    C = np.hstack([eye, zero])
    return _ss(A, B, C, np.zeros((n, n)))


def predicted_deflection(model, force, t):
    """Deflection (rows: time) the model predicts for a constant `force` applied at t = 0."""
    force = np.atleast_1d(np.asarray(force, dtype=float))
    t = np.asarray(t, dtype=float)
    u = np.repeat(force[:, None], len(t), axis=1)
    return np.atleast_2d(_forced_response(model, t, u).outputs).reshape(len(force), len(t)).T


def step_metrics(t, y, final=None, band=0.02):
    """Overshoot (% of the final value), settling time (s: last exit from the ±`band`
    band around the final value) and final value of a step response `y(t)` (one
    signal), measured by python-control's `step_info`. `final` defaults to the mean
    of the last 0.2 s."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if final is None:
        final = float(np.mean(y[t >= t[-1] - 0.2]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        info = _step_info(y, T=t, yfinal=final, SettlingTimeThreshold=band)
    return {"overshoot": float(info["Overshoot"]), "settling_time": float(info["SettlingTime"]),
            "final": float(final)}


# -- impedance with a force sensor: the inertia can be chosen ------------------------------
def force_feedback_impedance(M_d, B_d, K_d, x_r):
    """An impedance controller that uses the measured contact force to shape the inertia.

    The target `M_d ẍ + B_d ẋ + K_d (x - x_r) = f_ext` gives the acceleration the tip
    should have, with `f_ext = -F` (F is what the tip applies on the environment):

        ẍ_d = M_d⁻¹ (-F - B_d ẋ - K_d (x - x_r))
        τ   = g + Jᵀ (Λ ẍ_d + F)          (Coriolis terms neglected: slow motion)

    so the force measurement is fed back with a gain `Λ M_d⁻¹`; a slow sensor
    (`simulate(..., force_delay=...)`) makes that loop ring against a stiff wall.
    """
    M_d, B_d, K_d = (np.asarray(a, dtype=float) for a in (M_d, B_d, K_d))
    x_r = as_vector("x_r", x_r, 2)

    def controller(state, model):
        J = model.jacobian(state.q)
        Lambda = model.task_space_inertia(state.q)
        acceleration = _solve(M_d, -state.F - B_d @ state.dx - K_d @ (state.x - x_r))
        return model.gravity_torques(state.q) + J.T @ (Lambda @ acceleration + state.F)

    return controller


# -- the widget ----------------------------------------------------------------------------
FREQUENCIES = np.logspace(-2, 4, 400)   # rad/s
TIMES = np.linspace(0.0, 3.0, 600)      # s
TAP_FORCE, TAP_LENGTH = 10.0, 0.02      # N, s: the "sharp perturbation" of the widget


def _near(values, low, high):
    """The part of an asymptote inside the plotted range (NaN elsewhere, so autoscaling ignores it)."""
    return np.where((values >= low) & (values <= high), values, np.nan)


def impedance_curves(M_d, B_d, K_d):
    """What the widget draws: `(bode, time)` dicts of labelled `(x, y)` lines for one axis.

    bode: |Z(jω)| of `Z(s) = M_d s² + B_d s + K_d` (python-control), its three asymptotes
    and the crossovers `K_d/B_d` and `B_d/M_d`; time: deflection (mm) after a 1 N step
    and after a sharp tap (`TAP_FORCE` for `TAP_LENGTH` s), responses of `1/Z(s)`.
    """
    Z = control.tf([M_d, B_d, K_d], [1.0])
    magnitude = control.frequency_response(Z, FREQUENCIES).magnitude.ravel()
    w = FREQUENCIES
    low, high = magnitude.min() / 10, magnitude.max() * 2
    bode = {
        "|Z(jω)|": (w, magnitude),
        "spring: K_d": (w, _near(np.full_like(w, K_d), low, high)),
        "damper: B_d ω": (w, _near(B_d * w, low, high)),
        "mass: M_d ω²": (w, _near(M_d * w ** 2, low, high)),
        "ω = K_d/B_d": ([K_d / B_d] * 2, [low, high]),
        "ω = B_d/M_d": ([B_d / M_d] * 2, [low, high]),
    }
    Y = control.tf([1.0], [M_d, B_d, K_d])            # deflection per newton, m/N
    step = control.step_response(Y, TIMES).outputs
    tap = control.forced_response(Y, TIMES, np.where(TIMES < TAP_LENGTH, TAP_FORCE, 0.0)).outputs
    time = {"1 N step": (TIMES, 1000 * step),
            f"{TAP_FORCE:g} N tap for {1000 * TAP_LENGTH:g} ms": (TIMES, 1000 * tap)}
    return bode, time


def impedance_explorer():
    """Sliders for `M_d`, `B_d`, `K_d` redrawing the Bode magnitude of `Z(s)` with its
    three regimes, and the time responses of `impedance_curves`. Returns the `LivePlot`."""
    from .widgets import LivePlot

    def compute(M_d, B_d, K_d):
        bode, time = impedance_curves(M_d, B_d, K_d)
        return {"bode": bode, "time": time}

    live = LivePlot(
        compute,
        sliders={"M_d": (0.05, 20.0, 0.02, 1.0, "log"), "B_d": (0.5, 500.0, 0.02, 20.0, "log"),
                 "K_d": (5.0, 10000.0, 0.02, 400.0, "log")},
        panels={"bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Z(jω)| (N/m)",
                             xscale="log", yscale="log"),
                "time": dict(xlabel="time (s)", ylabel="deflection x − x_r (mm)")},
        title="Impedance Z(s) = M_d s² + B_d s + K_d (one axis)", figsize=(7.0, 5.6))
    lines = live.axes["bode"].get_lines()
    lines[0].set_linewidth(2.5)
    for line in lines[1:4]:
        line.set_linestyle("--")
    for line, grey in zip(lines[4:6], ("0.2", "0.55")):
        line.set_linestyle(":")
        line.set_color(grey)
    live.axes["bode"].legend(loc="upper left", fontsize="small")
    for ax in live.axes.values():   # minor ticks of log axes and re-layouts cost most of a redraw
        ax.minorticks_off()
    live.figure.set_layout_engine("none")   # fixed positions: no re-layout at every redraw
    live.axes["bode"].set_position([0.13, 0.57, 0.84, 0.36])
    live.axes["time"].set_position([0.13, 0.08, 0.84, 0.38])
    live.update()
    return live


# -- hidden tests -------------------------------------------------------------------------
STIFFNESS_TOLERANCE = 0.05   # relative, on the measured stiffness matrix
OVERSHOOT_TOLERANCE = 3.0    # percentage points
PULL_BACK = "the spring must pull the tip back towards x_r: the virtual force is -K_d (x - x_r)."


def _fail(message):
    _checks.check_array("grading", 0.0, 0.0)   # restores what the checks rely on, flags tampering
    raise AssertionError(message)


def _run(make_controller, K_d, B_d, x_r, force, duration, what):
    controller = _checks.call(make_controller, K_d, B_d, x_r)
    if not callable(controller):
        _fail(f"impedance_controller(K_d, B_d, x_r) should return a controller function "
              f"controller(state, model) -> tau, got a {type(controller).__name__}. "
              "Hint: define the controller inside and `return` it.")
    try:
        return force_step(free_arm(), controller, x_r, force, duration=duration)
    except SimulationError as error:
        _fail(f"{what}: the simulation of your controller stopped: {error} If the tip ran away from x_r, "
              f"{PULL_BACK}")


def check_stiffness(make_controller, K_d, B_d, x_r, push=5.0):
    """Push the tip with `push` newtons along x, then along z; the steady deflections
    must give back the stiffness matrix `K_d` within 5 %."""
    K_d, B_d = np.asarray(K_d, float), np.asarray(B_d, float)
    deflections = []
    for axis, name in ((0, "x"), (1, "z")):
        force = np.zeros(2)
        force[axis] = push
        traj, deflection = _run(make_controller, K_d, B_d, x_r, force, 1.5,
                                f"pushing the tip with {push:g} N along {name}")
        steady = np.mean(deflection[traj.t >= traj.t[-1] - 0.4], axis=0)
        if np.max(np.abs(deflection)) > 0.2:
            _fail(f"pushing the tip with {push:g} N along {name} (K_d = {np.round(K_d, 1).tolist()} N/m): "
                  f"the tip ran {np.max(np.abs(deflection)):.2f} m away from x_r instead of "
                  f"settling near K_d⁻¹ f = {np.round(1000 * _solve(K_d, force), 2).tolist()} mm. "
                  f"Hint: {PULL_BACK}")
        deflections.append(steady)
    D = np.array(deflections).T                       # columns: deflection per push
    if not abs(np.linalg.det(D)) > 1e-14:
        _fail(f"under {push:g} N pushes along x and along z the tip moved by {np.round(1000 * D, 3).tolist()} mm "
              f"(columns: per push); the stiffness cannot be measured. Hint: K_d (x - x_r) with finite K_d "
              "must let the tip yield by K_d⁻¹ f.")
    measured = push * _inv(D)                         # K such that K @ D = push * I
    scale = np.max(np.abs(K_d))
    worst = float(np.max(np.abs(measured - K_d)) / scale)
    if not worst <= STIFFNESS_TOLERANCE:
        sign = " Its sign is flipped: the spring pushes away from x_r." if np.all(np.diag(measured) < 0) else ""
        _fail(f"the steady deflections under a {push:g} N push give the stiffness "
              f"{np.round(measured, 1).tolist()} N/m; expected K_d = {np.round(K_d, 1).tolist()} N/m "
              f"within {100 * STIFFNESS_TOLERANCE:.0f} % (off by {100 * worst:.1f} %).{sign} "
              "Hint: τ = g(q) + Jᵀ(-B_d ẋ - K_d (x - x_r)); check gravity compensation and use "
              "matrix products (K_d @ e).")
    _checks.check_array("measured stiffness (N/m)", measured, K_d, rtol=0, atol=STIFFNESS_TOLERANCE * scale)


def check_force_step(make_controller, K_d, B_d, x_r, force):
    """Apply a force step to the tip; along the force, overshoot and settling time must
    match the promised model `Λ(q_r) ẍ + B_d ẋ + K_d (x - x_r) = f` (python-control).

    The settling time (2 % band) may lie anywhere between the model's settling times
    for a 4 % and a 1 % band (plus 30 ms): a small model mismatch must not flip a
    local peak in or out of the band.
    """
    K_d, B_d, force = np.asarray(K_d, float), np.asarray(B_d, float), np.asarray(force, float)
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
    traj, deflection = _run(make_controller, K_d, B_d, x_r, force, duration,
                            f"a {np.round(force, 1).tolist()} N force step")
    if np.max(np.abs(deflection)) > 0.2:
        _fail(f"after a {np.round(force, 1).tolist()} N force step (K_d = {np.round(K_d, 1).tolist()} N/m) the tip ran "
              f"{np.max(np.abs(deflection)):.2f} m away from x_r instead of settling near K_d⁻¹ f = "
              f"{np.round(1000 * _solve(K_d, force), 2).tolist()} mm. Hint: {PULL_BACK}")
    got = step_metrics(traj.t, deflection @ direction)
    if not abs(got["final"] - final) <= 0.1 * abs(final):
        _fail(f"after a {np.round(force, 1).tolist()} N force step (K_d = {np.round(K_d, 1).tolist()} N/m) the tip "
              f"settled {1000 * got['final']:.2f} mm along the force, the promised model {1000 * final:.2f} mm "
              f"(K_d⁻¹ f). Hint: {PULL_BACK} Compensate gravity with model.gravity_torques(q).")
    problems = []
    if not abs(got["overshoot"] - want["overshoot"]) <= OVERSHOOT_TOLERANCE:
        problems.append(f"overshoot {got['overshoot']:.1f} % (the model predicts {want['overshoot']:.1f} %, "
                        f"± {OVERSHOOT_TOLERANCE:g} points)")
    if not fastest - 0.03 <= got["settling_time"] <= slowest + 0.03:
        shown = "never settled" if math.isnan(got["settling_time"]) else f"{got['settling_time']:.3f} s"
        problems.append(f"settling time (2 % band) {shown} (the model predicts {want['settling_time']:.3f} s; "
                        f"accepted {max(fastest - 0.03, 0):.3f} to {slowest + 0.03:.3f} s)")
    if problems:
        _fail(f"after a {np.round(force, 1).tolist()} N force step with K_d = {np.round(K_d, 1).tolist()} N/m "
              f"and B_d = {np.round(B_d, 1).tolist()} N·s/m, the tip's response is not the promised "
              f"mass-spring-damper Λ ẍ + B_d ẋ + K_d (x - x_r) = f: " + "; ".join(problems) + ". "
              "Hint: the damping term -B_d ẋ uses the tip velocity state.dx; too much or too little "
              "damping changes the overshoot.")
    _checks.check_array("overshoot (%)", got["overshoot"], want["overshoot"], rtol=0, atol=OVERSHOOT_TOLERANCE)


def reference_task_space_inertia(J, M):
    """`Λ = (J M⁻¹ Jᵀ)⁻¹` (as `RobotModel.task_space_inertia`) with linear algebra captured
    at import, so a student's cell that replaces `np.linalg.inv` does not change the key."""
    J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
    return _inv(J @ _solve(M, J.T))


def as_numbers(answer, count, name):
    """A student's tuple of `count` numbers as plain floats, or an AssertionError that says why not."""
    if not isinstance(answer, (tuple, list, np.ndarray)) or len(answer) != count:
        shown = f"{len(answer)} values" if isinstance(answer, (tuple, list, np.ndarray)) else \
            f"a {type(answer).__name__}"
        _fail(f"{name}: expected a tuple of {count} numbers, got {shown}. Hint: `return a, b, c`.")
    try:
        return [float(v) for v in answer]
    except (TypeError, ValueError):
        _fail(f"{name}: expected {count} numbers, got {answer!r}.")


def check_impedance_tf(make_tf, m_d, b_d, k_d, omega):
    """`make_tf(m_d, b_d, k_d)` must be a continuous-time `control.TransferFunction` with
    `Z(jω) = k_d - m_d ω² + j b_d ω` at the frequencies `omega` (rad/s)."""
    name = f"impedance_tf({m_d:.3f}, {b_d:.3f}, {k_d:.3f})"
    Z = _checks.call(make_tf, m_d, b_d, k_d, name="impedance_tf")
    if not isinstance(Z, _TransferFunction):
        _fail(f"{name} should return a control.TransferFunction, got a {type(Z).__name__}. "
              "Hint: control.tf(numerator, denominator), coefficients from the highest power of s down.")
    if not (Z.ninputs == 1 and Z.noutputs == 1 and Z.isctime(strict=False)):
        _fail(f"{name} should be a single-input single-output, continuous-time transfer function "
              f"(got {Z.noutputs}x{Z.ninputs}, dt = {Z.dt}). Hint: control.tf(num, den) without a time step.")
    omega = np.asarray(omega, dtype=float)
    response = _frequency_response(Z, omega)
    got = response.magnitude.ravel() * np.exp(1j * response.phase.ravel())
    expected = [complex(k_d - m_d * w * w, b_d * w) for w in omega.tolist()]
    _checks.check_array(f"{name} at ω = {np.round(omega, 2).tolist()} rad/s, as [real parts, imaginary parts]",
                        np.concatenate([got.real, got.imag]),
                        [z.real for z in expected] + [z.imag for z in expected], rtol=1e-6, atol=1e-6,
                        hint="Z(jω) = k_d - m_d ω² + j b_d ω: the numerator is [m_d, b_d, k_d], the denominator [1].")
