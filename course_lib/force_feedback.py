"""Assignment 02: the arm pressing on a wall, its widget, and the checks of the exercises.

    plant = wall_plant()                                  # the arm, a wall at x = 0.6 m
    traj = press(open_loop_controller([10.0, 0.0]), mass_scale=1.2)
    live = force_widget(PIForceController)                # sliders K_p, K_i, mass_scale

The checks are what the notebook's self-check and hidden-test cells call. They hold
no answers beyond the lesson's equations: the Jacobian is compared with MuJoCo's,
the controllers are judged by what they do in simulation. Like `course_lib.checks`
they start with `checks._finish()` (put back whatever a student cell patched, flag it),
call the student's code through `checks.call` and decide through `checks.check_array`.
The notebook's hidden-test cells `importlib.reload` this module first, so a student
cell that replaced a check (`ff.check_pi_controller = ...`) replaced nothing.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from . import checks as _checks
from .arm import planar_arm
from .sim import SimulationError, simulate
from .widgets import LivePlot

WALL_X = 0.6           # face of the wall, m
FRICTION = 0.5         # a rubber tip: no stick-slip chatter while the force settles
START = (0.58, 0.0)    # tip centre at the start: its 2 cm ball just touches the wall, m
CONTROL_PERIOD = 0.001  # simulate's default control rate is 1 kHz, s
_plant = None


def wall_plant():
    """The planar arm with a wall at x = 0.6 m, friction 0.5 (built once; `simulate` resets it every run)."""
    global _plant
    if _plant is None:
        _plant = planar_arm(environment="wall", wall_x=WALL_X, friction=FRICTION)
    return _plant


def press(controller, mass_scale=1.0, duration=1.5):
    """Run `controller` on the arm at the wall, its internal model's masses × `mass_scale`."""
    plant = wall_plant()
    return simulate(plant, controller, duration, q0=plant.inverse_kinematics(START),
                    model=plant.internal_model(mass_scale=mass_scale), progress=False)


def open_loop_controller(F_d):
    """The open-loop force law `tau = g~(q) + J(q)^T F_d` (g~ and J from the internal model)."""
    F_d = np.asarray(F_d, dtype=float)

    def controller(state, model):
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F_d
    return controller


def force_widget(controller_class, F_d=(10.0, 0.0), duration=1.0):
    """Sliders K_p, K_i and the model's mass error; the plot shows F_x vs time, open loop and PI."""
    F_d = np.asarray(F_d, dtype=float)
    open_loop_runs = {}  # by mass_scale: moving a gain slider re-runs only the PI controller

    def compute(K_p, K_i, mass_scale):
        try:
            closed = press(controller_class(F_d, K_p=K_p, K_i=K_i), mass_scale, duration)
        except (NotImplementedError, SimulationError) as error:
            if isinstance(error, NotImplementedError) or isinstance(error.__cause__, NotImplementedError):
                raise RuntimeError(f"{controller_class.__name__} is not finished yet (it still raises "
                                   f"NotImplementedError): complete Exercise 3 to see it here.") from None
            raise
        if mass_scale not in open_loop_runs:
            open_loop_runs[mass_scale] = press(open_loop_controller(F_d), mass_scale, duration)
        opened = open_loop_runs[mass_scale]
        return {"force": {"open loop": (opened.t, opened.F[:, 0]), "PI feedback": (closed.t, closed.F[:, 0]),
                          "hlines": {"desired $F_x$": F_d[0]}}}
    return LivePlot(compute, sliders={"K_p": (0.0, 3.0, 0.05, 0.5), "K_i": (0.0, 2000.0, 5.0, 20.0),
                                      "mass_scale": (0.6, 1.4, 0.05, 1.2)},
                    panels={"force": dict(xlabel="time (s)", ylabel="force on the wall $F_x$ (N)")},
                    title="Pressing on the wall with a model whose masses are off by mass_scale")


# -- checks of the exercises -------------------------------------------------------------

def _same(got, expected, rtol=1e-6, atol=1e-9):
    try:
        _checks.check_array("", got, expected, rtol=rtol, atol=atol)
    except AssertionError:
        return False
    return True


