"""The reference controller of assignment 04's Exercise 4 and the table of its typical wrong variants.

    Reference(x_r, M_d, B_d, K_d, K_p, K_v, dt, step=None, order="new", variant=None)
    controller_law_table(qs, dqs, Fs, x_r, M_d, B_d, K_d, K_p, K_v, dt, mass_scale)

The table takes plain numbers and arrays only, so `python -m course_lib.keys.record` records it at
the self-check's inputs (`course_lib.recorded`): the visible self-check reads it from there, the
hidden test calls it; `adm.VARIANT_MESSAGES` names each variant to the student.
"""

from __future__ import annotations

import numpy as np

from ... import admittance as adm
from ... import laws
from ..laws import admittance_step

#: the typical wrong controllers, as switches of `Reference` (in the order the check names them)
VARIANTS = ("force_sign", "inner_gain", "fixed_dt", "frozen", "no_feed_forward", "no_gravity")


class Reference:
    """The promised controller, or one of its typical variants, stepping its own x_c: f_e = -state.F,
    (x_c, ẋ_c) = step(...) with the target's K_d and the controller's dt, then
    τ = g̃(q) + J̃ᵀ (K_p (x_c − x) + K_v (ẋ_c − ẋ)) from the controller's model. `order="old"`: the inner
    loop tracks the reference of the last period, then steps (right too)."""

    def __init__(self, x_r, M_d, B_d, K_d, K_p, K_v, dt, step=None, order="new", variant=None):
        self.x_r, self.M_d, self.B_d, self.K_d = x_r, M_d, B_d, K_d
        self.K_p, self.K_v, self.dt, self.order, self.variant = K_p, K_v, dt, order, variant
        self.step = step or admittance_step
        self.x_c, self.dx_c = np.array(x_r, dtype=float), np.zeros(2)

    def __call__(self, state, model):
        v = self.variant
        f_e = (1.0 if v == "force_sign" else -1.0) * np.asarray(state.F, dtype=float)
        K_outer = laws.gain(self.K_p, 2) if v == "inner_gain" else self.K_d
        dt = 0.001 if v == "fixed_dt" else self.dt
        old = self.x_c.copy(), self.dx_c.copy()
        if v != "frozen":
            stepped = self.step(self.x_c, self.dx_c, f_e, self.x_r, self.M_d, self.B_d, K_outer, dt)
            self.x_c, self.dx_c = (np.asarray(a, dtype=float).reshape(2) for a in stepped)
        x_c, dx_c = (self.x_c, self.dx_c) if self.order == "new" else old
        F = laws.position_loop_force(x_c, state.x, state.dx, self.K_p, self.K_v,
                                     np.zeros(2) if v == "no_feed_forward" else dx_c)
        J = model.jacobian(state.q)
        g = np.zeros(2) if v == "no_gravity" else model.gravity_torques(state.q)
        return g + J.T @ F


_models = {}


def _model(mass_scale):
    """The free arm's internal model `mass_scale` times heavier, built once."""
    key = float(mass_scale)
    if key not in _models:
        _models[key] = adm.free_arm().internal_model(mass_scale=key)
    return _models[key]


def controller_law_table(qs, dqs, Fs, x_r, M_d, B_d, K_d, K_p, K_v, dt, mass_scale):
    """Exercise 4 called directly: {"new": torques, "old": torques, <variant>: torques} over the states
    (joint angles `qs`, velocities `dqs`, wrist forces `Fs`), each an array (len(qs), 2), with the free
    arm's internal model `mass_scale` times heavier: the promised law in either order of stepping, and
    each typical mistake of VARIANTS, from x_c = x_r at rest."""
    model = _model(mass_scale)
    states = adm.states_at(model, qs, dqs, Fs, dt)
    args = (np.asarray(x_r, dtype=float), M_d, B_d, K_d, float(K_p), float(K_v), float(dt))
    controllers = {"new": Reference(*args), "old": Reference(*args, order="old"),
                   **{v: Reference(*args, variant=v) for v in VARIANTS}}
    return {name: np.array([controller(state, model) for state in states]) for name, controller in controllers.items()}
