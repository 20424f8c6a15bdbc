"""Assignment 04, admittance control: the arm's scenes, the course's controllers, the widget, the checks.

    from course_lib import admittance as adm
    arm = adm.free_arm(joint_friction=0.3)            # the arm in free space, Coulomb friction in its joints
    run = adm.push_and_release(adm.AdmittanceArm())   # a hand pushes the tip 5 N along x, then lets go
    wall = adm.wall_arm(50000.0)                      # a stiff wall at x = 0.6 m
    run = adm.press_wall(adm.AdmittanceArm(x_r=adm.X_WALL_REFERENCE), wall, delay=adm.SENSOR_DELAY)

Admittance control has two loops. The outer one integrates the target
M_d ẍ_c + B_d ẋ_c + K_d (x_c - x_r) = f_e from the measured external force f_e and
gives the compliant reference x_c; the inner one, a stiff position loop, makes the tip
track it:  F = K_p (x_c - x) + K_v (ẋ_c - ẋ),  τ = g̃(q) + J̃ᵀ F  (`laws.position_loop_force`).
Many texts call the inner derivative gain K_d; the course calls it K_v, since K_d is the
target's stiffness.

**The wrist sensor.** In this assignment's scenes `state.F` is a force/torque sensor at the
wrist: the force the tip applies on everything outside the arm, a wall *and* a hand
(`WristSensor`; a hand's push f_hand reads F = -f_hand). So f_e = -F. `press_wall(..., delay)`
and `push_and_release(..., delay)` make it report late, as a filtered sensor does.

Numbers (SI), one place: X_R, the target M_D, B_D, K_D (critically damped), the inner loop
INNER_K_P, INNER_K_V, the hand's PUSH between PUSH_START and PUSH_END, the JOINT_FRICTION
of the friction demo, the wall at WALL_X with SOFT_WALL and STIFF_WALL stiffness, the
SENSOR_DELAY, and K_STAR, the contact-loop stiffness above which admittance rings
(tests/test_admittance.py measures every number the notebook states).

Which file holds what (every name below is also `adm.<name>`):

    scenes.py            the numbers, the arm in free space and at the wall, Hand, WristSensor, the
                         course's AdmittanceArm and ImpedanceArm, the runs (push, release, press, the
                         ringing grid, K_STAR's estimate)
    target.py            the target model: exact (python-control), the semi-implicit step map, how
                         fast a step may be, the discretisation demo
    widgets.py           the explorer widget, |Y(jω)| with its asymptotes, the animation's run
    step_judge.py        Exercise 3's judge (the student's steps against the exact solution)
    controller_judge.py  Exercise 4's judge (direct calls against the law, then a simulated push)
    selfchecks.py        the options of Exercises 1 and 2, the judges of 5 and 6, and every
                         self-check `check_<exercise>(answer)` the notebook's test cells call

The hidden tests (random cases, the answer keys, the reference controller) are in the grading
package, `course_lib.keys.admittance`, which imports this package and never the reverse.
"""

from .scenes import (
    B_D, CONTROL_RATE, DT, GRID_GAINS, GRID_WALLS, INNER_DAMPING_RATIO, INNER_K_P, INNER_K_V, JOINT_FRICTION, K_D,
    K_STAR, M_D, PUSH, PUSH_DURATION, PUSH_END, PUSH_START, RING_THRESHOLD, SENSOR_DELAY, SOFT_WALL, STICTION_SOLIMP,
    STICTION_SOLREF, STIFF_WALL,
    WALL_X, X_R, X_WALL_REFERENCE, AdmittanceArm, Hand, ImpedanceArm, WristSensor, admittance_presses,
    contact_stiffness, estimated_k_star, free_arm, inner_velocity_gain, press_wall, pressed_force, push_and_release,
    push_summary, ring_amplitude, ringing_grid, rings, settle_after_release, wall_arm,
)
from .target import (
    DISCRETE_TARGETS, discretisation_errors, exact_response, own_step, semi_implicit_map, stable_period,
    step_growth, target_model,
)
from .widgets import FREQUENCIES, admittance_curves, admittance_explorer, explorer_run, for_animation
from .step_judge import (
    PROFILES, STEP_TASK, STEP_TOLERANCE, describe, fixed_step_case, integrate, judge_admittance_step, rounded, show,
)
from .controller_judge import (
    CONTROLLER_TASK, FIXED_DQS, FIXED_FS, FIXED_QS, MASS_SCALE, RETURN_TOLERANCE, SHAPE_TOLERANCE, VARIANT_MESSAGES,
    YIELD_TOLERANCE, controller_name, fixed_law_case, fixed_push_case, judge_admittance_controller,
    judge_law_calls, judge_push, law_case, states_at,
)
from .selfchecks import (
    COURSE_OUTER_LOOPS, COURSE_STEPS, FIXED_DESIGN_CASES, FIXED_FORCE_CASES, FIXED_TF_CASES, FORCE_TOLERANCE,
    LARGER_DAMPING_OPTIONS, OUTER_LOOP_OPTIONS, check_admittance_controller, check_admittance_step, check_admittance_tf,
    check_larger_damping, check_outer_loop_role, check_steady_force, judge_admittance_tf, judge_steady_force,
    judge_target_design, passes_own_step,
)
