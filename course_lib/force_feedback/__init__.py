"""Assignment 02: the arm pressing on a wall, its widget, and the self-checks of the exercises.

    plant = wall_plant()                                  # the arm, a wall at x = 0.6 m
    traj = press(open_loop_controller([10.0, 0.0]), mass_scale=1.2)
    live = force_widget(PIForceController)                # sliders K_p, K_i, mass_scale
    check_pi_step(pi_force_step)                          # a visible self-check (no rng)

Which file holds what:

    scenes.py             the wall scene: WALL_X, FRICTION, START, CONTROL_PERIOD, wall_plant, press,
                          open_loop_controller, controller_state
    widgets.py            force_widget
    judges.py             the judges of Exercises 1, 2, 3 (a): judge_tip_jacobian, judge_joint_torques,
                          judge_pi_step (and mujoco_tip_jacobian, numbers)
    controller_judges.py  the judges of the controller, 3 (b) and (c): judge_pi_controller (judge_pi_law,
                          judge_pi_runs), judge_pi_reset, their cases (direct_case, reset_case), LAW_MISTAKES
    selfchecks.py         the self-checks check_tip_jacobian, check_joint_torques, check_pi_step,
                          check_pi_controller, check_pi_reset: the judges at the notebook's numbers with the
                          laws recorded there (course_lib.recorded); course_jacobians, what Exercise 1 refuses

The hidden tests are the checks of the same names in `course_lib.keys.force_feedback` (the
grading machine's only): the same judges with random inputs and the laws themselves. An answer
that is, or runs, the course's or MuJoCo's own implementation of what the exercise asks for is
refused by identity (`exercise.refuse`), never by the names it uses.
"""

from __future__ import annotations

from .controller_judges import (LAW_MISTAKES, direct_case, judge_pi_controller, judge_pi_law, judge_pi_reset,
                                judge_pi_runs, new_controller, reset_case, torques)
from .judges import judge_joint_torques, judge_pi_step, judge_tip_jacobian, mujoco_tip_jacobian, numbers
from .scenes import (CONTROL_PERIOD, FRICTION, START, WALL_X, controller_state, open_loop_controller, press,
                     wall_plant)
from .selfchecks import (MUJOCO_JACOBIANS, check_joint_torques, check_pi_controller, check_pi_reset,
                         check_pi_step, check_tip_jacobian, course_jacobians, self_check_direct_case)

__all__ = ["WALL_X", "FRICTION", "START", "CONTROL_PERIOD", "wall_plant", "press", "open_loop_controller",
           "controller_state", "force_widget", "numbers", "mujoco_tip_jacobian", "judge_tip_jacobian",
           "judge_joint_torques", "judge_pi_step", "torques", "new_controller", "direct_case", "reset_case",
           "LAW_MISTAKES", "judge_pi_law", "judge_pi_runs", "judge_pi_controller", "judge_pi_reset",
           "MUJOCO_JACOBIANS", "course_jacobians", "self_check_direct_case", "check_tip_jacobian",
           "check_joint_torques", "check_pi_step", "check_pi_controller", "check_pi_reset"]


def __getattr__(name):
    """`force_widget` is imported on first use: its module loads ipywidgets, which grading never needs."""
    if name == "force_widget":
        from .widgets import force_widget
        globals()[name] = force_widget
        return force_widget
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
