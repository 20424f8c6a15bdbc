"""The hidden tests of assignment 06: random cases, the real laws, the course's code to refuse.

    check_constraints(natural_and_artificial, rng=None)       exercise 1: the score, 3 points
    check_hybrid_errors(selection_vector, hybrid_errors, rng=None)   exercise 2: random axes, frames, types
    check_stroke_controller(StrokeController, rng=None)       exercise 3: random states, gains, strokes
    check_summary_table(summary_table, rng=None)              exercise 4: the score, 2 points

Each draws its cases from `exercise.hidden_rng(rng)` (in the order the checks drew them before they
moved here, so a student's seed gives the same cases) and calls the judge of `course_lib.hybrid`
that the self-check calls, with the law itself (`course_lib.keys.laws`, `stroke_law_table`).
"""

from __future__ import annotations

import numpy as np

from ... import exercise
from ...hybrid import (AXIS_NAMES, CALL_ORDER, HOLD, MAX_TILT, STROKE_TIME, judge_constraints,
                       judge_hybrid_errors, judge_stroke_controller, judge_summary_table, law_state)
from .. import laws
from .reference import (CONSTRAINT_KEY, SUMMARY_KEY, HybridController, contact_errors, hybrid_controller, reference_torques,
                        stroke_controller, stroke_law_table, stroke_torques)

#: exercise 2's answer as the course's (and the keys') own code, refused by identity
REFUSED_ERRORS = {"the course's own course_lib.keys.hybrid.contact_errors": contact_errors,
                  "the course's own course_lib.keys.laws.hybrid_errors": laws.hybrid_errors}
#: exercise 3's answer as the course's own hybrid controller and law, refused by identity
REFUSED_STROKE = {   # labels read in order: "... runs the course's own hybrid controller and its ... factory"
    "the course's own hybrid controller": HybridController,
    "its table-stroke factory": hybrid_controller,
    "its exercise-3 factory": stroke_controller,
    "the course's own hybrid law": stroke_torques,
    "its reference": reference_torques,
}


# -- exercise 1 ---------------------------------------------------------------------------------------------
@exercise.check
def check_constraints(natural_and_artificial, rng=None):
    """Exercise 1's hidden test: 3 points shared among the 36 labels, returned as a float."""
    exercise.hidden_rng(rng)   # no random cases; asked for as the cell did before
    return judge_constraints(natural_and_artificial, key=CONSTRAINT_KEY)


