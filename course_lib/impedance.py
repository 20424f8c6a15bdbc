"""Assignment 03 (impedance control): scenarios, the model a controller promises, checks.

    from course_lib import impedance as imp
    plant = imp.free_arm()                              # the arm, no wall
    model = imp.promised_model(Lambda, B_d, K_d)         # Λ ẍ + B_d ẋ + K_d (x - x_r) = f_ext
    traj, deflection = imp.force_step(plant, controller, x_r, force=[5, 0])
    imp.step_metrics(traj.t, deflection @ direction)     # overshoot (%), settling time (s)

What an impedance controller promises is a linear mass-spring-damper in task space;
python-control simulates that promise (`promised_model`, `predicted_deflection`) and
measures its step response (`step_metrics`), so the hidden tests compare a student's
controller in MuJoCo against it. `force_feedback_impedance` is the variant with a
force sensor that shapes the apparent inertia (used to show what a sensor delay does
against a stiff wall), and `impedance_explorer` is the notebook's widget (one axis:
the scalars m_d, b_d, k_d).

The checks at the bottom, one per graded cell of the notebook, are its self-checks
(`rng=None`: fixed numbers, the lesson's where it has some) and its hidden tests
(`rng=random_generator()`: random inputs). They raise AssertionError with a message
for students (the inputs, expected, got, a hint), or return the points (Exercise 1):

    check_exercise_1(answer_exercise_1, rng)                 the letter of Exercise 1
    check_cosine_impedance(cosine_impedance, rng)            Exercise 2 (b): any passive (k_d, b_d, phi)
    check_cosine_phase(cosine_impedance_for_phase, rng)      Exercise 2 (c): (k_d, b_d) for a given phi
    check_task_space_inertia_square(task_space_inertia, rng)     Exercise 3, square J
    check_task_space_inertia_redundant(task_space_inertia, rng)  Exercise 3, n x m J, n < m
    check_stiffness(impedance_controller, rng)               Exercise 4: the static law, steady pushes
    check_force_step(impedance_controller, rng)              Exercise 4: the whole law, a force step
    check_impedance_tf(impedance_tf, rng)                    Exercise 5 (a)
    check_crossover_frequencies(crossover_frequencies, rng)  Exercise 5 (b)

The controller checks call the student's controller directly at known states with an
internal model that differs from the arm (other masses and link lengths) and compare
its torques with `model.gravity_torques(q) + model.jacobian(q).T @ laws.impedance_force(...)`;
only then do they simulate it. The answer keys of the hidden tests are in
`course_lib.keys.impedance`.
"""

from __future__ import annotations

import dis
import functools
import math
import sys
import warnings
from types import CodeType, FunctionType, MethodType, ModuleType, SimpleNamespace

import control
import numpy as np

from . import checks as _checks
from . import laws as _laws
from .arm import planar_arm
from .plotting import style_bode_lines
from .robot import as_vector
from .sim import SimulationError, simulate

try:  # the hidden tests' answer keys: left out of the student release
    from .keys import impedance as _keys
