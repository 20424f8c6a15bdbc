"""Assignment 03 (impedance control) on the grading side: the answer keys, the random inputs of the
hidden tests and the hidden tests themselves, `check_<exercise>(answer, rng=None)`.

Each hidden test draws its random cases (from `rng`, or the student's seeded generator while
grading), and calls the judge of `course_lib.impedance` that the self-check calls, with the
exercise's law itself (`course_lib.keys.laws`, the keys below) and refusing the course's code
and these keys by identity. The notebook's hidden regions call them:

    from course_lib.keys import impedance as hidden
    hidden.check_stiffness(impedance_controller)
"""

from __future__ import annotations

import math

import numpy as np

from .. import exercise
from .. import impedance as imp
from . import laws as keys_laws

#: Exercise 1: the parameter to increase so that a tap jolts the tip less (the virtual inertia).
EXERCISE_1 = "c"


def cosine_impedance(A, omega, m_d):
    """Exercise 2 (b): one passive (k_d, b_d, phi) for which x = cos(omega t + phi) answers with A cos(omega t).

    The solutions are a family, k_d = m_d omega^2 + A cos(phi), b_d = -A sin(phi) / omega; this is
    its undamped member phi = 0 (the lesson's). The check accepts any member with b_d >= 0, k_d >= 0.
    """
    return A + omega * omega * m_d, 0.0, 0.0


def cosine_impedance_for_phase(A, omega, m_d, phi):
    """Exercise 2 (c): the one (k_d, b_d) for a given phase phi (-pi/2 <= phi <= 0)."""
    return m_d * omega * omega + A * math.cos(phi), -A * math.sin(phi) / omega


def damping_for_band(m_d, k_d, decades):
    """Exercise 5 (b): the b_d whose crossovers k_d/b_d and b_d/m_d are `decades` decades apart:
    (b_d/m_d)/(k_d/b_d) = b_d^2/(m_d k_d) = 10^decades (N·s/m)."""
    return math.sqrt(10.0 ** decades * m_d * k_d)


_damping_for_band = damping_for_band   # the key, where a hidden test's parameter has its name


def band_mistakes(m_d, k_d, decades):
    """Exercise 5 (b): the typical wrong b_d at these inputs, with what each one is."""
    right = damping_for_band(m_d, k_d, decades)
    return [(10.0 ** decades * math.sqrt(m_d * k_d),
             "That b_d is 10^n sqrt(m_d k_d): the crossovers' ratio grows with b_d squared, so b_d grows only "
             "by a factor sqrt(10) per decade of band."),
            (math.sqrt(m_d * k_d), "That is the damping where the band just closes (zero decades wide)."),
            (math.sqrt(decades * m_d * k_d),
             "A band n decades wide spans a frequency ratio of 10^n, not n."),
            (-right, "A damper needs b_d > 0.")]


def refused(*laws):
    """{label: object} a hidden test refuses: these keys, the laws of `course_lib.keys.laws` named
    and, for the controller, the course's own code."""
    out = {f"course_lib.keys.laws.{name}": getattr(keys_laws, name) for name in laws}
    out.update({f"{__name__}.{f.__name__}": f for f in (cosine_impedance, cosine_impedance_for_phase,
                                                        damping_for_band)})
    return out


# --- random inputs --------------------------------------------------------------------------------
def cosine_cases(rng):
    """Exercise 2 (b): 5 random (A, omega, m_d)."""
    return [(float(rng.uniform(0.5, 5.0)), float(rng.uniform(1.0, 30.0)), float(rng.uniform(0.0, 2.0)))
            for _ in range(5)]


def phase_cases(rng):
    """Exercise 2 (c): 5 random (A, omega, m_d, phi), -π/2 <= φ < 0."""
    return [(float(rng.uniform(0.5, 5.0)), float(rng.uniform(1.0, 30.0)), float(rng.uniform(0.0, 2.0)),
             float(rng.uniform(-math.pi / 2, -0.05))) for _ in range(5)]


def random_mass_matrix(rng, m):
    """A symmetric positive definite m x m mass matrix."""
    R = rng.normal(size=(m, m))
    return R @ R.T + np.diag(rng.uniform(0.5, 2.0, m))


