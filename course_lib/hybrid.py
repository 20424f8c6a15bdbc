"""Assignment 06, hybrid force/motion control: the arm sliding its tip along a table, and the checks.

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
so the worked example's F_d = [0, -10] N. The lesson's objective s (F - F_d) + (1 - s)(x - x_d) = 0 is
`laws.hybrid_errors`; note its sign is measured minus desired, the opposite of F_e in 02's PI law.

    sketch_contact_frames()                 the three tasks of exercise 1, each with its contact frame
    tilt_comparison(tilt, StrokeController) normal force at the stroke's end: hybrid vs motion only
                                            (without a class: the open-loop-force hybrid)
    friction_comparison(friction)           what friction along the stroke does to the hybrid stroke
    stroke_widget(StrokeController)         sliders: tilt and gains -> x tracking and normal force
    check_constraints, check_hybrid_errors, check_stroke_controller, check_summary_table
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np

from . import checks as _checks
from .identity import reaches as _reaches
from . import laws as _laws
from . import recorded as _recorded
from .arm import planar_arm
from .robot import ParameterError, as_number, as_vector
from .sim import SimulationError, simulate

# Captured at import (the notebook's first cell): a student's cell that replaces them does not
# change what the checks run (the guard also puts them back).
_simulate = simulate
_CheckFailed = _checks.CheckFailed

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
    "friction_force_x": 3.0,            # N, mean F_x while sliding with friction 0.3 (μ f_n)
    "friction_force_mean": 10.0,        # N, mean normal force with friction (the samples are spikes)
    "x_rms_flat": 0.1,                  # mm, x tracking RMS error, exact model (flat, no friction)
    "x_rms_heavy": 0.3,                 # mm, the same with the 20 % heavy model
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
                                  friction=friction, stiffness=stiffness, timestep=timestep)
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


def start_pose(plant):
    """Joint angles with the tip's ball resting on the (possibly tilted) table at x = X_START."""
    tilt = plant.params.table_tilt
    return plant.inverse_kinematics([X_START, surface_height(X_START, tilt) + TIP_RADIUS / math.cos(tilt)])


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


# -- the course's hybrid controller -------------------------------------------------------------
class _Dynamics:
    """g~(q) and J~(q) of a RobotModel with plain MuJoCo calls on a private MjData (fast, for the
    demos and the widget; `RobotModel.gravity_torques` and `.jacobian` give the same numbers)."""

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
            dynamics = self._dynamics[id(model)] = _Dynamics(model)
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
    """A hybrid controller with the force along z open loop (not exercise 3's controller): motion control
    along x, and along z the desired force commanded as it is, tau = g~ + J~^T [F_motion,x, F_d,z].
    Nothing measured is fed back along z, so its force is only as right as the model (02's open loop)."""

    def __init__(self, reference, F_d=F_D, K_p=K_P, K_v=K_V):
        super().__init__(reference, K_p, K_v)
        self.F_d = as_vector("F_d", F_d, 2)

    def __call__(self, state, model):
        g, J = self._g_J(model, state.q)
        return g + J.T @ np.array([self._motion(state)[0], self.F_d[1]])


def series_stiffness(K_p=K_P, stiffness=TABLE_STIFFNESS):
    """Stiffness of the position loop and the table's spring in series (N/m)."""
    return K_p * stiffness / (K_p + stiffness)


def motion_only_controller(F_press=F_PRESS, K_p=K_P, K_v=K_V):
    """Position control along x *and* z (s = [0, 0]), its z reference pushed into the flat table so
    that it presses with `F_press` at rest: depth F_press / (K_p k / (K_p + k))."""
    return MotionOnlyController(pressing_reference(F_press / series_stiffness(K_p)), K_p, K_v)


def open_loop_force_controller(F_press=F_PRESS, K_p=K_P, K_v=K_V):
    """The demos' hybrid controller: motion control along x, F_z = -F_press commanded open loop."""
    return OpenLoopForceController(stroke_reference, (0.0, -F_press), K_p, K_v)


def stroke_controller(controller_class, F_press=F_PRESS, K_p=K_P, K_v=K_V, K_f=K_F, K_i=K_I, dt=DT):
    """The student's exercise 3 with the worked example's parameters:
    `controller_class(stroke_reference, [0, -F_press], K_p, K_v, K_f, K_i, dt)`."""
    return controller_class(stroke_reference, np.array([0.0, -F_press]), K_p, K_v, K_f, K_i, dt)


def run_stroke(controller, tilt=0.0, friction=0.0, mass_scale=1.0, duration=DURATION,
               control_rate=CONTROL_RATE, timestep=0.001, stiffness=TABLE_STIFFNESS):
    """Simulate `controller` on the table stroke from rest with the tip on the table at x = X_START.
    The controller's internal model has every mass scaled by `mass_scale`; it knows nothing of the
    table (nor of its tilt)."""
    plant = table_arm(tilt, friction, stiffness, timestep)
    return _simulate(plant, controller, duration, q0=start_pose(plant), control_rate=control_rate,
                     model=internal_model(plant, mass_scale), progress=False)


def normal_force(traj):
    """The force pressing on the table along its normal, positive while pressing (N)."""
    tilt = traj.plant.params.table_tilt
    return traj.F[:, 0] * math.sin(tilt) - traj.F[:, 1] * math.cos(tilt)


