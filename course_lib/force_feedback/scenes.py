"""Assignment 02: the arm pressing on a wall, its widget, and the checks of the exercises.

    plant = wall_plant()                                  # the arm, a wall at x = 0.6 m
    traj = press(open_loop_controller([10.0, 0.0]), mass_scale=1.2)
    live = force_widget(PIForceController)                # sliders K_p, K_i, mass_scale

The checks are what the notebook's self-check (no `rng`: the lesson's numbers) and
hidden-test cells (`rng=random_generator()`: random inputs) call. They hold no answers:
the Jacobian is compared with MuJoCo's, `joint_torques` and `pi_force_step` with the
exercises' laws, and the controller is called directly with known states and an internal
model whose masses and link lengths differ from the arm's (compared with the law of that
model, `course_lib.keys.force_feedback`) before it is run in simulation. The laws and the
reference controller live in `course_lib.keys`, which the student release leaves out: the
hidden tests (`rng`) compute with them, the self-checks read their values at the
self-checks' own inputs from `course_lib.recorded_values` (`course_lib.recorded`). An answer that is, or calls, the course's or MuJoCo's own implementation
of what the exercise asks for is refused by identity (what it runs), never by the names
it uses. Like `course_lib.checks` they start with `checks._finish()`, call the student's
code through `checks.call` and decide through `checks.check_array`; every failure
message states the inputs that failed.
"""

from __future__ import annotations

import contextlib
import math
import sys
from types import SimpleNamespace

import mujoco
import numpy as np

from . import checks as _checks
from . import laws as _laws
from . import recorded as _recorded
from .arm import planar_arm
from .robot import Plant, RobotModel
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


def press(controller, mass_scale=1.0, duration=1.5, control_rate=1000.0):
    """Run `controller` on the arm at the wall, its internal model's masses × `mass_scale`,
    called `control_rate` times a second."""
    plant = wall_plant()
    return simulate(plant, controller, duration, q0=plant.inverse_kinematics(START),
                    model=plant.internal_model(mass_scale=mass_scale), control_rate=control_rate,
                    progress=False)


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

_same = _checks.agrees   # got agrees with expected (shape, finite, within tolerance)


def _numbers(value):
    """A gain or vector as plain numbers for a message, so the failing case can be rerun."""
    return f"{value:.6g}" if isinstance(value, (int, float)) else str(np.round(np.asarray(value, float), 6).tolist())


# -- refusing the course's own implementations: by what the answer runs, never by its names --
_MUJOCO_JACOBIANS = ("mj_jac", "mj_jacSite", "mj_jacBody", "mj_jacBodyCom", "mj_jacGeom", "mj_jacPointAxis",
                     "mj_jacSubtreeCom", "mj_jacDot")


def _library_jacobians():
    """{label: object} of every Jacobian course_lib and MuJoCo compute."""
    found = {"course_lib's RobotModel.jacobian": RobotModel.jacobian}
    try:  # the analytic Jacobian is the exercise: only the instructor's course_lib (keys) has it
        from .keys.laws import planar_jacobian
        found["course_lib.planar_jacobian"] = planar_jacobian
    except ImportError:
        pass
    if callable(getattr(Plant, "tip_jacobian", None)):
        found["course_lib's Plant.tip_jacobian"] = Plant.tip_jacobian
    found.update({f"mujoco.{name}": getattr(mujoco, name) for name in _MUJOCO_JACOBIANS if hasattr(mujoco, name)})
    return found


def _law_functions(*names):
    """The course's own laws of these names where they exist (the instructor's course_lib), and the
    checks' references of the controller in course_lib.keys (run by an answer, they are refused too)."""
    found = {f"course_lib.laws.{name}": getattr(_laws, name) for name in names if hasattr(_laws, name)}
    try:  # only the instructor's course_lib (the grading machine) has them
        from .keys import force_feedback as _keys
    except ImportError:
        return found
    found.update({"course_lib's reference PI controller": _keys.PIController.__call__,
                  "course_lib's reference law": _keys.reference_torques,
                  "course_lib's reference of a shared integral": _keys.shared_torques})
    return found


