"""Assignment 04, admittance control: the arm's scenes, the course's controllers, the widget, the checks.

    from course_lib import admittance as adm
    arm = adm.free_arm(joint_friction=0.3)            # the arm in free space, Coulomb friction in its joints
    run = adm.push_and_release(adm.AdmittanceArm())   # a hand pushes the tip 5 N along x, then lets go
    wall = adm.wall_arm(50000.0)                      # a stiff wall at x = 0.6 m
    run = adm.press_wall(adm.AdmittanceArm(x_r=adm.X_WALL_REFERENCE), wall, delay=adm.SENSOR_DELAY)

Admittance control has two loops. The outer one integrates the target
M_d ẍ_c + B_d ẋ_c + K_d (x_c - x_r) = f_e from the measured external force f_e and
gives the compliant reference x_c; the inner one, a stiff position loop, makes the tip
track it:  F = K_p (x_c - x) + K_v (ẋ_c - ẋ),  τ = g̃(q) + J̃ᵀ F  (`laws.admittance_step`,
`laws.position_loop_force`). The lesson calls the inner derivative gain K_d; the course
calls it K_v, since K_d is the target's stiffness.

**The wrist sensor.** In this assignment's scenes `state.F` is a force/torque sensor at the
wrist: the force the tip applies on everything outside the arm, a wall *and* a hand
(`WristSensor`; a hand's push f_hand reads F = -f_hand). So f_e = -F. `press_wall(..., delay)`
and `push_and_release(..., delay)` make it report late, as a filtered sensor does.

Numbers (SI), one place: X_R, the target M_D, B_D, K_D (critically damped), the inner loop
INNER_K_P, INNER_K_V, the hand's PUSH between PUSH_START and PUSH_END, the JOINT_FRICTION
of the friction demo, the wall at WALL_X with SOFT_WALL and STIFF_WALL stiffness, the
SENSOR_DELAY, and K_STAR, the contact-loop stiffness above which admittance rings
(tests/test_admittance.py measures every number the notebook states).
"""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import control
import mujoco
import numpy as np

from . import checks as _checks
from .identity import reaches as _reaches
from . import laws as _laws
from .arm import planar_arm, planar_gravity_torques
from .plotting import style_bode_lines
from .robot import as_number, as_vector
from .sim import SimulationError, Trajectory, simulate

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no check.
_simulate, _tf, _frequency_response = simulate, control.tf, control.frequency_response
_forced_response, _ss, _TransferFunction = control.forced_response, control.ss, control.TransferFunction
_solve, _inv, _eigvals = np.linalg.solve, np.linalg.inv, np.linalg.eigvals

X_R = (0.55, 0.0)            # m, the reference of the free-space scenes (tip level with the base)
M_D, B_D, K_D = 1.0, 40.0, 400.0   # kg, N·s/m, N/m: the worked example's target, critically damped
INNER_K_P = 50000.0          # N/m, the stiff inner position loop
INNER_DAMPING_RATIO = 0.7    # of the inner loop on a 0.8 kg tip: K_v = 2 ζ sqrt(0.8 K_p)
INNER_K_V = 280.0            # N·s/m = inner_velocity_gain(INNER_K_P), rounded
CONTROL_RATE = 1000.0        # Hz
DT = 1.0 / CONTROL_RATE      # s
PUSH = (5.0, 0.0)            # N, the hand's push on the tip
PUSH_START, PUSH_END, PUSH_DURATION = 0.1, 0.8, 1.5   # s
JOINT_FRICTION = 0.3         # N·m, Coulomb friction in each joint for the friction demo
WALL_X = 0.6                 # m, the wall's face; the tip (a 2 cm ball) touches it at x = 0.58 m
X_WALL_REFERENCE = (0.605, 0.0)   # m, 2.5 cm behind where the tip touches: 10 N with K_d = 400 N/m
SOFT_WALL, STIFF_WALL = 5000.0, 50000.0   # N/m
SENSOR_DELAY = 0.002         # s, a filtered force/torque sensor
K_STAR = 15000.0             # N/m, contact-loop stiffness above which the example's admittance rings
RING_THRESHOLD = 1.0         # N, peak-to-peak contact force over the last 0.5 s of a press that "rings"

_TIP_RADIUS = 0.02
_plants = {}


# -- scenes ----------------------------------------------------------------------------------------
def free_arm(joint_friction=0.0):
    """The arm in free space, with Coulomb friction `joint_friction` (N·m) in both joints.

    MuJoCo's `dof_frictionloss` of the built plant: the joint sticks until the torque on it
    exceeds this much. (The arm's model has viscous joint damping but no dry friction.)"""
    joint_friction = as_number("joint_friction", joint_friction, "zero or a positive torque in N·m",
                               minimum=0.0, example=0.3)
    key = ("free", joint_friction)
    if key not in _plants:
        plant = planar_arm(environment="none")
        plant.mj_model.dof_frictionloss[plant.dof_index] = joint_friction
        _plants[key] = plant
    return _plants[key]


def wall_arm(stiffness=STIFF_WALL):
    """The arm in front of a wall at x = WALL_X of `stiffness` N/m (no damping of its own)."""
    stiffness = as_number("stiffness", stiffness, "a positive wall stiffness in N/m", positive=True,
                          example=STIFF_WALL)
    key = ("wall", stiffness)
    if key not in _plants:
        _plants[key] = planar_arm(environment="wall", wall_x=WALL_X, stiffness=stiffness, damping=0.0)
    return _plants[key]


class Hand:
    """A hand that pushes the tip with `force` (N, on the tip, [x, z]) from `start` to `end` s."""

    def __init__(self, force=PUSH, start=PUSH_START, end=PUSH_END):
        self.force = as_vector("force", force, 2)
        self.start = as_number("start", start, "a time in s, zero or later", minimum=0.0)
        self.end = as_number("end", end, f"a time in s after start = {self.start:g} s", minimum=self.start)
        self._zero = np.zeros(2)

    def __call__(self, t):
        return self.force if self.start <= t < self.end else self._zero

    def __repr__(self):
        return f"Hand({self.force.tolist()} N from {self.start:g} s to {self.end:g} s)"


class WristSensor:
    """Wrap a controller so that its `state.F` is a wrist force sensor: the contact force the
    simulation measures *minus* the `hand`'s push (the tip pushes back on the hand), both
    `delay` s late (the simulation delays the contact force by the same `force_delay`)."""

    def __init__(self, controller, hand=None, delay=0.0):
        self.controller, self.hand, self.delay = controller, hand, float(delay)

    def reset(self):
        if callable(getattr(self.controller, "reset", None)):
            self.controller.reset()

    def __call__(self, state, model):
        if self.hand is not None:
            state.F = np.array(state.F, dtype=float) - self.hand(max(state.t - self.delay, 0.0))
        return self.controller(state, model)


