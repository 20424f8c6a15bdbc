"""Assignment 03 (impedance control): the self-checks, one per graded cell, with the notebook's inputs.

    check_exercise_1(answer_exercise_1)                       the letter of Exercise 1: its form only
    check_cosine_impedance(cosine_impedance)                  Exercise 2 (b): any passive (k_d, b_d, phi)
    check_cosine_phase(cosine_impedance_for_phase)            Exercise 2 (c): (k_d, b_d) for a given phi
    check_task_space_inertia_square(task_space_inertia)       Exercise 3, square J
    check_task_space_inertia_redundant(task_space_inertia)    Exercise 3, n x m J, n < m
    check_stiffness(impedance_controller)                     Exercise 4: the static law, steady pushes
    check_force_step(impedance_controller)                    Exercise 4: the whole law, a force step
    check_impedance_tf(impedance_tf)                          Exercise 5 (a)
    check_damping_for_band(damping_for_band)                  Exercise 5 (b)

Each calls its judge (`judges.py`, `controller.py`) with fixed inputs (the statements' where they give
some) and expected values that are data here: the student release has no answers to compute them
with. The hidden tests, with random inputs and the laws themselves, are in
`course_lib.keys.impedance`; they call the same judges.
"""

from __future__ import annotations

import math

import numpy as np

from .. import exercise, laws
from .controller import judge_force_step, judge_stiffness, virtual_force
from .judges import (EXERCISE_1_OPTIONS, judge_cosine_impedance, judge_cosine_phase, judge_damping_for_band,
                     judge_impedance_tf, judge_task_space_inertia, rounded)
from .scenes import force_feedback_impedance, free_arm

# The self-checks' numbers: symmetric, clearly not diagonal (a law that keeps only the
# diagonal of K_d or B_d fails them), and an internal model that is not the arm.
SELF_CHECK_K_D = np.array([[500.0, 120.0], [120.0, 300.0]])     # N/m
SELF_CHECK_B_D = np.array([[25.0, 6.0], [6.0, 18.0]])           # N·s/m
SELF_CHECK_X_R = [0.6, 0.1]                                     # m
SELF_CHECK_FORCE = np.array([3.0, 4.0])                         # N
SELF_CHECK_MODEL = {"mass_scale": (1.25, 0.8), "l1": 0.53, "l2": 0.47}
#: joint offsets from the pose of x_r and joint velocities of the direct calls
SELF_CHECK_STATES = ([np.array([0.05, -0.08]), np.array([-0.06, 0.04])],
                     [np.array([0.4, -0.6]), np.array([-0.5, 0.3])])

#: The statement's A = 2 N, omega = 10 rad/s with three masses (Exercise 2 (b)), and the phases of (c).
SELF_CHECK_COSINE = [(2.0, 10.0, 0.01), (2.0, 10.0, 0.0), (2.0, 10.0, 0.02)]
SELF_CHECK_PHASES = [(2.0, 10.0, 0.01, -math.pi / 6), (2.0, 10.0, 0.01, 0.0)]
#: The self-check's answers of Exercise 2 (c) for A = 2 N, omega = 10 rad/s, m_d = 0.01 kg.
SELF_CHECK_PHASE_ANSWERS = {-math.pi / 6: (1.0 + math.sqrt(3.0), 0.1), 0.0: (3.0, 0.0)}

#: The self-check's redundant cases, J and M with the Λ they give (data: the student build has no
#: answer to compute it with; tests/test_impedance.py checks it against course_lib.keys.laws)
SELF_CHECK_REDUNDANT = [
    ([[1.0, 0.5]], [[2.0, 0.3], [0.3, 1.0]], [[1.5916666666666668]]),
    ([[1.0, 0.0, 0.5], [0.2, 1.0, 0.4]], [[3.0, 0.5, 0.2], [0.5, 2.0, 0.3], [0.2, 0.3, 1.0]],
     [[1.8237647058823532, -0.33352941176470596], [-0.333529411764706, 1.822058823529412]]),
]
REDUNDANT_HINT = "a non-square J has no inverse: use (J M^-1 J^T)^-1, which works for any n <= m."

#: Exercise 5 (a): the notebook's 1 kg, 40 N·s/m, 400 N/m at 10 rad/s.
SELF_CHECK_IMPEDANCE = [(1.0, 40.0, 400.0, np.array([10.0]))]
#: Exercise 5 (b): (m_d, k_d, decades) -> the b_d that gives that damper band (N·s/m).
SELF_CHECK_BANDS = {(1.0, 400.0, 1.0): 63.245553203367585, (2.0, 800.0, 2.0): 400.0}


def course_code():
    """{label: object}: the course's public code that a controller answer must not run (form 2's
    controller and the laws it would be built from)."""
    return {"course_lib.laws.impedance_torques": laws.impedance_torques,
            "course_lib.laws.force_feedback_impedance_force": laws.force_feedback_impedance_force,
            "course_lib.impedance.force_feedback_impedance": force_feedback_impedance}