except ImportError:  # pragma: no cover - the student release
    _keys = None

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

    so the measured force reaches the motors with the net gain `I - Λ M_d⁻¹` (its own `+F`
    and the `-Λ M_d⁻¹ F` of the target): zero for `M_d = Λ` (form 1), `-I` for a robot asked
    to feel half as heavy. A slow sensor (`simulate(..., force_delay=...)`) makes that loop
    ring against a stiff wall (`delay_demo_numbers`).
    """
    M_d, B_d, K_d = (np.asarray(a, dtype=float) for a in (M_d, B_d, K_d))
    x_r = as_vector("x_r", x_r, 2)

    def controller(state, model):
        Lambda = model.task_space_inertia(state.q)
        command = _laws.force_feedback_impedance_force(state.F, Lambda, state.x, state.dx, x_r, M_d, B_d, K_d)
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ command

    return controller


# -- the delay demo (the notebook's section 6) ---------------------------------------------
DEMO_START = (0.58, 0.0)     # m, tip (ball centre) at the start: the 2 cm ball touches the wall's face
DEMO_X_R = (0.62, 0.0)       # m, the reference of the ball's centre
DEMO_K_D = 3000.0            # N/m, on both axes
DEMO_INERTIA_FRACTION = 0.5  # M_d = this times the arm's Λ(q0): "feel half as heavy"
DEMO_DELAY = 0.005           # s, the late force sensor
DEMO_PAD_STIFFNESS = 5000.0  # N/m, the softer contact of the second remedy
DEMO_B_D = {"perfect sensor": (30.0, 0.0, WALL_STIFFNESS), "late sensor": (30.0, DEMO_DELAY, WALL_STIFFNESS),
            "more damping": (200.0, DEMO_DELAY, WALL_STIFFNESS),
            "soft pad": (30.0, DEMO_DELAY, DEMO_PAD_STIFFNESS)}   # case -> (B_d, delay, wall stiffness)


def delay_demo_numbers():
    """The numbers section 6 states, computed from the scene (no simulation).

    Geometry: the tip ball's radius, the gap between ball and wall at the start (0: touching)
    and how far the reference asks the ball into the wall. Statics: the steady force, the series
    stiffness of K_d and the wall times that depth. Dynamics (small delay T, F(t - T) ≈ F - T k_w ẋ):
    the net gain of the measured force `I - Λ M_d⁻¹` (a number: M_d is a multiple of Λ), the
    negative damping the late force puts on the arm, `(Λ M_d⁻¹ - 1) k_w T`, against the damping the
    law puts on it, `Λ M_d⁻¹ B_d`, and their difference per case (negative: the robot is not passive).
    """
    wall = stiff_wall_arm()
    radius = float(wall.mj_model.geom_size[wall.tip_geom][0])
    gap = WALL_X - (DEMO_START[0] + radius)
    depth = DEMO_X_R[0] + radius - WALL_X
    gain = 1.0 / DEMO_INERTIA_FRACTION                   # Λ M_d⁻¹
    out = {"tip_radius": radius, "start_gap": gap, "depth": depth, "force_gain": gain, "net_force_gain": 1.0 - gain}
    for name, (B_d, delay, k_w) in DEMO_B_D.items():
        series = DEMO_K_D * k_w / (DEMO_K_D + k_w)
        negative = (gain - 1.0) * k_w * delay
        out[name] = {"steady_force": series * depth, "series_stiffness": series, "injected_damping": gain * B_d,
                     "delay_damping": negative, "net_damping": gain * B_d - negative}
    return out


# -- the widget ----------------------------------------------------------------------------
FREQUENCIES = np.logspace(-2, 4, 400)   # rad/s
TIMES = np.linspace(0.0, 3.0, 600)      # s
TAP_FORCE, TAP_LENGTH = 10.0, 0.02      # N, s: the "sharp perturbation" of the widget


def _near(values, low, high):
    """The part of an asymptote inside the plotted range (NaN elsewhere, so autoscaling ignores it)."""
    return np.where((values >= low) & (values <= high), values, np.nan)


def impedance_curves(m_d, b_d, k_d):
    """What the widget draws: `(bode, time)` dicts of labelled `(x, y)` lines for one axis.

    bode: |Z(jω)| of `Z(s) = m_d s² + b_d s + k_d` (python-control; the one-axis, scalar
    version of M_d, B_d, K_d), its three asymptotes and the crossovers `k_d/b_d` and
    `b_d/m_d`; time: deflection (mm) after a 1 N step and after a sharp tap (`TAP_FORCE`
    for `TAP_LENGTH` s), responses of `1/Z(s)`.
    """
    Z = control.tf([m_d, b_d, k_d], [1.0])
    magnitude = control.frequency_response(Z, FREQUENCIES).magnitude.ravel()
    w = FREQUENCIES
    low, high = magnitude.min() / 10, magnitude.max() * 2
    bode = {
        "|Z(jω)|": (w, magnitude),
        "spring: k_d": (w, _near(np.full_like(w, k_d), low, high)),
        "damper: b_d ω": (w, _near(b_d * w, low, high)),
        "mass: m_d ω²": (w, _near(m_d * w ** 2, low, high)),
        "ω = k_d/b_d": ([k_d / b_d] * 2, [low, high]),
        "ω = b_d/m_d": ([b_d / m_d] * 2, [low, high]),
    }
    Y = control.tf([1.0], [m_d, b_d, k_d])            # deflection per newton, m/N
    step = control.step_response(Y, TIMES).outputs
    tap = control.forced_response(Y, TIMES, np.where(TIMES < TAP_LENGTH, TAP_FORCE, 0.0)).outputs
    time = {"1 N step": (TIMES, 1000 * step),
            f"{TAP_FORCE:g} N tap for {1000 * TAP_LENGTH:g} ms": (TIMES, 1000 * tap)}
    return bode, time


def impedance_explorer():
    """Sliders for `m_d`, `b_d`, `k_d` (one axis) redrawing the Bode magnitude of `Z(s)`
    with its three regimes, and the time responses of `impedance_curves`. Returns the `LivePlot`."""
    from .widgets import LivePlot

    def compute(m_d, b_d, k_d):
        bode, time = impedance_curves(m_d, b_d, k_d)
        return {"bode": bode, "time": time}

    live = LivePlot(
        compute,
        sliders={"m_d": (0.05, 20.0, 0.02, 1.0, "log"), "b_d": (0.5, 500.0, 0.02, 20.0, "log"),
                 "k_d": (5.0, 10000.0, 0.02, 400.0, "log")},
        panels={"bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Z(jω)| (N/m)",
                             xscale="log", yscale="log"),
                "time": dict(xlabel="time (s)", ylabel="deflection x − x_r (mm)")},
        title="Impedance Z(s) = m_d s² + b_d s + k_d (one axis)", figsize=(7.0, 5.6))
    style_bode_lines(live.axes["bode"])
    live.axes["bode"].legend(loc="upper left", fontsize="small")
    for ax in live.axes.values():   # minor ticks of log axes and re-layouts cost most of a redraw
        ax.minorticks_off()
    live.figure.set_layout_engine("none")   # fixed positions: no re-layout at every redraw
    live.axes["bode"].set_position([0.13, 0.57, 0.84, 0.36])
    live.axes["time"].set_position([0.13, 0.08, 0.84, 0.38])
    live.update()
    return live


# -- the exercises' data ---------------------------------------------------------------------
EXERCISE_1_OPTIONS = {
    "a": "the stiffness K_d",
    "b": "the damping B_d",
    "c": "the virtual inertia M_d",
    "d": "none: decrease the virtual inertia M_d instead",
}

# -- self-checks and hidden tests ----------------------------------------------------------------
STIFFNESS_TOLERANCE = 0.05   # relative, on the measured stiffness matrix
OVERSHOOT_TOLERANCE = 3.0    # percentage points
PULL_BACK = "the spring must pull the tip back towards x_r: the virtual force is -K_d (x - x_r)."
LAW = ("τ = model.gravity_torques(q) + model.jacobian(q).T @ (-B_d @ state.dx - K_d @ (state.x - x_r)), "
       "everything from the `model` the controller is given")

# The self-checks' numbers: symmetric, clearly not diagonal (a law that keeps only the
# diagonal of K_d or B_d fails them), and an internal model that is not the arm.
SELF_CHECK_K_D = np.array([[500.0, 120.0], [120.0, 300.0]])     # N/m
SELF_CHECK_B_D = np.array([[25.0, 6.0], [6.0, 18.0]])           # N·s/m
SELF_CHECK_X_R = [0.6, 0.1]                                     # m
SELF_CHECK_FORCE = np.array([3.0, 4.0])                         # N
SELF_CHECK_MODEL = {"mass_scale": (1.25, 0.8), "l1": 0.53, "l2": 0.47}


def _fail(message):
    _checks._finish()   # restores what the checks rely on, flags tampering
    raise AssertionError(message)


def _key(name):
    if _keys is None:
        _fail("The hidden tests need the course's answer keys (course_lib.keys.impedance), which the "
              "student release leaves out: they run when your work is graded.")
    return getattr(_keys, name)


def _numbers(a, digits=3):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def _close(got, expected, rtol=1e-6, atol=1e-6):
    try:
        got = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    expected = np.asarray(expected, dtype=float)
    return got.shape == expected.shape and bool(np.all(np.abs(got - expected) <= atol + rtol * np.abs(expected)))


# --- refusing the course's own implementations, by identity ---------------------------------------
_NOTHING = object()
_SKIPPED = frozenset({"CACHE", "EXTENDED_ARG", "NOP", "PUSH_NULL", "RESUME", "COPY_FREE_VARS"})


def _code_objects(code):
    yield code
    for const in code.co_consts:
        if isinstance(const, CodeType):
            yield from _code_objects(const)


def _resolve(owner, name):
    """`owner.name` for a module or a class (never an instance: no property runs)."""
    if isinstance(owner, (ModuleType, type)):
        try:
            return getattr(owner, name, _NOTHING)
        except Exception:
            return _NOTHING
    return _NOTHING


def _names_reached(function):
    """The objects a function's code reaches by name: globals, closure cells, imports
    and the attribute chains on modules and classes (`cl.laws.task_space_inertia`)."""
    space = function.__globals__
    builtins = space.get("__builtins__", {})
    builtins = builtins if isinstance(builtins, dict) else vars(builtins)
    cells = {}
    for name, cell in zip(function.__code__.co_freevars, function.__closure__ or ()):
        try:
            cells[name] = cell.cell_contents
        except ValueError:   # an empty cell
            pass
    found = [v for v in (function.__defaults__ or ()) if callable(v)]
    found += [v for v in (function.__kwdefaults__ or {}).values() if callable(v)]
    for code in _code_objects(function.__code__):
        local, current, importing = {}, _NOTHING, None
        for ins in dis.get_instructions(code):
            op, arg = ins.opname, ins.argval
            if op in _SKIPPED:
                continue
            if op in ("LOAD_GLOBAL", "LOAD_NAME"):
                current = space.get(arg, builtins.get(arg, _NOTHING)) if isinstance(arg, str) else _NOTHING
            elif op in ("LOAD_DEREF", "LOAD_CLASSDEREF"):
                current = cells.get(arg, local.get(arg, _NOTHING))
            elif op == "LOAD_FAST":
                current = local.get(arg, _NOTHING)
            elif op == "IMPORT_NAME":
                importing = arg
                current = sys.modules.get(arg, _NOTHING)
            elif op == "IMPORT_FROM":
                module = sys.modules.get(importing, _NOTHING)
                current = _resolve(module, arg)
                if current is _NOTHING and (importing == arg or str(importing).endswith("." + arg)):
                    current = module
            elif op in ("LOAD_ATTR", "LOAD_METHOD"):
                current = _resolve(current, arg)
            elif op.startswith("STORE_") and op != "STORE_ATTR" and op != "STORE_SUBSCR":
                if current is not _NOTHING:
                    local[arg] = current
                current = _NOTHING
                continue
            else:
                current = _NOTHING
            if current is not _NOTHING:
                found.append(current)
    found += list(cells.values())
    return found


def _reached(answer):
    """Every object the student's answer is or reaches, following the student's own helpers
    (functions and classes defined where the answer was) but not the libraries' code."""
    root = answer.__func__ if isinstance(answer, MethodType) else answer
    home = getattr(root, "__globals__", None)
    home_module = getattr(root, "__module__", None) if not isinstance(root, FunctionType) else None
    if home is None and not isinstance(root, type):
        home_module = getattr(type(root), "__module__", None)
    out, seen, todo = [], set(), [(answer, 0)]
    while todo:
        obj, depth = todo.pop()
        if id(obj) in seen or depth > 6:
            continue
        seen.add(id(obj))
        out.append(obj)
        if isinstance(obj, functools.partial):
            todo += [(obj.func, depth + 1)] + [(a, depth + 1) for a in obj.args if callable(a)]
        elif isinstance(obj, MethodType):
            todo += [(obj.__func__, depth + 1), (obj.__self__, depth + 1)]
        elif isinstance(obj, (staticmethod, classmethod)):
            todo.append((obj.__func__, depth + 1))
        elif isinstance(obj, FunctionType):
            if depth == 0 or obj.__globals__ is home or obj.__module__ == home_module:
                todo += [(v, depth + 1) for v in _names_reached(obj)]
        elif isinstance(obj, type):
            if depth == 0 or obj.__module__ in (home_module, getattr(root, "__module__", None)) or (
                    home is not None and obj.__module__ == home.get("__name__")):
                for value in vars(obj).values():
                    if isinstance(value, (FunctionType, staticmethod, classmethod, property)):
                        todo.append((value.fget if isinstance(value, property) else value, depth + 1))
        elif callable(obj) and not isinstance(obj, (ModuleType, type(len))) and depth <= 1:
            todo.append((type(obj), depth + 1))   # an instance: its class, and what it holds
            try:
                todo += [(v, depth + 1) for v in vars(obj).values() if callable(v)]
            except TypeError:
                pass
    return out