# -- the course's own controllers (worked examples, widget, the plots) --------------------------------
def inner_velocity_gain(K_p, damping_ratio=INNER_DAMPING_RATIO, tip_mass=0.8):
    """K_v = 2 ζ sqrt(m K_p) (N·s/m): the inner loop's damping for a tip of about `tip_mass` kg."""
    return 2.0 * damping_ratio * math.sqrt(tip_mass * K_p)


_DATA = {}


def _fast_model(model, q):
    """(g(q), J(q)) of the controller's model, quickly: the arm's gravity formula with the model's own
    parameters, and MuJoCo's Jacobian of the tip from the kinematics alone (the widget re-simulates on
    every drag; `RobotModel.jacobian` and `gravity_torques` give the same numbers)."""
    m = model.mj_model
    entry = _DATA.get(id(m))
    if entry is None or entry[0] is not m:
        entry = _DATA[id(m)] = (m, mujoco.MjData(m), np.zeros((3, m.nv)))
    _, d, jac = entry
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)          # the Jacobian needs the joint axes in the com frame (cdof)
    mujoco.mj_jacSite(m, d, jac, None, model._site)
    return planar_gravity_torques(q, model.params), jac[model.task_axes]


class AdmittanceArm:
    """The course's admittance controller of the arm (`laws.admittance_step` around
    `laws.position_loop_force`), logging `x_c`. Gains are numbers (each axis alike) or 2x2 matrices.

    The outer loop is the semi-implicit Euler step written as one linear map of the state
    (`semi_implicit_map`); gravity and the Jacobian come from the controller's model."""

    def __init__(self, x_r=X_R, M_d=M_D, B_d=B_D, K_d=K_D, K_p=INNER_K_P, K_v=INNER_K_V, dt=DT):
        self.x_r = as_vector("x_r", x_r, 2)
        self.M_d, self.B_d, self.K_d = (_laws.gain(v, 2, name) for v, name in ((M_d, "M_d"), (B_d, "B_d"),
                                                                              (K_d, "K_d")))
        self.K_p, self.K_v, self.dt = _laws.gain(K_p, 2, "K_p"), _laws.gain(K_v, 2, "K_v"), float(dt)

        self._map = semi_implicit_map(self.M_d, self.B_d, self.K_d, self.dt)
        self.reset()

    def reset(self):
        self.x_c, self.dx_c = self.x_r.copy(), np.zeros(2)

    def __call__(self, state, model):
        f_e = -np.asarray(state.F, dtype=float)
        Phi, Gamma = self._map
        new = Phi @ np.concatenate([self.x_c - self.x_r, self.dx_c]) + Gamma @ f_e
        self.x_c, self.dx_c = self.x_r + new[:2], new[2:]
        F = _laws.position_loop_force(self.x_c, state.x, state.dx, self.K_p, self.K_v, self.dx_c)
        g, J = _fast_model(model, state.q)
        return g + J.T @ F, {"x_c": self.x_c.copy()}


class ImpedanceArm:
    """Impedance control of the same stiffness (03's form 1, no force sensor):
    τ = g̃ + J̃ᵀ(-B_d ẋ - K_d (x - x_r)); the tip keeps the arm's own inertia."""

    def __init__(self, x_r=X_R, B_d=B_D, K_d=K_D):
        self.x_r = as_vector("x_r", x_r, 2)
        self.B_d, self.K_d = _laws.gain(B_d, 2, "B_d"), _laws.gain(K_d, 2, "K_d")

    def __call__(self, state, model):
        F = -_laws.target_force(state.x, state.dx, np.zeros(2), self.x_r, 0.0, self.B_d, self.K_d)
        g, J = _fast_model(model, state.q)
        return g + J.T @ F


# -- runs ----------------------------------------------------------------------------------------------
def push_and_release(controller, plant=None, hand=None, x_r=X_R, duration=PUSH_DURATION, delay=0.0,
                     control_rate=CONTROL_RATE, model=None):
    """Start at rest at `x_r`, let `hand` (default: PUSH from PUSH_START to PUSH_END) push the tip,
    and record; the controller sees the push through the wrist sensor (`WristSensor`)."""
    plant = free_arm() if plant is None else plant
    hand = Hand() if hand is None else hand
    q0 = plant.inverse_kinematics(as_vector("x_r", x_r, 2))
    traj = _simulate(plant, WristSensor(controller, hand, delay), duration, q0=q0, model=model,
                     external_force=hand, force_delay=delay, control_rate=control_rate, progress=False)
    traj.hand = np.array([hand(t) for t in traj.t.tolist()])
    return traj


def settle_after_release(controller, plant, x_r=X_R, start=(0.03, 0.02), duration=1.0):
    """Start at rest `start` (m) away from `x_r` (as where a hand let go) and record the return."""
    x_r = as_vector("x_r", x_r, 2)
    q0 = plant.inverse_kinematics(x_r + as_vector("start", start, 2))
    return _simulate(plant, WristSensor(controller), duration, q0=q0, progress=False)


def press_wall(controller, plant=None, delay=SENSOR_DELAY, duration=1.5, start=(0.575, 0.0)):
    """Start at rest 5 mm in front of the wall and let the controller press (reference behind it)."""
    plant = wall_arm() if plant is None else plant
    q0 = plant.inverse_kinematics(as_vector("start", start, 2))
    try:
        return _simulate(plant, WristSensor(controller, None, delay), duration, q0=q0, force_delay=delay,
                         progress=False)
    except SimulationError as error:
        return error


def ring_amplitude(traj, window=0.5):
    """Peak-to-peak contact force F_x over the last `window` s (N); infinite for a diverged run."""
    if isinstance(traj, Exception):
        return math.inf
    last = traj.F[traj.t >= traj.t[-1] - window, 0]
    return float(last.max() - last.min())


def rings(traj):
    """True if a press rings (RING_THRESHOLD N peak-to-peak or more) or diverged."""
    return ring_amplitude(traj) >= RING_THRESHOLD


def contact_stiffness(k_wall, K_p):
    """The stiffness the outer loop feels through the contact: wall and inner loop in series (N/m)."""
    return 1.0 / (1.0 / k_wall + 1.0 / K_p)


def admittance_presses(k_wall, K_p, delay=SENSOR_DELAY, duration=1.5):
    """The course's admittance controller (inner gain K_p, K_v from `inner_velocity_gain`) pressing
    a wall of `k_wall` N/m with its reference X_WALL_REFERENCE; the run, or the error if it diverged."""
    controller = AdmittanceArm(x_r=X_WALL_REFERENCE, K_p=K_p, K_v=inner_velocity_gain(K_p))
    return press_wall(controller, wall_arm(k_wall), delay=delay, duration=duration)


def estimated_k_star(M_d=M_D, B_d=B_D, K_d=K_D, lag=SENSOR_DELAY + 1.5 * DT):
    """A first estimate of K_STAR (N/m): the contact stiffness at which the outer loop, a mass
    M_d on B_d and K_d plus the contact spring seen `lag` s late, has no phase margin left.

    At the crossover ω_c the damper's phase lead atan(B_d / (M_d ω_c)) equals the lag's ω_c·lag;
    the contact spring there equals |K_d - M_d ω_c² + j B_d ω_c|. The default lag is the sensor's
    delay, one physics step of the contact measurement and half a control period of the hold."""
    low, high = 1e-3, math.pi / 2 / lag
    for _ in range(100):
        w = 0.5 * (low + high)
        low, high = (w, high) if math.atan(B_d / (M_d * w)) > w * lag else (low, w)
    return abs(complex(K_d - M_d * w * w, B_d * w))