def moving_average(values, window=40):
    """A moving average over `window` samples (the friction demo's jagged force; an even window, since
    the skipping tip touches every other sample)."""
    values = np.asarray(values, dtype=float)
    kernel = np.ones(window) / window
    padded = np.pad(values, (window // 2, window - 1 - window // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def stroke_window(traj):
    """The samples of the stroke itself (the metrics' window)."""
    return (traj.t >= HOLD) & (traj.t <= HOLD + STROKE_TIME)


def stroke_metrics(traj, F_d=F_D):
    """x tracking RMS error (m) over the stroke, and |F_z - F_d,z| over it: mean and largest (N)."""
    window = stroke_window(traj)
    x_error = traj.x[window, 0] - desired_x(traj.t[window])
    force_error = np.abs(traj.F[window, 1] - float(np.asarray(F_d, float)[1]))
    return {"x_rms": float(np.sqrt(np.mean(x_error ** 2))), "force_mean_error": float(force_error.mean()),
            "force_peak_error": float(force_error.max()), "force_x_mean": float(traj.F[window, 0].mean())}


def pressing_force(traj):
    """The mean force pressing down on the table over the stroke, -F_z (N)."""
    return float(-traj.F[stroke_window(traj), 1].mean())


def end_force(traj, window=0.1):
    """The normal force over the last `window` s of the run (mean, N)."""
    return float(normal_force(traj)[traj.t >= traj.t[-1] - window].mean())


def _hybrid(controller_class, **parameters):
    """The student's class with these parameters (see stroke_controller), else the open-loop-force demo."""
    if controller_class is None:
        return open_loop_force_controller(**{k: v for k, v in parameters.items() if k in ("K_p", "K_v")})
    return stroke_controller(controller_class, **parameters)


def tilt_comparison(tilt=DEMO_TILT, controller_class=None, mass_scale=1.0):
    """Normal force at the stroke's end (N) on a table tilted by `tilt`, for a hybrid controller and the
    motion-only one (both tuned for the flat table; neither is told about the tilt). The hybrid one is
    `controller_class` (your StrokeController) with the worked example's parameters, or without it the
    open-loop-force demo controller."""
    hybrid = run_stroke(_hybrid(controller_class), tilt=tilt, mass_scale=mass_scale)
    motion = run_stroke(motion_only_controller(), tilt=tilt, mass_scale=mass_scale)
    return {"hybrid": end_force(hybrid), "motion_only": end_force(motion), "runs": (hybrid, motion)}


def friction_comparison(friction=DEMO_FRICTION, controller_class=None, mass_scale=1.0):
    """A hybrid stroke (as in tilt_comparison) without and with Coulomb `friction`: the runs and their metrics."""
    runs = {mu: run_stroke(_hybrid(controller_class), friction=mu, mass_scale=mass_scale) for mu in (0.0, friction)}
    return {mu: (traj, stroke_metrics(traj)) for mu, traj in runs.items()}


def compliance_sink(traj):
    """How far the tip's ball sits below the unloaded table surface at the end (m, along the normal)."""
    tilt = traj.plant.params.table_tilt
    x, z = traj.x[-1]
    distance = -math.sin(tilt) * x + math.cos(tilt) * (z - traj.plant.params.table_z)   # centre above the surface
    return TIP_RADIUS - distance


# -- figures --------------------------------------------------------------------------------------
def _frame(ax, origin, axes, labels, color="tab:red", length=0.35):
    """Draw a contact frame: arrows from `origin` along the 2-D directions `axes`, with labels
    (a direction of None is drawn as 'out of the page')."""
    for direction, label in zip(axes, labels):
        if direction is None:
            ax.plot(*origin, marker="o", ms=11, mfc="white", mec=color, mew=2)
            ax.plot(*origin, marker=".", ms=5, color=color)
            ax.annotate(label + " (out of page)", origin, xytext=(8, -16), textcoords="offset points",
                        color=color, fontsize=9)
            continue
        tip = np.asarray(origin) + length * np.asarray(direction, dtype=float)
        ax.annotate("", tip, origin, arrowprops=dict(arrowstyle="-|>", color=color, lw=2))
        ax.annotate(label, tip, xytext=(4, 4), textcoords="offset points", color=color, fontsize=10,
                    fontweight="bold")


def sketch_contact_frames():
    """The three tasks of exercise 1, side by side, each with the contact frame of the lesson's key."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyArrowPatch, Rectangle

    fig, axes = plt.subplots(1, 3, figsize=(9.0, 3.3), layout="constrained")
    ax = axes[0]   # sliding: a block on a flat surface, z along the normal
    ax.add_patch(Rectangle((-1.2, -0.3), 2.4, 0.3, color="0.75"))
    ax.add_patch(Rectangle((-0.35, 0.0), 0.7, 0.35, color="tab:blue", alpha=0.7))
    _frame(ax, (0.0, 0.0), [(1, 0), (0, 1), None], ["x", "z", "y"])
    ax.annotate("", (1.0, 0.55), (0.45, 0.55), arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.text(0.45, 0.62, "slides in x, y", fontsize=8, color="0.3")
    ax.set_title("sliding on a flat surface")
    ax = axes[1]   # peg in a hole: z along the hole's axis
    ax.add_patch(Rectangle((-1.2, -1.0), 0.95, 1.0, color="0.75"))
    ax.add_patch(Rectangle((0.25, -1.0), 0.95, 1.0, color="0.75"))
    ax.add_patch(Rectangle((-0.22, -0.55), 0.44, 1.4, color="tab:blue", alpha=0.7))
    _frame(ax, (0.0, -0.55), [(1, 0), (0, 1), None], ["x", "z", "y"])
    ax.set_title("peg in a hole")
    ax = axes[2]   # crank: seen along its axis; the knob's frame: x radial, y tangent, z along the knob
    centre, radius, angle = np.array([-0.4, -0.3]), 0.9, np.radians(35)
    knob = centre + radius * np.array([math.cos(angle), math.sin(angle)])
    ax.add_patch(Circle(centre, 0.08, color="0.3"))
    ax.plot([centre[0], knob[0]], [centre[1], knob[1]], lw=6, color="0.6", solid_capstyle="round")
    ax.add_patch(Circle(knob, 0.1, color="tab:blue", alpha=0.7))
    ax.add_patch(FancyArrowPatch(centre + radius * np.array([math.cos(angle - 0.6), math.sin(angle - 0.6)]),
                                 centre + radius * np.array([math.cos(angle - 0.15), math.sin(angle - 0.15)]),
                                 connectionstyle="arc3,rad=0.25", arrowstyle="->", color="0.3"))
    radial = -np.array([math.cos(angle), math.sin(angle)])
    tangent = np.array([-math.sin(angle), math.cos(angle)])
    _frame(ax, knob, [radial, tangent, None], ["", "y", "z"])
    ax.annotate("x", knob + 0.35 * radial, xytext=(6, -14), textcoords="offset points", color="tab:red",
                fontsize=10, fontweight="bold")
    ax.text(centre[0] - 0.1, centre[1] - 0.3, "crank axis\n(parallel to z)", fontsize=8, color="0.3")
    ax.set_title("crank rotation (seen along its axis)")
    for ax in axes:
        ax.set_xlim(-1.2, 1.2)
        ax.set_ylim(-1.0, 1.1)
        ax.set_aspect("equal")
        ax.set_xlabel("(sketch, not to scale)")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Contact frames c of the three tasks (red); the robot holds the blue part")
    return fig


def plot_stroke(runs, F_d=F_D, title="The table stroke"):
    """Two panels: x tracking (x and x_d, mm) and the normal force (N) against time, one line per
    labelled run in `runs` ({label: traj})."""
    import matplotlib.pyplot as plt

    fig, (ax_x, ax_f) = plt.subplots(1, 2, figsize=(9.0, 3.5), layout="constrained")
    first = next(iter(runs.values()))
    ax_x.plot(first.t, 1000 * desired_x(first.t), "k--", lw=1, label="$x_d$")
    for label, traj in runs.items():
        ax_x.plot(traj.t, 1000 * traj.x[:, 0], label=f"x ({label})")
        ax_f.plot(traj.t, normal_force(traj), label=label)
    ax_f.axhline(-float(np.asarray(F_d, float)[1]), color="k", ls="--", lw=1, label="desired")
    ax_x.set_xlabel("time (s)")
    ax_x.set_ylabel("tip x (mm)")
    ax_x.set_title("Motion along the stroke (x)")
    ax_f.set_xlabel("time (s)")
    ax_f.set_ylabel("normal force on the table (N)")
    ax_f.set_title("Force along the normal (z)")
    for ax in (ax_x, ax_f):
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title)
    return fig


# -- the widget -------------------------------------------------------------------------------------
WIDGET_RATE = 500.0        # Hz: the widget simulates at 500 Hz on 2 ms physics steps, to redraw fast
WIDGET_TIMESTEP = 0.002    # s


def stroke_curves(controller_class, tilt=DEMO_TILT, K_p=K_P, K_f=K_F, K_i=K_I):
    """What the widget draws: x tracking error (mm) and normal force (N) of `controller_class` (your
    StrokeController) and of the motion-only controller on a table tilted by `tilt`, K_p applying to both."""
    dt = 1.0 / WIDGET_RATE
    try:
        hybrid = run_stroke(stroke_controller(controller_class, K_p=K_p, K_f=K_f, K_i=K_i, dt=dt), tilt=tilt,
                            control_rate=WIDGET_RATE, timestep=WIDGET_TIMESTEP)
    except (NotImplementedError, SimulationError) as error:
        if isinstance(error, NotImplementedError) or isinstance(error.__cause__, NotImplementedError):
            raise RuntimeError(f"{getattr(controller_class, '__name__', 'StrokeController')} is not finished yet (it "
                               f"still raises NotImplementedError): complete Exercise 3 to see it here.") from None
        raise
    motion = run_stroke(motion_only_controller(K_p=K_p), tilt=tilt, control_rate=WIDGET_RATE,
                        timestep=WIDGET_TIMESTEP)
    t = hybrid.t
    return {"tracking": {"your hybrid": (t, 1000 * (hybrid.x[:, 0] - desired_x(t))),
                         "motion only": (t, 1000 * (motion.x[:, 0] - desired_x(t)))},
            "force": {"your hybrid": (t, normal_force(hybrid)), "motion only": (t, normal_force(motion)),
                      "hlines": {"desired 10 N": F_PRESS}}}


def stroke_widget(controller_class):
    """Sliders for the tilt (rad) and the gains K_p, K_f, K_i, redrawing the x tracking error and the
    normal force of `controller_class` (your StrokeController) and of the motion-only controller.
    Returns the `LivePlot`."""
    from .widgets import LivePlot

    live = LivePlot(lambda tilt, K_p, K_f, K_i: stroke_curves(controller_class, tilt, K_p, K_f, K_i),
                    sliders={"tilt": (-MAX_TILT, MAX_TILT, 0.005, DEMO_TILT), "K_p": (500.0, 5000.0, 100.0, K_P),
                             "K_f": (0.0, 1.5, 0.05, K_F), "K_i": (0.0, 60.0, 1.0, K_I)},
                    panels={"tracking": dict(xlabel="time (s)", ylabel="x - x_d (mm)"),
                            "force": dict(xlabel="time (s)", ylabel="normal force (N)")},
                    title="Table stroke: drag the tilt (rad) and the gains", figsize=(7.5, 4.2))
    return live


# -- checks: shared helpers ------------------------------------------------------------------------
def _fail(message):
    _checks._finish()
    raise _CheckFailed(message)


def _complain(message):
    """A format problem: an error for the student, a printed note while nbgrader autogrades."""
    if _checks.nbgrader_mode() == "autograde":
        print("Self-check: " + message)
    else:
        raise _CheckFailed(message)


_same = _checks.agrees   # got agrees with expected (shape, finite, within tolerance)


def _nested_labels(answer, groups, columns, what, kind):
    """{"group: column": label} from the student's nested dict {group: {column: label}} (plain str
    copies); None, after saying why, if it is not a dict of dicts."""
    value = _checks.call(answer) if callable(answer) and not isinstance(answer, (dict, type)) else answer
    _checks._finish()
    if not isinstance(value, dict):
        _complain(f"{what} should return a dict {{{kind}: {{...}}}}, got a {type(value).__name__}. Hint: copy the "
                  "template in the docstring and replace every `...`.")
        return None
    flat = {}
    for group, labels in value.items():
        if not isinstance(group, str):
            continue
        if not isinstance(labels, dict):
            _complain(f"{what}: the entry for {group!r} should be a dict {{name: label}}, got a "
                      f"{type(labels).__name__}. Hint: copy the template in the docstring.")
            return None
        for column, label in labels.items():
            if isinstance(column, str):
                flat[f"{_checks.normalize(group)}: {_checks.normalize(column)}"] = label
    return flat


# -- exercise 1: natural and artificial constraints -----------------------------------------------------
TASKS = ("sliding on a flat surface", "peg in a hole", "crank rotation")
COMPONENTS = ("vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "mx", "my", "mz")
CONSTRAINT_TYPES = ("natural", "artificial")
POINTS = {"constraints": 3, "hybrid_errors": 2, "stroke_controller": 4, "summary_table": 2}

_GRADED_LATER = ("Self-check passed: format OK, graded later. This check cannot tell a right label from a "
                 "wrong one; the hidden tests score each {what} when your work is graded.")


def _constraint_pairs(flat):
    """Directions whose velocity (or angular velocity) and force (or moment) carry the same label."""
    pairs = []
    for task in TASKS:
        for motion, force in (("v", "f"), ("w", "m")):
            for axis in "xyz":
                a = flat.get(f"{task}: {motion}{axis}")
                b = flat.get(f"{task}: {force}{axis}")
                if isinstance(a, str) and isinstance(b, str) and _checks.normalize(a) == _checks.normalize(b):
                    pairs.append(f"{task}: {motion}{axis} and {force}{axis} are both {_checks.normalize(a)!r}")
    return pairs


def check_constraints(natural_and_artificial, rng=None):
    """Exercise 1: without `rng` the format (12 components per task, each "natural" or "artificial"),
    plus a note where a direction's motion and force carry the same label; with `rng` (the hidden
    test) the score, 3 points shared among the 36 labels, returned as a float."""
    flat = _nested_labels(natural_and_artificial, TASKS, COMPONENTS, "natural_and_artificial", "task")
    items = [f"{task}: {c}" for task in TASKS for c in COMPONENTS]
    if rng is None:
        if flat is None:
            return None
        _checks.check_label_format(flat, items, CONSTRAINT_TYPES, what="component")
        pairs = _constraint_pairs(flat)
        if pairs:
            print("Note: along every direction one of (motion, force) is fixed by the contact and the other is "
                  "yours to command, so the two never share a label; look again at: " + "; ".join(pairs) + ".")
        elif set(flat) == set(items):
            print(_GRADED_LATER.format(what="label"))
        return None
    from .keys import hybrid as _keys
    key = {f"{task}: {c}": label for task, labels in _keys.CONSTRAINT_KEY.items() for c, label in labels.items()}
    _checks._finish()
    return _checks.check_labels(flat if flat is not None else {}, key, CONSTRAINT_TYPES,
                                points=POINTS["constraints"], what="component")


# -- exercise 2: the selection vector and the per-axis errors ----------------------------------------------
AXIS_NAMES = ("x", "y", "z", "wx", "wy", "wz")


def _errors_cases(rng):
    """(x, x_d, f, f_d, s) cases; under `rng` random sizes and values where both terms of every axis
    matter: |x - x_d| and |f - f_d| never near 0 nor near each other, s holds a 0 and a 1."""
    if rng is None:
        return [([0.3, 0.5, 0.1], [0.35, 0.55, 0.0], [0.0, 1.0, 8.0], [0.0, 0.0, 10.0], [0, 0, 1]),
                ([0.2, -0.1], [0.25, -0.1], [3.0, -12.0], [0.0, -10.0], [0, 1])]
    cases = []
    for k in range(6):
        n = int(rng.integers(2, 7))
        s = np.zeros(n, dtype=int)
        s[rng.permutation(n)[:int(rng.integers(1, n))]] = 1
        x = rng.uniform(-0.8, 0.8, n)
        dx = rng.uniform(0.01, 0.2, n) * rng.choice([-1.0, 1.0], n)
        f_d = rng.uniform(-20.0, 20.0, n)
        df = rng.uniform(0.5, 5.0, n) * rng.choice([-1.0, 1.0], n)
        x_d, f = x - dx, f_d + df
        forms = [lambda v: [float(e) for e in v], np.asarray]      # plain floats and arrays
        form = forms[k % 2]
        s_form = [lambda v: [int(e) for e in v], np.asarray, lambda v: np.asarray(v, dtype=float)][k % 3]
        cases.append((form(x), form(x_d), form(f), form(f_d), s_form(s)))
    return cases


def _selection_cases(rng):
    if rng is None:
        return [(["z"], ("x", "y", "z"), [0, 0, 1]), (["x", "y"], ("x", "y", "z"), [1, 1, 0])]
    cases = []
    for k in range(5):
        n = int(rng.integers(2, 7))
        axes = tuple(str(a) for a in rng.permutation(AXIS_NAMES)[:n])
        chosen = [axes[i] for i in sorted(rng.permutation(n)[:int(rng.integers(1, n))])]
        force_axes = list(rng.permutation(chosen)) if k % 2 else tuple(chosen)
        force_axes = type(force_axes)(str(a) for a in force_axes)
        cases.append((force_axes, axes, [1 if a in chosen else 0 for a in axes]))
    return cases


def check_hybrid_errors(selection_vector, hybrid_errors, rng=None):
    """Exercise 2: `selection_vector(force_axes, axes)` and `hybrid_errors(x, x_d, f, f_d, s)`.

    The errors are compared with `laws.hybrid_errors` (the course's own is refused by identity);
    without `rng` the lesson's drawing exercise and one planar case, with `rng` random sizes 2-6,
    plain-float lists and arrays, s as ints, an int array or a float array."""
    _checks._finish()
    if _reaches(hybrid_errors, tuple(getattr(_laws, name) for name in ("hybrid_errors",) if hasattr(_laws, name))):
        _fail("hybrid_errors is (or calls) the course's own course_lib.laws.hybrid_errors, not yours: write the "
              "per-axis errors yourself, from s, x - x_d and f - f_d.")
    for force_axes, axes, expected in _selection_cases(rng):
        where = f"selection_vector({force_axes!r}, {axes!r})"
        got = _checks.call(selection_vector, force_axes, axes, name="selection_vector")
        if _same(got, [1 - e for e in expected]):
            _fail(f"{where} returned {np.asarray(got).tolist()}, expected {expected}: s is inverted. s_j = 1 marks a "
                  "force-controlled axis, s_j = 0 a motion-controlled one.")
        _checks.check_array(where, got, expected, hint="1 on every axis named in force_axes, 0 elsewhere, in the "
                                                       "order of axes.")
    for x, x_d, f, f_d, s in _errors_cases(rng):
        where = f"hybrid_errors(x={_shown(x)}, x_d={_shown(x_d)}, f={_shown(f)}, f_d={_shown(f_d)}, s={_shown(s)})"
        got = _checks.call(hybrid_errors, x, x_d, f, f_d, s, name="hybrid_errors")
        expected = _recorded.law("hybrid_errors", rng)(x, x_d, f, f_d, s)
        if not _same(got, expected):
            S = np.asarray(s, dtype=float)
            X, XD, FF, FD = (np.asarray(v, dtype=float) for v in (x, x_d, f, f_d))
            diagnoses = [
                (-expected, "the errors have the wrong sign: the lesson writes them measured minus desired, "
                            "f - f_d and x - x_d (the opposite of 02's F_e = F_d - F)."),
                ((1 - S) * (FF - FD) + S * (X - XD), "s is inverted: s_j = 1 selects the force error f_j - f_d,j, "
                                                     "s_j = 0 the position error x_j - x_d,j."),
                (S * (FD - FF) + (1 - S) * (X - XD), "the force errors have the wrong sign: f - f_d, measured minus desired."),
                (S * (FF - FD) + (1 - S) * (XD - X), "the position errors have the wrong sign: x - x_d, measured minus desired."),
                ((FF - FD) + (X - XD), "every axis mixes both errors: multiply the force error by s and the position "
                                       "error by (1 - s), element by element."),
            ]
            for wrong, why in diagnoses:
                if _same(got, wrong):
                    _fail(f"{where} returned {_shown(np.asarray(got, dtype=float))}, expected {_shown(expected)}: {why}")
        _checks.check_array(where, got, expected, hint="s ⊙ (f - f_d) + (1 - s) ⊙ (x - x_d), element by element; "
                                                       "one number per axis.")
    if rng is None:
        print("Self-check passed: the lesson's drawing exercise gives "
              f"{np.round(_recorded.law('hybrid_errors')(*_errors_cases(None)[0]), 4).tolist()} (m, m, N).")


def _shown(value):
    a = np.asarray(value)
    return str(np.round(a.astype(float), 4).tolist()) if a.dtype.kind in "iufb" else repr(value)


# -- exercise 3: the stroke controller -------------------------------------------------------------------
def _law_plan(rng):
    """Two controllers' parameters for the direct calls: (F_d, K_p, K_v, K_f, K_i, dt)."""
    if rng is None:
        return [((0.0, -10.0), 2000.0, 60.0, 0.5, 20.0, 0.002), ((0.0, -6.0), 1500.0, 40.0, 0.8, 30.0, 0.0005)]
    plans = []
    for dt in rng.permutation([0.0005, 0.002, 0.0025])[:2]:
        plans.append(((0.0, -float(rng.uniform(5.0, 15.0))), float(rng.uniform(1000.0, 3000.0)),
                      float(rng.uniform(30.0, 90.0)), float(rng.uniform(0.3, 1.0)), float(rng.uniform(20.0, 60.0)),
                      float(dt)))
    return plans


def _mass_scale(rng):
    if rng is None:
        return MASS_SCALE
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(0.12, 0.25) + 1.0)