def _code_names(function):
    """Every global and attribute name a function's code (and its inner functions) uses."""
    names, stack = set(), [getattr(function, "__code__", None)]
    while stack:
        code = stack.pop()
        if code is not None and hasattr(code, "co_names"):
            names.update(code.co_names)
            stack.extend(c for c in code.co_consts if hasattr(c, "co_names"))
    return names


def check_tip_jacobian(tip_jacobian, trials=1, rng=None):
    """`tip_jacobian(q, l1, l2)` equals MuJoCo's Jacobian of the tip [x, z] (random q and lengths if `rng`)."""
    _checks._finish()
    if _code_names(tip_jacobian) & {"planar_jacobian", "jacobian", "mj_jacSite", "mj_jac"}:
        raise AssertionError("tip_jacobian calls a library Jacobian (course_lib or MuJoCo). This exercise asks "
                             "you to write the formula from the forward kinematics yourself.")
    for k in range(trials):
        if rng is None:
            q, l1, l2 = np.array([0.3, 0.8]), 0.5, 0.5
        else:
            q, (l1, l2) = rng.uniform(-math.pi, math.pi, 2), rng.uniform(0.2, 1.0, 2)
        expected = planar_arm(l1=l1, l2=l2).true_model.jacobian(q)
        got = _checks.call(tip_jacobian, q.copy(), l1, l2, name="tip_jacobian")
        where = f"tip_jacobian(q={np.round(q, 4).tolist()}, l1={l1:.4f}, l2={l2:.4f})"
        try:
            _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9,
                                hint="row 0 is dx/dq, row 1 is dz/dq; column j is the derivative by q_j.")
        except AssertionError:
            if _same(got, expected.T) and not _same(got, expected):
                raise AssertionError(f"{where} returned the transpose of J: rows must be the task directions "
                                     f"(x, z), columns the joints (q1, q2), so that tip velocity = J @ dq.") from None
            raise


def check_joint_torques(joint_torques, rng=None):
    """`joint_torques(J, F, g=None)` is `g + J^T F` (the lesson's numbers, or random n x m cases if `rng`)."""
    _checks._finish()
    if rng is None:  # the lesson's Exercise 2: scenario A (F_d) and scenario B (F_tip), g~ = 0
        J = np.array([[1.0, 2.0], [0.0, 1.0]])
        cases = [(J, np.array([3.0, 1.0]), None), (J, np.array([2.0, 0.5]), None)]
    else:
        cases = []
        for n, m, with_g in ((2, 2, False), (3, 2, True), (2, 4, False), (6, 3, True)):
            cases.append((rng.normal(size=(n, m)), rng.normal(size=n) * 10, rng.normal(size=m) if with_g else None))
    for J, F, g in cases:
        n, m = J.shape
        expected = J.T @ F + (0.0 if g is None else g)
        args = (J.copy(), F.copy()) if g is None else (J.copy(), F.copy(), g.copy())
        where = f"joint_torques(J of shape {J.shape}, F={np.round(F, 3).tolist()}" + \
                ("" if g is None else f", g={np.round(g, 3).tolist()}") + ")"
        try:
            got = _checks.call(joint_torques, *args, name="joint_torques")
        except AssertionError as failure:
            if "NotImplementedError" in str(failure):
                raise
            raise AssertionError(f"{failure} With J of shape ({n}, {m}) ({n} task directions, {m} joints), "
                                 f"F has {n} entries and tau = g + J^T F has {m}: did you multiply by J "
                                 f"instead of J.T?") from None
        try:
            _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9,
                                hint=f"expected one torque per joint, a flat array of {m} numbers.")
        except AssertionError:
            if n == m and _same(got, J @ F + (0.0 if g is None else g)):
                raise AssertionError(f"{where} returned J @ F: a force maps to joint torques through the "
                                     f"transpose, tau = g + J.T @ F.") from None
            if g is not None and _same(got, J.T @ F):
                raise AssertionError(f"{where} left out the gravity torques g: tau = g + J^T F.") from None
            raise


def _pi_reference(F_d, F_tip, integral, dt, K_p, K_i):
    n = len(F_d)
    K_p, K_i = (np.eye(n) * K if np.ndim(K) == 0 else np.asarray(K, float) for K in (K_p, K_i))
    F_e = F_d - F_tip
    new = integral + F_e * dt
    return F_d + K_p @ F_e + K_i @ new, new, F_d + K_p @ F_e + K_i @ integral