def _refuse(answer, name, references):
    """Fail if the answer is, or reaches by identity, one of `references` (course_lib's own code);
    a student's helper that only shares a name with one is fine."""
    banned = {id(r): r for r in references if r is not None}
    for obj in _reached(answer):
        if id(obj) in banned:
            ref = banned[id(obj)]
            # the exercises' laws live in course_lib.keys.laws; students reach them as course_lib.laws.<name>
            home = "course_lib.laws" if ref.__module__ == "course_lib.keys.laws" else ref.__module__
            _fail(f"{name} uses course_lib's own {home}.{ref.__qualname__}: this exercise asks you "
                  "to write that computation yourself, with NumPy. Replace the call by your own code.")


def _references(*names):
    # getattr with a default: in the student build the exercises' laws are not in course_lib.laws
    return [law for n in names if (law := getattr(_laws, n, None)) is not None] + (
        [v for k, v in vars(_keys).items() if callable(v) and not k.startswith("_")] if _keys is not None else [])


# --- Exercise 1 -------------------------------------------------------------------------------------
def check_exercise_1(answer, rng=None):
    """The letter of Exercise 1: only its format (rng=None), or scored, 1 point (the hidden test)."""
    _checks._finish()
    if rng is None:
        _checks.check_choice_format(answer, EXERCISE_1_OPTIONS)
        return None
    return _checks.check_choice(answer, _key("EXERCISE_1"), EXERCISE_1_OPTIONS, points=1,
                                hint="solve the target behaviour for the acceleration: which parameter divides "
                                     "the force?")


# --- Exercise 2 -------------------------------------------------------------------------------------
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


COSINE_TOLERANCE = 1e-6   # N per N of A: the largest gap between the two sides of the equation
ROUNDED_TOLERANCE = 1e-3  # ... and up to which a message calls an answer with rounded numbers "satisfying" it
PASSIVE_TOLERANCE = 1e-9  # a b_d or k_d of -1e-12 is rounding, not a negative damper or spring


