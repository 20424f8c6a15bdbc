"""Assignment 03 (impedance control): the scenes, the model a controller promises, the delay demo.

    plant = imp.free_arm()                              # the arm, no wall
    model = imp.promised_model(Lambda, B_d, K_d)         # Λ ẍ + B_d ẋ + K_d (x - x_r) = f_ext
    traj, deflection = imp.force_step(plant, controller, x_r, force=[5, 0])
    imp.step_metrics(traj.t, deflection @ direction)     # overshoot (%), settling time (s)

What an impedance controller promises is a linear mass-spring-damper in task space;
python-control simulates that promise (`promised_model`, `predicted_deflection`) and
measures its step response (`step_metrics`), so the checks compare a student's controller
in MuJoCo against it. `force_feedback_impedance` is the variant with a force sensor that
shapes the apparent inertia (used to show what a sensor delay does against a stiff wall).
"""

from __future__ import annotations

import warnings

import control
import numpy as np

from .. import laws
from ..arm import planar_arm
from ..robot import as_vector
from ..sim import simulate

# Captured at import (the notebook's first cell): a student's cell that replaces
# course_lib.simulate or control.step_info does not change what the checks run.
_simulate, _step_info, _ss = simulate, control.step_info, control.ss
_forced_response = control.forced_response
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
        J = model.jacobian(state.q)                       # one J for Λ and for the torques
        Lambda = model.task_space_inertia(state.q, J=J)
        command = laws.force_feedback_impedance_force(state.F, Lambda, state.x, state.dx, x_r, M_d, B_d, K_d)
        return model.gravity_torques(state.q) + J.T @ command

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
