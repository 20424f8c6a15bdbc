"""Answer keys and the course's own hybrid controller of assignment 06 (hybrid force/motion control),
read only by the hidden tests (`course_lib.keys.hybrid.hidden`); the self-checks never need them.

    CONSTRAINT_KEY   exercise 1: "natural" or "artificial" for the 12 components of each task's
                     contact frame (COURSE.md section 06, the lesson's frames)
    SUMMARY_KEY      exercise 4: the closing table, the right label(s) per scheme and column

    HybridController   exercise 3: the course's hybrid force/motion controller (any s; fast MuJoCo calls)
    hybrid_controller  it with the worked example's parameters on the table stroke
    stroke_controller  it with exercise 3's signature, StrokeController(reference, F_d, K_p, K_v, K_f, K_i, dt)
    stroke_torques     one control period of the law, and by its switches of the typical wrong laws
    reference_torques  the law itself, one control period: (tau, new integral)
    stroke_law_table   exercise 3's direct calls: the torques of the law and of each wrong law, call by call

    contact_errors     exercise 2: the per-axis errors in the contact frame

The per-axis errors are compared with `contact_errors`. The stroke law table
takes plain numbers and arrays only, so `python -m course_lib.keys.record` records it at the
self-check's fixed states: the visible self-check reads it from `course_lib.recorded_values`.
"""

from types import SimpleNamespace

import numpy as np

from ...hybrid import DT, F_D, K_F, K_I, K_P, K_V, S_TABLE, Dynamics, internal_model, stroke_reference, table_arm
from ...laws import force_error, gain, position_loop_force
from ...robot import ParameterError, as_number, as_vector

_SPLIT = {  # task -> (natural, artificial), as in COURSE.md
    "sliding on a flat surface": ("vz wx wy fx fy mz", "vx vy wz fz mx my"),
    "peg in a hole": ("vx vy wx wy fz mz", "vz wz fx fy mx my"),
    "crank rotation": ("vx vz wx wy fy mz", "vy wz fx fz mx my"),
}

CONSTRAINT_KEY = {
    task: {**{c: "natural" for c in natural.split()}, **{c: "artificial" for c in artificial.split()}}
    for task, (natural, artificial) in _SPLIT.items()
}

SUMMARY_KEY = {   # a tuple: every label in it is right (the first is the instructor's answer); see the notebook's exercise 4
    "position": {"work space": ("task space", "joint space"), "measured variables": "position",
                 "applied situations": "free motion", "control objectives": "desired position"},
    "force": {"work space": "task space", "measured variables": "contact force",
              "applied situations": "constrained motion", "control objectives": "desired contact force"},
    "impedance": {"work space": "task space", "measured variables": ("position, contact force", "position"),
                  "applied situations": "all kinds of motion", "control objectives": "impedance"},
    "hybrid": {"work space": "position subspace, force subspace", "measured variables": "position, contact force",
               "applied situations": "all kinds of motion",
               "control objectives": "desired position, desired contact force"},
}
#: why a cell accepts two labels (issue 26.7): position control runs in task space (04/05's inner loop) or in
#: joint space (01's joint PD); impedance in 03's first form, tau = g + J^T (K (x_d - x) + D (dx_d - dx)), reads
#: no force sensor (the arm keeps its own inertia), while an impedance that also shapes the inertia (04's
#: admittance, a target mass M_d) needs the contact force


# -- exercise 2: the per-axis errors in the contact frame ----------------------------------------------------
def contact_errors(x, x_d, F, F_d, s, R_c):
    """s ⊙ R_c^T (F - F_d) + (1 - s) ⊙ R_c^T (x - x_d): x, x_d, F, F_d in world coordinates, R_c's columns
    the contact frame's axes in world coordinates, s over the contact axes (1 = force control)."""
    R = np.asarray(R_c, dtype=float)
    s = np.asarray(s, dtype=float)
    x, x_d, F, F_d = (np.asarray(v, dtype=float) for v in (x, x_d, F, F_d))
    return s * (R.T @ (F - F_d)) + (1 - s) * (R.T @ (x - x_d))


# -- exercise 3: the course's hybrid controller ------------------------------------------------------------
class HybridController:
    """The course's hybrid force/motion controller, for any selection vector s over [x, z]:

        F_motion = K_p (x_d - x) + K_v (dx_d - dx),  F_force = F_d + K_f F_e + K_i integral,  F_e = F_d - F
        tau = g~(q) + J~(q)^T ((1 - s) F_motion + s F_force),  the integral of s F_e dt

    `reference(t) -> (x_d, dx_d)`; `dt` the control period (s). g~ and J~ come from plain MuJoCo calls
    on a private MjData (course_lib.hybrid.Dynamics; the same numbers as RobotModel's).
    """

    def __init__(self, reference, F_d=F_D, s=S_TABLE, K_p=K_P, K_v=K_V, K_f=K_F, K_i=K_I, dt=DT):
        if not callable(reference):
            raise ParameterError(f"reference must be a function reference(t) -> (x_d, dx_d), e.g. "
                                 f"hyb.stroke_reference, got {reference!r}")
        self.reference = reference
        self.F_d = as_vector("F_d", F_d, 2)
        self.s = as_vector("s", s, 2)
        if not np.all((self.s == 0) | (self.s == 1)):
            raise ParameterError(f"s must hold 0 (motion control) or 1 (force control) per axis [x, z], got {s!r}")
        self.K_p, self.K_v = as_number("K_p", K_p, "a gain in N/m", minimum=0), as_number("K_v", K_v, "a gain in N·s/m", minimum=0)
        self.K_f, self.K_i = as_number("K_f", K_f, "a gain (1)", minimum=0), as_number("K_i", K_i, "a gain in 1/s", minimum=0)
        self.dt = as_number("dt", dt, "a control period in s (e.g. 0.001)", positive=True)
        self._dynamics = {}
        self.reset()

    def reset(self):
        """Clear the integral of the force error."""
        self.integral = np.zeros(2)

    def __call__(self, state, model):
        dynamics = self._dynamics.get(id(model))
        if dynamics is None:
            dynamics = self._dynamics[id(model)] = Dynamics(model)
        g, J = dynamics(state.q)
        x_d, dx_d = self.reference(float(state.t))
        error = force_error(self.F_d, state.F)
        self.integral = self.integral + self.s * error * self.dt
        along_motion = position_loop_force(x_d, state.x, state.dx, self.K_p, self.K_v, dx_d)
        along_force = self.F_d + self.K_f * error + self.K_i * self.integral
        return g + J.T @ (self.s * along_force + (1.0 - self.s) * along_motion)


