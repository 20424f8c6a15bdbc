"""course_lib: the helper package of the robot force control course.

    import course_lib as cl
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    traj = cl.simulate(plant, controller, duration=2.0)
    cl.plot_contact_force(traj)

Modules: `arm` and `leg` (the two MuJoCo models and their equations), `robot`
(model access named like the lesson), `sim` (the simulation loop), `laws` (the
lesson's control laws, one function per equation), `plotting`, `animation`,
`widgets`, `checks` (the grading checks); one module per assignment (`interaction`,
`force_feedback`, `impedance`, `admittance`, `direct_force`, `hybrid`, `monopod`).
"""

import os as _os
import sys as _sys

# Without a display, MuJoCo's default OpenGL back-end (GLFW) cannot render anyway, yet importing
# mujoco would load it (a third of a second). Say so before mujoco is imported; an explicit
# MUJOCO_GL (egl, osmesa) is kept, and `render` still explains what to set.
if (_sys.platform.startswith("linux") and "mujoco" not in _sys.modules and not _os.environ.get("MUJOCO_GL")
        and not _os.environ.get("DISPLAY") and not _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "disable"

from .arm import ArmParameters, planar_arm, planar_mass_matrix, planar_gravity_torques
from .arm import forward_kinematics, inverse_kinematics
from .leg import LegParameters, boom_leg
from .robot import ParameterError, ParameterTypeError, Plant, RobotModel
from .sim import ControllerError, SimulationError, Trajectory, UnstableSimulationError, simulate

__all__ = [
    "ArmParameters", "LegParameters", "Plant", "RobotModel", "Trajectory",
    "planar_arm", "boom_leg", "simulate",
    "planar_mass_matrix", "planar_gravity_torques",
    "forward_kinematics", "inverse_kinematics",
    "SimulationError", "ControllerError", "UnstableSimulationError", "ParameterError", "ParameterTypeError",
]

# Figures, animations and widgets load matplotlib's pyplot, its animation module and ipywidgets
# (about a second together): they are imported on first use, never by `import course_lib`,
# so that a kernel that only simulates (a grading run, a test) does not pay for them.
_LAZY = {"plot_contact_force": "plotting", "plot_hopping": "plotting", "plot_trajectory": "plotting",
         "animate": "animation", "render": "animation", "LivePlot": "widgets"}
__all__ += list(_LAZY)


def __getattr__(name):
    """The lazy names above (imported on first use), and a friendly word for `cl.planar_jacobian`,
    which is assignment 02's exercise (yours to write)."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    if name == "planar_jacobian":
        from . import arm
        return arm.planar_jacobian            # raises, with what to do instead
    raise AttributeError(f"module 'course_lib' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
