"""Assignment 07 (the monopod) for the grader: reference answers and hidden tests.

    reference.py   the reference answers: hop_phase, passive_leg_force, hopper, GroundForcePI,
                   MeasuredForcePI, LegImpedance, and what their laws command for recorded inputs
    hidden.py      the hidden tests check_<exercise>(answer, rng=None): random cases, the reference
                   law and its wrong variants, judged by `course_lib.monopod`'s judges

The notebook's hidden regions: `from course_lib.keys import monopod as hidden`,
`hidden.check_<exercise>(answer)`.
"""

from .reference import (G, GroundForcePI, LegImpedance, MeasuredForcePI, ground_force_pi_outputs, hop_phase, hopper,
                        leg_forces, leg_impedance_outputs, measured_force_pi_outputs, passive_leg_force)
from .hidden import (REFUSED, check_ground_force_pi, check_hop_phase, check_leg_damping, check_leg_impedance,
                     check_leg_stiffness, check_measured_force_pi, check_passive_leg_force, check_soft_hop,
                     check_thrust_for_apex, check_tuned_pi_gains)