@contextlib.contextmanager
def _watching(forbidden, answer=None):
    """Collects the labels of the `forbidden` objects that run inside the block (Python functions
    by their code, C functions by identity), and of `answer` if it is one of them."""
    codes = {obj.__code__: label for label, obj in forbidden.items() if hasattr(obj, "__code__")}
    builtin = {id(obj): label for label, obj in forbidden.items() if not hasattr(obj, "__code__")}
    ran = [label for label, obj in forbidden.items() if answer is obj]

    def watch(frame, event, arg):
        label = codes.get(frame.f_code) if event == "call" else builtin.get(id(arg)) if event == "c_call" else None
        if label is not None and label not in ran:
            ran.append(label)

    previous = sys.getprofile()
    sys.setprofile(watch)
    try:
        yield ran
    finally:
        sys.setprofile(previous)


def _watched_call(function, forbidden, *args, name):
    """`checks.call(function, *args)`, and the labels of the `forbidden` objects it ran (itself included)."""
    with _watching(forbidden, function) as ran:
        result = _checks.call(function, *args, name=name)
    return result, ran


def _refuse(where, ran, task):
    _checks._finish()
    raise _checks.CheckFailed(f"{where} ran {' and '.join(ran)}, the course's (or MuJoCo's) own implementation: "
                         f"0 points for this part. {task} Helper functions of your own are fine, whatever "
                         f"their names.")


# -- Exercise 1: the Jacobian -----------------------------------------------------------------
def check_tip_jacobian(tip_jacobian, rng=None, trials=None):
    """`tip_jacobian(q, l1, l2)` equals MuJoCo's Jacobian of the tip [x, z]: at q = [0.3, 0.8] rad of the
    default arm without `rng`, at `trials` (5) random q and link lengths with it. Refused if it is or
    runs a Jacobian of course_lib or MuJoCo."""
    _checks._finish()
    trials = (1 if rng is None else 5) if trials is None else trials
    forbidden = _library_jacobians()
    for k in range(trials):
        if rng is None:
            q, l1, l2 = np.array([0.3, 0.8]), 0.5, 0.5
        else:
            q, (l1, l2) = rng.uniform(-math.pi, math.pi, 2), (float(v) for v in rng.uniform(0.2, 1.0, 2))
        expected = planar_arm(l1=l1, l2=l2).true_model.jacobian(q)
        where = f"tip_jacobian(q={np.round(q, 4).tolist()}, l1={l1:.4f}, l2={l2:.4f})"
        got, ran = _watched_call(tip_jacobian, forbidden, q.copy(), l1, l2, name="tip_jacobian")
        if ran:
            _refuse(where, ran, "This exercise asks you to write the Jacobian from the forward kinematics "
                                "yourself (np.sin and np.cos of q1 and q1 + q2).")
        try:
            _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9,
                                hint="row 0 is dx/dq, row 1 is dz/dq; column j is the derivative by q_j.")
        except AssertionError:
            if _same(got, expected.T) and not _same(got, expected):
                raise _checks.CheckFailed(f"{where} returned the transpose of J: rows must be the task directions "
                                     f"(x, z), columns the joints (q1, q2), so that tip velocity = J @ dq.") from None
            raise