def _law_states(rng, count):
    """States of the arm near the table: q near the stroke's poses, small velocities, forces with a
    clear error on both axes, times inside the stroke (so x_d and dx_d are not constant)."""
    plant = table_arm()
    states = []
    for k in range(count):
        if rng is None:
            x_tip, dq, F, t = [0.5 + 0.05 * k, -0.28 - 0.002 * k], [0.1 - 0.05 * k, -0.2], [1.0 - 0.5 * k, -7.0 - k], 0.6 + 0.2 * k
        else:
            x_tip = [float(rng.uniform(0.45, 0.75)), float(rng.uniform(-0.29, -0.27))]
            dq = [float(v) for v in rng.uniform(0.05, 0.4, 2) * rng.choice([-1.0, 1.0], 2)]
            F = [float(rng.uniform(-3.0, 3.0)), float(-rng.uniform(2.0, 20.0))]
            t = float(rng.uniform(HOLD + 0.1, HOLD + STROKE_TIME - 0.1))
        q = plant.inverse_kinematics(x_tip)
        model = plant.true_model
        states.append(SimpleNamespace(t=t, q=np.array(q), dq=np.array(dq, float), x=model.tip_position(q),
                                      dx=model.tip_velocity(q, dq), F=np.array(F, float), in_contact=True))
    return states