def push_summary(traj, window=(0.7, 0.8)):
    """The steady yield along the push (m, mean over `window`) and what is left at the end (m)."""
    deflection = traj.x - np.asarray(X_R)
    push = np.asarray(PUSH) / np.linalg.norm(PUSH)
    inside = (traj.t >= window[0]) & (traj.t < window[1])
    return {"yield": float(deflection[inside].mean(axis=0) @ push),
            "left": float(np.linalg.norm(deflection[-1]))}


#: The walls and inner gains of the boundary map (N/m); `quick` takes every other one.
GRID_WALLS = (3000.0, 6000.0, 12000.0, 25000.0, 50000.0, 100000.0)
GRID_GAINS = (5000.0, 10000.0, 20000.0, 50000.0, 100000.0)


def ringing_grid(quick=False, delay=SENSOR_DELAY):
    """{(k_wall, K_p): rings?} from simulated presses of the course's admittance controller."""
    walls, gains = (GRID_WALLS[::2], GRID_GAINS[::2]) if quick else (GRID_WALLS, GRID_GAINS)
    return {(k_wall, K_p): rings(admittance_presses(k_wall, K_p, delay)) for k_wall in walls for K_p in gains}


# -- the target model: exact, and integrated by a step function -------------------------------------------
def target_model(M_d, B_d, K_d):
    """M_d ẍ_c + B_d ẋ_c + K_d (x_c - x_r) = f_e as a python-control state-space system:
    state [x_c - x_r, ẋ_c], input f_e (N), output x_c - x_r (m); n×n matrices or numbers."""
    M_d, B_d, K_d = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_d, B_d, K_d))
    n = M_d.shape[0]
    zero, eye = np.zeros((n, n)), np.eye(n)
    A = np.block([[zero, eye], [-_solve(M_d, K_d), -_solve(M_d, B_d)]])
    return _ss(A, np.vstack([zero, _inv(M_d)]), np.hstack([eye, zero]), np.zeros((n, n)))


def exact_response(M_d, B_d, K_d, x_r, x0, dx0, t, f):
    """x_c(t) of the target from x0, dx0 under the force samples f (rows: times t), exact for a
    force that is linear between the samples (python-control's forced_response)."""
    x_r = np.atleast_1d(np.asarray(x_r, dtype=float))
    state0 = np.concatenate([np.atleast_1d(np.asarray(x0, float)) - x_r, np.atleast_1d(np.asarray(dx0, float))])
    f = np.asarray(f, dtype=float).reshape(len(t), -1)
    response = _forced_response(target_model(M_d, B_d, K_d), np.asarray(t, float), f.T, state0)
    return np.asarray(response.outputs).reshape(len(x_r), len(t)).T + x_r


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


def semi_implicit_map(M_d, B_d, K_d, dt):
    """(Phi, Gamma): one semi-implicit Euler period of the target as a linear map,
    [x_c - x_r, ẋ_c] <- Phi [x_c - x_r, ẋ_c] + Gamma f_e (1 axis or n×n matrices)."""
    M_d, B_d, K_d = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_d, B_d, K_d))
    n = M_d.shape[0]
    a_x, a_v, a_f = -_solve(M_d, K_d), -_solve(M_d, B_d), _inv(M_d)
    eye = np.eye(n)
    velocity = np.hstack([a_x * dt, eye + a_v * dt])                   # v' = v + dt (a_x x + a_v v + a_f f)
    position = np.hstack([eye, np.zeros((n, n))]) + dt * velocity      # x' = x + dt v'
    Gamma = np.vstack([a_f * dt * dt, a_f * dt])
    return np.vstack([position, velocity]), Gamma


def _own_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    """The semi-implicit step through `semi_implicit_map` (the self-checks' reference, in any build)."""
    x_c, dx_c, f_e, x_r = [np.atleast_1d(np.asarray(value, dtype=float)) for value in (x_c, dx_c, f_e, x_r)]
    Phi, Gamma = semi_implicit_map(M_d, B_d, K_d, dt)
    new = Phi @ np.concatenate([x_c - x_r, dx_c]) + Gamma @ f_e
    return x_r + new[:x_c.size], new[x_c.size:]


def step_growth(M_d, B_d, K_d, dt):
    """Spectral radius of one semi-implicit Euler step of the target (1 axis or matrices): below 1
    the discrete outer loop settles, above 1 it blows up, however the target was meant."""
    return float(np.max(np.abs(_eigvals(semi_implicit_map(M_d, B_d, K_d, dt)[0]))))


#: The two targets of section 2 of the notebook: (M_d, B_d, K_d), one axis.
DISCRETE_TARGETS = {"example: M_d = 1 kg, K_d = 400 N/m": (1.0, 40.0, 400.0),
                    "stiff: M_d = 0.1 kg, K_d = 1e5 N/m": (0.1, 140.0, 1e5)}


def stable_period(M_d, B_d, K_d, longest=0.5):
    """The longest control period (s) for which the semi-implicit step of the target settles."""
    low, high = 1e-6, longest
    for _ in range(60):   # bisection on the period
        period = (low + high) / 2
        low, high = (period, high) if step_growth(M_d, B_d, K_d, period) < 1.0 else (low, period)
    return low


def discretisation_errors(rates=(1000.0, 100.0), force=5.0, duration=0.6):
    """The example target under a `force` step from rest, stepped by the semi-implicit step at each
    rate, against the exact solution: {"runs": {rate: (t, x_c)}, "errors": {rate: largest error (m)},
    "exact": (t, x_c), "limits": {target name: stable_period}}."""
    M_d, B_d, K_d = DISCRETE_TARGETS["example: M_d = 1 kg, K_d = 400 N/m"]
    runs, errors = {}, {}
    for rate in rates:
        t = np.arange(int(round(duration * rate)) + 1) / rate
        x_c, dx_c, out = 0.0, 0.0, [0.0]
        for _ in t[1:]:
            x_c, dx_c = _own_step(x_c, dx_c, force, 0.0, M_d, B_d, K_d, 1.0 / rate)
            out.append(float(x_c[0]))
        exact = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, t, np.full((len(t), 1), force))[:, 0]
        runs[rate], errors[rate] = (t, np.array(out)), float(np.max(np.abs(np.array(out) - exact)))
    fine = np.linspace(0.0, duration, 1201)
    exact = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, fine, np.full((len(fine), 1), force))[:, 0]
    limits = {name: stable_period(*target) for name, target in DISCRETE_TARGETS.items()}
    return {"runs": runs, "errors": errors, "exact": (fine, exact), "limits": limits}


