"""The grading side of assignment 04 (admittance control): the hidden tests, their random cases,
the answer keys and the reference controller. It imports the public package
`course_lib.admittance` (the judges, the scenes), never the reverse; the student release leaves it out.

    answers.py     the keys of Exercises 1 and 2, corner_frequencies (5) and choose_controller (6)
    cases.py       the hidden tests' random cases and their ranges
    reference.py   Exercise 4's reference controller, its wrong variants, controller_law_table
    hidden.py      the hidden tests `check_<exercise>(answer, rng=None)` the notebook's hidden regions call
"""

from .answers import LARGER_DAMPING, OUTER_LOOP_ROLE, choose_controller, corner_frequencies
from .cases import call_states, controller_args, prediction_cases, push_case, random_spd, step_case
from .reference import VARIANTS, Reference, controller_law_table
from .hidden import (
    REFUSED_CHOICE, REFUSED_CORNERS, REFUSED_OUTER_LOOPS, REFUSED_STEPS, check_admittance_controller,
    check_admittance_step, check_admittance_tf, check_choose_controller, check_larger_damping, check_outer_loop_role,
)
