"""Assignment 04's scenes: the worked examples' numbers, the arm in free space and at a wall, the hand
and the wrist sensor, the course's own controllers (AdmittanceArm, ImpedanceArm) and the runs of
the worked examples (a push and its release, a press on a wall, where admittance rings).

The wrist sensor: in these scenes `state.F` is a force/torque sensor at the wrist, the force the tip
applies on everything outside the arm, a wall *and* a hand (`WristSensor`; a hand's push f_hand
reads F = -f_hand), so f_e = -F. `press_wall(..., delay)` and `push_and_release(..., delay)` make it
report late, as a filtered sensor does.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .. import laws as _laws
from ..arm import _planar_gravity, planar_arm
from ..robot import as_number, as_vector
from ..sim import SimulationError, simulate
from .target import semi_implicit_map

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no check.
_simulate = simulate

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

#: the dry-friction constraint of the rough arm, stiff enough that a joint below the threshold holds:
#: a time constant of two physics steps (1 ms) and an impedance of 0.9999, MuJoCo's largest
STICTION_SOLREF = (0.002, 1.0)
STICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)

_TIP_RADIUS = 0.02
_plants = {}


# -- scenes ----------------------------------------------------------------------------------------
def free_arm(joint_friction=0.0):
    """The arm in free space, with Coulomb friction `joint_friction` (N·m) in both joints.

    MuJoCo's `dof_frictionloss` of the built plant: the joint sticks until the torque on it
    exceeds this much. (The arm's model has viscous joint damping but no dry friction.)

    MuJoCo solves dry friction as a *soft* constraint: with its default settings (`dof_solref`
    0.02 s, `dof_solimp` 0.9-0.95) a joint held below the threshold still slides slowly, about
    0.8 mm/s at the tip in the friction demo, so a "stuck" arm creeps on to x_r in seconds. The
    rough arm sets that constraint as stiff as MuJoCo takes (STICTION_SOLREF, STICTION_SOLIMP):
    it holds, as Coulomb friction does (tests/test_admittance.py measures the hold over 5 s)."""
    joint_friction = as_number("joint_friction", joint_friction, "zero or a positive torque in N·m",
                               minimum=0.0, example=0.3)
    key = ("free", joint_friction)
    if key not in _plants:
        plant = planar_arm(environment="none")
        plant.mj_model.dof_frictionloss[plant.dof_index] = joint_friction
        if joint_friction > 0:
            plant.mj_model.dof_solref[plant.dof_index] = STICTION_SOLREF
            plant.mj_model.dof_solimp[plant.dof_index] = STICTION_SOLIMP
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
    return _planar_gravity(q[0], q[1], model.params), jac[model.task_axes]   # q: the simulation's, checked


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
    """{(k_wall, K_p): rings?} from simulated presses of the course's admittance controller.

    The map's full grid with the 2 ms sensor (the notebook's map) is recorded (`course_lib.precomputed`,
    which tests/test_precomputed.py recomputes); any other grid is simulated now."""
    from .. import precomputed
    return precomputed.recorded("admittance.ringing_grid", {"quick": quick, "delay": delay},
                                lambda: compute_ringing_grid(quick, delay))


def pressed_force(k_wall, K_p, K_d, x_r, duration=2.0):
    """Exercise 6's press in MuJoCo: the course's admittance controller (the example target with `K_d`,
    the inner loop `K_p` with its K_v, `inner_velocity_gain`) pressing from `x_r` behind a `k_wall` N/m
    wall: {"mean_force": the mean F_x over the last 0.5 s of the `duration` s press (N)}. The notebook's
    press (the self-check's) is recorded (`course_lib.precomputed`); other presses are simulated now."""
    from .. import precomputed
    return precomputed.recorded("admittance.pressed_force",
                                {"k_wall": k_wall, "K_p": K_p, "K_d": K_d, "x_r": x_r, "duration": duration},
                                lambda: compute_pressed_force(k_wall, K_p, K_d, x_r, duration))


def compute_pressed_force(k_wall, K_p, K_d, x_r, duration=2.0):
    """`pressed_force`, simulated now."""
    presser = AdmittanceArm(x_r=x_r, K_d=K_d, K_p=K_p, K_v=inner_velocity_gain(K_p))
    press = press_wall(presser, wall_arm(k_wall), duration=duration)
    return {"mean_force": float(press.F[press.t > duration - 0.5, 0].mean())}


def compute_ringing_grid(quick=False, delay=SENSOR_DELAY):
    """`ringing_grid`, simulated now: 30 presses of 1.5 s (9 if `quick`)."""
    walls, gains = (GRID_WALLS[::2], GRID_GAINS[::2]) if quick else (GRID_WALLS, GRID_GAINS)
    return {(k_wall, K_p): rings(admittance_presses(k_wall, K_p, delay)) for k_wall in walls for K_p in gains}