def away_from_one(rng, spread, gap):
    """A factor in [1 - spread, 1 - gap] or [1 + gap, 1 + spread]: clearly not 1."""
    return float(1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(gap, spread))


def rotated(rng, low, high, ratio):
    """A symmetric positive definite 2x2 matrix R diag(l, r l) R^T that is clearly not diagonal:
    its eigenvalues differ by the factor r in `ratio` and R turns by 22.5° to 67.5° (mod 90°),
    so every off-diagonal entry is at least 0.35 (r - 1) / r of the largest entry."""
    angle = rng.uniform(np.pi / 8, 3 * np.pi / 8) + rng.choice([0.0, np.pi / 2])
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    small = rng.uniform(low, high)
    return R @ np.diag([small, small * rng.uniform(*ratio)]) @ R.T


def draw_target(rng):
    """Random `(K_d, B_d, x_r)` of the hidden tests: stiffness 250-1000 N/m and damping
    9-34 N·s/m (eigenvalues), both full matrices (off-diagonal >= 15 % of the largest entry),
    x_r in the arm's comfortable workspace."""
    K_d = rotated(rng, 250.0, 420.0, (1.8, 2.4))
    B_d = rotated(rng, 9.0, 14.0, (1.8, 2.4))
    x_r = [float(rng.uniform(0.45, 0.7)), float(rng.uniform(-0.2, 0.2))]
    return K_d, B_d, x_r


def draw_model(rng):
    """The options of `plant.internal_model` for the direct calls: other masses and link lengths."""
    return {"mass_scale": (away_from_one(rng, 0.4, 0.15), away_from_one(rng, 0.4, 0.15)),
            "l1": 0.5 * away_from_one(rng, 0.12, 0.05), "l2": 0.5 * away_from_one(rng, 0.12, 0.05)}


def draw_states(rng):
    """Three joint offsets from the pose of x_r, and three joint velocities (used while moving)."""
    offsets = [rng.uniform(0.03, 0.1, 2) * rng.choice([-1.0, 1.0], 2) for _ in range(3)]
    speeds = [rng.uniform(0.3, 1.0, 2) * rng.choice([-1.0, 1.0], 2) for _ in range(3)]
    return offsets, speeds


def impedance_cases(rng, count):
    """Exercise 5: `count` random (m_d, b_d, k_d, omega)."""
    return [(float(rng.uniform(0.1, 5.0)), float(rng.uniform(1.0, 100.0)), float(rng.uniform(10.0, 3000.0)),
             np.sort(rng.uniform(0.01, 1000.0, 6))) for _ in range(count)]


# --- the hidden tests -------------------------------------------------------------------------------
@exercise.check
def check_exercise_1(answer, rng=None):
    """Exercise 1, 1 point: the letter, scored."""
    return exercise.choice(answer, imp.EXERCISE_1_OPTIONS, key=EXERCISE_1, points=1, hint=imp.EXERCISE_1_HINT)


@exercise.check
def check_cosine_impedance(cosine_impedance, rng=None):
    """Exercise 2 (b), 1 point: 5 random (A, omega, m_d); any passive answer that satisfies the equation."""
    rng = exercise.hidden_rng(rng)
    imp.judge_cosine_impedance(cosine_impedance, cosine_cases(rng), refused())
    print("Your impedance is right (and passive) for random A, omega and m_d.")


@exercise.check
def check_cosine_phase(cosine_impedance_for_phase, rng=None):
    """Exercise 2 (c), 1 point: 5 random (A, omega, m_d) and -π/2 <= φ < 0."""
    rng = exercise.hidden_rng(rng)
    imp.judge_cosine_phase(cosine_impedance_for_phase, phase_cases(rng), refused())
    print("(k_d, b_d) are right for random A, omega, m_d and phi.")


@exercise.check
def check_task_space_inertia_square(task_space_inertia, rng=None):
    """Exercise 3, 1 point: square Jacobians, 3 random matrices and the arm at 3 random poses."""
    rng = exercise.hidden_rng(rng)
    cases = []
    for _ in range(3):
        J, M = rng.normal(size=(2, 2)) + 2 * np.eye(2), random_mass_matrix(rng, 2)
        cases.append((J, M, f"task_space_inertia(J, M) for J = {imp.rounded(J)}, M = {imp.rounded(M)}",
                      "Lambda = (J M^-1 J^T)^-1, not J M J^T."))
    model = imp.free_arm().true_model
    for _ in range(3):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(0.3, 2.8) * rng.choice([-1, 1])])
        cases.append((model.jacobian(q), model.mass_matrix(q), f"task_space_inertia of the arm at q = "
                      f"{imp.rounded(q)} rad", "Lambda = (J M^-1 J^T)^-1."))
    imp.judge_task_space_inertia(task_space_inertia, cases, keys_laws.task_space_inertia,
                                 refused("task_space_inertia"))
    print("Lambda is right for square Jacobians.")