# -- Exercise 2: joint torques ---------------------------------------------------------------
def check_joint_torques(joint_torques, rng=None):
    """`joint_torques(J, F, g=None)` is `g + J^T F` (laws.jacobian_transpose_torques): the lesson's numbers
    without `rng`, random n x m cases with and without g with it."""
    _checks._finish()
    if rng is None:  # the lesson's Exercise 2: scenario A (F_d) and scenario B (F_tip), g~ = 0
        J = np.array([[1.0, 2.0], [0.0, 1.0]])
        cases = [(J, np.array([3.0, 1.0]), None), (J, np.array([2.0, 0.5]), None)]
    else:
        cases = []
        for n, m, with_g in ((2, 2, False), (3, 2, True), (2, 4, False), (6, 3, True)):
            cases.append((rng.normal(size=(n, m)), rng.normal(size=n) * 10, rng.normal(size=m) if with_g else None))
    forbidden = _law_functions("jacobian_transpose_torques")
    law = _recorded.law("jacobian_transpose_torques", rng)
    for J, F, g in cases:
        n, m = J.shape
        expected = law(J, F, g)
        args = (J.copy(), F.copy()) if g is None else (J.copy(), F.copy(), g.copy())
        where = f"joint_torques(J={np.round(J, 4).tolist()}, F={np.round(F, 4).tolist()}" + \
                ("" if g is None else f", g={np.round(g, 4).tolist()}") + ")"
        try:
            got, ran = _watched_call(joint_torques, forbidden, *args, name="joint_torques")
        except AssertionError as failure:
            if "NotImplementedError" in str(failure):
                raise
            raise _checks.CheckFailed(f"{failure} With J of shape ({n}, {m}) ({n} task directions, {m} joints), "
                                 f"F has {n} entries and tau = g + J^T F has {m}: did you multiply by J "
                                 f"instead of J.T? (inputs: {where})") from None
        if ran:
            _refuse(where, ran, "Write tau = g + J^T F yourself.")
        try:
            _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9,
                                hint=f"expected one torque per joint, a flat array of {m} numbers.")
        except AssertionError:
            if n == m and _same(got, J @ F + (0.0 if g is None else g)):
                raise _checks.CheckFailed(f"{where} returned J @ F: a force maps to joint torques through the "
                                     f"transpose, tau = g + J.T @ F.") from None
            if g is not None and _same(got, J.T @ F):
                raise _checks.CheckFailed(f"{where} left out the gravity torques g: tau = g + J^T F.") from None
            raise


# -- Exercise 3 (a): one step of the PI law ----------------------------------------------------
def _gain_matrix(rng, n, size):
    """A gain matrix that is clearly not diagonal: |off-diagonal| >= 0.2 x the diagonal's scale."""
    off = rng.choice([-1.0, 1.0], (n, n)) * rng.uniform(0.2, 0.4, (n, n)) * (1.0 - np.eye(n))
    return size * (np.diag(rng.uniform(0.6, 1.4, n)) + off)


def check_pi_step(pi_force_step, rng=None):
    """`pi_force_step(F_d, F_tip, integral, dt, K_p, K_i)` returns `(F_command, new_integral)` as
    laws.pi_force_step does (either order of updating and using the integral). The gains are
    given as the text promises: plain Python floats, or n x n NumPy matrices (not diagonal)."""
    _checks._finish()
    if rng is None:  # the notebook's numbers, then the same with gain matrices
        F_d, F_tip, integral = np.array([10.0, 0.0]), np.array([9.0, 0.5]), np.array([0.1, -0.2])
        cases = [(F_d, F_tip, integral, 0.001, 0.5, 20.0),
                 (F_d, F_tip, integral, 0.001, np.array([[0.5, 0.1], [0.0, 0.8]]),
                  np.array([[20.0, 0.0], [5.0, 10.0]]))]
    else:
        cases = []
        for n, matrix in ((2, False), (3, False), (2, True), (3, True)):
            if matrix:
                gains = (_gain_matrix(rng, n, rng.uniform(0.3, 2.0)), _gain_matrix(rng, n, rng.uniform(5.0, 50.0)))
            else:
                gains = (float(rng.uniform(0.1, 2.0)), float(rng.uniform(5.0, 50.0)))
            cases.append((rng.normal(size=n) * 10, rng.normal(size=n) * 10, rng.normal(size=n),
                          float(rng.uniform(1e-4, 1e-2)), *gains))
    forbidden = _law_functions("pi_force_step")
    law = _recorded.law("pi_force_step", rng)
    for F_d, F_tip, integral, dt, K_p, K_i in cases:
        command, new = law(F_d, F_tip, integral, dt, K_p, K_i)
        command_before = law(F_d, F_tip, integral, 0.0, K_p, K_i)[0]
        where = (f"pi_force_step(F_d={np.round(F_d, 4).tolist()}, F_tip={np.round(F_tip, 4).tolist()}, "
                 f"integral={np.round(integral, 4).tolist()}, dt={dt:.6g}, K_p={_numbers(K_p)}, K_i={_numbers(K_i)})")
        given = [K if isinstance(K, float) else np.array(K) for K in (K_p, K_i)]  # fresh copies, same form
        out, ran = _watched_call(pi_force_step, forbidden, F_d.copy(), F_tip.copy(), integral.copy(), dt,
                                 *given, name="pi_force_step")
        if ran:
            _refuse(where, ran, "Write the PI step yourself.")
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            _checks._finish()
            raise _checks.CheckFailed(f"{where} should return two arrays, (F_command, new_integral); got "
                                 f"{type(out).__name__}. Hint: end with `return F_command, integral`.")
        got_command, got_new = out
        flipped, flipped_new = law(F_d, 2 * F_d - F_tip, integral, dt, K_p, K_i)
        if _same(got_command, flipped) or (_same(got_new, flipped_new) and not _same(got_new, new)):
            raise _checks.CheckFailed(f"{where}: the force error has the wrong sign. It is F_e = F_d - F_tip, "
                                 f"positive when the tip presses less than desired, so the command grows.")
        if np.ndim(K_p) and not _same(got_command, command) and _same(
                got_command, F_d + np.diag(K_p) * (F_d - F_tip) + np.diag(K_i) * new):
            raise _checks.CheckFailed(f"{where}: with gain matrices, multiply with @ (K_p @ F_e), not elementwise.")
        _checks.check_array(f"{where}, new_integral", got_new, new, rtol=1e-6, atol=1e-9,
                            hint="add this step's error times dt to the integral: integral + F_e * dt.")
        if not _same(got_command, command_before):  # either order of update and use is fine
            _checks.check_array(f"{where}, F_command", got_command, command, rtol=1e-6, atol=1e-9,
                                hint="F_command = F_d + K_p F_e + K_i * integral; a plain-number gain k "
                                     "means k times the identity, a matrix multiplies with @.")