def _two_arrays(got, shape, name):
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        _checks._finish()
        raise _checks.CheckFailed(
            f"{name} should return a pair (x_c, dx_c), the new compliant position and velocity; got "
            f"{_describe(got)}. Hint: `return x_c, dx_c`.")
    size = int(np.prod(shape)) if shape else 1
    out = []
    for value, what in zip(got, ("x_c", "dx_c")):
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.size != size:
            _checks._finish()
            raise _checks.CheckFailed(
                f"{name} returned {what} = {_describe(value)}; expected {size} number(s), like the "
                f"x_c it was given (shape {shape}). Hint: keep vectors as vectors, and use matrix "
                "products (K_d @ (x_c - x_r)).")
        out.append(a.reshape(shape))
    return out


def _describe(value):
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) < 80 else text[:77] + '...'}"


# -- Y(s) and the widget ----------------------------------------------------------------------------------
FREQUENCIES = np.logspace(-1, 3, 300)   # rad/s


def _near(values, low, high):
    return np.where((values >= low) & (values <= high), values, np.nan)


def admittance_curves(M_d, B_d, K_d):
    """|Y(jω)| and |Z(jω)| (one axis) of the target, the three asymptotes of Y and its corners,
    as labelled (x, y) lines in mm/N and N/m."""
    w = FREQUENCIES
    Y = _tf([1.0], [M_d, B_d, K_d])
    magnitude = _frequency_response(Y, w).magnitude.ravel()
    low, high = magnitude.min() / 10, magnitude.max() * 3
    return {
        "|Y(jω)|": (w, 1000 * magnitude),
        "spring: 1/K_d": (w, 1000 * _near(np.full_like(w, 1.0 / K_d), low, high)),
        "damper: 1/(B_d ω)": (w, 1000 * _near(1.0 / (B_d * w), low, high)),
        "mass: 1/(M_d ω²)": (w, 1000 * _near(1.0 / (M_d * w * w), low, high)),
        "ω = K_d/B_d": ([K_d / B_d] * 2, [1000 * low, 1000 * high]),
        "ω = B_d/M_d": ([B_d / M_d] * 2, [1000 * low, 1000 * high]),
    }


_EXPLORER_HAND = Hand((5.0, 0.0), 0.1, 0.7)
_EXPLORER_DURATION, _EXPLORER_RATE = 1.3, 500.0


def explorer_run(M_d, B_d, K_d):
    """The widget's run: the hand pushes 5 N along x from 0.1 to 0.7 s; the arm at 500 Hz, and the
    target's own response (python-control) for comparison. Returns (traj, predicted x - x_r)."""
    controller = AdmittanceArm(M_d=M_d, B_d=B_d, K_d=K_d, dt=1.0 / _EXPLORER_RATE)
    traj = push_and_release(controller, hand=_EXPLORER_HAND, duration=_EXPLORER_DURATION,
                            control_rate=_EXPLORER_RATE)
    predicted = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, traj.t, traj.hand[:, 0])[:, 0]
    return traj, predicted


def admittance_explorer():
    """Sliders M_d, B_d, K_d: the arm's yield under a 5 N push and its return (MuJoCo, with the
    target's own response dashed), and the Bode magnitude of Y(s) with its asymptotes and corners."""
    from .widgets import LivePlot

    def compute(M_d, B_d, K_d):
        traj, predicted = explorer_run(M_d, B_d, K_d)
        x_r = np.asarray(X_R)
        return {"response": {"arm (MuJoCo)": (traj.t, 1000 * (traj.x[:, 0] - x_r[0])),
                             "target model": (traj.t, 1000 * predicted),
                             "F / K_d": ([0.1, 0.7], [5000.0 / K_d] * 2)},
                "bode": admittance_curves(M_d, B_d, K_d)}

    live = LivePlot(compute,
                    sliders={"M_d": (0.1, 10.0, 0.02, M_D, "log"), "B_d": (4.0, 400.0, 0.02, B_D, "log"),
                             "K_d": (100.0, 4000.0, 0.02, K_D, "log")},
                    panels={"response": dict(xlabel="time (s)", ylabel="yield x − x_r along the push (mm)"),
                            "bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Y(jω)| (mm/N)",
                                         xscale="log", yscale="log")},
                    title="Admittance Y(s) = 1/(M_d s² + B_d s + K_d): a 5 N push, then release",
                    figsize=(7.5, 5.0))
    response = live.axes["response"].get_lines()
    response[1].set_linestyle("--")
    response[1].set_color("k")
    response[2].set_linestyle(":")
    response[2].set_color("0.4")
    style_bode_lines(live.axes["bode"])
    for ax in live.axes.values():
        ax.legend(loc="upper right", fontsize="small")
        ax.minorticks_off()
    live.figure.set_layout_engine("none")
    live.axes["response"].set_position([0.12, 0.60, 0.84, 0.31])
    live.axes["bode"].set_position([0.12, 0.11, 0.84, 0.36])
    live.update()
    return live


def for_animation(traj):
    """A copy of a push run whose drawn force is the tip's force on the hand (animate draws traj.F)."""
    fields = dict(vars(traj))
    fields["F"] = -traj.hand
    return Trajectory(**fields)


# -- telling the course's own code from a student's (by identity, never by name) ---------------------------
def _course_steps():
    """The course's own outer steps: its map and step here, and `laws.admittance_step` where the
    answer keys exist (the instructor's machine; the student build has none)."""
    try:
        law = _laws.admittance_step
    except AttributeError:
        law = None
    return (_own_step, semi_implicit_map) + ((law,) if law is not None else ())


def _reference_step(rng):
    """The law a check compares with: the lesson's `laws.admittance_step` in a hidden test, the same
    step through `semi_implicit_map` in a self-check (which must run without the answer keys)."""
    if rng is not None:
        try:
            return _laws.admittance_step
        except AttributeError:
            pass
    return _own_step


def _fail(message):
    _checks._finish()
    raise _checks.CheckFailed(message)


def _round(a, digits=3):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


# -- Exercises 1 and 2: multiple choice ---------------------------------------------------------------------
OUTER_LOOP_OPTIONS = {
    "a": "it computes the joint torques that resist the external force",
    "b": "it reads the measured external force and turns it into a change of the motion the robot is asked "
         "to make (the compliant reference x_c)",
    "c": "it makes the tip follow its reference as accurately as possible",
    "d": "it measures the joint velocities and compensates the Coriolis and centrifugal terms",
}
LARGER_DAMPING_OPTIONS = {
    "a": "the robot becomes more compliant: it yields further under the same steady push",
    "b": "the robot oscillates more after a push",
    "c": "the robot becomes unstable",
    "d": "the robot resists motion more and comes back to its reference more slowly (it still comes back, "
         "since k_d > 0)",
}


def check_outer_loop_role(answer, rng=None):
    """Exercise 1: without `rng` the letter's form only; with `rng` 1 or 0 points from the key."""
    if rng is None:
        return _checks.check_choice_format(answer, OUTER_LOOP_OPTIONS)
    from .keys import admittance as _keys
    return _checks.check_choice(answer, _keys.OUTER_LOOP_ROLE, OUTER_LOOP_OPTIONS, points=1,
                                hint="what goes into the outer loop, and what comes out of it?")