def check_pi_step(pi_force_step, rng=None):
    """`pi_force_step(F_d, F_tip, integral, dt, K_p, K_i)` returns `(F_command, new_integral)`."""
    _checks._finish()
    if rng is None:
        cases = [(np.array([10.0, 0.0]), np.array([9.0, 0.5]), np.array([0.1, -0.2]), 0.001, 0.5, 20.0)]
    else:
        cases = []
        for n, matrix in ((2, False), (3, True)):
            gains = [rng.uniform(0.1, 2.0), rng.uniform(5.0, 50.0)]
            if matrix:
                gains = [np.diag(rng.uniform(0.5, 1.5, n)) * g + 0.1 * rng.normal(size=(n, n)) for g in gains]
            cases.append((rng.normal(size=n) * 10, rng.normal(size=n) * 10, rng.normal(size=n),
                          rng.uniform(1e-4, 1e-2), *gains))
    for F_d, F_tip, integral, dt, K_p, K_i in cases:
        command, new, command_before = _pi_reference(F_d, F_tip, integral, dt, K_p, K_i)
        kind = "gain matrices" if np.ndim(K_p) else f"K_p={K_p:.4g}, K_i={K_i:.4g}"
        where = (f"pi_force_step(F_d={np.round(F_d, 3).tolist()}, F_tip={np.round(F_tip, 3).tolist()}, "
                 f"integral={np.round(integral, 3).tolist()}, dt={dt:.4g}, {kind})")
        out = _checks.call(pi_force_step, F_d.copy(), F_tip.copy(), integral.copy(), dt,
                           np.copy(K_p), np.copy(K_i), name="pi_force_step")
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            raise AssertionError(f"{where} should return two arrays, (F_command, new_integral); got "
                                 f"{type(out).__name__}. Hint: end with `return F_command, integral`.")
        got_command, got_new = out
        flipped, flipped_new, _ = _pi_reference(F_d, 2 * F_d - F_tip, integral, dt, K_p, K_i)
        if _same(got_command, flipped) or (_same(got_new, flipped_new) and not _same(got_new, new)):
            raise AssertionError(f"{where}: the force error has the wrong sign. It is F_e = F_d - F_tip, "
                                 f"positive when the tip presses less than desired, so the command grows.")
        if np.ndim(K_p) and not _same(got_command, command) and _same(
                got_command, F_d + np.diag(K_p) * (F_d - F_tip) + np.diag(K_i) * new):
            raise AssertionError(f"{where}: with gain matrices, multiply with @ (K_p @ F_e), not elementwise.")
        _checks.check_array(f"{where}, new_integral", got_new, new, rtol=1e-6, atol=1e-9,
                            hint="add this step's error times dt to the integral: integral + F_e * dt.")
        if not _same(got_command, command_before):  # either order of update and use is fine
            _checks.check_array(f"{where}, F_command", got_command, command, rtol=1e-6, atol=1e-9,
                                hint="F_command = F_d + K_p F_e + K_i * integral.")


def _simulated(PIForceController, F_d, K_p, K_i, mass_scale, duration, label):
    controller = _checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, name="PIForceController")
    try:
        return press(controller, mass_scale, duration)
    except SimulationError as error:
        cause = error.__cause__
        if isinstance(cause, NotImplementedError):
            raise AssertionError(f"{label}: your controller still raises NotImplementedError. Hint: replace "
                                 f"`raise NotImplementedError()` with your code.") from None
        hint = (" If it diverges even with small gains, check the sign of F_e = F_d - F_tip: the wrong sign "
                "turns the feedback positive." if "unstable" in str(error) else "")
        raise AssertionError(f"{label}: the simulation stopped. {error}{hint}") from None


