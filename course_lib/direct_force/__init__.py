"""Assignment 05, direct force control (`df` in the notebook): the leg as a position-controlled
1-DOF robot pressing on the ground, its "wall".

    scenes.py       the robot: constants, plant, the inner position loop, runs, their summaries,
                    the worked example's law (CommandPI, demo_law); the model's story is its docstring
    widgets.py      force_widget, the sliders K_p, K_v and the wall's stiffness
    selfchecks.py   judges and self-checks of Exercise 1 (force_to_position) and 2 (DirectForceLaw)
    prediction.py   judge and self-check of Exercise 3 (command_beyond_wall); Exercise 4's options and
                    the self-check of its form

The hidden tests are in `course_lib.keys.direct_force` (the grading package, not in the release).
"""

from __future__ import annotations

from .prediction import (EXERCISE_4_OPTIONS, PREDICTION_CASES, SIMULATION, check_command_beyond_wall,
                         check_inner_loop_question, judge_command_beyond_wall, simulated_prediction)
from .scenes import (CONTROL_PERIOD, F_D, FOOT_MASS, G0, GROUND_STIFFNESS, HIP_HEIGHT, INNER_K_P, INNER_K_V, K_P, K_V, X_SOURCES,
                     CommandPI, PositionControlledLeg, demo_law, force, gap, measured_reading_force, plant,
                     press_summary, proportional_step, run, settling_by_rate, settling_time, steady_force_by_reading)
from .selfchecks import (CALL_SEQUENCES, DEMO_LAW, OFFSET_CASES, check_direct_force_law, check_force_to_position,
                         judge_direct_force_law, judge_force_to_position, offset_variants)

__all__ = ["EXERCISE_4_OPTIONS", "PREDICTION_CASES", "SIMULATION", "check_command_beyond_wall",
           "check_inner_loop_question", "judge_command_beyond_wall", "simulated_prediction",
           "CONTROL_PERIOD", "F_D", "FOOT_MASS", "G0", "GROUND_STIFFNESS", "HIP_HEIGHT", "INNER_K_P", "INNER_K_V", "K_P", "K_V",
           "X_SOURCES", "CommandPI", "PositionControlledLeg", "demo_law", "force", "gap", "measured_reading_force",
           "plant", "press_summary", "proportional_step", "run", "settling_by_rate", "settling_time",
           "steady_force_by_reading", "CALL_SEQUENCES", "DEMO_LAW", "OFFSET_CASES", "check_direct_force_law",
           "check_force_to_position", "judge_direct_force_law", "judge_force_to_position", "offset_variants",
           "force_widget"]


def __getattr__(name):
    """`force_widget` is imported on first use: its module loads ipywidgets, which grading never needs."""
    if name == "force_widget":
        from .widgets import force_widget
        globals()[name] = force_widget
        return force_widget
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