# -- Exercise 3 (b): the controller, called directly and in simulation --------------------------
def _state(t, q, F, x):
    return SimpleNamespace(t=t, q=np.array(q, dtype=float), dq=np.zeros(2), x=np.array(x, dtype=float),
                           dx=np.zeros(2), F=np.array(F, dtype=float), in_contact=True)


def _torques(controller, state, model, what, flatten=False):
    """One call of the student's controller; its torques as a float array of shape (2,)
    (`flatten`: two torques in another shape are fine too, for the tests of part (c))."""
    out = _checks.call(controller, state, model, name=what)
    tau = out[0] if isinstance(out, tuple) else out
    try:
        tau = np.array(tau, dtype=float)
    except (TypeError, ValueError):
        tau = None
    _checks._finish()
    if flatten and tau is not None and tau.size == 2:
        tau = tau.reshape(2)
    if tau is None or tau.shape != (2,):
        shape = "" if tau is None else f" of shape {tau.shape}" + (
            ": return a flat array (np.ravel), as joint_torques should" if tau.size == 2 else "")
        raise _checks.CheckFailed(f"{what} should return one torque per joint, an array of shape (2,); it returned "
                             f"{type(out).__name__}{shape} for the state t = {state.t:.4g} s, F = "
                             f"{np.round(state.F, 4).tolist()} N ({tau if tau is None else tau.tolist()}).")
    if not np.all(np.isfinite(tau)):
        raise _checks.CheckFailed(f"{what} returned non-finite torques {tau.tolist()} for ordinary measurements "
                             f"(t = {state.t:.4g} s, F = {state.F.tolist()} N): check for a division by zero "
                             f"or an uninitialised integral.")
    return tau


def _new_controller(PIForceController, F_d, K_p, K_i, dt):
    controller = _checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, dt=dt, name="PIForceController")
    if callable(getattr(controller, "reset", None)):
        _checks.call(controller.reset, name="reset")  # as cl.simulate does before a run
    return controller