def cosine_force(t, omega, phi, m_d, b_d, k_d):
    """What the impedance answers to the motion x(t) = cos(omega t + phi) (m): m_d ẍ + b_d ẋ + k_d x,
    in N, with ẋ and ẍ of that motion (x_r = 0). The checks of Exercise 2 substitute answers into it."""
    t = np.asarray(t, dtype=float)
    x = np.cos(omega * t + phi)
    dx = -omega * np.sin(omega * t + phi)
    ddx = -omega * omega * np.cos(omega * t + phi)
    return m_d * ddx + b_d * dx + k_d * x


def cosine_work_per_period(omega, phi, m_d, b_d, k_d, samples=2001):
    """Energy (J) that the force F_e = m_d ẍ + b_d ẋ + k_d x puts into the robot over one period of
    x(t) = cos(omega t + phi): the integral of F_e ẋ (trapezoids). Only the damper keeps any: π ω b_d."""
    t = np.linspace(0.0, 2 * np.pi / omega, samples)
    power = cosine_force(t, omega, phi, m_d, b_d, k_d) * (-omega * np.sin(omega * t + phi))
    return float(np.sum((power[1:] + power[:-1]) * np.diff(t)) / 2)


def _cosine_gap(A, omega, m_d, k_d, b_d, phi):
    """Largest |m_d ẍ + b_d ẋ + k_d x - A cos(omega t)| over one period (N), and the t where it is."""
    t = np.linspace(0.0, 2 * np.pi / omega, 97)
    gap = np.abs(cosine_force(t, omega, phi, m_d, b_d, k_d) - A * np.cos(omega * t))
    worst = int(np.argmax(gap))
    return float(gap[worst]), float(t[worst])


def _cosine_cases(rng):
    """(A, omega, m_d): the lesson's A = 2 N, omega = 10 rad/s with its three masses, or 5 random ones."""
    if rng is None:
        return [(2.0, 10.0, 0.01), (2.0, 10.0, 0.0), (2.0, 10.0, 0.02)]
    return [(float(rng.uniform(0.5, 5.0)), float(rng.uniform(1.0, 30.0)), float(rng.uniform(0.0, 2.0)))
            for _ in range(5)]


def _cosine_numbers(function, name, args, count):
    _refuse(function, name, _references())
    out = _checks.call(function, *args, name=name)
    shown = f"{name}({', '.join(f'{a:.4g}' for a in args)})"
    values = as_numbers(out, count, shown)
    if not all(math.isfinite(v) for v in values):
        _fail(f"{shown} returned {_numbers(values, 4)}: expected finite numbers.")
    return values, shown


def _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned):
    """Fail unless (k_d, b_d, phi) turns x = cos(omega t + phi) into A cos(omega t), naming the slip."""
    gap, where = _cosine_gap(A, omega, m_d, k_d, b_d, phi)
    if gap <= COSINE_TOLERANCE * A:
        return
    what = (f"{shown} returned {returned}; substituted into F_e = m_d ẍ + b_d ẋ + k_d x with x = cos(ωt + φ), "
            f"they give a force that differs from A cos(ωt) by up to {gap:.4g} N (at t = {where:.4g} s)")
    if _cosine_gap(A, omega, m_d, k_d + 2 * omega * omega * m_d, b_d, phi)[0] <= COSINE_TOLERANCE * A:
        _fail(f"{what}: the mass term has the wrong sign. Hint: ẍ = -ω² cos(ωt + φ), so m_d enters as -m_d ω².")
    if _cosine_gap(A, omega, m_d, k_d, -b_d, phi)[0] <= COSINE_TOLERANCE * A:
        _fail(f"{what}: the damping has the wrong sign. Hint: ẋ = -ω sin(ωt + φ).")
    if b_d == 0.0 and abs(math.sin(phi)) > 1e-9:
        _fail(f"{what}: with b_d = 0 the force is k_d - m_d ω² times cos(ωt + φ), a cosine shifted by φ, so "
              "φ ≠ 0 needs damping. Hint: expand cos(ωt + φ) and sin(ωt + φ); the cos(ωt) parts must add up "
              "to A and the sin(ωt) parts to 0.")
    _fail(f"{what}. Hint: expand cos(ωt + φ) and sin(ωt + φ) into cos(ωt) and sin(ωt) parts; the cos(ωt) parts "
          "must add up to A and the sin(ωt) parts to 0: two equations.")


def _no_negative_damper(shown, A, omega, m_d, k_d, b_d, phi, returned):
    """Fail if b_d < 0, saying why a negative damper matters (the issue's φ = π/6, b_d = -0.1 lands here)."""
    if b_d >= -PASSIVE_TOLERANCE:
        return
    gap = _cosine_gap(A, omega, m_d, k_d, b_d, phi)[0]
    equation = "It does satisfy F_e = A cos(ωt), but" if gap <= ROUNDED_TOLERANCE * A else \
        "(It does not satisfy F_e = A cos(ωt) either.) Whatever the phase,"
    _fail(f"{shown} returned {returned}: b_d = {b_d:.4g} N·s/m is a negative damper. {equation} a damper with "
          "b_d < 0 pushes along the motion instead of against it: over each period it gives "
          f"π ω |b_d| = {math.pi * omega * abs(b_d):.4g} J back to the environment instead of absorbing it. Such a "
          "robot is not passive, and a robot that is not passive can go unstable against a perfectly ordinary "
          "(passive) environment (section 6). Hint: with b_d >= 0 the motion lags the force: look for φ between "
          "-π and 0.")


def _no_negative_spring(shown, k_d, returned):
    if k_d < -PASSIVE_TOLERANCE:
        _fail(f"{shown} returned {returned}: k_d = {k_d:.4g} N/m is a negative spring: it pushes the tip away "
              "from x_r, so the robot is not passive (it can release energy it was never given). Hint: choose "
              "another φ, one for which k_d >= 0; φ = 0 always gives one.")