# -- exercise 2 ---------------------------------------------------------------------------------------------
def random_frame(rng, n):
    """A random contact frame R_c (n = 2: a planar tilt of any angle; n = 3: a rotation about a random axis
    by 0.2-2.5 rad), never near the identity."""
    if n == 2:
        angle = float(rng.uniform(0.15, 3.0)) * float(rng.choice([-1.0, 1.0]))
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s], [s, c]])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = float(rng.uniform(0.2, 2.5))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def errors_cases(rng):
    """Six (x, x_d, f, f_d, s, R_c): planar and 3-D, random frames and values where both terms of every axis
    matter (|x - x_d| and |f - f_d| never near 0, s holds a 0 and a 1)."""
    cases = []
    for k in range(6):
        n = (2, 3)[k % 2]
        s = np.zeros(n, dtype=int)
        s[rng.permutation(n)[:int(rng.integers(1, n))]] = 1
        x = rng.uniform(-0.8, 0.8, n)
        dx = rng.uniform(0.01, 0.2, n) * rng.choice([-1.0, 1.0], n)
        f_d = rng.uniform(-20.0, 20.0, n)
        df = rng.uniform(0.5, 5.0, n) * rng.choice([-1.0, 1.0], n)
        x_d, f = x - dx, f_d + df
        R_c = random_frame(rng, n)
        forms = [lambda v: [float(e) for e in v], np.asarray]      # plain floats and arrays
        form = forms[(k // 2) % 2]
        R_form = [lambda R: [[float(e) for e in row] for row in R], np.asarray][(k // 3) % 2]
        s_form = [lambda v: [int(e) for e in v], np.asarray, lambda v: np.asarray(v, dtype=float)][k % 3]
        cases.append((form(x), form(x_d), form(f), form(f_d), s_form(s), R_form(R_c)))
    return cases


def selection_cases(rng):
    """Five (force_axes, axes, s): 2-6 axes of AXIS_NAMES, force_axes a tuple or a shuffled list."""
    cases = []
    for k in range(5):
        n = int(rng.integers(2, 7))
        axes = tuple(str(a) for a in rng.permutation(AXIS_NAMES)[:n])
        chosen = [axes[i] for i in sorted(rng.permutation(n)[:int(rng.integers(1, n))])]
        force_axes = list(rng.permutation(chosen)) if k % 2 else tuple(chosen)
        force_axes = type(force_axes)(str(a) for a in force_axes)
        cases.append((force_axes, axes, [1 if a in chosen else 0 for a in axes]))
    return cases


@exercise.check
def check_hybrid_errors(selection_vector, hybrid_errors, rng=None):
    """Exercise 2's hidden test: random planar and 3-D contact frames, plain-float lists and arrays, s as ints,
    an int array or a float array, against contact_errors; the course's own refused."""
    rng = exercise.hidden_rng(rng)
    selection = selection_cases(rng)
    errors = errors_cases(rng)
    judge_hybrid_errors(selection_vector, hybrid_errors, selection, errors, contact_errors, REFUSED_ERRORS)


# -- exercise 3 ---------------------------------------------------------------------------------------------
def law_plans(rng):
    """Two controllers' parameters for the direct calls: (F_d, K_p, K_v, K_f, K_i, dt), dt never 1 ms."""
    plans = []
    for dt in rng.permutation([0.0005, 0.002, 0.0025])[:2]:
        plans.append(((0.0, -float(rng.uniform(5.0, 15.0))), float(rng.uniform(1000.0, 3000.0)),
                      float(rng.uniform(30.0, 90.0)), float(rng.uniform(0.3, 1.0)), float(rng.uniform(20.0, 60.0)),
                      float(dt)))
    return plans


def mass_scale(rng):
    """An internal model 12-25 % heavier or lighter than the plant."""
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(0.12, 0.25) + 1.0)


def law_states(rng, count):
    """States of the arm near the table: q near the stroke's poses, small velocities, forces with a
    clear error on both axes, times inside the stroke (so x_d and dx_d are not constant)."""
    states = []
    for _ in range(count):
        x_tip = [float(rng.uniform(0.45, 0.75)), float(rng.uniform(-0.29, -0.27))]
        dq = [float(v) for v in rng.uniform(0.05, 0.4, 2) * rng.choice([-1.0, 1.0], 2)]
        F = [float(rng.uniform(-3.0, 3.0)), float(-rng.uniform(2.0, 20.0))]
        t = float(rng.uniform(HOLD + 0.1, HOLD + STROKE_TIME - 0.1))
        states.append(law_state(x_tip, dq, F, t))
    return states


def simulation_cases(rng):
    """(F_d, tilt, mass_scale, gains (K_p, K_v, K_f, K_i), dt) of the two runs in simulation: a flat
    table at 1 kHz and one tilted by 0.02-0.05 rad either way at 500 Hz."""
    cases = []
    for tilt, dt in ((0.0, 0.001), (float(rng.choice([-1.0, 1.0]) * rng.uniform(0.02, MAX_TILT)), 0.002)):
        cases.append(((0.0, -float(rng.uniform(6.0, 14.0))), tilt, mass_scale(rng),
                      (float(rng.uniform(1500.0, 3000.0)), float(rng.uniform(40.0, 80.0)),
                       float(rng.uniform(0.3, 0.8)), float(rng.uniform(15.0, 30.0))), dt))
    return cases


@exercise.check
def check_stroke_controller(StrokeController, rng=None):
    """Exercise 3's hidden test: the law on random states and gains (two controllers interleaved, a
    reset() in between, a model 12-25 % off, dt never 1 ms) against stroke_law_table, then two
    strokes with random F_d, tilt, model error and gains; the course's own controller refused."""
    rng = exercise.hidden_rng(rng)
    plans = law_plans(rng)
    scale = mass_scale(rng)
    states = law_states(rng, len(CALL_ORDER))
    runs = simulation_cases(rng)
    judge_stroke_controller(StrokeController, plans, scale, states, runs, stroke_law_table, REFUSED_STROKE)


# -- exercise 4 ---------------------------------------------------------------------------------------------
@exercise.check
def check_summary_table(summary_table, rng=None):
    """Exercise 4's hidden test: 2 points shared among the 16 cells, returned as a float."""
    exercise.hidden_rng(rng)   # no random cases; asked for as the cell did before
    return judge_summary_table(summary_table, key=SUMMARY_KEY)

