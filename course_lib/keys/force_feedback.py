"""Reference answers of assignment 02 (the PI force controller), for the checks of
`course_lib.force_feedback` only. The student release of the course leaves this package out.

    PIController(F_d, K_p, K_i, dt)          the lesson's PI force controller (exercise 3 (b))
    reference_torques(states, model, ...)    its law over a recorded sequence of states, and the typical
                                             wrong laws (switches), from a zero integral
    pi_law_table(...)                        the self-check's and hidden tests' expected torques of part (b)
    pi_reset_table(...)                      part (c)'s law over the calls of its two controllers (its messages)

The two tables take plain numbers and arrays only (joint angles, measured forces, gains, model
errors), so `python -m course_lib.keys.record` can record them at the self-checks' inputs
(`course_lib.recorded`): the visible self-checks read them from there, never from here.

The hidden tests (what the notebook's hidden regions call, `hidden.check_<exercise>(answer)`):
the judges of `course_lib.force_feedback` with random inputs (`exercise.hidden_rng`), the laws
themselves, and `refused` = the public course code plus these keys' own objects.

    check_tip_jacobian(tip_jacobian, rng=None, trials=5)
    check_joint_torques(joint_torques, rng=None)
    check_pi_step(pi_force_step, rng=None)               gain_matrix(rng, n, size): its random gain matrices
    check_pi_law(PIForceController, rng=None)            part (b) called directly, on direct_case(rng)
    check_pi_controller(PIForceController, rng=None, cases=2, duration=1.5)
    check_pi_reset(PIForceController, rng=None)
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .. import exercise
from .. import force_feedback as ff
from ..force_feedback import wall_plant
from ..laws import force_error, gain
from . import laws
from .laws import jacobian_transpose_torques, pi_force_step

#: the typical wrong laws of part (b), as switches of `reference_torques` (and which model gives J and g~);
#: course_lib.force_feedback.LAW_MISTAKES names them to the student
LAW_VARIANTS = {
    "right": {},
    "no_gravity": dict(gravity=False),
    "true_model": dict(J_of="true", g_of="true"),
    "true_J": dict(J_of="true"),
    "true_g": dict(g_of="true"),
    "dt_1ms": dict(dt=0.001),
    "default_gains": dict(K_p=0.5, K_i=20.0),
    "not_transposed": dict(transpose=False),
    "sign": dict(sign=-1.0),
    "no_feedforward": dict(feedforward=False),
}
class PIController:
    """tau = g~(q) + J(q)^T (F_d + K_p F_e + K_i * integral), F_e = F_d - state.F, J and g~ from `model`."""

    def __init__(self, F_d, K_p=0.5, K_i=20.0, dt=0.001):
        self.F_d, self.K_p, self.K_i, self.dt = np.asarray(F_d, dtype=float), K_p, K_i, dt
        self.reset()

    def reset(self):
        self.integral = np.zeros(len(self.F_d))

    def __call__(self, state, model):
        command, self.integral = pi_force_step(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)
        return jacobian_transpose_torques(model.jacobian(state.q), command, model.gravity_torques(state.q))


def reference_torques(states, model, F_d, K_p, K_i, dt, before=False, sign=1.0, gravity=True, feedforward=True,
                      transpose=True, J_model=None, g_model=None):
    """The lesson's law over a recorded sequence of states, from a zero integral, with J and g~ of
    `model` (or of `J_model`, `g_model`). `before`: the integral used before this step's update; the
    other switches make the typical wrong laws, to name them."""
    J_model, g_model = J_model or model, g_model or model
    integral, out = np.zeros(len(F_d)), []
    for state in states:
        F_e = sign * force_error(F_d, state.F)
        updated = integral + F_e * dt
        command = ((F_d if feedforward else 0.0) + gain(K_p, len(F_d)) @ F_e
                   + gain(K_i, len(F_d)) @ (integral if before else updated))
        integral = updated
        J = J_model.jacobian(state.q)
        out.append((J if transpose else J.T).T @ command + (g_model.gravity_torques(state.q) if gravity else 0.0))
    return np.array(out)


def _states(qs, Fs):
    """The states the laws read (q and the measured F) of a recorded sequence."""
    return [SimpleNamespace(q=np.asarray(q, dtype=float), F=np.asarray(F, dtype=float)) for q, F in zip(qs, Fs)]


_models = {}


def _model(mass_scale, lengths=None):
    """The wall arm's internal model with these mass scales (and link lengths), built once."""
    key = (tuple(np.atleast_1d(np.asarray(mass_scale, dtype=float)).tolist()),
           None if lengths is None else tuple(np.asarray(lengths, dtype=float).tolist()))
    if key not in _models:
        extra = {} if lengths is None else dict(l1=float(lengths[0]), l2=float(lengths[1]))
        scale = float(mass_scale) if np.ndim(mass_scale) == 0 else np.asarray(mass_scale, dtype=float)
        _models[key] = wall_plant().internal_model(mass_scale=scale, **extra)
    return _models[key]


