"""The grading side of assignment 04 (admittance control): the hidden tests, their random cases,
the answer keys and the reference controller. It imports the public package
`course_lib.admittance` (the judges, the scenes), never the reverse; the student release leaves it out.

    answers.py     the keys of Exercises 1 and 2, target_for (5) and steady_force (6)
    cases.py       the hidden tests' random cases and their ranges
    reference.py   Exercise 4's reference controller, its wrong variants, controller_law_table
    hidden.py      the hidden tests `check_<exercise>(answer, rng=None)` the notebook's hidden regions call
"""

from .answers import LARGER_DAMPING, OUTER_LOOP_ROLE, steady_force, steady_force_variants, target_for
from .cases import call_states, controller_args, design_cases, force_cases, push_case, random_spd, step_case
from .reference import VARIANTS, Reference, controller_law_table
from .hidden import (
    REFUSED_DESIGN, REFUSED_FORCE, REFUSED_OUTER_LOOPS, REFUSED_STEPS, check_admittance_controller,
    check_admittance_step, check_admittance_tf, check_steady_force, check_larger_damping, check_outer_loop_role,
)
