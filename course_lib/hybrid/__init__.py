"""Assignment 06, hybrid force/motion control (`from course_lib import hybrid as hyb`).

What each file holds:

    scenes.py      the table arm, the stroke, the demos' controllers (motion only, open-loop force),
                   runs, metrics, the notebook's STATED numbers and the hidden tests' bounds; `Dynamics`
    widgets.py     the contact-frame sketch, `plot_stroke`, `stroke_widget`
    labels.py      exercises 1 and 4 (labelling cells): judges and self-checks of the format
    selfchecks.py  exercises 2 and 3: judges (shared with the hidden tests) and self-checks

The hidden tests, the answer keys and the course's own hybrid controller are the grading package's,
`course_lib.keys.hybrid` (the notebook's hidden regions call it as `hidden`), which the student
release leaves out; nothing here imports it.
"""

from .scenes import (APPROACH_DAMPINGS, APPROACH_LIFT, CONTROL_RATE, DEMO_FRICTION, DEMO_TILT, DT, DURATION, F_D,
                     F_PRESS, FORCE_MEAN_BOUND, FORCE_PEAK_BOUND, HOLD, K_F, K_I, K_P, K_V, MASS_SCALE, MAX_TILT,
                     S_TABLE, STATED, STROKE_TIME, TABLE_STIFFNESS, TABLE_Z, TIP_RADIUS, X_END, X_RMS_BOUND, X_START,
                     Dynamics, MotionOnlyController, OpenLoopForceController, SLIDING_SPEED, compliance_sink,
                     contact_frame_controller, contact_frame_forces, demo_run, desired_x, end_force,
                     friction_comparison, internal_model, landings, motion_only_controller, moving_average,
                     normal_force, open_loop_force_controller, pressing_force, pressing_reference, run_stroke,
                     series_stiffness, sliding_window, start_pose, stroke_controller, stroke_metrics, stroke_reference,
                     stroke_window, surface_height, surface_reference, table_arm, tilt_comparison, told_stroke,
                     touchdown)
from .widgets import WIDGET_RATE, WIDGET_TIMESTEP, plot_stroke, sketch_contact_frames, stroke_curves, stroke_widget
from .labels import (COLUMNS, COMPONENTS, CONSTRAINT_TYPES, POINTS, SCHEMES, TASKS, canonical, check_constraints,
                     check_summary_table, judge_constraints, judge_summary_table, nested_labels)
from .selfchecks import (AXIS_NAMES, CALL_ORDER, ERRORS_CASES, LAW_PLANS, SELECTION_CASES, SIMULATION_CASES, frame_about_z, planar_frame,
                         STROKE_MISTAKES, check_hybrid_errors, check_stroke_controller, judge_hybrid_errors,
                         judge_stroke_controller, law_state, lesson_law_states)

__all__ = [name for name in dir() if not name.startswith("_") and name not in ("scenes", "widgets", "labels",
                                                                                "selfchecks")]