def pi_law_table(qs, Fs, F_d, K_p, K_i, dt, mass_scale, lengths):
    """Part (b) called directly: {variant: torques}, for every entry of LAW_VARIANTS an array of shape
    (2, len(qs), 2): the torques of that law over the sequence (joint angles `qs`, measured forces `Fs`),
    integral updated before its use [0] and after [1], with the wall arm's internal model of these mass
    scales and link lengths (the real arm's for the variants that use it)."""
    states, model, true = _states(qs, Fs), _model(mass_scale, lengths), wall_plant().true_model
    models = {None: model, "true": true}
    table = {}
    for name, change in LAW_VARIANTS.items():
        change = dict(change)
        J_model, g_model = models[change.pop("J_of", None)], models[change.pop("g_of", None)]
        given = {**dict(F_d=np.asarray(F_d, dtype=float), K_p=K_p, K_i=K_i, dt=dt), **change}
        table[name] = np.array([reference_torques(states, model, **given, before=before, J_model=J_model,
                                                  g_model=g_model) for before in (False, True)])
    return table


def pi_reset_table(q, F_a, F_b, F_d_a, F_d_b, K_p, K_i, dt, mass_scale):
    """Part (c): two controllers A and B at the joint angles `q`, fed the measured forces `F_a` and `F_b`
    from a zero integral: {"A", "B": the PI law's torques of each, an array (len(F_a), 2)}. Part (c)'s
    judge grades the controller's state against its own calls and shows these in its messages only."""
    model = _model(mass_scale)
    states_a, states_b = _states([q] * len(F_a), F_a), _states([q] * len(F_b), F_b)
    return {"A": reference_torques(states_a, model, np.asarray(F_d_a, dtype=float), K_p, K_i, dt),
            "B": reference_torques(states_b, model, np.asarray(F_d_b, dtype=float), K_p, K_i, dt)}


# -- the hidden tests -------------------------------------------------------------------------------
def refused(*names):
    """{label: object} of these keys' own code an answer must not be or run: the laws `names` of
    course_lib.keys.laws, and the reference controller and laws above."""
    found = {"course_lib's reference PI controller": PIController,     # first: what a borrowed controller is
             "course_lib's reference law": reference_torques}
    found.update({f"course_lib.keys.laws.{name}": getattr(laws, name) for name in names})
    return found


@exercise.check
def check_tip_jacobian(tip_jacobian, rng=None, trials=5):
    """`tip_jacobian(q, l1, l2)` equals MuJoCo's Jacobian of the tip [x, z] at `trials` random q and link
    lengths. Refused if it is or runs a Jacobian of course_lib (the analytic one here too) or MuJoCo."""
    rng = exercise.hidden_rng(rng)
    cases = []
    for _ in range(trials):
        q, (l1, l2) = rng.uniform(-math.pi, math.pi, 2), (float(v) for v in rng.uniform(0.2, 1.0, 2))
        cases.append((q, l1, l2))
    jacobians = {"course_lib.planar_jacobian": laws.planar_jacobian, **ff.course_jacobians()}
    ff.judge_tip_jacobian(tip_jacobian, cases, ff.mujoco_tip_jacobian, jacobians)


@exercise.check
def check_joint_torques(joint_torques, rng=None):
    """`joint_torques(J, F, g=None)` is `g + J^T F` (laws.jacobian_transpose_torques) at random n x m
    cases, with and without g."""
    rng = exercise.hidden_rng(rng)
    cases = []
    for n, m, with_g in ((2, 2, False), (3, 2, True), (2, 4, False), (6, 3, True)):
        cases.append((rng.normal(size=(n, m)), rng.normal(size=n) * 10, rng.normal(size=m) if with_g else None))
    ff.judge_joint_torques(joint_torques, cases, jacobian_transpose_torques, refused("jacobian_transpose_torques"))


def gain_matrix(rng, n, size):
    """A gain matrix that is clearly not diagonal: |off-diagonal| >= 0.2 x the diagonal's scale."""
    off = rng.choice([-1.0, 1.0], (n, n)) * rng.uniform(0.2, 0.4, (n, n)) * (1.0 - np.eye(n))
    return size * (np.diag(rng.uniform(0.6, 1.4, n)) + off)