def _direct_case(rng):
    """A controller's gains and control period, a model whose masses and link lengths are off,
    and a recorded sequence of states at that control period."""
    plant = wall_plant()
    q0 = plant.inverse_kinematics(START)
    if rng is None:
        F_d, K_p, K_i, dt = np.array([10.0, 0.0]), 0.8, 30.0, 0.002
        mass_scale, lengths = np.array([1.2, 1.2]), (0.53, 0.47)
        qs = [q0 + np.array([0.01, -0.02]) * k for k in range(4)]
        Fs = [np.array([3.0, 0.4]), np.array([7.5, -0.3]), np.array([11.0, 0.8]), np.array([9.6, -0.1])]
    else:
        F_x = rng.uniform(5.0, 20.0)
        F_d = np.array([F_x, rng.uniform(-0.1, 0.1) * F_x])
        K_p, K_i = float(rng.uniform(0.7, 1.5)), float(rng.uniform(30.0, 80.0))   # clearly not 0.5 and 20
        dt = float(rng.choice([0.0005, 0.002, 0.004]))                           # clearly not 1 ms
        mass_scale = rng.choice([-1.0, 1.0], 2) * rng.uniform(0.15, 0.35, 2) + 1.0
        lengths = tuple(float(v) for v in 0.5 + rng.choice([-1.0, 1.0], 2) * rng.uniform(0.03, 0.07, 2))
        qs = [q0 + rng.normal(scale=0.05, size=2) for _ in range(6)]
        Fs = [F_d * rng.uniform(0.0, 1.3) + rng.normal(scale=0.5, size=2) for _ in range(6)]
    model = plant.internal_model(mass_scale=mass_scale, l1=lengths[0], l2=lengths[1])
    states = [_state(k * dt, q, F, plant.true_model.tip_position(q)) for k, (q, F) in enumerate(zip(qs, Fs))]
    return SimpleNamespace(F_d=F_d, K_p=K_p, K_i=K_i, dt=dt, mass_scale=mass_scale, lengths=lengths,
                           model=model, plant=plant, states=states)


