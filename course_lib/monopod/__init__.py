"""Assignment 07, the monopod on a boom (`from course_lib import monopod`): its hopper, hop metrics,
scenarios and visible self-checks.

    scenes.py      the plants, the course's hopper, the runs and what they measure (constants too)
    calls.py       the direct calls of a controller (its state, its force) and of exercise 2's PI loops
    judges.py      the judges: one per graded cell, shared by the self-checks and the hidden tests
    selfchecks.py  the self-checks: the lesson's fixed inputs and the law's values there

The reference answers and the hidden tests live in `course_lib.keys.monopod`, which the student
release leaves out; it calls the same judges.
"""

from .scenes import (B, DROP_HEIGHT, F_D, G, HEAVY_FOOT_MASS, HOPPING_LEG, K, LEG_FOOT_MASS, LIFT, PHASES, THRUST,
                     TUNE_SETTLE_BY, PassiveHopper, apparent_impedance, clamped_leg, damping_shown, hop_metrics,
                     hop_sweep, hopping_leg, legends_beside, passive_controller, run_force_control, run_hop,
                     run_impedance, run_lifted, sensor_spring_damper, settling_report, standing_leg, standing_start)
from .calls import LOOPS, leg_state, pi_law, scalar
from .judges import (between, judge_force_pi, judge_hop_phase, judge_leg_damping, judge_leg_impedance,
                     judge_leg_stiffness, judge_passive_leg_force, judge_soft_hop, judge_thrust_for_apex,
                     judge_tuned_pi_gains)
from .selfchecks import (COURSE_CODE, IMPEDANCE_EXAMPLE, IMPEDANCE_PARAMETERS, MEASURED_ESTIMATE_HINT,
                         MEASURED_EXAMPLE_FORCES, MEASURED_EXAMPLE_FORCES_LATE, MEASURED_EXAMPLE_GROUND_FORCES,
                         MEASURED_EXAMPLE_MISTAKES, MEASURED_FOOT_HINT, MEASURED_SIGN_HINT, PASSIVE_EXAMPLES,
                         PHASE_EXAMPLES, PI_EXAMPLE, PI_EXAMPLE_FORCES, PI_EXAMPLE_FORCES_LATE, PI_EXAMPLE_LENGTHS,
                         PI_EXAMPLE_MISTAKES, PI_FOOT_HINT, PI_PERIOD_HINT, PI_SIGN_HINT, check_ground_force_pi,
                         check_hop_phase, check_leg_damping, check_leg_impedance, check_leg_stiffness,
                         check_measured_force_pi, check_passive_leg_force, check_soft_hop, check_thrust_for_apex,
                         check_tuned_pi_gains)