@exercise.check
def check_pi_step(pi_force_step, rng=None):
    """`pi_force_step(F_d, F_tip, integral, dt, K_p, K_i)` as laws.pi_force_step, at random forces and
    time steps, the gains as plain floats (n = 2, 3) and as matrices that are not diagonal."""
    rng = exercise.hidden_rng(rng)
    cases = []
    for n, matrix in ((2, False), (3, False), (2, True), (3, True)):
        if matrix:
            gains = (gain_matrix(rng, n, rng.uniform(0.3, 2.0)), gain_matrix(rng, n, rng.uniform(5.0, 50.0)))
        else:
            gains = (float(rng.uniform(0.1, 2.0)), float(rng.uniform(5.0, 50.0)))
        cases.append((rng.normal(size=n) * 10, rng.normal(size=n) * 10, rng.normal(size=n),
                      float(rng.uniform(1e-4, 1e-2)), *gains))
    ff.judge_pi_step(pi_force_step, cases, laws.pi_force_step, refused("pi_force_step"))


def direct_case(rng):
    """A random case of part (b) called directly: gains and a control period other than the
    notebook's, a model whose masses and link lengths are off by 3-35 %, six states near the start."""
    q0 = wall_plant().inverse_kinematics(ff.START)
    F_x = rng.uniform(5.0, 20.0)
    F_d = np.array([F_x, rng.uniform(-0.1, 0.1) * F_x])
    K_p, K_i = float(rng.uniform(0.7, 1.5)), float(rng.uniform(30.0, 80.0))   # clearly not 0.5 and 20
    dt = float(rng.choice([0.0005, 0.002, 0.004]))                           # clearly not 1 ms
    mass_scale = rng.choice([-1.0, 1.0], 2) * rng.uniform(0.15, 0.35, 2) + 1.0
    lengths = tuple(float(v) for v in 0.5 + rng.choice([-1.0, 1.0], 2) * rng.uniform(0.03, 0.07, 2))
    qs = [q0 + rng.normal(scale=0.05, size=2) for _ in range(6)]
    Fs = [F_d * rng.uniform(0.0, 1.3) + rng.normal(scale=0.5, size=2) for _ in range(6)]
    return ff.direct_case(F_d, K_p, K_i, dt, mass_scale, lengths, qs, Fs)


CONTROLLER_REFUSED = ("pi_force_step", "jacobian_transpose_torques")


@exercise.check
def check_pi_law(PIForceController, rng=None):
    """Part (b) called directly on a random `direct_case`: the torques of the law (`pi_law_table`)."""
    ff.judge_pi_law(PIForceController, direct_case(exercise.hidden_rng(rng)), pi_law_table,
                    refused(*CONTROLLER_REFUSED))


@exercise.check
def check_pi_controller(PIForceController, rng=None, cases=2, duration=1.5):
    """The controller's law called directly on a random `direct_case` (which tells a wrong law), then
    `cases` random runs (F_d inside the wall's friction cone, model masses x 0.8-1.25, K_p 0.3-1,
    K_i 10-40): the steady force within 2 % of F_d, without oscillating."""
    rng = exercise.hidden_rng(rng)
    case = direct_case(rng)
    runs = []
    for _ in range(cases):
        F_x = rng.uniform(5.0, 20.0)
        F_d = np.array([F_x, rng.uniform(-0.08, 0.08) * F_x])  # inside the wall's friction cone
        mass_scale, K_p, K_i = rng.uniform(0.8, 1.25, 2), float(rng.uniform(0.3, 1.0)), float(rng.uniform(10.0, 40.0))
        runs.append((F_d, mass_scale, K_p, K_i))
    ff.judge_pi_controller(PIForceController, case, runs, pi_law_table, refused(*CONTROLLER_REFUSED), duration)


@exercise.check
def check_pi_reset(PIForceController, rng=None):
    """Part (c) with random desired forces and measurements of the two controllers A and B."""
    rng = exercise.hidden_rng(rng)
    F_d_a, F_d_b = (np.array([rng.uniform(5.0, 20.0), rng.uniform(-1.0, 1.0)]) for _ in range(2))
    measured_a, measured_b = (list(F_d * rng.uniform(0.0, 1.2, (8, 1)) + rng.normal(scale=0.5, size=(8, 2)))
                              for F_d in (F_d_a, F_d_b))
    ff.judge_pi_reset(PIForceController, ff.reset_case(F_d_a, F_d_b, measured_a, measured_b), pi_reset_table)
