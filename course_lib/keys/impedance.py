"""Answer keys of assignment 03 (impedance control), read by `course_lib.impedance`'s
hidden tests only (`check_<exercise>(answer, rng=...)`); the self-checks never need them."""

#: Exercise 1: the parameter to increase so that a tap jolts the tip less (the virtual inertia).
EXERCISE_1 = "c"


def cosine_impedance(A, omega, m_d):
    """Exercise 2: (k_d, b_d, phi) for which x = cos(omega t + phi) answers with A cos(omega t).

    The sine terms vanish only with b_d = 0 and phi = 0 (0 <= phi < pi); the cosine terms
    then give -m_d omega^2 + k_d = A.
    """
    return A + omega * omega * m_d, 0.0, 0.0


def crossover_frequencies(m_d, b_d, k_d):
    """Exercise 5 (b): where k_d = b_d w and where b_d w = m_d w^2 (rad/s)."""
    return k_d / b_d, b_d / m_d
