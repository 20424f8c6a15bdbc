"""Answer keys of assignment 03 (impedance control), read by `course_lib.impedance`'s
hidden tests only (`check_<exercise>(answer, rng=...)`); the self-checks never need them."""

import math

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


def crossover_frequencies(m_d, b_d, k_d):
    """Exercise 5 (b): where k_d = b_d w and where b_d w = m_d w^2 (rad/s)."""
    return k_d / b_d, b_d / m_d
