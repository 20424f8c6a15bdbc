"""Answer keys of assignment 04 (admittance control), read by the hidden tests
(`course_lib.keys.admittance.hidden`) and recorded for the self-checks (`corner_frequencies`)."""

#: Exercise 1: the outer loop reads the external force and shifts the motion the robot is asked to make.
OUTER_LOOP_ROLE = "b"

#: Exercise 2: a much larger b_d resists motion more and returns more slowly (still returns: k_d > 0).
LARGER_DAMPING = "d"


def corner_frequencies(M_d, B_d, K_d):
    """Exercise 5: where 1/K_d meets 1/(B_d w), and where 1/(B_d w) meets 1/(M_d w^2) (rad/s)."""
    return K_d / B_d, B_d / M_d


def choose_controller(k_wall, K_p, k_star):
    """Exercise 6: "admittance" when the contact loop's gain, the wall and the inner position
    loop in series, stays below the ringing threshold k_star; else "impedance"."""
    k_contact = 1.0 / (1.0 / k_wall + 1.0 / K_p)
    return "admittance" if k_contact < k_star else "impedance"