_LAW_MISTAKES = {  # variant of course_lib.keys.force_feedback.LAW_VARIANTS -> what the student reads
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


def _law_table(case, rng):
    """The torques of part (b)'s law and of its typical mistakes over the case's states:
    {variant: array (2 orders of the integral's update, states, 2)} (course_lib.keys.force_feedback)."""
    table = _recorded.law("force_feedback.pi_law_table", rng)
    return table(np.array([s.q for s in case.states]), np.array([s.F for s in case.states]), case.F_d, case.K_p,
                 case.K_i, case.dt, np.asarray(case.mass_scale, dtype=float), np.asarray(case.lengths, dtype=float))


def _check_law_directly(PIForceController, rng):
    case = _direct_case(rng)
    label = (f"PIForceController(F_d={_numbers(case.F_d)}, K_p={case.K_p:.6g}, K_i={case.K_i:.6g}, "
             f"dt={case.dt:.6g}) called directly with a model whose masses are x {_numbers(case.mass_scale)} "
             f"and link lengths {_numbers(case.lengths)} m")
    controller = _new_controller(PIForceController, case.F_d, case.K_p, case.K_i, case.dt)
    forbidden = _law_functions("pi_force_step", "jacobian_transpose_torques")
    with _watching(forbidden, PIForceController) as ran:
        got = [_torques(controller, state, case.model, "your controller") for state in case.states]
    if ran:
        _refuse(label, ran, "Build the controller from your own joint_torques and pi_force_step.")
    got = np.array(got)
    table = _law_table(case, rng)
    if any(_same(got, torques, rtol=1e-6, atol=1e-8) for torques in table["right"]):
        return
    for name, why in _LAW_MISTAKES.items():
        if any(_same(got, torques, rtol=1e-6, atol=1e-8) for torques in table[name]):
            raise _checks.CheckFailed(f"{label}: your controller {why}")
    expected = table["right"][0]
    k = int(np.argmax(np.max(np.abs(got - expected), axis=1) > 1e-6 + 1e-6 * np.abs(expected).max()))
    state = case.states[k]
    history = "; ".join(f"F = {np.round(s.F, 4).tolist()}" for s in case.states[:k + 1])
    _checks.check_array(
        f"{label}, call {k + 1} (t = {state.t:.6g} s, q = {np.round(state.q, 6).tolist()} rad; measured so far, "
        f"from a fresh reset: {history} N): tau", got[k], expected[k], rtol=1e-6, atol=1e-8,
        hint="tau = g~(q) + J(q)^T (F_d + K_p F_e + K_i * integral), F_e = F_d - state.F, the integral grown by "
             "F_e * self.dt per call, J and g~ from `model`.")


def _simulated(PIForceController, F_d, K_p, K_i, mass_scale, duration, label):
    controller = _checks.call(PIForceController, F_d.copy(), K_p=K_p, K_i=K_i, name="PIForceController")
    try:
        return press(controller, mass_scale, duration)
    except SimulationError as error:
        cause = error.__cause__
        if isinstance(cause, NotImplementedError):
            raise _checks.CheckFailed(f"{label}: your controller still raises NotImplementedError. Hint: replace "
                                 f"`raise NotImplementedError()` with your code.") from None
        hint = (" If it diverges even with small gains, check the sign of F_e = F_d - F_tip: the wrong sign "
                "turns the feedback positive." if "unstable" in str(error) else "")
        raise _checks.CheckFailed(f"{label}: the simulation stopped. {error}{hint}") from None


def check_pi_controller(PIForceController, rng=None, cases=None, duration=1.5):
    """The controller's law, then its force on the wall.

    1. Called directly on a recorded sequence of states, with a control period other than 1 ms
       and an internal model whose masses and link lengths differ from the arm's, it returns
       the torques of laws.pi_force_step + laws.jacobian_transpose_torques of that model
       (either order of updating and using the integral).
    2. In simulation (1 kHz, `cases` runs: 1 without `rng`, 3 random ones with it) the steady
       force on the wall is within 2 % of F_d despite a wrong model, without oscillating.
    """
    _checks._finish()
    cases = (1 if rng is None else 3) if cases is None else cases
    _check_law_directly(PIForceController, rng)
    for k in range(cases):
        if rng is None:
            F_d, mass_scale, K_p, K_i = np.array([10.0, 0.0]), np.array([1.2, 1.2]), 0.5, 20.0
        else:
            F_x = rng.uniform(5.0, 20.0)
            F_d = np.array([F_x, rng.uniform(-0.08, 0.08) * F_x])  # inside the wall's friction cone
            mass_scale, K_p, K_i = rng.uniform(0.8, 1.25, 2), float(rng.uniform(0.3, 1.0)), float(rng.uniform(10.0, 40.0))
        label = (f"case {k + 1} of {cases} (F_d = {np.round(F_d, 3).tolist()} N, K_p = {K_p:.6g}, K_i = {K_i:.6g}, "
                 f"model masses x {np.round(mass_scale, 4).tolist()})")
        traj = _simulated(PIForceController, F_d, K_p, K_i, mass_scale, duration, label)
        last = traj.F[traj.t >= traj.t[-1] - 0.2]
        size = float(np.linalg.norm(F_d))
        error = float(np.linalg.norm(last.mean(axis=0) - F_d)) / size
        swing = float(np.max(np.linalg.norm(last - F_d, axis=1))) / size
        _checks._finish()
        if not (math.isfinite(error) and error <= 0.02 and swing <= 0.05):
            raise _checks.CheckFailed(
                f"{label}: over the last 0.2 s the force on the wall was {np.round(last.mean(axis=0), 3).tolist()} N "
                f"on average, {100 * error:.1f} % away from F_d (at most 2 % allowed), and up to {100 * swing:.1f} % "
                f"away at times (at most 5 %). Hint: a steady offset means the integral term is missing or "
                f"wrong; a swing means an oscillation. Compare with the open-loop run above.")


# -- Exercise 3 (c): reset() and one integral per controller ----------------------------------
def check_pi_reset(PIForceController, rng=None):
    """Every controller keeps its own integral, and `reset()` clears it.

    Two controllers A and B (different F_d, the notebook's gains 0.5 and 20, dt = 1 ms) are
    called in turn, A, B, A, B, ..., with the same joint angles and changing measured forces;
    from call to call each one's torques must change as the PI law says (laws.pi_force_step,
    either order): a shared integral, or torques that never change, fail. Then A.reset() and
    A's measurements again: the same torques as the first time. (Steps of the torques, not
    the torques themselves, and J or J^T, either sign of F_e: a mistake of the law that
    Exercise 2 or parts (a) and (b) grade - the gravity term, the model, dt, the transpose,
    the sign - costs nothing here.)
    """
    _checks._finish()
    plant = wall_plant()
    mass_scale = 1.2
    model = plant.internal_model(mass_scale=mass_scale)
    q = plant.inverse_kinematics(START)
    x = plant.true_model.tip_position(q)
    K_p, K_i, dt = 0.5, 20.0, CONTROL_PERIOD
    if rng is None:
        F_d_a, F_d_b = np.array([10.0, 0.0]), np.array([6.0, 1.0])
        measured_a = [np.array([2.0 + 0.9 * k, 0.3]) for k in range(8)]
        measured_b = [np.array([9.0 - 0.5 * k, -0.4]) for k in range(8)]
    else:
        F_d_a, F_d_b = (np.array([rng.uniform(5.0, 20.0), rng.uniform(-1.0, 1.0)]) for _ in range(2))
        measured_a, measured_b = (list(F_d * rng.uniform(0.0, 1.2, (8, 1)) + rng.normal(scale=0.5, size=(8, 2)))
                                  for F_d in (F_d_a, F_d_b))
    states_a = lambda: [_state(k * dt, q, F, x) for k, F in enumerate(measured_a)]  # noqa: E731 (fresh each time)
    states_b = [_state(k * dt, q, F, x) for k, F in enumerate(measured_b)]
    first = _checks.call(PIForceController, F_d_a.copy(), K_p=K_p, K_i=K_i, dt=dt, name="PIForceController")
    if not callable(getattr(first, "reset", None)):
        _checks._finish()
        raise _checks.CheckFailed("PIForceController has no reset() method. simulate() calls it before every run "
                             "to start the integral from zero.")
    second = _new_controller(PIForceController, F_d_b, K_p, K_i, dt)
    _checks.call(first.reset, name="reset")
    got_a, got_b = [], []
    for state_a, state_b in zip(states_a(), states_b):
        got_a.append(_torques(first, state_a, model, "your controller", flatten=True))
        got_b.append(_torques(second, state_b, model, "your controller", flatten=True))
    got_a, got_b = np.array(got_a), np.array(got_b)
    setting = f"K_p = {K_p:g}, K_i = {K_i:g}, dt = {dt:g} s, q = {np.round(q, 6).tolist()} rad at every call"

    def steps(torques):
        return torques - torques[0]

    # per controller, the law in either order, and also with the two mistakes that Exercise 2 and parts (a)
    # and (b) already grade (J instead of J^T, F_e the wrong way round): this part grades the state only;
    # and A's torques if both shared one integral (course_lib.keys.force_feedback.pi_reset_table)
    table = _recorded.law("force_feedback.pi_reset_table", rng)(q, np.array(measured_a), np.array(measured_b),
                                                               F_d_a, F_d_b, K_p, K_i, dt, mass_scale)

    def follows(got, forms):
        return any(_same(steps(got), steps(torques), rtol=1e-6, atol=1e-8) for torques in forms)

    for name, got, states in (("A", got_a, states_a()), ("B", got_b, states_b)):
        F_d = F_d_a if name == "A" else F_d_b
        if follows(got, table[name]):
            continue
        if follows(got_a, table["shared"]):
            raise _checks.CheckFailed(
                f"Two controllers, A (F_d = {_numbers(F_d_a)} N) and B (F_d = {_numbers(F_d_b)} N), called in turn "
                f"({setting}): A's torques grew with B's force errors too, so the integral is shared between "
                f"controllers (kept at module or class level?). Keep it on the instance: self.integral = ... in "
                f"reset(), and self.integral = self.integral + ... in __call__.")
        expected = steps(table[name][0])
        raise _checks.CheckFailed(
            f"Controller {name} (F_d = {_numbers(F_d)} N, {setting}), fed the measured forces "
            f"{np.round([s.F for s in states], 4).tolist()} N one per call, after reset(): its torques should change "
            f"from the first call by J^T (K_p (F_e[k] - F_e[0]) + K_i (integral[k] - integral[0])) = "
            f"{np.round(expected, 4).tolist()} N·m, got {np.round(steps(got), 4).tolist()} N·m. Hint: the integral "
            f"is state: it must grow by F_e * dt at every call and the torques must use it (a controller whose "
            f"torques never change has no integral).")
    _checks.call(first.reset, name="reset")
    again = np.array([_torques(first, state, model, "your controller", flatten=True) for state in states_a()])
    if not _same(again, got_a, rtol=1e-6, atol=1e-8):
        raise _checks.CheckFailed(
            f"After reset(), controller A (F_d = {_numbers(F_d_a)} N, {setting}) gave torques "
            f"{np.round(again, 4).tolist()} N·m for the same measurements, not {np.round(got_a, 4).tolist()} as the "
            f"first time: reset() does not clear the integral, so a second simulation starts wound up with the "
            f"error of the first. Set the integral back to zero in reset().")