def _copy(state):
    return SimpleNamespace(**{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(state).items()})


#: wrong laws of exercise 3 (course_lib.keys.hybrid.STROKE_VARIANTS) -> what the student reads
_STROKE_MISTAKES = {
    "s_inverted": "force control along the stroke and motion control along z: s is inverted. On the table, x is "
                  "free (motion control, s_x = 0) and z is blocked (force control, s_z = 1).",
    "open_loop": "the force loop ignores the measured force: F_command,z = F_d,z alone is open loop; add K_f F_e + "
                 "K_i ∫F_e dt with F_e = F_d - F.",
    "force_sign": "the force error has the wrong sign: F_e = F_d - F (F is the force the tip applies on the table).",
    "motion_sign": "the position error has the wrong sign: the motion loop pulls with K_p (x_d - x).",
    "no_gravity": "gravity compensation is missing: add model.gravity_torques(state.q).",
    "not_transposed": "the force maps to joint torques through the transpose: tau = g + J^T F.",
    "dt_1ms": "the integral used dt = 0.001 s instead of this controller's dt = {dt!r} s (self.dt).",
    "no_damping": "the damping term K_v (dx_d - dx) of the motion loop is missing.",
    "no_feedforward": "the feed-forward F_d of the force loop is missing: F_force = F_d + K_f F_e + K_i ∫F_e dt.",
}
_CALL_ORDER = [(0, False), (1, False), (0, False), (1, False), (0, True), (1, False), (0, False), (1, False)]


