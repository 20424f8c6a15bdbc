"""Assignment 06, hybrid force/motion control: the arm sliding its tip along a table (scenes, runs, constants).

    plant = table_arm(tilt=0.03)                    # the arm over a table tilted by 0.03 rad (cached)
    traj = run_stroke(open_loop_force_controller(), tilt=0.03, mass_scale=1.2)
    stroke_metrics(traj, F_D)                       # x tracking RMS error, force errors over the stroke
    traj = run_stroke(stroke_controller(StrokeController))   # the student's exercise 3, the example's gains

The scene: the planar arm (two 0.5 m links) above a table whose top is at z = -0.3 m, its plate on
a 5000 N/m spring (arm.py builds it; `tilt` rotates it, rising towards +x). The tip starts resting
on the table at x = 0.45 m, presses for HOLD = 0.3 s, then strokes to x = 0.75 m in
STROKE_TIME = 1.5 s (a cosine profile) and holds there for 0.2 s.

The hybrid law of exercise 3, with the selection vector s over the task axes [x, z] (1 =
force-controlled, 0 = motion-controlled):

    F_motion = K_p (x_d - x) + K_v (dx_d - dx)                 laws.position_loop_force
    F_force  = F_d + K_f F_e + K_i integral,  F_e = F_d - F     02's PI law, integral of s F_e dt
    tau      = g~(q) + J~(q)^T ((1 - s) F_motion + s F_force)

is the student's to write: the course's own controller and the checks' reference of the law live in
`course_lib.keys.hybrid`, which the student release leaves out (the hidden tests use them; the
self-check reads the law's torques at its fixed states from `course_lib.recorded_values`). The
demos before the exercise use two other laws: `MotionOnlyController` (position control on both
axes, its z reference pushed into the table) and `OpenLoopForceController` (motion control along x,
the desired force along z commanded open loop, nothing measured fed back: 02's open-loop law on the
force axis). After the exercise the notebook runs the student's own class (`tilt_comparison`,
`stroke_widget`); the course's closed-loop numbers it quotes are `STATED`'s (tests/test_hybrid.py
recomputes them with the keys).

F is the force the tip applies on the table (course sign): pressing down with 10 N is F_z = -10 N,
so the worked example's F_d = [0, -10] N. The objective s (F - F_d) + (1 - s)(x - x_d) = 0 is
`laws.hybrid_errors`; note its sign is measured minus desired, the opposite of F_e in 02's PI law.

    tilt_comparison(tilt, StrokeController) normal force at the stroke's end: hybrid vs motion only
                                            (without a class: the open-loop-force hybrid)
    friction_comparison(friction)           what friction along the stroke does to the hybrid stroke
    demo_run("motion only", tilt)           a demo controller's stroke, simulated once and reused
    landings()                              section 5.4's two landings from 3 cm (recorded: course_lib.precomputed)
    told_stroke(tilt)                       section 5.1's stroke of the controller told the tilt (recorded there too)
    Dynamics(model)                         fast g~(q), J~(q) of a model (the demos' and the keys' controllers)
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from .. import laws as _laws
from .. import precomputed
from ..arm import planar_arm
from ..robot import ParameterError, as_number, as_vector
from ..sim import simulate

# Captured at import (the notebook's first cell): a student's cell that replaces it does not
# change what the checks run (the guard also puts it back).
_simulate = simulate

# -- the scene ------------------------------------------------------------------------------------
TABLE_Z = -0.3             # m, the top of the (untilted) table
TABLE_STIFFNESS = 5000.0   # N/m, the table's plate spring
TIP_RADIUS = 0.02          # m, the tip's ball (models/planar_arm.xml)
X_START, X_END = 0.45, 0.75  # m, the stroke along x
HOLD = 0.3                 # s, pressing at the start before the stroke begins
STROKE_TIME = 1.5          # s, the stroke itself
DURATION = HOLD + STROKE_TIME + 0.2   # s, one run
F_PRESS = 10.0             # N, the worked example's pressing force
F_D = (0.0, -F_PRESS)      # N, [x, z]: the force the tip should apply on the table
S_TABLE = (0, 1)           # motion control along x, force control along z
K_P, K_V = 2000.0, 60.0    # N/m, N·s/m: the motion loop
K_F, K_I = 0.5, 20.0       # 1, 1/s: the force loop (proportional, integral on the force error)
CONTROL_RATE = 1000.0      # Hz
DT = 1.0 / CONTROL_RATE    # s
MASS_SCALE = 1.2           # the worked example's internal model believes the links 20 % heavier
DEMO_TILT = 0.03           # rad (1.7°), the tilt the controller is not told about
DEMO_FRICTION = 0.3        # Coulomb coefficient of the friction demo
MAX_TILT = 0.05            # rad, the widget's and the hidden tests' largest tilt
SLIDING_SPEED = 0.1        # m/s: the friction demo's numbers are read where the tip slides faster than this

# Numbers the notebook states (tests/test_hybrid.py recomputes every one of them; those of the course's
# closed-loop controller with course_lib.keys.hybrid, which the student build does not have).
STATED = {
    "open_loop_force_exact": 10.0,      # N, mean F_z pressing over the stroke, open-loop force, exact model
    "open_loop_force_heavy": 7.2,       # N, the same with the 20 % heavy model: the gravity-model error of 02
    "hybrid_force_heavy": 10.0,         # N, the same for the course's closed-loop controller (exercise 3's law)
    "hybrid_force_flat": 10.0,          # N, normal force at the stroke's end, flat table, hybrid
    "motion_only_force_flat": 10.0,     # N, the same for the motion-only controller (tuned on the flat table)
    "hybrid_force_tilted": 10.0,        # N, tilt +-0.03 rad, hybrid (the open-loop demo and the closed loop)
    "motion_only_force_tilted": 23.0,   # N, tilt +0.03 rad, motion only: 10 N + k_s x 9 mm
    "motion_only_force_tilted_down": 0.0,  # N, tilt -0.03 rad, motion only: the tip has lifted off
    "surface_rise": 9.0,                # mm, how far the tilted top rises over the 0.3 m stroke
    "series_stiffness": 1429.0,         # N/m, the position loop (2000 N/m) and the table (5000 N/m) in series
    "compliance_sink": 2.0,             # mm, how far the pressed tip sinks below the unloaded surface (f / k)
    "free_axis_force_world": 0.3,       # N, tilt 0.03 rad: force along the free axis of the world-frame hybrid (f_n sin)
    "free_axis_force_frame": 0.0,       # N, the same along the free axis (tangent) of the contact-frame hybrid
    "x_rms_tilted_world": 0.17,         # mm, x RMS error on the 0.03 rad table, world-frame hybrid
    "x_rms_tilted_frame": 0.11,         # mm, the same, contact-frame hybrid
    "approach_lift": 30.0,              # mm, the damping demo starts the tip this far above the table
    "approach_damping": 60.0,           # N·s/m, K_d of the damped approach
    "approach_peak_undamped": 270.0,    # N, peak normal force landing without damping (rounded to 10 N)
    "approach_peak_damped": 80.0,       # N, the same with K_d = 60 N·s/m (rounded to 10 N)
    "friction_force_x": 3.0,            # N, mean F_x while sliding faster than SLIDING_SPEED, friction 0.3 (μ f_n)
    "friction_force_mean": 10.0,        # N, mean normal force with friction
    "friction_normal_band": (9.7, 10.4),  # N, every normal-force sample of the friction stroke lies in it
    "friction_lag": 1.6,                # mm, mean x_d - x while sliding faster than SLIDING_SPEED, friction 0.3
    "friction_lag_estimate": 1.5,       # mm, 3 N / K_p
    "x_rms_flat": 0.1,                  # mm, x tracking RMS error, exact model (flat, no friction)
    "x_rms_heavy": 0.26,                # mm, the same with the 20 % heavy model
    "x_rms_friction": 1.5,              # mm, exact model, friction 0.3: 3 N / K_p
}

# Hidden-test bounds of exercise 3, over the stroke (HOLD <= t <= HOLD + STROKE_TIME).
X_RMS_BOUND = 0.003        # m
FORCE_MEAN_BOUND = 0.05    # share of |F_d|: mean |F_z - F_d,z|
FORCE_PEAK_BOUND = 0.25    # share of |F_d|: largest |F_z - F_d,z|

_plants = {}
_models = {}


def table_arm(tilt=0.0, friction=0.0, stiffness=TABLE_STIFFNESS, timestep=0.001):
    """The arm over the table, tilted by `tilt` rad (rising towards +x), with Coulomb `friction`
    between tip and table (0: frictionless) and the plate on a `stiffness` N/m spring. Built once
    per set of values."""
    tilt = as_number("tilt", tilt, f"an angle in rad between -{MAX_TILT * 10:g} and {MAX_TILT * 10:g}",
                     minimum=-0.5, maximum=0.5, example=0.03)
    friction = as_number("friction", friction, "zero or a positive Coulomb coefficient (e.g. 0.3)", minimum=0.0)
    stiffness = as_number("stiffness", stiffness, "a positive stiffness in N/m", positive=True, example=5000.0)
    key = (tilt, friction, stiffness, float(timestep))
    if key not in _plants:
        # arm.py tilts the table about its point above x = 0; lower it so that the tilted top still
        # passes through the stroke's start: the tilt then only changes the surface along the stroke
        _plants[key] = planar_arm(environment="table", table_z=TABLE_Z - X_START * math.tan(tilt), table_tilt=tilt,
                                  friction=friction, stiffness=stiffness, timestep=timestep, sliding_contact=True)
    return _plants[key]


def internal_model(plant, mass_scale=1.0):
    """`plant.internal_model(mass_scale)`, built once per plant and mass scale."""
    key = (id(plant), float(mass_scale))
    if key not in _models:
        _models[key] = plant.internal_model(mass_scale=mass_scale)
    return _models[key]


def surface_height(x, tilt=0.0):
    """z of the unloaded table top above x (m): TABLE_Z at the stroke's start, rising by tan(tilt)
    per metre towards +x."""
    return TABLE_Z + (x - X_START) * math.tan(tilt)


def start_pose(plant, lift=0.0):
    """Joint angles with the tip's ball resting on the (possibly tilted) table at x = X_START, or `lift` m
    above it."""
    tilt = plant.params.table_tilt
    return plant.inverse_kinematics([X_START, surface_height(X_START, tilt) + TIP_RADIUS / math.cos(tilt) + lift])


def stroke_reference(t):
    """The desired tip position and velocity at time t (s): `(x_d, dx_d)`, each [x, z] (m, m/s).

    x holds X_START for HOLD s, moves to X_END in STROKE_TIME s along a cosine profile and holds;
    z is the height of the tip's centre resting on the flat table (for a force-controlled z it is
    not used)."""
    u = min(max((t - HOLD) / STROKE_TIME, 0.0), 1.0)
    x = X_START + (X_END - X_START) * (0.5 - 0.5 * math.cos(math.pi * u))
    dx = (X_END - X_START) * 0.5 * math.pi / STROKE_TIME * math.sin(math.pi * u) if 0.0 < u < 1.0 else 0.0
    return np.array([x, TABLE_Z + TIP_RADIUS]), np.array([dx, 0.0])


def desired_x(t):
    """x_d (m) of `stroke_reference` at the times t (an array), for plots and metrics."""
    t = np.asarray(t, dtype=float)
    u = np.clip((t - HOLD) / STROKE_TIME, 0.0, 1.0)
    return X_START + (X_END - X_START) * (0.5 - 0.5 * np.cos(np.pi * u))


def pressing_reference(depth):
    """`stroke_reference` with z pushed `depth` m below the flat table's contact height: what a
    motion-only controller must ask for to press at all."""
    def reference(t):
        x_d, dx_d = stroke_reference(t)
        x_d[1] -= depth
        return x_d, dx_d
    return reference


# -- the demos' controllers ---------------------------------------------------------------------
class Dynamics:
    """g~(q) and J~(q) of a RobotModel with plain MuJoCo calls on a private MjData (fast, for the
    demos, the widget and the course's own controller in course_lib.keys.hybrid;
    `RobotModel.gravity_torques` and `.jacobian` give the same numbers).

        dynamics = Dynamics(model)
        g, J = dynamics(q)          # g~(q) (n,), the task rows of J~(q) (2, n)
    """

    def __init__(self, model):
        self.m = model.mj_model
        self.d = mujoco.MjData(self.m)
        self.site = self.m.site("tip").id
        self.rows = list(model.task_axes)
        self.jac = np.zeros((3, self.m.nv))
        self.g = np.zeros(self.m.nv)

    def __call__(self, q):
        m, d = self.m, self.d
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, self.g)
        mujoco.mj_jacSite(m, d, self.jac, None, self.site)
        return self.g, self.jac[self.rows]


class _TaskSpaceController:
    """What the demo controllers share: a reference and the fast g~, J~ of the model they are given."""

    def __init__(self, reference, K_p, K_v):
        if not callable(reference):
            raise ParameterError(f"reference must be a function reference(t) -> (x_d, dx_d), e.g. "
                                 f"hyb.stroke_reference, got {reference!r}")
        self.reference = reference
        self.K_p, self.K_v = as_number("K_p", K_p, "a gain in N/m", minimum=0), as_number("K_v", K_v, "a gain in N·s/m", minimum=0)
        self._dynamics = {}

    def reset(self):
        """Nothing to clear: these laws keep no state."""

    def _g_J(self, model, q):
        dynamics = self._dynamics.get(id(model))
        if dynamics is None:
            dynamics = self._dynamics[id(model)] = Dynamics(model)
        return dynamics(q)

    def _motion(self, state):
        """The position loop of 04/05 on both axes: K_p (x_d - x) + K_v (dx_d - dx)."""
        x_d, dx_d = self.reference(float(state.t))
        return _laws.position_loop_force(x_d, state.x, state.dx, self.K_p, self.K_v, dx_d)


class MotionOnlyController(_TaskSpaceController):
    """Position control along x *and* z, no force control: tau = g~ + J~^T (K_p (x_d - x) + K_v (dx_d - dx)).

    To press at all, its z reference must lie below the surface (`pressing_reference`)."""

    def __call__(self, state, model):
        g, J = self._g_J(model, state.q)
        return g + J.T @ self._motion(state)


class OpenLoopForceController(_TaskSpaceController):
    """A hybrid controller with the force along the normal open loop (not exercise 3's controller): motion
    control along the surface, and along its normal the desired force commanded as it is, written in the contact
    frame c of a surface the controller believes tilted by `tilt` (R_c = selfchecks.planar_frame(tilt); 0, the
    demos of sections 4 and 5: the world frame):

        tau = g~ + J~^T R_c [K_p t.(x_d - x) + K_v t.(dx_d - dx),  F_d,n - K_d n.dx]

    with t and n the columns of R_c (tangent, normal) and F_d in the contact frame ([0, -10]: press 10 N into the
    surface). `K_d` (N·s/m) damps the velocity along the force axis (Modern Robotics, section 11.5); 0: none.
    Nothing measured is fed back along the normal, so its force is only as right as the model (02's open loop)."""

    def __init__(self, reference, F_d=F_D, K_p=K_P, K_v=K_V, tilt=0.0, K_d=0.0):
        super().__init__(reference, K_p, K_v)
        self.F_d = as_vector("F_d", F_d, 2)
        self.tilt = as_number("tilt", tilt, "the tilt of the contact frame in rad, e.g. 0.03", minimum=-0.5, maximum=0.5)
        self.K_d = as_number("K_d", K_d, "a damping gain in N·s/m, e.g. 30", minimum=0)
        c, s = math.cos(self.tilt), math.sin(self.tilt)
        self.R_c = np.array([[c, -s], [s, c]])

    def __call__(self, state, model):
        g, J = self._g_J(model, state.q)
        x_d, dx_d = self.reference(float(state.t))
        R = self.R_c
        motion = self.K_p * (R[:, 0] @ (x_d - state.x)) + self.K_v * (R[:, 0] @ (dx_d - state.dx))
        force = self.F_d[1] - self.K_d * (R[:, 1] @ state.dx)
        return g + J.T @ (R @ np.array([motion, force]))


def surface_reference(tilt):
    """`stroke_reference` moved onto a table tilted by `tilt` (what a controller that knows the tilt asks for):
    x as before, z the tip centre's height over the tilted top."""
    rise, offset = math.tan(tilt), TIP_RADIUS / math.cos(tilt)

    def reference(t):
        x_d, dx_d = stroke_reference(t)
        x_d[1] = surface_height(x_d[0], tilt) + offset
        dx_d[1] = dx_d[0] * rise
        return x_d, dx_d
    return reference


def contact_frame_controller(tilt, F_press=F_PRESS, K_p=K_P, K_v=K_V, K_d=0.0):
    """The open-loop-force hybrid told the tilt: its selection in the contact frame of the tilted table."""
    return OpenLoopForceController(surface_reference(tilt), (0.0, -F_press), K_p, K_v, tilt=tilt, K_d=K_d)


def contact_frame_forces(traj, tilt):
    """The measured force in the contact frame of a table tilted by `tilt`: columns tangent, normal (N)."""
    c, s = math.cos(tilt), math.sin(tilt)
    return traj.F @ np.array([[c, -s], [s, c]])


def series_stiffness(K_p=K_P, stiffness=TABLE_STIFFNESS):
    """Stiffness of the position loop and the table's spring in series (N/m)."""
    return K_p * stiffness / (K_p + stiffness)


def motion_only_controller(F_press=F_PRESS, K_p=K_P, K_v=K_V):
    """Position control along x *and* z (s = [0, 0]), its z reference pushed into the flat table so
    that it presses with `F_press` at rest: depth F_press / (K_p k / (K_p + k))."""
    return MotionOnlyController(pressing_reference(F_press / series_stiffness(K_p)), K_p, K_v)


def open_loop_force_controller(F_press=F_PRESS, K_p=K_P, K_v=K_V, K_d=0.0):
    """The demos' hybrid controller: motion control along x, F_z = -F_press commanded open loop (damped by K_d)."""
    return OpenLoopForceController(stroke_reference, (0.0, -F_press), K_p, K_v, K_d=K_d)


def stroke_controller(controller_class, F_press=F_PRESS, K_p=K_P, K_v=K_V, K_f=K_F, K_i=K_I, dt=DT):
    """The student's exercise 3 with the worked example's parameters:
    `controller_class(stroke_reference, [0, -F_press], K_p, K_v, K_f, K_i, dt)`."""
    return controller_class(stroke_reference, np.array([0.0, -F_press]), K_p, K_v, K_f, K_i, dt)


def run_stroke(controller, tilt=0.0, friction=0.0, mass_scale=1.0, duration=DURATION,
               control_rate=CONTROL_RATE, timestep=0.001, stiffness=TABLE_STIFFNESS, lift=0.0):
    """Simulate `controller` on the table stroke from rest with the tip on the table at x = X_START (or
    `lift` m above it). The controller's internal model has every mass scaled by `mass_scale`; it knows
    nothing of the table (nor of its tilt)."""
    plant = table_arm(tilt, friction, stiffness, timestep)
    return _simulate(plant, controller, duration, q0=start_pose(plant, lift), control_rate=control_rate,
                     model=internal_model(plant, mass_scale), progress=False)


def normal_force(traj):
    """The force pressing on the table along its normal, positive while pressing (N)."""
    tilt = traj.plant.params.table_tilt
    return traj.F[:, 0] * math.sin(tilt) - traj.F[:, 1] * math.cos(tilt)


def moving_average(values, window=40):
    """A moving average over `window` samples (for noisy signals)."""
    values = np.asarray(values, dtype=float)
    kernel = np.ones(window) / window
    padded = np.pad(values, (window // 2, window - 1 - window // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def stroke_window(traj):
    """The samples of the stroke itself (the metrics' window)."""
    return (traj.t >= HOLD) & (traj.t <= HOLD + STROKE_TIME)


def sliding_window(traj, speed=SLIDING_SPEED):
    """The samples of the stroke where the tip slides along +x faster than `speed` m/s."""
    return stroke_window(traj) & (traj.dx[:, 0] > speed)


def stroke_metrics(traj, F_d=F_D):
    """x tracking RMS error (m) over the stroke, and |F_z - F_d,z| over it: mean and largest (N); the mean
    F_x over the stroke and where the tip slides faster than SLIDING_SPEED (N), and the mean lag
    x_d - x there (m)."""
    window, sliding = stroke_window(traj), sliding_window(traj)
    x_error = traj.x[window, 0] - desired_x(traj.t[window])
    force_error = np.abs(traj.F[window, 1] - float(np.asarray(F_d, float)[1]))
    return {"x_rms": float(np.sqrt(np.mean(x_error ** 2))), "force_mean_error": float(force_error.mean()),
            "force_peak_error": float(force_error.max()), "force_x_mean": float(traj.F[window, 0].mean()),
            "force_x_sliding": float(traj.F[sliding, 0].mean()),
            "lag_sliding": float(np.mean(desired_x(traj.t[sliding]) - traj.x[sliding, 0]))}


def pressing_force(traj):
    """The mean force pressing down on the table over the stroke, -F_z (N)."""
    return float(-traj.F[stroke_window(traj), 1].mean())


def end_force(traj, window=0.1):
    """The normal force over the last `window` s of the run (mean, N)."""
    return float(normal_force(traj)[traj.t >= traj.t[-1] - window].mean())


def demo_run(kind, tilt=0.0, friction=0.0, mass_scale=1.0):
    """The stroke of one of the demos' own controllers with its default parameters: `kind` "motion only"
    (motion_only_controller()) or "open loop" (open_loop_force_controller()). They keep no state and the
    simulation is deterministic, so each run is simulated once per tilt, friction and mass scale and then
    reused: the comparisons before and after exercise 3 share their motion-only strokes (the last 32 kept)."""
    if kind not in _DEMO_CONTROLLERS:
        raise ParameterError(f"kind must be one of {sorted(_DEMO_CONTROLLERS)}, got {kind!r}")
    return _demo_stroke(kind, float(tilt), float(friction), float(mass_scale))


_DEMO_CONTROLLERS = {"motion only": motion_only_controller, "open loop": open_loop_force_controller}


@functools.lru_cache(maxsize=32)
def _demo_stroke(kind, tilt, friction, mass_scale):
    return run_stroke(_DEMO_CONTROLLERS[kind](), tilt=tilt, friction=friction, mass_scale=mass_scale)


def _hybrid_run(controller_class, tilt=0.0, friction=0.0, mass_scale=1.0):
    """The stroke of the student's class with the worked example's parameters (see stroke_controller), else of
    the open-loop-force demo (demo_run)."""
    if controller_class is None:
        return demo_run("open loop", tilt=tilt, friction=friction, mass_scale=mass_scale)
    return run_stroke(stroke_controller(controller_class), tilt=tilt, friction=friction, mass_scale=mass_scale)


def tilt_comparison(tilt=DEMO_TILT, controller_class=None, mass_scale=1.0):
    """Normal force at the stroke's end (N) on a table tilted by `tilt`, for a hybrid controller and the
    motion-only one (both tuned for the flat table; neither is told about the tilt). The hybrid one is
    `controller_class` (your StrokeController) with the worked example's parameters, or without it the
    open-loop-force demo controller."""
    hybrid = _hybrid_run(controller_class, tilt=tilt, mass_scale=mass_scale)
    motion = demo_run("motion only", tilt=tilt, mass_scale=mass_scale)
    return {"hybrid": end_force(hybrid), "motion_only": end_force(motion), "runs": (hybrid, motion)}


def friction_comparison(friction=DEMO_FRICTION, controller_class=None, mass_scale=1.0):
    """A hybrid stroke (as in tilt_comparison) without and with Coulomb `friction`: the runs and their metrics."""
    runs = {mu: _hybrid_run(controller_class, friction=mu, mass_scale=mass_scale) for mu in (0.0, friction)}
    return {mu: (traj, stroke_metrics(traj)) for mu, traj in runs.items()}


def touchdown(traj):
    """How a run that starts above the table lands: the first contact's time (s), how often the tip leaves
    the table again afterwards (bounces), and the largest normal force (N)."""
    contact = np.asarray(traj.in_contact, dtype=bool)
    first = int(np.argmax(contact))
    bounces = int(np.sum(np.diff(contact[first:].astype(int)) == -1))
    return {"first_contact": float(traj.t[first]), "bounces": bounces, "peak_force": float(normal_force(traj).max())}


def told_stroke(tilt=DEMO_TILT):
    """Section 5.1: the stroke of `contact_frame_controller(tilt)` on the table tilted by `tilt`, as means over
    the stroke: "free_force", the force along its free axis (the tangent, N), "normal_force" (N), and "x_rms",
    the x tracking RMS error (m). The notebook's tilt is recorded (`course_lib.precomputed`); others simulate."""
    return precomputed.recorded("hybrid.told_stroke", {"tilt": tilt}, lambda: compute_told_stroke(tilt))


def compute_told_stroke(tilt=DEMO_TILT):
    """`told_stroke`, simulated now: one stroke of 2 s."""
    run = run_stroke(contact_frame_controller(tilt), tilt=tilt)
    window = stroke_window(run)
    return {"free_force": float(contact_frame_forces(run, tilt)[window, 0].mean()),
            "normal_force": float(normal_force(run)[window].mean()), "x_rms": stroke_metrics(run)["x_rms"]}


APPROACH_LIFT = 0.03              # m, section 5.4: the tip starts this far above the table
APPROACH_DAMPINGS = (0.0, 60.0)   # N·s/m, section 5.4: K_d of the open-loop force law, undamped and damped


def landings(K_ds=APPROACH_DAMPINGS, lift=APPROACH_LIFT):
    """Section 5.4: {K_d: touchdown(run) and "pressing": pressing_force(run)} of the open-loop-force stroke
    with damping K_d on the force axis, started `lift` m above the table. The notebook's two landings are
    recorded (`course_lib.precomputed`, recomputed by tests/test_precomputed.py); other arguments simulate."""
    return precomputed.recorded("hybrid.landings", {"K_ds": K_ds, "lift": lift}, lambda: compute_landings(K_ds, lift))


def compute_landings(K_ds=APPROACH_DAMPINGS, lift=APPROACH_LIFT):
    """`landings`, simulated now: one stroke of 2 s per K_d."""
    out = {}
    for K_d in K_ds:
        run = run_stroke(open_loop_force_controller(K_d=K_d), lift=lift)
        out[float(K_d)] = {**touchdown(run), "pressing": pressing_force(run)}
    return out


def compliance_sink(traj):
    """How far the tip's ball sits below the unloaded table surface at the end (m, along the normal)."""
    tilt = traj.plant.params.table_tilt
    x, z = traj.x[-1]
    distance = -math.sin(tilt) * x + math.cos(tilt) * (z - traj.plant.params.table_z)   # centre above the surface
    return TIP_RADIUS - distance