def check_cosine_impedance(cosine_impedance, rng=None):
    """Exercise 2 (b), 1 point: `cosine_impedance(A, omega, m_d) -> (k_d, b_d, phi)`, any passive answer.

    The answer is a family (one free phase), so the check substitutes the student's numbers into
    F_e = m_d ẍ + b_d ẋ + k_d x with x = cos(omega t + phi) over a period and compares with
    A cos(omega t), then requires b_d >= 0 and k_d >= 0. The lesson's A = 2 N, omega = 10 rad/s with
    m_d = 0.01, 0 and 0.02 kg (rng=None), or 5 random cases.
    """
    _checks._finish()
    for A, omega, m_d in _cosine_cases(rng):
        (k_d, b_d, phi), shown = _cosine_numbers(cosine_impedance, "cosine_impedance", (A, omega, m_d), 3)
        returned = f"k_d = {k_d:.6g} N/m, b_d = {b_d:.6g} N·s/m, φ = {phi:.6g} rad"
        _no_negative_damper(shown, A, omega, m_d, k_d, b_d, phi, returned)
        _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned)
        _no_negative_spring(shown, k_d, returned)


def _phase_cases(rng):
    """(A, omega, m_d, phi): the lesson's numbers with φ = -π/6 and φ = 0, or 5 random ones, -π/2 <= φ <= 0."""
    if rng is None:
        return [(2.0, 10.0, 0.01, -math.pi / 6), (2.0, 10.0, 0.01, 0.0)]
    return [(float(rng.uniform(0.5, 5.0)), float(rng.uniform(1.0, 30.0)), float(rng.uniform(0.0, 2.0)),
             float(rng.uniform(-math.pi / 2, -0.05))) for _ in range(5)]


#: The self-check's answers of Exercise 2 (c) for A = 2 N, omega = 10 rad/s, m_d = 0.01 kg.
SELF_CHECK_PHASE_ANSWERS = {-math.pi / 6: (1.0 + math.sqrt(3.0), 0.1), 0.0: (3.0, 0.0)}


def check_cosine_phase(cosine_impedance_for_phase, rng=None):
    """Exercise 2 (c), 1 point: `cosine_impedance_for_phase(A, omega, m_d, phi) -> (k_d, b_d)`, the one
    pair for a given phase -π/2 <= phi <= 0, judged by substitution (the lesson's numbers with φ = -π/6
    and φ = 0 for rng=None, where the expected pair is also shown; or 5 random cases)."""
    _checks._finish()
    for A, omega, m_d, phi in _phase_cases(rng):
        (k_d, b_d), shown = _cosine_numbers(cosine_impedance_for_phase, "cosine_impedance_for_phase",
                                            (A, omega, m_d, phi), 2)
        returned = f"k_d = {k_d:.6g} N/m, b_d = {b_d:.6g} N·s/m"
        if rng is None:
            expected = SELF_CHECK_PHASE_ANSWERS[phi]
            returned += f" (expected k_d = {expected[0]:.6g} N/m, b_d = {expected[1]:.6g} N·s/m)"
        _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned)


# --- Exercise 3 -------------------------------------------------------------------------------------
def _random_mass_matrix(rng, m):
    R = rng.normal(size=(m, m))
    return R @ R.T + np.diag(rng.uniform(0.5, 2.0, m))


#: The self-check's redundant cases, J and M with the Λ they give (data: the student build has no
#: answer to compute it with; tests/test_impedance.py checks it against course_lib.keys.laws)
SELF_CHECK_REDUNDANT = [
    ([[1.0, 0.5]], [[2.0, 0.3], [0.3, 1.0]], [[1.5916666666666668]]),
    ([[1.0, 0.0, 0.5], [0.2, 1.0, 0.4]], [[3.0, 0.5, 0.2], [0.5, 2.0, 0.3], [0.2, 0.3, 1.0]],
     [[1.8237647058823532, -0.33352941176470596], [-0.333529411764706, 1.822058823529412]]),
]


def _check_inertia(task_space_inertia, J, M, where, hint, expected=None):
    """`expected` given by the self-checks; the hidden tests compute it with the exercise's law."""
    J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
    got = _checks.call(task_space_inertia, J.copy(), M.copy(), name="task_space_inertia")
    expected = _laws.task_space_inertia(J, M) if expected is None else np.asarray(expected, dtype=float)
    if not _close(got, expected, 1e-6, 1e-9) and _close(got, J @ M @ J.T, 1e-6, 1e-9):
        _fail(f"{where}: you returned J M J^T = {_numbers(J @ M @ J.T)}, expected {_numbers(expected)}. "
              "Hint: the inertia seen from the tip is (J M^-1 J^T)^-1: invert M inside and the product outside.")
    _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9, hint=hint)


def _inertia_references():
    return _references("task_space_inertia")


def check_task_space_inertia_square(task_space_inertia, rng=None):
    """Λ for square Jacobians: the arm at its home pose (rng=None); random matrices and arm poses (rng)."""
    _checks._finish()
    _refuse(task_space_inertia, "task_space_inertia", _inertia_references())
    plant = free_arm()
    if rng is None:
        q = plant.home
        _check_inertia(task_space_inertia, plant.true_model.jacobian(q), plant.true_model.mass_matrix(q),
                       "task_space_inertia(J, M) of the arm at its home pose (kg)",
                       "Lambda = inv(J @ inv(M) @ J.T).", expected=plant.true_model.task_space_inertia(q))
        return
    for _ in range(3):
        J, M = rng.normal(size=(2, 2)) + 2 * np.eye(2), _random_mass_matrix(rng, 2)
        _check_inertia(task_space_inertia, J, M, f"task_space_inertia(J, M) for J = {_numbers(J)}, M = {_numbers(M)}",
                       "Lambda = (J M^-1 J^T)^-1, not J M J^T.")
    for _ in range(3):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(0.3, 2.8) * rng.choice([-1, 1])])
        _check_inertia(task_space_inertia, plant.true_model.jacobian(q), plant.true_model.mass_matrix(q),
                       f"task_space_inertia of the arm at q = {_numbers(q)} rad", "Lambda = (J M^-1 J^T)^-1.")


def check_task_space_inertia_redundant(task_space_inertia, rng=None):
    """Λ for Jacobians with more columns (joints) than rows (task directions)."""
    _checks._finish()
    _refuse(task_space_inertia, "task_space_inertia", _inertia_references())
    hint = "a non-square J has no inverse: use (J M^-1 J^T)^-1, which works for any n <= m."
    if rng is None:   # one task direction of a 2-joint robot, and a 3-joint planar robot
        cases = [(np.array(J), np.array(M), expected) for J, M, expected in SELF_CHECK_REDUNDANT]
    else:
        cases = [(rng.normal(size=(n, m)), _random_mass_matrix(rng, m), None)
                 for n, m in ((2, 3), (1, 2), (2, 4), (3, 3))]
    for J, M, expected in cases:
        n, m = J.shape
        where = f"task_space_inertia(J, M) for a {n}x{m} Jacobian and a {m}x{m} mass matrix"
        _check_inertia(task_space_inertia, J, M, f"{where} (J = {_numbers(J)}, M = {_numbers(M)})", hint, expected)