def check_larger_damping(answer, rng=None):
    """Exercise 2: without `rng` the letter's form only; with `rng` 1 or 0 points from the key."""
    if rng is None:
        return _checks.check_choice_format(answer, LARGER_DAMPING_OPTIONS)
    from .keys import admittance as _keys
    return _checks.check_choice(answer, _keys.LARGER_DAMPING, LARGER_DAMPING_OPTIONS, points=1,
                                hint="a damper resists velocity; at rest it pushes with nothing. Where does the "
                                     "tip settle, and how fast does it get there?")


# -- Exercise 3: one step of the outer loop -----------------------------------------------------------------
STEP_TOLERANCE = 0.06   # of the response's size, at 1 ms; scaled with dt / 1 ms (a first-order integrator)
PROFILES = ("step", "ramp", "sinusoid")


def _random_spd(rng, n, low, high, coupling=0.2):
    """A symmetric positive definite n×n matrix with eigenvalues in [low, high], clearly not diagonal:
    its largest off-diagonal entry is at least `coupling` times the spread high - low."""
    if n == 1:
        return np.array([[rng.uniform(low, high)]])
    while True:
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        eigenvalues = rng.uniform(low, high, n)
        eigenvalues[:2] = low + (high - low) * rng.uniform(0.0, 0.2), high - (high - low) * rng.uniform(0.0, 0.2)
        A = Q @ np.diag(eigenvalues) @ Q.T
        A = 0.5 * (A + A.T)
        if np.abs(A - np.diag(np.diag(A))).max() >= coupling * (high - low):
            return A


def _step_case(rng, n, profile, dt):
    """A random target and force, drawn so that the mistakes of Exercise 3 show on every draw:
    M_d 0.1 to 0.3 kg (far from 1 kg), damping ratio 0.4 to 1.2, natural
    frequency 5 to 30 rad/s; a start well away from the force's equilibrium; a force step, a
    ramp to its final value in a fifth of the run, or a sinusoid near the natural frequency."""
    while True:
        m = rng.uniform(0.1, 0.3)
        M = _random_spd(rng, n, 0.8 * m, 1.2 * m)
        omega = rng.uniform(5.0, 30.0)
        K = _random_spd(rng, n, 0.7 * m * omega ** 2, 1.3 * m * omega ** 2)
        zeta = rng.uniform(0.4, 1.2)
        B = _random_spd(rng, n, 1.6 * zeta * m * omega, 2.4 * zeta * m * omega)
        poles = _eigvals(target_model(M, B, K).A)
        if poles.real.max() < -1.0 and (np.abs(poles) < 40).all() and (np.abs(poles) > 3).all():
            break
    x_r = rng.uniform(-0.2, 0.6, n)
    yield_ = rng.uniform(0.01, 0.1, n) * rng.choice([-1.0, 1.0], n)     # m, under the force's size
    f0 = K @ yield_
    x0 = x_r + yield_ * rng.uniform(-0.6, 0.4)
    dx0 = yield_ * omega * rng.uniform(-0.5, 0.5)
    duration = float(min(2.0, max(0.6, 8.0 / (zeta * omega))))
    t = np.arange(int(round(duration / dt)) + 1) * dt
    if profile == "step":
        f = np.tile(f0, (len(t), 1))
    elif profile == "ramp":
        f = np.outer(np.minimum(t / min(0.2 * duration, 2.0 / omega), 1.0), f0)
    else:
        w = omega * rng.uniform(0.6, 1.4)
        f = np.outer(np.sin(w * t), f0)
    if n == 1:
        M, B, K = float(M[0, 0]), float(B[0, 0]), float(K[0, 0])
        x_r, x0, dx0 = float(x_r[0]), float(x0[0]), float(dx0[0])
        f = f[:, :1]
    return dict(M_d=M, B_d=B, K_d=K, x_r=x_r, x0=x0, dx0=dx0, t=t, f=f, profile=profile)


def _fixed_step_case():
    """The self-check: a 10 N step on a 2 kg, 20 N·s/m, 100 N/m target from rest at x_r = 0, 1 ms."""
    t = np.arange(601) * DT
    return dict(M_d=2.0, B_d=20.0, K_d=100.0, x_r=0.0, x0=0.0, dx0=0.0, t=t, f=np.full((len(t), 1), 10.0),
                profile="step")


def _show(value):
    a = np.asarray(value, dtype=float)
    return f"{float(a):.4g}" if a.ndim == 0 else str(_round(a, 4))


def _step_error(step, case, name="admittance_step"):
    """(largest |x_c - exact|, size of the response, the trajectory, the exact one)."""
    got = integrate(step, case["M_d"], case["B_d"], case["K_d"], case["x_r"], case["x0"], case["dx0"],
                    case["t"], case["f"], name=name)
    exact = exact_response(case["M_d"], case["B_d"], case["K_d"], case["x_r"], case["x0"], case["dx0"],
                           case["t"], case["f"])
    size = float(np.max(np.abs(exact - np.atleast_1d(case["x_r"]))))
    if len(got) < len(exact) or not np.all(np.isfinite(got)):
        return math.inf, size, got, exact
    return float(np.max(np.abs(got - exact))), size, got, exact


def _step_diagnosis(step, case):
    """What a wrong step most likely did, judged by which wrong integrator its trajectory follows."""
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
        return _own_step(x_c, dx_c, f_e, x_r_, M_d, B_d, K_d, 0.001)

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
    got = integrate(step, M, B, K, x_r, case["x0"], case["dx0"], case["t"], case["f"])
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


