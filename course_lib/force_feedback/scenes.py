"""Assignment 02's scene: the planar arm pressing on a wall, and how a controller is run there.

    plant = wall_plant()                                  # the arm, a wall at x = 0.6 m
    traj = press(open_loop_controller([10.0, 0.0]), mass_scale=1.2)
    state = controller_state(t, q, F, x)                  # what a controller is called with, made by hand
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..arm import planar_arm
from ..sim import simulate

WALL_X = 0.6           # face of the wall, m
FRICTION = 0.5         # a rubber tip: no stick-slip chatter while the force settles
START = (0.58, 0.0)    # tip centre at the start: its 2 cm ball just touches the wall, m
CONTROL_PERIOD = 0.001  # simulate's default control rate is 1 kHz, s
_plant = None


def wall_plant():
    """The planar arm with a wall at x = 0.6 m, friction 0.5 (built once; `simulate` resets it every run)."""
    global _plant
    if _plant is None:
        _plant = planar_arm(environment="wall", wall_x=WALL_X, friction=FRICTION)
    return _plant


def press(controller, mass_scale=1.0, duration=1.5, control_rate=1000.0):
    """Run `controller` on the arm at the wall, its internal model's masses × `mass_scale`,
    called `control_rate` times a second."""
    plant = wall_plant()
    return simulate(plant, controller, duration, q0=plant.inverse_kinematics(START),
                    model=plant.internal_model(mass_scale=mass_scale), control_rate=control_rate,
                    progress=False)


def open_loop_controller(F_d):
    """The open-loop force law `tau = g~(q) + J(q)^T F_d` (g~ and J from the internal model)."""
    F_d = np.asarray(F_d, dtype=float)

    def controller(state, model):
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F_d
    return controller


def controller_state(t, q, F, x):
    """A state as `simulate` hands it to a controller (time t, joint angles q, measured force F,
    tip position x; at rest, in contact), for the checks that call a controller directly."""
    return SimpleNamespace(t=t, q=np.array(q, dtype=float), dq=np.zeros(2), x=np.array(x, dtype=float),
                           dx=np.zeros(2), F=np.array(F, dtype=float), in_contact=True)
