"""The hidden tests of assignment 04, one per graded cell, as its solution notebook calls them:

    from course_lib.keys import admittance as hidden
    hidden.check_admittance_step(admittance_step)

Each draws its random cases from `exercise.hidden_rng(rng)` (the student's seeded generator while
grading) and calls the judge of the public package (`course_lib.admittance`) that the self-check
calls, with the laws themselves (`course_lib.keys.laws`, this package's answers and reference) and
with the course's own code, public and grading, to refuse by identity.
"""

from __future__ import annotations

import numpy as np

from ... import admittance as adm
from ... import exercise
from ..laws import admittance_step
from .answers import LARGER_DAMPING, OUTER_LOOP_ROLE, steady_force, steady_force_variants, target_for
from .cases import call_states, controller_args, design_cases, force_cases, push_case, step_case
from .reference import Reference, controller_law_table

#: Exercise 3: the course's own steps, the grading package's law first
REFUSED_STEPS = {"the course's own step course_lib.keys.laws.admittance_step": admittance_step, **adm.COURSE_STEPS}
#: Exercise 4: the course's own outer loop, the grading package's law and reference controller first
REFUSED_OUTER_LOOPS = {"the course's own outer loop course_lib.keys.laws.admittance_step": admittance_step,
                       "the course's own outer loop (the grading package's reference controller)": Reference,
                       **adm.COURSE_OUTER_LOOPS}
#: Exercises 5 and 6: the answer keys themselves
REFUSED_DESIGN = {"the answer key's target_for": target_for}
REFUSED_FORCE = {"the answer key's steady_force": steady_force}

OUTER_LOOP_HINT = "what goes into the outer loop, and what comes out of it?"
LARGER_DAMPING_HINT = ("a damper resists velocity; at rest it pushes with nothing. Where does the tip settle, and "
                       "how fast does it get there?")
#: Exercise 3's draws: the shapes and force profiles, in order; the periods permuted over them
STEP_SHAPES = [(1, "step"), (2, "ramp"), (3, "sinusoid"), (2, "step"), (1, "sinusoid"), (2, "sinusoid")]
STEP_PERIODS = [0.0005, 0.001, 0.002]


@exercise.check
def check_outer_loop_role(answer, rng=None):
    """Exercise 1: 1 or 0 points from the key."""
    exercise.hidden_rng(rng)
    return exercise.choice(answer, adm.OUTER_LOOP_OPTIONS, key=OUTER_LOOP_ROLE, points=1, hint=OUTER_LOOP_HINT)


@exercise.check
def check_larger_damping(answer, rng=None):
    """Exercise 2: 1 or 0 points from the key."""
    exercise.hidden_rng(rng)
    return exercise.choice(answer, adm.LARGER_DAMPING_OPTIONS, key=LARGER_DAMPING, points=1,
                           hint=LARGER_DAMPING_HINT)


@exercise.check
def check_admittance_step(step, rng=None, cases=None):
    """Exercise 3: one axis with plain floats and 2 and 3 axes with clearly coupled matrices, M_d never
    near 1 kg, step, ramp and sinusoid forces, from a random start, at 0.5, 1 and 2 ms (`cases` of
    them, all six unless given), against the exact solution (`adm.judge_admittance_step`)."""
    rng = exercise.hidden_rng(rng)
    dts = list(rng.permutation(STEP_PERIODS))
    plan = [step_case(rng, n, profile, float(dts[k % 3])) for k, (n, profile) in enumerate(STEP_SHAPES[:cases or 6])]
    adm.judge_admittance_step(step, plan, adm.exact_response, REFUSED_STEPS)


@exercise.check
def check_admittance_controller(make, rng=None, step=None, runs=None):
    """Exercise 4: called directly with random coupled targets, gains and period, at random states, an
    internal model 30 % heavier than the arm, every torque the promised law (the course's step, or
    `step`, the student's own, when it passes Exercise 3's hidden test on three cases); then `runs`
    (1 unless given) simulated push of a random target and hand (`adm.judge_admittance_controller`):
    the law calls already tell a wrong law, the push checks that the controller keeps its state."""
    rng = exercise.hidden_rng(rng)
    own_step_failed = False
    if step is not None:
        try:
            check_admittance_step(step, rng=np.random.default_rng(0), cases=3)
        except AssertionError:
            step, own_step_failed = None, True
    args = controller_args(rng)
    model = adm.free_arm().internal_model(mass_scale=adm.MASS_SCALE)
    case = adm.law_case(args, *call_states(rng, model))
    pushes = [push_case(rng) for _ in range(runs or 1)]
    adm.judge_admittance_controller(make, case, pushes, controller_law_table, REFUSED_OUTER_LOOPS, step=step,
                                    own_step_failed=own_step_failed)


@exercise.check
def check_admittance_tf(make_tf, design, rng=None):
    """Exercise 5: (a) Y(s) of three random targets at five random frequencies each; (b) three random
    targets to design (a compliance and two corners), judged on the asymptotes of what comes back."""
    rng = exercise.hidden_rng(rng)
    targets = [(float(rng.uniform(0.1, 5.0)), float(rng.uniform(5.0, 100.0)), float(rng.uniform(50.0, 3000.0)))
               for _ in range(3)]
    cases = [(M_d, B_d, K_d, np.sort(rng.uniform(0.05, 500.0, 5))) for M_d, B_d, K_d in targets]
    adm.judge_admittance_tf(make_tf, design, cases, design_cases(rng), REFUSED_DESIGN)


@exercise.check
def check_steady_force(answer, rng=None):
    """Exercise 6: six random presses (wall, inner loop, target, gap), each within 0.1 % of the key."""
    rng = exercise.hidden_rng(rng)
    adm.judge_steady_force(answer, force_cases(rng), steady_force, REFUSED_FORCE, variants=steady_force_variants)
