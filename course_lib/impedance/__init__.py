"""Assignment 03 (impedance control), as the notebook uses it: `from course_lib import impedance as imp`.

    scenes.py       the arm in free space and before a stiff wall, the force step, the model a controller
                    promises (python-control), step metrics, form 2 with a force sensor, the delay demo
    widgets.py      the notebook's widget `impedance_explorer` and what it draws (`impedance_curves`)
    judges.py       the judges of Exercises 1, 2, 3 and 5 (answer, cases, law, refused) and their data
    controller.py   the judges of Exercise 4 (the impedance controller: direct calls, then MuJoCo runs)
    selfchecks.py   the self-checks `check_<exercise>(answer)`: the judges at the notebook's inputs

The hidden tests (random inputs, the laws themselves) are in the grading package,
`course_lib.keys.impedance`, which the student release leaves out; they call the same judges.
"""

from .controller import (LAW, OVERSHOOT_TOLERANCE, PULL_BACK, STIFFNESS_TOLERANCE, internal_model, judge_force_step,
                         judge_stiffness, virtual_force)
from .judges import (COSINE_TOLERANCE, EXERCISE_1_HINT, EXERCISE_1_OPTIONS, PASSIVE_TOLERANCE, ROUNDED_TOLERANCE,
                     WRITE_IT, as_numbers, cosine_force, cosine_work_per_period, judge_cosine_impedance,
                     judge_cosine_phase, judge_damping_for_band, judge_impedance_tf, judge_task_space_inertia,
                     rounded)
from .scenes import (DEMO_B_D, DEMO_DELAY, DEMO_INERTIA_FRACTION, DEMO_K_D, DEMO_PAD_STIFFNESS, DEMO_START, DEMO_X_R,
                     WALL_STIFFNESS, WALL_X, delay_demo_numbers, force_feedback_impedance, force_step, free_arm,
                     predicted_deflection, promised_model, step_metrics, stiff_wall_arm)
from .selfchecks import (REDUNDANT_HINT, SELF_CHECK_BANDS, SELF_CHECK_B_D, SELF_CHECK_COSINE, SELF_CHECK_FORCE,
                         SELF_CHECK_IMPEDANCE, SELF_CHECK_K_D, SELF_CHECK_MODEL, SELF_CHECK_PHASE_ANSWERS,
                         SELF_CHECK_PHASES, SELF_CHECK_REDUNDANT, SELF_CHECK_STATES, SELF_CHECK_X_R,
                         check_cosine_impedance, check_cosine_phase, check_damping_for_band, check_exercise_1,
                         check_force_step, check_impedance_tf, check_stiffness, check_task_space_inertia_redundant,
                         check_task_space_inertia_square, course_code, redundant_cases)
from .widgets import FREQUENCIES, TAP_FORCE, TAP_LENGTH, TIMES, impedance_curves, impedance_explorer