# --- Exercise 4 -------------------------------------------------------------------------------------
def _away_from_one(rng, spread, gap):
    """A factor in [1 - spread, 1 - gap] or [1 + gap, 1 + spread]: clearly not 1."""
    return float(1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(gap, spread))


def _rotated(rng, low, high, ratio):
    """A symmetric positive definite 2x2 matrix R diag(l, r l) R^T that is clearly not diagonal:
    its eigenvalues differ by the factor r in `ratio` and R turns by 22.5° to 67.5° (mod 90°),
    so every off-diagonal entry is at least 0.35 (r - 1) / r of the largest entry."""
    angle = rng.uniform(np.pi / 8, 3 * np.pi / 8) + rng.choice([0.0, np.pi / 2])
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    small = rng.uniform(low, high)
    return R @ np.diag([small, small * rng.uniform(*ratio)]) @ R.T


def draw_target(rng):
    """Random `(K_d, B_d, x_r)` of the hidden tests: stiffness 250-1000 N/m and damping
    9-34 N·s/m (eigenvalues), both full matrices (off-diagonal >= 15 % of the largest entry),
    x_r in the arm's comfortable workspace."""
    K_d = _rotated(rng, 250.0, 420.0, (1.8, 2.4))
    B_d = _rotated(rng, 9.0, 14.0, (1.8, 2.4))
    x_r = [float(rng.uniform(0.45, 0.7)), float(rng.uniform(-0.2, 0.2))]
    return K_d, B_d, x_r


def _wrong_model(plant, rng):
    """The controller's internal model for the direct calls: other masses and link lengths than the arm."""
    if rng is None:
        options = dict(SELF_CHECK_MODEL)
    else:
        options = {"mass_scale": (_away_from_one(rng, 0.4, 0.15), _away_from_one(rng, 0.4, 0.15)),
                   "l1": 0.5 * _away_from_one(rng, 0.12, 0.05), "l2": 0.5 * _away_from_one(rng, 0.12, 0.05)}
    model = plant.internal_model(**options)
    scale = np.broadcast_to(options["mass_scale"], (2,))
    what = (f"an internal model whose link masses are {_numbers(scale, 3)} times the arm's and whose links are "
            f"l1 = {options['l1']:.4f} m, l2 = {options['l2']:.4f} m long")
    return model, what


def _make(impedance_controller, K_d, B_d, x_r):
    controller = _checks.call(impedance_controller, np.array(K_d, dtype=float), np.array(B_d, dtype=float),
                              list(x_r), name=getattr(impedance_controller, "__name__", "impedance_controller"))
    if not callable(controller):
        _fail(f"impedance_controller(K_d, B_d, x_r) should return a controller function "
              f"controller(state, model) -> tau, got a {type(controller).__name__}. "
              "Hint: define the controller inside and `return` it.")
    if callable(getattr(controller, "reset", None)):
        _checks.call(controller.reset, name="your controller's reset")
    return controller


def _torques(controller, q, dq, model):
    x, dx = model.tip_position(q), model.jacobian(q) @ dq
    state = SimpleNamespace(t=0.0, q=q.copy(), dq=dq.copy(), x=x.copy(), dx=dx.copy(),
                            F=np.zeros(2), in_contact=False)
    out = _checks.call(controller, state, model, name="your controller")
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]   # (tau, {"name": value}) logs values in simulate
    try:
        tau = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (2,):
        _fail(f"your controller should return one torque per joint, an array of shape (2,); it returned {out!r}. "
              "Hint: model.jacobian(q).T @ force gives the two torques.")
    return tau, x, dx


def _law_states(plant, x_r, rng, moving):
    """Known states around x_r (joint angles and, if `moving`, joint velocities)."""
    q_r = plant.inverse_kinematics(x_r)
    if rng is None:
        offsets = [np.array([0.05, -0.08]), np.array([-0.06, 0.04])]
        speeds = [np.array([0.4, -0.6]), np.array([-0.5, 0.3])]
    else:
        offsets = [rng.uniform(0.03, 0.1, 2) * rng.choice([-1.0, 1.0], 2) for _ in range(3)]
        speeds = [rng.uniform(0.3, 1.0, 2) * rng.choice([-1.0, 1.0], 2) for _ in range(3)]
    return [(q_r + dq_offset, speed if moving else np.zeros(2)) for dq_offset, speed in zip(offsets, speeds)]


def _virtual_force(x, dx, x_r, B_d, K_d):
    """The force of form 1 at rest in the target's terms: -(B_d dx + K_d (x - x_r)), the lesson's
    target behaviour with no inertia term (laws.target_force)."""
    return -_laws.target_force(x, dx, np.zeros_like(np.asarray(x, dtype=float)), x_r, 0.0, B_d, K_d)