def redundant_cases(cases, hint=REDUNDANT_HINT):
    """(J, M, where, hint) of Exercise 3's redundant judge, for (J, M) pairs."""
    out = []
    for J, M in cases:
        J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
        n, m = J.shape
        where = f"task_space_inertia(J, M) for a {n}x{m} Jacobian and a {m}x{m} mass matrix"
        out.append((J, M, f"{where} (J = {rounded(J)}, M = {rounded(M)})", hint))
    return out


def _table(entries):
    """A law given as data: the value recorded for the first argument(s) that match."""
    def law(*args):
        for key, value in entries:
            if all(np.shape(a) == np.shape(k) and np.allclose(a, k, rtol=0, atol=0) for a, k in zip(args, key)):
                return value
        raise KeyError(args)   # pragma: no cover - the self-checks ask only for their own inputs
    return law


@exercise.check
def check_exercise_1(answer):
    """The letter of Exercise 1: only its form (one of the offered letters), never whether it is right."""
    exercise.choice(answer, EXERCISE_1_OPTIONS)


@exercise.check
def check_cosine_impedance(cosine_impedance):
    """Exercise 2 (b): the statement's A = 2 N, omega = 10 rad/s with m_d = 0.01, 0 and 0.02 kg, by substitution."""
    judge_cosine_impedance(cosine_impedance, SELF_CHECK_COSINE, {})


@exercise.check
def check_cosine_phase(cosine_impedance_for_phase):
    """Exercise 2 (c): the statement's numbers with φ = -π/6 and φ = 0, by substitution (the expected pair
    is shown on a failure)."""
    judge_cosine_phase(cosine_impedance_for_phase, SELF_CHECK_PHASES, {},
                       law=lambda A, omega, m_d, phi: SELF_CHECK_PHASE_ANSWERS[phi])


@exercise.check
def check_task_space_inertia_square(task_space_inertia):
    """Exercise 3, square J: the arm at its home pose, against course_lib's own computation from MuJoCo."""
    plant = free_arm()
    model, q = plant.true_model, plant.home
    J, M = model.jacobian(q), model.mass_matrix(q)
    judge_task_space_inertia(task_space_inertia,
                             [(J, M, "task_space_inertia(J, M) of the arm at its home pose (kg)",
                               "Lambda = inv(J @ inv(M) @ J.T).")],
                             _table([((J, M), model.task_space_inertia(q))]), {})


@exercise.check
def check_task_space_inertia_redundant(task_space_inertia):
    """Exercise 3, n x m J with n < m: one task direction of a 2-joint robot, and a 3-joint planar robot."""
    cases = redundant_cases([(J, M) for J, M, _ in SELF_CHECK_REDUNDANT])
    law = _table([((np.asarray(J, float), np.asarray(M, float)), np.asarray(L, float))
                  for J, M, L in SELF_CHECK_REDUNDANT])
    judge_task_space_inertia(task_space_inertia, cases, law, {})


@exercise.check
def check_stiffness(impedance_controller):
    """Exercise 4, stiffness: the static law at two known states at rest (an internal model that is not the
    arm), then 5 N pushes along x and z at x_r = [0.6, 0.1] m: K_d must come back within 5 %."""
    judge_stiffness(impedance_controller, [(SELF_CHECK_K_D, SELF_CHECK_B_D, SELF_CHECK_X_R, 5.0)], virtual_force,
                    course_code(), SELF_CHECK_MODEL, SELF_CHECK_STATES)


@exercise.check
def check_force_step(impedance_controller):
    """Exercise 4, dynamics: the whole law at two known moving states, then a [3, 4] N force step whose
    overshoot and settling time along the force must match the promised model."""
    judge_force_step(impedance_controller, [(SELF_CHECK_K_D, SELF_CHECK_B_D, SELF_CHECK_X_R, SELF_CHECK_FORCE)],
                     virtual_force, course_code(), SELF_CHECK_MODEL, SELF_CHECK_STATES)


@exercise.check
def check_impedance_tf(impedance_tf):
    """Exercise 5 (a): m_d = 1 kg, b_d = 40 N·s/m, k_d = 400 N/m at ω = 10 rad/s."""
    judge_impedance_tf(impedance_tf, SELF_CHECK_IMPEDANCE, {})


@exercise.check
def check_damping_for_band(damping_for_band):
    """Exercise 5 (b): a one-decade band for 1 kg and 400 N/m, a two-decade one for 2 kg and 800 N/m."""
    judge_damping_for_band(damping_for_band, list(SELF_CHECK_BANDS), lambda *case: SELF_CHECK_BANDS[case], {},
                           hint="A band n decades wide has crossovers whose ratio (b_d/m_d)/(k_d/b_d) is 10^n.")
