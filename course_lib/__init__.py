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

from .plotting import plot_contact_force, plot_hopping, plot_trajectory  # noqa: E402
from .animation import animate, render  # noqa: E402
from .widgets import LivePlot  # noqa: E402

__all__ += ["plot_contact_force", "plot_hopping", "plot_trajectory", "animate", "render", "LivePlot"]


def __getattr__(name):
    """A friendly word for `cl.planar_jacobian`, which is assignment 02's exercise (yours to write)."""
    if name == "planar_jacobian":
        from . import arm
        return arm.planar_jacobian            # raises, with what to do instead
    raise AttributeError(f"module 'course_lib' has no attribute {name!r}")