def _check_law(impedance_controller, K_d, B_d, x_r, rng, moving):
    """Call the controller at known states with a model that is not the arm; its torques must be
    model.gravity_torques(q) (or model.bias_torques(q, dq)) + model.jacobian(q).T @ laws.impedance_force(...)."""
    plant = free_arm()
    model, what = _wrong_model(plant, rng)
    true = plant.true_model
    controller = _make(impedance_controller, K_d, B_d, x_r)
    _refuse(controller, "your controller", _references("impedance_force", "impedance_torques",
                                                       "force_feedback_impedance_force") + [force_feedback_impedance])
    x_r = np.asarray(x_r, dtype=float)
    for q, dq in _law_states(plant, x_r, rng, moving):
        tau, x, dx = _torques(controller, q, dq, model)
        J, g = model.jacobian(q), model.gravity_torques(q)
        F = _virtual_force(x, dx, x_r, B_d, K_d)
        expected = g + J.T @ F
        if _close(tau, expected) or (moving and _close(tau, model.bias_torques(q, dq) + J.T @ F)):
            continue
        where = (f"your controller at q = {_numbers(q, 4)} rad, dq = {_numbers(dq, 4)} rad/s (state.x = "
                 f"{_numbers(x, 4)} m, state.dx = {_numbers(dx, 4)} m/s), for K_d = {_numbers(K_d, 2)} N/m, "
                 f"B_d = {_numbers(B_d, 2)} N·s/m, x_r = {_numbers(x_r, 4)} m and {what}")
        shown = f"returned {_numbers(tau, 4)} N·m, expected {_numbers(expected, 4)} N·m"
        e = x - x_r
        J_true, g_true = true.jacobian(q), true.gravity_torques(q)
        variants = [
            (g + J.T @ (-B_d @ dx + K_d @ e), PULL_BACK),
            (J.T @ F, "it left out the gravity torques: add model.gravity_torques(q)."),
            (J.T @ F - g, "it subtracts the gravity torques: add model.gravity_torques(q), the torques that hold "
                          "the arm up."),
        ] + [(g_ + J_.T @ F, "it computes with the real arm's equations (course_lib's planar_* functions, a plant "
                             "of its own, ...), not with the internal model: use the `model` the controller is "
                             "given, model.jacobian(q) and model.gravity_torques(q).")
             for J_, g_ in ((J_true, g_true), (J, g_true), (J_true, g))]
        if moving:
            variants.append((g + J.T @ (-K_d @ e), "it leaves out the damping: the virtual force is "
                             "-B_d ẋ - K_d (x - x_r), with ẋ = state.dx."))
        for candidate, why in variants:
            if _close(tau, candidate):
                _fail(f"{where}: {shown}; {why}")
        # the gains it is given must matter: the same state with doubled gains
        for name, K2, B2 in (("K_d", 2 * K_d, B_d), ("B_d", K_d, 2 * B_d))[:2 if moving else 1]:
            other, _, _ = _torques(_make(impedance_controller, K2, B2, x_r), q, dq, model)
            if _close(other, tau):
                _fail(f"{where}: {shown}; with {name} doubled it returns the same torques, so it ignores the "
                      f"{name} it is given: use the parameters of impedance_controller(K_d, B_d, x_r), not numbers "
                      "of your own.")
        diagonal = (np.diag(np.diag(K_d)), np.diag(np.diag(B_d)))
        for K_, B_ in ((diagonal[0], B_d), (K_d, diagonal[1]), diagonal):
            if _close(tau, g + J.T @ _virtual_force(x, dx, x_r, B_, K_)):
                _fail(f"{where}: {shown}; it uses only the diagonal of K_d or B_d: they are full matrices (the axes "
                      "are coupled); multiply with @, K_d @ (state.x - x_r).")
        _checks.check_array(f"{where}: torques (N·m)", tau, expected, rtol=1e-6, atol=1e-6, hint=LAW + ".")


def _run(impedance_controller, K_d, B_d, x_r, force, duration, what):
    controller = _make(impedance_controller, K_d, B_d, x_r)
    try:
        return force_step(free_arm(), controller, x_r, force, duration=duration)
    except SimulationError as error:
        if isinstance(error.__cause__, NotImplementedError):
            _fail(f"{what}: your controller still raises NotImplementedError. Hint: replace "
                  "`raise NotImplementedError()` with your code.")
        _fail(f"{what}: the simulation of your controller stopped: {error} If the tip ran away from x_r, "
              f"{PULL_BACK}")


def _measure_stiffness(impedance_controller, K_d, B_d, x_r, push):
    """Push the tip with `push` newtons along x, then along z; the steady deflections
    must give back the stiffness matrix `K_d` within 5 %."""
    label = f"K_d = {_numbers(K_d, 1)} N/m, B_d = {_numbers(B_d, 1)} N·s/m, x_r = {_numbers(x_r)} m"
    columns = []
    for axis, name in ((0, "x"), (1, "z")):
        force = np.zeros(2)
        force[axis] = push
        traj, deflection = _run(impedance_controller, K_d, B_d, x_r, force, 1.5,
                                f"pushing the tip with {push:g} N along {name} ({label})")
        steady = np.mean(deflection[traj.t >= traj.t[-1] - 0.4], axis=0)
        if np.max(np.abs(deflection)) > 0.2:
            _fail(f"pushing the tip with {push:g} N along {name} ({label}): "
                  f"the tip ran {np.max(np.abs(deflection)):.2f} m away from x_r instead of "
                  f"settling near K_d⁻¹ f = {_numbers(1000 * _solve(K_d, force), 2)} mm. Hint: {PULL_BACK}")
        columns.append(steady)
    deflections = np.array(columns).T                  # columns: the steady deflection under each push
    if not abs(np.linalg.det(deflections)) > 1e-14:
        _fail(f"under {push:g} N pushes along x and along z ({label}) the tip moved by "
              f"{_numbers(1000 * deflections, 3)} mm (columns: per push); the stiffness cannot be measured. "
              "Hint: K_d (x - x_r) with finite K_d must let the tip yield by K_d⁻¹ f.")
    measured = push * _inv(deflections)                # K such that K @ deflections = push * I
    scale = np.max(np.abs(K_d))
    worst = float(np.max(np.abs(measured - K_d)) / scale)
    if not worst <= STIFFNESS_TOLERANCE:
        sign = " Its sign is flipped: the spring pushes away from x_r." if np.all(np.diag(measured) < 0) else ""
        _fail(f"the steady deflections under {push:g} N pushes ({label}) give the stiffness "
              f"{_numbers(measured, 1)} N/m; expected K_d within {100 * STIFFNESS_TOLERANCE:.0f} % "
              f"(off by {100 * worst:.1f} %).{sign} Hint: {LAW}; use matrix products (K_d @ e).")
    _checks.check_array(f"measured stiffness (N/m) ({label})", measured, K_d, rtol=0,
                        atol=STIFFNESS_TOLERANCE * scale)