def check_admittance_step(step, rng=None, cases=None):
    """`step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt) -> (x_c, dx_c)`: a trajectory built from the
    student's steps against the exact solution of the target.

    Without `rng` one fixed case (1 axis, plain numbers, a 10 N step on 2 kg at 1 ms). With `rng`: one
    axis with plain floats and 2 and 3 axes with clearly coupled matrices, M_d never near 1 kg,
    step, ramp and sinusoid forces, from a random start, at 0.5, 1 and 2 ms. Accepted: within
    STEP_TOLERANCE of the response's size (scaled with dt): any consistent first-order or better
    integrator; refused: a missing M_d, a sign error, a missing or hard-coded dt."""
    _checks._finish()
    if _reaches(step, _course_steps()):
        _fail("admittance_step is (or calls) the course's own course_lib.laws.admittance_step, not yours: "
              "write the step yourself, from the target's acceleration.")
    if rng is None:
        plan = [_fixed_step_case()]
    else:
        dts = list(rng.permutation([0.0005, 0.001, 0.002]))
        shapes = [(1, "step"), (2, "ramp"), (3, "sinusoid"), (2, "step"), (1, "sinusoid"), (2, "sinusoid")]
        plan = [_step_case(rng, n, profile, float(dts[k % 3])) for k, (n, profile) in enumerate(shapes[:cases or 6])]
    for case in plan:
        dt = float(case["t"][1] - case["t"][0])
        error, size, got, exact = _step_error(step, case)
        allowed = STEP_TOLERANCE * size * max(dt / 0.001, 1.0)
        if error <= allowed:
            continue
        n = np.size(case["x_r"])
        where = (f"a {case['profile']} force on {n} ax{'is' if n == 1 else 'es'} at dt = {dt:g} s "
                 f"(M_d = {_show(case['M_d'])}, B_d = {_show(case['B_d'])}, K_d = {_show(case['K_d'])}, "
                 f"x_r = {_show(case['x_r'])}, start x_c = {_show(case['x0'])}, dx_c = {_show(case['dx0'])}, "
                 f"force at t = 0: {_show(case['f'][0])} N, at the end: {_show(case['f'][-1])} N)")
        why = _step_diagnosis(step, case)
        if math.isfinite(error):
            k = int(np.argmax(np.max(np.abs(got - exact), axis=1)))
            what = (f"at t = {case['t'][k]:.3f} s x_c was {_show(got[k])} m, the exact solution {_show(exact[k])} m "
                    f"(off by {error:.3g} m; accepted {allowed:.2g} m)")
        else:
            k = len(got) - 1
            what = (f"x_c ran away by t = {case['t'][k]:.3f} s, where the exact solution is {_show(exact[k])} m "
                    f"(accepted: within {allowed:.2g} m of it)")
        _fail(f"{len(case['t']) - 1} calls of admittance_step for {where}: {what}. "
              + (f"Likely cause: {why}." if why else
                 "Hint: ẍ_c = M_d⁻¹ (f_e − B_d ẋ_c − K_d (x_c − x_r)), then ẋ_c += ẍ_c·dt and x_c += ẋ_c·dt."))


# -- Exercise 4: the admittance controller of the arm -------------------------------------------------------
YIELD_TOLERANCE = 0.05      # relative, on the steady yield under the push
RETURN_TOLERANCE = 0.05     # of the yield, left over 0.6 s after the release
SHAPE_TOLERANCE = 0.10      # of the yield: largest gap between the arm and the target model


def _call_states(rng, model, n_calls=5):
    """Known states near the reference pose: q, dq random; x, dx from the model; F a push."""
    states = []
    for k in range(n_calls):
        x = np.asarray(X_R) + rng.uniform(-0.02, 0.02, 2)
        q = np.asarray(model.params.inverse_kinematics(x)) + rng.uniform(-0.01, 0.01, 2)
        dq = rng.uniform(-0.4, 0.4, 2)
        F = rng.uniform(3.0, 10.0, 2) * rng.choice([-1.0, 1.0], 2)
        states.append(SimpleNamespace(t=k * 0.0, q=q, dq=dq, x=model.tip_position(q), dx=model.tip_velocity(q, dq),
                                      F=F, in_contact=False))
    return states


class _Reference:
    """The promised controller, or one of its typical variants, stepping its own x_c."""

    def __init__(self, x_r, M_d, B_d, K_d, K_p, K_v, dt, step=None, order="new", variant=None):
        self.x_r, self.M_d, self.B_d, self.K_d = x_r, M_d, B_d, K_d
        self.K_p, self.K_v, self.dt, self.order, self.variant = K_p, K_v, dt, order, variant
        self.step = step or _own_step
        self.x_c, self.dx_c = np.array(x_r, dtype=float), np.zeros(2)

    def __call__(self, state, model):
        v = self.variant
        f_e = (1.0 if v == "force_sign" else -1.0) * np.asarray(state.F, dtype=float)
        K_outer = _laws.gain(self.K_p, 2) if v == "inner_gain" else self.K_d
        dt = 0.001 if v == "fixed_dt" else self.dt
        old = self.x_c.copy(), self.dx_c.copy()
        if v != "frozen":
            stepped = self.step(self.x_c, self.dx_c, f_e, self.x_r, self.M_d, self.B_d, K_outer, dt)
            self.x_c, self.dx_c = (np.asarray(a, dtype=float).reshape(2) for a in stepped)
        x_c, dx_c = (self.x_c, self.dx_c) if self.order == "new" else old
        F = _laws.position_loop_force(x_c, state.x, state.dx, self.K_p, self.K_v,
                                      np.zeros(2) if v == "no_feed_forward" else dx_c)
        J = model.jacobian(state.q)
        g = np.zeros(2) if v == "no_gravity" else model.gravity_torques(state.q)
        return g + J.T @ F


_VARIANTS = {
    "force_sign": "the force has the wrong sign: state.F is what the tip applies on the outside world, the force "
                  "on the robot is f_e = -state.F",
    "inner_gain": "the outer loop's stiffness is the inner loop's K_p: the target yields by K_d⁻¹ f_e, so the "
                  "step needs the target's K_d",
    "fixed_dt": "the step uses dt = 0.001 s instead of the controller's own self.dt",
    "frozen": "the compliant reference never moves: step it with the measured force every call",
    "no_feed_forward": "the inner loop's velocity term is K_v (ẋ_c − ẋ): it leaves out ẋ_c",
    "no_gravity": "the gravity torques g̃(q) = model.gravity_torques(q) are missing",
}