def _course_controllers():
    """The course's own hybrid controller and law (course_lib.keys.hybrid, on the grading machine only):
    an answer that is, or uses, one of them is refused."""
    try:
        from .keys import hybrid as _keys
    except ImportError:
        return ()
    return (_keys.HybridController, _keys.hybrid_controller, _keys.stroke_controller, _keys.stroke_torques,
            _keys.reference_torques)


def _law_table(plans, states, mass_scale, rng):
    """{variant: torques at every call of _CALL_ORDER} (course_lib.keys.hybrid.stroke_law_table)."""
    table = _recorded.law("hybrid.stroke_law_table", rng)
    return table(np.array([[*F_d, K_p, K_v, K_f, K_i, dt] for F_d, K_p, K_v, K_f, K_i, dt in plans], dtype=float),
                 np.array([s.t for s in states]), np.array([s.q for s in states]), np.array([s.dq for s in states]),
                 np.array([s.F for s in states]), np.array(_CALL_ORDER, dtype=float), mass_scale)


def _check_law_calls(StrokeController, rng):
    """Call two of the student's controllers directly, interleaved, with a reset() of one in between,
    with an internal model heavier or lighter than the plant; compare every torque with the law
    (course_lib.keys.hybrid's table of it), the integral updated before or after its use."""
    plant = table_arm()
    plans = _law_plan(rng)
    mass_scale = _mass_scale(rng)
    model = plant.internal_model(mass_scale=mass_scale)   # stroke_law_table builds the same from mass_scale
    states = _law_states(rng, len(_CALL_ORDER))
    controllers, names = [], []
    for F_d, K_p, K_v, K_f, K_i, dt in plans:
        name = (f"StrokeController(stroke_reference, F_d={list(F_d)!r}, K_p={K_p!r}, K_v={K_v!r}, K_f={K_f!r}, "
                f"K_i={K_i!r}, dt={dt!r})")
        controller = _checks.call(StrokeController, stroke_reference, np.array(F_d), K_p, K_v, K_f, K_i, dt,
                                  name="StrokeController")
        if _reaches(controller, _course_controllers()):
            _fail("StrokeController uses the course's own hybrid controller, not yours: write the hybrid law "
                  "yourself.")
        if not callable(controller):
            _fail(f"{name} should make a controller you can call as controller(state, model), got a "
                  f"{type(controller).__name__}.")
        if callable(getattr(controller, "reset", None)):
            _checks.call(controller.reset, name=f"{name}.reset")
        controllers.append(controller)
        names.append(name)
    table = _law_table(plans, states, mass_scale, rng)
    for k, ((which, reset_first), state) in enumerate(zip(_CALL_ORDER, states)):
        controller, name, dt = controllers[which], names[which], plans[which][-1]
        if reset_first and callable(getattr(controller, "reset", None)):
            _checks.call(controller.reset, name=f"{name}.reset")
        got = _checks.call(controller, _copy(state), model, name=f"{name}(state, model)")
        # the integral updated before its use (as 02's PI step) or after: both are the law
        if _same(got, table["right"][k]) or _same(got, table["later"][k]):
            continue
        where = (f"{name}: call {k + 1} (t = {state.t:.3f} s, q = {np.round(state.q, 4).tolist()} rad, "
                 f"dq = {np.round(state.dq, 4).tolist()} rad/s, F = {np.round(state.F, 3).tolist()} N, an "
                 f"internal model with link masses {model.params.m1:.3f} kg)")
        why = next((text.format(dt=dt) for variant, text in _STROKE_MISTAKES.items()
                    if not (variant == "dt_1ms" and dt == 0.001) and _same(got, table[variant][k])),
                   "tau = g~ + J~^T ((1 - s) F_motion + s F_force) with s = [0, 1], F_motion = K_p (x_d - x) + "
                   "K_v (dx_d - dx), F_force = F_d + K_f F_e + K_i ∫F_e dt, F_e = F_d - F, g~ and J~ from model.")
        shown = np.round(np.asarray(got, dtype=float), 4).tolist() if _is_numbers(got) else repr(got)
        _fail(f"{where} returned {shown} N·m, expected {np.round(table['right'][k], 4).tolist()} N·m. {why}")