def hybrid_controller(F_press=-F_D[1], K_p=K_P, K_v=K_V, K_f=K_F, K_i=K_I, dt=DT):
    """The course's hybrid controller of the table stroke: motion along x, force along z."""
    return HybridController(stroke_reference, (0.0, -F_press), S_TABLE, K_p, K_v, K_f, K_i, dt)


def stroke_controller(reference, F_d, K_p, K_v, K_f, K_i, dt):
    """The course's controller with exercise 3's signature (StrokeController's)."""
    return HybridController(reference, F_d, S_TABLE, K_p, K_v, K_f, K_i, dt)


def stroke_torques(state, model, reference, F_d, s, K_p, K_v, K_f, K_i, dt, integral, motion_sign=1.0,
                   force_sign=1.0, feedforward=1.0, gravity=True, transpose=True, use_before=False):
    """One control period of the hybrid law, with g~ and J~ of `model`: (tau, new integral of s F_e dt).
    The switches make the typical wrong laws (`use_before`: the integral used before this period's
    update, which is the law too, one period later)."""
    s = np.asarray(s, dtype=float)
    x_d, dx_d = reference(state.t)
    F_motion = motion_sign * gain(K_p, 2) @ (x_d - state.x) + gain(K_v, 2) @ (dx_d - state.dx)
    F_e = force_sign * force_error(F_d, state.F)
    new = s * (np.asarray(integral, dtype=float) + F_e * dt)          # the force-controlled axes only
    F_force = feedforward * np.asarray(F_d, dtype=float) + gain(K_f, 2) @ F_e + gain(K_i, 2) @ (
        s * np.asarray(integral, dtype=float) if use_before else new)
    J = model.jacobian(state.q)
    tau = (J.T if transpose else J) @ ((1.0 - s) * F_motion + s * F_force)
    return tau + (model.gravity_torques(state.q) if gravity else 0.0), new


def reference_torques(state, model, reference, F_d, s, K_p, K_v, K_f, K_i, dt, integral):
    """The hybrid law, one control period: (tau, new integral)."""
    return stroke_torques(state, model, reference, F_d, s, K_p, K_v, K_f, K_i, dt, integral)


#: exercise 3's law and its typical wrong forms, as switches of `stroke_torques` (course_lib.hybrid's
#: STROKE_MISTAKES names them)
STROKE_VARIANTS = {
    "right": {},
    "later": dict(use_before=True),
    "s_inverted": dict(s=(1.0, 0.0)),
    "open_loop": dict(K_f=0.0, K_i=0.0),
    "force_sign": dict(force_sign=-1.0),
    "motion_sign": dict(motion_sign=-1.0),
    "no_gravity": dict(gravity=False),
    "not_transposed": dict(transpose=False),
    "dt_1ms": dict(dt=0.001),
    "no_damping": dict(K_v=0.0),
    "no_feedforward": dict(feedforward=0.0),
}


def stroke_law_table(plans, t, q, dq, F, order, mass_scale):
    """Exercise 3's direct calls: {variant of STROKE_VARIANTS: torques, an array (len(order), 2)}.

    `plans`: one row (F_d,x, F_d,z, K_p, K_v, K_f, K_i, dt) per controller; the states of the calls
    (time t, joint angles q and velocities dq of the arm over the table, measured forces F), one per
    row of `order` = (which controller, reset() before this call). Each variant keeps its own
    integral per controller, from zero at the start and at every reset, with the table arm's internal
    model of these mass scales."""
    plant = table_arm()
    model, true = internal_model(plant, float(mass_scale)), plant.true_model
    states = [SimpleNamespace(t=float(t_k), q=np.asarray(q_k, dtype=float), dq=np.asarray(dq_k, dtype=float),
                              x=true.tip_position(q_k), dx=true.tip_velocity(q_k, dq_k), F=np.asarray(F_k, dtype=float))
              for t_k, q_k, dq_k, F_k in zip(t, q, dq, F)]
    table = {}
    for name, change in STROKE_VARIANTS.items():
        integrals, out = [np.zeros(2) for _ in plans], []
        for (which, reset_first), state in zip(np.asarray(order, dtype=int), states):
            if reset_first:
                integrals[which] = np.zeros(2)
            F_d_x, F_d_z, K_p, K_v, K_f, K_i, dt = (float(v) for v in plans[which])
            given = dict(F_d=np.array([F_d_x, F_d_z]), s=(0.0, 1.0), K_p=K_p, K_v=K_v, K_f=K_f, K_i=K_i, dt=dt)
            given.update(change)
            tau, integrals[which] = stroke_torques(state, model, stroke_reference, integral=integrals[which], **given)
            out.append(tau)
        table[name] = np.array(out)
    return table