def _torques(controller, state, model, name):
    out = _checks.call(controller, state, model, name=name)
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]
    try:
        tau = np.array(out, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (2,) or not np.all(np.isfinite(tau)):
        _fail(f"{name} returned {_describe(out)}; expected 2 finite joint torques (N·m). Hint: "
              "return model.gravity_torques(q) + model.jacobian(q).T @ F.")
    return tau



def _make_controller(make, args, name):
    controller = _checks.call(make, *args, name=name)
    if not callable(controller):
        _fail(f"{name} should make a controller you can call as controller(state, model), got "
              f"{_describe(controller)}.")
    if callable(getattr(controller, "reset", None)):
        _checks.call(controller.reset, name=f"{name}.reset")
    return controller


def _controller_args(rng):
    """(x_r, M_d, B_d, K_d, K_p, K_v, dt) of a direct check: coupled matrices, plain-float gains."""
    if rng is None:
        return (np.array(X_R), np.diag([1.0, 2.0]), np.diag([40.0, 60.0]), np.diag([400.0, 500.0]),
                INNER_K_P, INNER_K_V, 0.002)
    M = _random_spd(rng, 2, 0.5, 3.0)
    K = _random_spd(rng, 2, 200.0, 800.0)
    B = _random_spd(rng, 2, 20.0, 80.0)
    K_p = float(rng.uniform(20000.0, 60000.0))
    dt = float(rng.choice([0.0005, 0.002]))
    return (np.asarray(X_R) + rng.uniform(-0.03, 0.03, 2), M, B, K, K_p, float(inner_velocity_gain(K_p)), dt)


def _check_law(make, rng, step, own_step_failed=False):
    """Call the student's controller with known states and an internal model 30 % heavier than the
    plant; compare every torque with the promised law (either order of stepping, the course's
    step or the student's own when it passed Exercise 3's check)."""
    args = _controller_args(rng)
    x_r, M_d, B_d, K_d, K_p, K_v, dt = args
    plant = free_arm()
    model = plant.internal_model(mass_scale=1.3)
    states = _call_states(rng if rng is not None else np.random.default_rng(4), model)
    name = (f"AdmittanceController(x_r={_round(x_r)}, M_d={_round(M_d)}, B_d={_round(B_d, 1)}, "
            f"K_d={_round(K_d, 1)}, K_p={K_p!r}, K_v={K_v!r}, dt={dt!r})")
    controller = _make_controller(make, args, name)
    steps = [_reference_step(rng)] + ([step] if step is not None else [])
    accepted = [_Reference(*args, step=s, order=o) for s in steps for o in ("new", "old")]
    wrong = {v: _Reference(*args, variant=v) for v in _VARIANTS}
    history = []
    for k, state in enumerate(states):
        history.append(f"x = {_round(state.x, 4)}, F = {_round(state.F, 2)}")
        got = _torques(controller, SimpleNamespace(**vars(state)), model, f"{name}(state, model)")
        expected = [r(SimpleNamespace(**vars(state)), model) for r in accepted]
        variants = {v: r(SimpleNamespace(**vars(state)), model) for v, r in wrong.items()}
        if any(np.allclose(got, e, rtol=1e-6, atol=1e-6) for e in expected):
            continue
        why = next((text for v, text in _VARIANTS.items() if np.allclose(got, variants[v], rtol=1e-6, atol=1e-6)),
                   None)
        if why is None and np.allclose(got, expected[0] - model.gravity_torques(state.q)
                                       + plant.true_model.gravity_torques(state.q), rtol=1e-6, atol=1e-6):
            why = "gravity comes from the true robot, not from the controller's model: use model.gravity_torques"
        note = (" Your admittance_step does not pass Exercise 3's check, so your controller's x_c cannot follow "
                "the target: fix the step first." if own_step_failed and why is None else "")
        _fail(f"{name}, called {k + 1} time(s) with states {'; '.join(history)} (each F the wrist sensor's reading, "
              f"the model 30 % heavier than the arm): it returned τ = {_round(got, 4)} N·m, expected "
              f"{_round(expected[0], 4)} N·m. " + (f"Likely cause: {why}." if why else
              "Hint: each call, f_e = -state.F; (x_c, ẋ_c) = admittance_step(..., self.dt); "
              "F = K_p (x_c − x) + K_v (ẋ_c − ẋ); τ = model.gravity_torques(q) + model.jacobian(q).T @ F.") + note)


def _push_case(rng):
    """(x_r, M_d, B_d, K_d, hand) of a simulated push: a well-damped coupled target, a random push."""
    if rng is None:
        return np.array(X_R), np.eye(2), 40.0 * np.eye(2), 400.0 * np.eye(2), Hand(PUSH, 0.05, 0.75)
    while True:
        M = _random_spd(rng, 2, 0.6, 2.0)
        K = _random_spd(rng, 2, 250.0, 700.0)
        B = _random_spd(rng, 2, 30.0, 70.0)
        poles = _eigvals(target_model(M, B, K).A)
        if poles.real.max() < -8.0 and (np.abs(poles.imag) <= 0.8 * np.abs(poles.real)).all():
            break
    angle = rng.uniform(0, 2 * np.pi)
    push = rng.uniform(3.0, 8.0) * np.array([math.cos(angle), math.sin(angle)])
    return np.asarray(X_R) + rng.uniform(-0.03, 0.03, 2), M, B, K, Hand(push, 0.05, 0.75)


def _check_push(make, rng, index):
    x_r, M_d, B_d, K_d, hand = _push_case(rng)
    K_p, K_v = INNER_K_P, INNER_K_V
    name = (f"AdmittanceController(x_r={_round(x_r)}, M_d={_round(M_d)}, B_d={_round(B_d, 1)}, K_d={_round(K_d, 1)}, "
            f"K_p={K_p!r}, K_v={K_v!r}, dt={DT!r})")
    where = f"run {index}: {name} with a hand pushing {_round(hand.force, 2)} N from 0.05 to 0.75 s"
    controller = _make_controller(make, (x_r, M_d, B_d, K_d, K_p, K_v, DT), name)
    try:
        traj = push_and_release(controller, hand=hand, x_r=x_r, duration=1.4)
    except SimulationError as error:
        _checks._finish()
        if isinstance(error.__cause__, NotImplementedError):
            _fail(f"{where}: your controller still raises NotImplementedError. Hint: replace "
                  "`raise NotImplementedError()` with your code.")
        _fail(f"{where}: the simulation stopped. {error} Hint: the outer loop must yield along the push "
              "(f_e = -state.F) and its spring pull x_c back to x_r.")
    _checks._finish()
    deflection = traj.x - x_r
    target = _solve(K_d, hand.force)
    size = float(np.linalg.norm(target))
    steady = deflection[(traj.t >= 0.6) & (traj.t < 0.75)].mean(axis=0)
    if not np.linalg.norm(steady - target) <= YIELD_TOLERANCE * size:
        along = float(steady @ target) / size
        hint = (" The tip moved against the push: f_e = -state.F." if along < 0 else
                " It yields far too little, as if the outer loop's stiffness were the inner loop's K_p: the "
                "step needs K_d." if abs(along) < 0.2 * size else "")
        _fail(f"{where}: under the push the tip settled {_round(1000 * steady, 2)} mm from x_r, expected the target's "
              f"yield K_d⁻¹ f = {_round(1000 * target, 2)} mm within {100 * YIELD_TOLERANCE:.0f} %.{hint}")
    end = deflection[traj.t >= 1.35].mean(axis=0)
    if not np.linalg.norm(end) <= RETURN_TOLERANCE * size:
        _fail(f"{where}: 0.6 s after the hand let go the tip was still {_round(1000 * end, 2)} mm from x_r "
              f"(a yield of {1000 * size:.2f} mm; at most {100 * RETURN_TOLERANCE:.0f} % of it may remain). "
              "Hint: the spring − K_d (x_c − x_r) must bring x_c back to x_r once f_e is gone.")
    predicted = exact_response(M_d, B_d, K_d, x_r, x_r, np.zeros(2), traj.t, traj.hand) - x_r
    gap = np.linalg.norm(deflection - predicted, axis=1)
    if not gap.max() <= SHAPE_TOLERANCE * size:
        k = int(np.argmax(gap))
        _fail(f"{where}: at t = {traj.t[k]:.3f} s the tip was {_round(1000 * deflection[k], 2)} mm from x_r, the "
              f"target model {_round(1000 * predicted[k], 2)} mm (apart by {1000 * gap[k]:.2f} mm, at most "
              f"{100 * SHAPE_TOLERANCE:.0f} % of the {1000 * size:.2f} mm yield): the response oscillates or lags "
              "beyond what M_d ẍ_c + B_d ẋ_c + K_d (x_c − x_r) = f_e does. Hint: check M_d and the damper in your step.")


def check_admittance_controller(make, rng=None, step=None, runs=None):
    """`make(x_r, M_d, B_d, K_d, K_p, K_v, dt)` makes the admittance controller of the arm (a class
    or a factory of a closure). Checked: called directly with known states and an internal model
    30 % heavier than the arm, every torque is the promised law (the course's step, or `step`, the
    student's own, when it passes Exercise 3); then simulated with a hand's push: the steady yield
    within 5 % of K_d⁻¹ f, the return to x_r after the release, and no more oscillation than the
    target model has (SHAPE_TOLERANCE). Gains K_p, K_v are plain floats; M_d, B_d, K_d 2x2 matrices."""
    _checks._finish()
    if _reaches(make, _course_steps() + (AdmittanceArm,)):
        _fail("AdmittanceController uses the course's own outer loop (course_lib.laws.admittance_step or "
              "adm.AdmittanceArm), not yours: step x_c with your admittance_step. (The inner loop "
              "course_lib.laws.position_loop_force is welcome.)")
    own_step_failed = False
    if step is not None:
        try:
            check_admittance_step(step, rng=np.random.default_rng(0), cases=3)
        except AssertionError:
            step, own_step_failed = None, True
    _check_law(make, rng, step, own_step_failed)
    for index in range(1, (runs or (1 if rng is None else 2)) + 1):
        _check_push(make, rng, index)


# -- Exercise 5: Y(s) with python-control ---------------------------------------------------------------
def check_admittance_tf(make_tf, corners, rng=None):
    """`make_tf(M_d, B_d, K_d)` is Y(s) = 1/(M_d s² + B_d s + K_d) (a continuous control.TransferFunction)
    and `corners(M_d, B_d, K_d)` its corner frequencies (K_d/B_d, B_d/M_d) in rad/s."""
    cases = [(1.0, 40.0, 400.0)] if rng is None else [
        (float(rng.uniform(0.1, 5.0)), float(rng.uniform(5.0, 100.0)), float(rng.uniform(50.0, 3000.0)))
        for _ in range(3)]
    for M_d, B_d, K_d in cases:
        name = f"admittance_tf({M_d!r}, {B_d!r}, {K_d!r})"
        Y = _checks.call(make_tf, M_d, B_d, K_d, name="admittance_tf")
        _checks.check_siso_tf(name, Y, _TransferFunction)
        omega = np.array([0.3, 3.0, 30.0, 300.0]) if rng is None else np.sort(rng.uniform(0.05, 500.0, 5))
        response = _frequency_response(Y, omega)
        got = response.magnitude.ravel() * np.exp(1j * response.phase.ravel())
        expected = np.array([1.0 / complex(K_d - M_d * w * w, B_d * w) for w in omega.tolist()])
        if not np.allclose(got, expected, rtol=1e-6, atol=0):
            inverse = np.array([complex(K_d - M_d * w * w, B_d * w) for w in omega.tolist()])
            hint = (" That is Z(s), the impedance: the admittance is its inverse, numerator [1] and denominator "
                    "[M_d, B_d, K_d]." if np.allclose(got, inverse, rtol=1e-6) else
                    " Hint: Y(jω) = 1 / (K_d − M_d ω² + j B_d ω).")
            _fail(f"{name} at ω = {_round(omega, 2)} rad/s: |Y| = {_round(np.abs(got), 8)} m/N, expected "
                  f"{_round(np.abs(expected), 8)} m/N.{hint}")
        got_corners = _checks.call(corners, M_d, B_d, K_d, name="corner_frequencies")
        try:
            values = np.array(got_corners, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            values = np.zeros(0)
        _checks._finish()
        if values.shape != (2,):
            _fail(f"corner_frequencies({M_d!r}, {B_d!r}, {K_d!r}) should return two numbers (rad/s), got "
                  f"{_describe(got_corners)}. Hint: `return w_spring_damper, w_damper_mass`.")
        _checks.check_array(f"corner_frequencies({M_d!r}, {B_d!r}, {K_d!r}) (rad/s)", values, [K_d / B_d, B_d / M_d],
                            rtol=1e-6, hint="set two asymptotes of |Y| equal: 1/K_d = 1/(B_d ω), and "
                                            "1/(B_d ω) = 1/(M_d ω²); the spring-damper corner first.")


# -- Exercise 6: a prediction -------------------------------------------------------------------------
CONTROLLERS = ("admittance", "impedance")


def _prediction_cases(rng):
    """(k_wall, K_p) pairs whose contact stiffness is at least 1.6 times away from K_STAR, among them
    pairs where the wall alone, or the inner gain alone, or both summed, would mislead."""
    if rng is None:
        return [(SOFT_WALL, INNER_K_P), (STIFF_WALL, INNER_K_P)]
    cases = []
    traps = [
        lambda: (K_STAR * rng.uniform(1.7, 6.0), K_STAR * rng.uniform(0.35, 0.45)),   # stiff wall, soft loop
        lambda: (K_STAR * rng.uniform(0.35, 0.55), K_STAR * rng.uniform(1.7, 6.0)),   # soft wall, stiff loop
        lambda: (K_STAR * rng.uniform(0.7, 0.9), K_STAR * rng.uniform(0.7, 0.9)),      # each below, their sum above
        lambda: (K_STAR * rng.uniform(2.6, 6.6), K_STAR * rng.uniform(2.6, 6.6)),      # both stiff: rings
    ]
    for make in traps + traps:
        while True:
            k_wall, K_p = make()
            ratio = contact_stiffness(k_wall, K_p) / K_STAR
            if ratio <= 1 / 1.3 or ratio >= 1.6:
                break
        cases.append((float(round(k_wall, -1)), float(round(K_p, -1))))
    return [cases[i] for i in rng.permutation(len(cases))]


def check_choose_controller(choose, rng=None):
    """`choose(k_wall, K_p)` is "admittance" if the example's admittance controller with inner gain
    K_p settles on a wall of k_wall N/m (2 ms sensor delay), else "impedance"; all pairs right."""
    _checks._finish()
    from_key = rng is not None
    if from_key:
        from .keys import admittance as _keys
    for k_wall, K_p in _prediction_cases(rng):
        got = _checks.call(choose, k_wall, K_p, name="choose_controller")
        plain = _checks.normalize(got) if isinstance(got, str) else None
        _checks._finish()
        if plain not in CONTROLLERS:
            _fail(f"choose_controller(k_wall={k_wall!r}, K_p={K_p!r}) returned {_describe(got)}; expected "
                  "\"admittance\" or \"impedance\".")
        if not from_key:
            continue
        expected = _keys.choose_controller(k_wall, K_p, K_STAR)
        if plain != expected:
            _fail(f"choose_controller(k_wall={k_wall!r} N/m, K_p={K_p!r} N/m) returned {plain!r}, which is not the "
                  "right choice for these numbers. Hint: what stiffness does the outer loop feel through the "
                  "contact, the wall and the inner position loop one behind the other?")
    if not from_key:
        print("Format OK: your function answers \"admittance\" or \"impedance\". Whether it chooses right is "
              "checked by the hidden tests.")