def _is_numbers(value):
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _simulation_cases(rng):
    """(F_d, tilt, mass_scale, gains (K_p, K_v, K_f, K_i), dt) of the runs in simulation."""
    if rng is None:
        return [((0.0, -F_PRESS), 0.0, MASS_SCALE, (K_P, K_V, K_F, K_I), 0.001),
                ((0.0, -F_PRESS), DEMO_TILT, MASS_SCALE, (K_P, K_V, K_F, K_I), 0.002)]
    cases = []
    for tilt, dt in ((0.0, 0.001), (float(rng.choice([-1.0, 1.0]) * rng.uniform(0.02, MAX_TILT)), 0.002)):
        cases.append(((0.0, -float(rng.uniform(6.0, 14.0))), tilt, _mass_scale(rng),
                      (float(rng.uniform(1500.0, 3000.0)), float(rng.uniform(40.0, 80.0)),
                       float(rng.uniform(0.3, 0.8)), float(rng.uniform(15.0, 30.0))), dt))
    return cases


def check_stroke_controller(StrokeController, rng=None):
    """Exercise 3: `StrokeController(reference, F_d, K_p, K_v, K_f, K_i, dt)`, motion along x and force
    along z.

    First its law, called directly (two controllers interleaved, a reset() in between, an internal
    model with wrong masses, dt never 1 ms), against the law (course_lib.keys.hybrid; the self-check
    reads its torques at the fixed states from course_lib.recorded_values). Then two
    table strokes in simulation, one on a flat table and one tilted by a small angle the controller
    is not told about (random under `rng`: F_d, tilt, model error, gains; 1 kHz and 500 Hz): over
    the stroke x must track with an RMS error below 3 mm, and F_z stay within 5 % of F_d,z on
    average and 25 % at every instant."""
    _checks._finish()
    if _reaches(StrokeController, _course_controllers()):
        _fail("StrokeController is (or uses) the course's own hybrid controller, not yours: write the hybrid "
              "law yourself.")
    _check_law_calls(StrokeController, rng)
    for k, (F_d, tilt, mass_scale, (K_p, K_v, K_f, K_i), dt) in enumerate(_simulation_cases(rng)):
        label = (f"run {k + 1} of 2 (F_d = {list(F_d)!r} N, table tilt {tilt:+.4f} rad, internal model masses "
                 f"x {mass_scale:.3f}, K_p = {K_p!r}, K_v = {K_v!r}, K_f = {K_f!r}, K_i = {K_i!r}, dt = {dt} s)")
        controller = _checks.call(StrokeController, stroke_reference, np.array(F_d), K_p, K_v, K_f, K_i, dt,
                                  name="StrokeController")
        try:
            traj = run_stroke(controller, tilt=tilt, mass_scale=mass_scale, control_rate=1.0 / dt)
        except SimulationError as error:
            _checks._finish()
            if isinstance(error.__cause__, NotImplementedError):
                _fail(f"{label}: your controller still raises NotImplementedError. Hint: replace "
                      "`raise NotImplementedError()` with your code.")
            _fail(f"{label}: the simulation stopped. {error}")
        _checks._finish()
        m = stroke_metrics(traj, F_d)
        f = abs(F_d[1])
        problems = []
        if not m["x_rms"] <= X_RMS_BOUND:
            problems.append(f"x tracked the stroke with an RMS error of {1000 * m['x_rms']:.2f} mm (at most "
                            f"{1000 * X_RMS_BOUND:g} mm)")
        if not m["force_mean_error"] <= FORCE_MEAN_BOUND * f:
            problems.append(f"F_z was {m['force_mean_error']:.2f} N from F_d,z on average (at most "
                            f"{FORCE_MEAN_BOUND * f:.2f} N, 5 %)")
        if not m["force_peak_error"] <= FORCE_PEAK_BOUND * f:
            problems.append(f"F_z was up to {m['force_peak_error']:.2f} N from F_d,z (at most "
                            f"{FORCE_PEAK_BOUND * f:.2f} N, 25 %)")
        if problems:
            _fail(f"{label}: over the stroke " + "; ".join(problems) + ". Hint: motion control along x "
                  "(s_x = 0), force control along z (s_z = 1) with the measured force fed back.")
    if rng is None:
        print("Self-check passed: your law matches the course's on fixed states, and the stroke on a flat and a "
              "tilted table stays within the bounds.")


