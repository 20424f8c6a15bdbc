"""The grading side of assignment 06 (hybrid force/motion control): `from course_lib.keys import hybrid
as hidden` in the notebook's hidden regions.

    reference.py   the answer keys (CONSTRAINT_KEY, SUMMARY_KEY), the course's own hybrid controller
                   (HybridController, hybrid_controller, stroke_controller), the law and its wrong
                   variants (stroke_torques, reference_torques, STROKE_VARIANTS, stroke_law_table:
                   `python -m course_lib.keys.record` records the latter at the self-check's states)
    hidden.py      the hidden tests check_<exercise>(answer, rng=None), their case generators and
                   random ranges, and the course's code they refuse (REFUSED_ERRORS, REFUSED_STROKE)

The hidden tests call the judges of `course_lib.hybrid` (the self-checks' too) with random cases and
the real laws. This package imports the public one, never the reverse.
"""

from .reference import (CONSTRAINT_KEY, STROKE_VARIANTS, SUMMARY_KEY, HybridController, contact_errors, hybrid_controller,
                        reference_torques, stroke_controller, stroke_law_table, stroke_torques)
from .hidden import (REFUSED_ERRORS, REFUSED_STROKE, check_constraints, check_hybrid_errors,
                     check_stroke_controller, check_summary_table, errors_cases, law_plans, law_states, mass_scale,
                     selection_cases, simulation_cases)