def check_stiffness(impedance_controller, rng=None):
    """Exercise 4, stiffness (2 points): the controller's static law at known states, with an
    internal model that is not the arm, then 5 N (random 3-8 N) pushes along x and z whose
    steady deflections must give back K_d within 5 % (one case, or two random ones)."""
    _checks._finish()
    if rng is None:
        cases = [(SELF_CHECK_K_D, SELF_CHECK_B_D, SELF_CHECK_X_R, 5.0)]
    else:
        cases = [(*draw_target(rng), float(rng.uniform(3.0, 8.0))) for _ in range(2)]
    _check_law(impedance_controller, *cases[0][:3], rng, moving=False)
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
    label = (f"a {_numbers(force, 2)} N force step with K_d = {_numbers(K_d, 1)} N/m, B_d = {_numbers(B_d, 1)} N·s/m "
             f"and x_r = {_numbers(x_r)} m")
    traj, deflection = _run(impedance_controller, K_d, B_d, x_r, force, duration, label)
    if np.max(np.abs(deflection)) > 0.2:
        _fail(f"after {label} the tip ran {np.max(np.abs(deflection)):.2f} m away from x_r instead of settling "
              f"near K_d⁻¹ f = {_numbers(1000 * _solve(K_d, force), 2)} mm. Hint: {PULL_BACK}")
    got = step_metrics(traj.t, deflection @ direction)
    if not abs(got["final"] - final) <= 0.1 * abs(final):
        _fail(f"after {label} the tip settled {1000 * got['final']:.2f} mm along the force, the promised model "
              f"{1000 * final:.2f} mm (K_d⁻¹ f). Hint: {PULL_BACK} Compensate gravity with model.gravity_torques(q).")
    problems = []
    if not abs(got["overshoot"] - want["overshoot"]) <= OVERSHOOT_TOLERANCE:
        problems.append(f"overshoot {got['overshoot']:.1f} % (the model predicts {want['overshoot']:.1f} %, "
                        f"± {OVERSHOOT_TOLERANCE:g} points)")
    if not fastest - 0.03 <= got["settling_time"] <= slowest + 0.03:
        shown = "never settled" if math.isnan(got["settling_time"]) else f"{got['settling_time']:.3f} s"
        problems.append(f"settling time (2 % band) {shown} (the model predicts {want['settling_time']:.3f} s; "
                        f"accepted {max(fastest - 0.03, 0):.3f} to {slowest + 0.03:.3f} s)")
    if problems:
        _fail(f"after {label}, the tip's response is not the promised mass-spring-damper "
              f"Λ ẍ + B_d ẋ + K_d (x - x_r) = f: " + "; ".join(problems) + ". "
              "Hint: the damping term -B_d ẋ uses the tip velocity state.dx; too much or too little "
              "damping changes the overshoot.")
    _checks.check_array(f"overshoot (%) after {label}", got["overshoot"], want["overshoot"], rtol=0,
                        atol=OVERSHOOT_TOLERANCE)


def check_force_step(impedance_controller, rng=None):
    """Exercise 4, dynamics (2 points): the controller's whole law (spring, damper, gravity) at
    known moving states with an internal model that is not the arm, then a force step whose
    overshoot and settling time along the force must match the promised model (one case, or
    two random ones)."""
    _checks._finish()
    if rng is None:
        cases = [(SELF_CHECK_K_D, SELF_CHECK_B_D, SELF_CHECK_X_R, SELF_CHECK_FORCE)]
    else:
        cases = []
        for _ in range(2):
            K_d, B_d, x_r = draw_target(rng)
            direction = rng.uniform(0, 2 * np.pi)
            cases.append((K_d, B_d, x_r, rng.uniform(3.0, 8.0) * np.array([np.cos(direction), np.sin(direction)])))
    _check_law(impedance_controller, *cases[0][:3], rng, moving=True)
    for K_d, B_d, x_r, force in cases:
        _force_step_response(impedance_controller, np.asarray(K_d, float), np.asarray(B_d, float), x_r,
                             np.asarray(force, float))


# --- Exercise 5 -------------------------------------------------------------------------------------
def _impedance_cases(rng, count):
    """(m_d, b_d, k_d, omega): the notebook's 1 kg, 40 N·s/m, 400 N/m at 10 rad/s, or `count` random ones."""
    if rng is None:
        return [(1.0, 40.0, 400.0, np.array([10.0]))]
    return [(float(rng.uniform(0.1, 5.0)), float(rng.uniform(1.0, 100.0)), float(rng.uniform(10.0, 3000.0)),
             np.sort(rng.uniform(0.01, 1000.0, 6))) for _ in range(count)]


def check_impedance_tf(impedance_tf, rng=None):
    """`impedance_tf(m_d, b_d, k_d)` is a continuous-time `control.TransferFunction` with
    `Z(jω) = k_d - m_d ω² + j b_d ω` (m_d = 1, b_d = 40, k_d = 400 at ω = 10 rad/s; or random)."""
    _checks._finish()
    _refuse(impedance_tf, "impedance_tf", _references())
    for m_d, b_d, k_d, omega in _impedance_cases(rng, 3):
        name = f"impedance_tf({m_d:.4g}, {b_d:.4g}, {k_d:.4g})"
        Z = _checks.call(impedance_tf, m_d, b_d, k_d, name="impedance_tf")
        _checks.check_siso_tf(name, Z, _TransferFunction)
        response = _frequency_response(Z, omega)
        got = response.magnitude.ravel() * np.exp(1j * response.phase.ravel())
        expected = [complex(k_d - m_d * w * w, b_d * w) for w in omega.tolist()]
        _checks.check_array(f"{name} at ω = {_numbers(omega, 2)} rad/s, as [real parts, imaginary parts]",
                            np.concatenate([got.real, got.imag]),
                            [z.real for z in expected] + [z.imag for z in expected], rtol=1e-6, atol=1e-6,
                            hint="Z(j w) = k_d - m_d w^2 + j b_d w: the numerator is [m_d, b_d, k_d], "
                                 "the denominator [1].")


def check_crossover_frequencies(crossover_frequencies, rng=None):
    """`crossover_frequencies(m_d, b_d, k_d)`: (10, 40) rad/s for 1, 40, 400 (rng=None), or random ones."""
    _checks._finish()
    _refuse(crossover_frequencies, "crossover_frequencies", _references())
    for m_d, b_d, k_d, _ in _impedance_cases(rng, 5):
        got = _checks.call(crossover_frequencies, m_d, b_d, k_d, name="crossover_frequencies")
        name = f"crossover_frequencies({m_d:.4g}, {b_d:.4g}, {k_d:.4g}) (rad/s)"
        if rng is None:
            expected, hint = [10.0, 40.0], "set two asymptotes equal and solve for omega."
        else:
            expected = list(_key("crossover_frequencies")(m_d, b_d, k_d))
            hint = "k_d = b_d w gives the first, b_d w = m_d w^2 the second."
        if not _close(got, expected) and _close(got, expected[::-1]):
            _fail(f"{name}: got {_numbers(got)}, expected {_numbers(expected)}: the two come in the wrong order, "
                  "first where the spring meets the damper, then where the damper meets the mass.")
        _checks.check_array(name, got, expected, rtol=1e-6, hint=hint)