# -- exercise 4: the lesson's closing table -------------------------------------------------------------
SCHEMES = ("position", "force", "impedance", "hybrid")
COLUMNS = {
    "work space": ("task space", "joint space", "position subspace, force subspace"),
    "measured variables": ("position", "contact force", "position, contact force"),
    "applied situations": ("free motion", "constrained motion", "all kinds of motion"),
    "control objectives": ("desired position", "desired contact force", "impedance",
                           "desired position, desired contact force"),
}


def _canonical(label):
    """A label with its comma-separated parts in a fixed order ("contact force, position" is
    "position, contact force")."""
    if not isinstance(label, str):
        return label
    parts = sorted(_checks.normalize(p) for p in label.split(",") if p.strip())
    return ", ".join(parts)


def check_summary_table(summary_table, rng=None):
    """Exercise 4: without `rng` the format (16 cells, each from its column's options); with `rng`
    the score, 2 points shared among the 16 cells, returned as a float. Parts of a two-part label
    may come in either order."""
    flat = _nested_labels(summary_table, SCHEMES, COLUMNS, "summary_table", "scheme")
    items = [f"{scheme}: {column}" for scheme in SCHEMES for column in COLUMNS]
    if rng is None:
        if flat is None:
            return None
        problems = []
        for scheme in SCHEMES:
            for column, options in COLUMNS.items():
                item = f"{scheme}: {column}"
                if item not in flat:
                    problems.append(f"no label for {item!r}")
                elif _canonical(flat[item]) not in {_canonical(o) for o in options}:
                    problems.append(f"{item!r} -> {flat[item]!r} is not one of {list(options)}")
        extra = sorted(set(flat) - set(items))
        if extra:
            problems.append(f"not a cell of the table (a typo?): {extra}")
        if problems:
            _complain("Your table does not have the expected format:\n  - " + "\n  - ".join(problems)
                      + "\nHint: copy the template from the docstring; each cell takes one of its column's options.")
            return None
        print(f"Format OK: all {len(items)} cells carry one of their column's options. " + _GRADED_LATER.format(what="cell"))
        return None
    from .keys import hybrid as _keys
    key = {f"{scheme}: {column}": _canonical(label) for scheme, row in _keys.SUMMARY_KEY.items()
           for column, label in row.items()}
    answers = {item: _canonical(label) for item, label in (flat or {}).items()}
    vocabulary = sorted({_canonical(o) for options in COLUMNS.values() for o in options})
    _checks._finish()
    return _checks.check_labels(answers, key, vocabulary, points=POINTS["summary_table"], what="cell")
