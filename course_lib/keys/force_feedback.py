"""Reference answers of assignment 02 (the PI force controller), for the checks of
`course_lib.force_feedback` only. The student release of the course leaves this package out.

    PIController(F_d, K_p, K_i, dt)          the lesson's PI force controller (exercise 3 (b))
    reference_torques(states, model, ...)    its law over a recorded sequence of states, and the typical
                                             wrong laws (switches), from a zero integral
    shared_torques(states_a, states_b, ...)  what controller A returns when A and B share one integral
    pi_law_table(...)                        the self-check's and hidden tests' expected torques of part (b)
    pi_reset_table(...)                      the same for part (c)

The two tables take plain numbers and arrays only (joint angles, measured forces, gains, model
errors), so `python -m course_lib.keys.record` can record them at the self-checks' inputs
(`course_lib.recorded`): the visible self-checks read them from there, never from here.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..force_feedback import wall_plant
from ..laws import force_error, gain
from .laws import jacobian_transpose_torques, pi_force_step

#: the typical wrong laws of part (b), as switches of `reference_torques` (and which model gives J and g~);
#: force_feedback.py names them to the student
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
#: the forms part (c) accepts: the law in either order, J or J^T, either sign of F_e (mistakes that
#: Exercise 2 and parts (a) and (b) grade cost nothing there); the first is the law itself
RESET_FORMS = [dict(before=b, transpose=t, sign=sign) for b in (False, True) for t in (True, False)
               for sign in (1.0, -1.0)]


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


def shared_torques(states_a, states_b, model, F_d_a, F_d_b, K_p, K_i, dt, before=False, transpose=True, sign=1.0):
    """What controller A returns when A and B, called in turn, add to ONE integral."""
    integral, out = np.zeros(2), []
    for state_a, state_b in zip(states_a, states_b):
        F_e = sign * force_error(F_d_a, state_a.F)
        used = integral if before else integral + F_e * dt
        integral = integral + F_e * dt
        command = F_d_a + gain(K_p, 2) @ F_e + gain(K_i, 2) @ used
        J = model.jacobian(state_a.q)
        out.append((J if transpose else J.T).T @ command + model.gravity_torques(state_a.q))
        integral = integral + sign * force_error(F_d_b, state_b.F) * dt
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
    """Part (c): two controllers A and B called in turn at the joint angles `q`, fed the measured forces
    `F_a` and `F_b`: {"A", "B": the torques of each alone, "shared": A's with one integral for both},
    each an array (len(RESET_FORMS), len(F_a), 2), one row per form of RESET_FORMS."""
    model = _model(mass_scale)
    states_a, states_b = _states([q] * len(F_a), F_a), _states([q] * len(F_b), F_b)
    F_d_a, F_d_b = np.asarray(F_d_a, dtype=float), np.asarray(F_d_b, dtype=float)
    return {
        "A": np.array([reference_torques(states_a, model, F_d_a, K_p, K_i, dt, **form) for form in RESET_FORMS]),
        "B": np.array([reference_torques(states_b, model, F_d_b, K_p, K_i, dt, **form) for form in RESET_FORMS]),
        "shared": np.array([shared_torques(states_a, states_b, model, F_d_a, F_d_b, K_p, K_i, dt, **form)
                            for form in RESET_FORMS]),
    }