@exercise.check
def check_task_space_inertia_redundant(task_space_inertia, rng=None):
    """Exercise 3, 1 point: random n x m Jacobians with n <= m (2x3, 1x2, 2x4, 3x3)."""
    rng = exercise.hidden_rng(rng)
    pairs = [(rng.normal(size=(n, m)), random_mass_matrix(rng, m)) for n, m in ((2, 3), (1, 2), (2, 4), (3, 3))]
    imp.judge_task_space_inertia(task_space_inertia, imp.redundant_cases(pairs), keys_laws.task_space_inertia,
                                 refused("task_space_inertia"))
    print("Lambda is right for non-square Jacobians.")


#: Exercise 4's simulated cases per graded cell (each a run of the arm per axis pushed or stepped)
CONTROLLER_CASES = 1


def _controller_refused():
    return {**imp.course_code(), **refused("impedance_force")}


def _push(rng):
    """A 3-8 N push along x and z in turn (the stiffness is measured from both)."""
    return float(rng.uniform(3.0, 8.0))


def _force_step(rng):
    """A 3-8 N force step in a random direction."""
    direction = rng.uniform(0, 2 * np.pi)
    return rng.uniform(3.0, 8.0) * np.array([np.cos(direction), np.sin(direction)])


def _controller_check(judge, impedance_controller, rng, force, passed):
    """One random full K_d, B_d, x_r with `force(rng)`, a random internal model and random states,
    judged by `judge` with the law itself (its direct calls tell a wrong law; one simulated run
    measures what the law does); `passed` is printed when it passes."""
    rng = exercise.hidden_rng(rng)
    cases = [(*draw_target(rng), force(rng)) for _ in range(CONTROLLER_CASES)]
    judge(impedance_controller, cases, keys_laws.impedance_force, _controller_refused(), draw_model(rng),
          draw_states(rng))
    print(passed)


@exercise.check
def check_stiffness(impedance_controller, rng=None):
    """Exercise 4, stiffness (2 points): a random full K_d, B_d, x_r with 3-8 N pushes, a random
    internal model and random states at rest."""
    _controller_check(imp.judge_stiffness, impedance_controller, rng, _push,
                      "The static law is right, and the steady stiffness is K_d within 5 %.")


@exercise.check
def check_force_step(impedance_controller, rng=None):
    """Exercise 4, dynamics (2 points): a random full K_d, B_d, x_r with a 3-8 N force step in a random
    direction, a random internal model and random moving states."""
    _controller_check(imp.judge_force_step, impedance_controller, rng, _force_step,
                      "The whole law is right, and the force-step response matches the promised model.")


@exercise.check
def check_impedance_tf(impedance_tf, rng=None):
    """Exercise 5 (a), 1 point: Z(s) for 3 random m_d, b_d, k_d, compared at 6 random frequencies."""
    rng = exercise.hidden_rng(rng)
    imp.judge_impedance_tf(impedance_tf, impedance_cases(rng, 3), refused())
    print("Z(s) is right for random parameters.")


@exercise.check
def check_damping_for_band(damping_for_band, rng=None):
    """Exercise 5 (b), 1 point: the damping of a band 0.3 to 2.5 decades wide for 5 random m_d and k_d."""
    rng = exercise.hidden_rng(rng)
    cases = [(float(rng.uniform(0.1, 5.0)), float(rng.uniform(10.0, 3000.0)), float(rng.uniform(0.3, 2.5)))
             for _ in range(5)]
    imp.judge_damping_for_band(damping_for_band, cases, _damping_for_band, refused(), mistakes=band_mistakes,
                               hint="The band's width in decades is log10 of the crossovers' ratio.")
    print("The damping gives the damper band asked for, for random parameters.")