def check_pi_controller(PIForceController, cases=1, rng=None, duration=1.5):
    """In simulation, the controller's steady force on the wall is within 2 % of F_d despite a wrong model."""
    _checks._finish()
    for k in range(cases):
        if rng is None:
            F_d, mass_scale, K_p, K_i = np.array([10.0, 0.0]), np.array([1.2, 1.2]), 0.5, 20.0
        else:
            F_x = rng.uniform(5.0, 20.0)
            F_d = np.array([F_x, rng.uniform(-0.08, 0.08) * F_x])  # inside the wall's friction cone
            mass_scale, K_p, K_i = rng.uniform(0.8, 1.25, 2), rng.uniform(0.3, 1.0), rng.uniform(10.0, 40.0)
        label = (f"case {k + 1} of {cases} (F_d = {np.round(F_d, 3).tolist()} N, K_p = {K_p:.3g}, K_i = {K_i:.3g}, "
                 f"model masses x {np.round(mass_scale, 3).tolist()})")
        traj = _simulated(PIForceController, F_d, K_p, K_i, mass_scale, duration, label)
        last = traj.F[traj.t >= traj.t[-1] - 0.2]
        size = float(np.linalg.norm(F_d))
        error = float(np.linalg.norm(last.mean(axis=0) - F_d)) / size
        swing = float(np.max(np.linalg.norm(last - F_d, axis=1))) / size
        _checks._finish()
        if not (math.isfinite(error) and error <= 0.02 and swing <= 0.05):
            raise AssertionError(
                f"{label}: over the last 0.2 s the force on the wall was {np.round(last.mean(axis=0), 3).tolist()} N "
                f"on average, {100 * error:.1f} % away from F_d (at most 2 % allowed), and up to {100 * swing:.1f} % "
                f"away at times (at most 5 %). Hint: a steady offset means the integral term is missing or "
                f"wrong; a swing means an oscillation. Compare with the open-loop run above.")


def check_pi_reset(PIForceController, rng=None):
    """`reset()` clears the integral: after it, and in a new controller, the same inputs give the same torques
    (F_d = [10, 0] N and a rising measured force, or random ones if `rng`)."""
    _checks._finish()
    plant = wall_plant()
    model = plant.internal_model(mass_scale=1.2)
    q = plant.inverse_kinematics(START)
    if rng is None:
        F_d, K_p, K_i = np.array([10.0, 0.0]), 0.5, 20.0
        measured = [np.array([2.0 + 0.2 * k, 0.3]) for k in range(30)]
    else:
        F_d, K_p, K_i = np.array([rng.uniform(5.0, 20.0), 0.0]), rng.uniform(0.3, 1.0), rng.uniform(10.0, 40.0)
        measured = list(F_d * rng.uniform(0.0, 1.2, (30, 1)) + rng.normal(scale=0.5, size=(30, 2)))
    x = model.tip_position(q)

    def run(controller):  # fresh state objects every time, in case a controller writes into them
        out = []
        for k, F in enumerate(measured):
            state = SimpleNamespace(t=k * CONTROL_PERIOD, q=q.copy(), dq=np.zeros(2), x=x.copy(),
                                    dx=np.zeros(2), F=F.copy(), in_contact=True)
            tau = _checks.call(controller, state, model, name="your controller")
            out.append(tau[0] if isinstance(tau, tuple) else tau)
        _checks._finish()
        try:
            out = np.array(out, dtype=float)
        except (TypeError, ValueError):
            raise AssertionError("your controller should return one torque per joint, an array of shape (2,); "
                                 f"it returned {out[0]!r}.") from None
        if not np.all(np.isfinite(out)):
            raise AssertionError(f"your controller returned non-finite torques (e.g. {out[~np.isfinite(out)][0]}) "
                                 "for ordinary measurements: check for a division by zero or an uninitialised "
                                 "integral.")
        return out

    first = _checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, name="PIForceController")
    if not callable(getattr(first, "reset", None)):
        raise AssertionError("PIForceController has no reset() method. simulate() calls it before every run "
                             "to start the integral from zero.")
    _checks.call(first.reset, name="reset")
    before = run(first)
    _checks.call(first.reset, name="reset")
    again = run(first)
    if not _same(again, before):
        raise AssertionError("After reset() the same measurements gave different torques than the first time: "
                             "reset() does not clear the integral, so a second simulation starts wound up "
                             "with the error of the first. Set the integral back to zero in reset().")
    other = _checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, name="PIForceController")
    _checks.call(other.reset, name="reset")
    if not _same(run(other), before):
        raise AssertionError("A new controller, after reset(), gave different torques than the first one for "
                             "the same measurements: the integral is shared between controllers (kept at module "
                             "or class level?). Keep it on the instance: self.integral = ... in reset().")
