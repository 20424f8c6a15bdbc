"""The self-checks of assignment 02: the judges at the notebook's numbers, with the recorded laws.

Each `check_<exercise>(answer)` is what the notebook's visible self-check calls (`ff.check_...`):
the judge of `judges.py` / `controller_judges.py` at the fixed inputs below, with the law's
values recorded at those inputs (`course_lib.recorded`; the laws themselves are in
course_lib.keys, which the student release leaves out). The hidden tests are the checks of the
same names in `course_lib.keys.force_feedback`: the same judges, random inputs, the laws.
`course_jacobians()` is the course's and MuJoCo's code that Exercise 1 refuses.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .. import exercise, recorded
from ..robot import Plant, RobotModel
from .controller_judges import direct_case, judge_pi_controller, judge_pi_reset, reset_case
from .judges import judge_joint_torques, judge_pi_step, judge_tip_jacobian, mujoco_tip_jacobian
from .scenes import START, wall_plant

MUJOCO_JACOBIANS = ("mj_jac", "mj_jacSite", "mj_jacBody", "mj_jacBodyCom", "mj_jacGeom", "mj_jacPointAxis",
                    "mj_jacSubtreeCom", "mj_jacDot")


def course_jacobians():
    """{label: object} of every Jacobian the public course_lib and MuJoCo compute (refused by identity
    in Exercise 1; the hidden check adds the analytic one of course_lib.keys)."""
    found = {"course_lib's RobotModel.jacobian": RobotModel.jacobian}
    if callable(getattr(Plant, "tip_jacobian", None)):
        found["course_lib's Plant.tip_jacobian"] = Plant.tip_jacobian
    found.update({f"mujoco.{name}": getattr(mujoco, name) for name in MUJOCO_JACOBIANS if hasattr(mujoco, name)})
    return found


# -- Exercise 1: the Jacobian -----------------------------------------------------------------
@exercise.check
def check_tip_jacobian(tip_jacobian):
    """`tip_jacobian(q, l1, l2)` equals MuJoCo's Jacobian of the tip [x, z] at q = [0.3, 0.8] rad of the
    default arm. Refused if it is or runs a Jacobian of course_lib or MuJoCo."""
    judge_tip_jacobian(tip_jacobian, [(np.array([0.3, 0.8]), 0.5, 0.5)], mujoco_tip_jacobian, course_jacobians())


# -- Exercise 2: joint torques ---------------------------------------------------------------
@exercise.check
def check_joint_torques(joint_torques):
    """`joint_torques(J, F, g=None)` is `g + J^T F` at the example of Exercise 2: scenario A (F_d) and
    scenario B (F_tip), g~ = 0."""
    J = np.array([[1.0, 2.0], [0.0, 1.0]])
    cases = [(J, np.array([3.0, 1.0]), None), (J, np.array([2.0, 0.5]), None)]
    judge_joint_torques(joint_torques, cases, recorded.law("jacobian_transpose_torques"), {})


# -- Exercise 3 (a): one step of the PI law ----------------------------------------------------
@exercise.check
def check_pi_step(pi_force_step):
    """`pi_force_step(F_d, F_tip, integral, dt, K_p, K_i)` returns `(F_command, new_integral)` (either
    order of updating and using the integral) at the notebook's numbers, then the same with gain
    matrices. The gains are given as the text promises: plain Python floats, or NumPy matrices."""
    F_d, F_tip, integral = np.array([10.0, 0.0]), np.array([9.0, 0.5]), np.array([0.1, -0.2])
    cases = [(F_d, F_tip, integral, 0.001, 0.5, 20.0),
             (F_d, F_tip, integral, 0.001, np.array([[0.5, 0.1], [0.0, 0.8]]), np.array([[20.0, 0.0], [5.0, 10.0]]))]
    judge_pi_step(pi_force_step, cases, recorded.law("pi_force_step"), {})


# -- Exercise 3 (b): the controller, called directly and in simulation --------------------------
def self_check_direct_case():
    """The self-check's case of part (b) called directly: dt = 2 ms, a model 20 % heavy with link
    lengths 0.53 and 0.47 m, four states."""
    q0 = wall_plant().inverse_kinematics(START)
    qs = [q0 + np.array([0.01, -0.02]) * k for k in range(4)]
    Fs = [np.array([3.0, 0.4]), np.array([7.5, -0.3]), np.array([11.0, 0.8]), np.array([9.6, -0.1])]
    return direct_case(np.array([10.0, 0.0]), 0.8, 30.0, 0.002, np.array([1.2, 1.2]), (0.53, 0.47), qs, Fs)


@exercise.check
def check_pi_controller(PIForceController):
    """The controller's law, then its force on the wall.

    1. Called directly on a sequence of states, with a control period of 2 ms and an internal
       model whose masses and link lengths differ from the arm's, it returns the torques of the
       PI step + tau = g~ + J^T F_command of that model (either order of updating and using the
       integral).
    2. In simulation (1 kHz, F_d = [10, 0] N, the model 20 % heavy, K_p = 0.5, K_i = 20) the steady
       force on the wall is within 2 % of F_d despite the wrong model, without oscillating.
    """
    runs = [(np.array([10.0, 0.0]), np.array([1.2, 1.2]), 0.5, 20.0)]
    judge_pi_controller(PIForceController, self_check_direct_case(), runs, recorded.law("force_feedback.pi_law_table"),
                        {})


# -- Exercise 3 (c): reset() and one integral per controller ----------------------------------
@exercise.check
def check_pi_reset(PIForceController):
    """Every controller keeps its own integral, and `reset()` clears it: two controllers A (F_d =
    [10, 0] N) and B (F_d = [6, 1] N) called in turn, then A again after reset() (see
    `controller_judges.judge_pi_reset`)."""
    case = reset_case(np.array([10.0, 0.0]), np.array([6.0, 1.0]),
                      [np.array([2.0 + 0.9 * k, 0.3]) for k in range(8)],
                      [np.array([9.0 - 0.5 * k, -0.4]) for k in range(8)])
    judge_pi_reset(PIForceController, case, recorded.law("force_feedback.pi_reset_table"))
