"""Answer keys of assignment 04 (admittance control), read by the hidden tests
(`course_lib.keys.admittance.hidden`) and recorded for the self-checks (`steady_force`)."""

#: Exercise 1: the outer loop reads the external force and shifts the motion the robot is asked to make.
OUTER_LOOP_ROLE = "b"

#: Exercise 2: a much larger b_d resists motion more and returns more slowly (still returns: k_d > 0).
LARGER_DAMPING = "d"


def target_for(compliance, w_spring_damper, w_damper_mass):
    """Exercise 5 (b): the target (M_d, B_d, K_d) whose |Y| is `compliance` (m/N) at low frequency and whose
    corners are at w_spring_damper = K_d / B_d and w_damper_mass = B_d / M_d (rad/s)."""
    K_d = 1.0 / compliance
    B_d = K_d / w_spring_damper
    return B_d / w_damper_mass, B_d, K_d


def steady_force(k_wall, K_p, K_d, gap):
    """Exercise 6: the steady force (N) of the admittance controller pressing on a wall whose contact
    point is `gap` m short of x_r: the target's spring K_d, the inner loop K_p and the wall k_wall in
    series, each carrying the same force (the target yields K_d⁻¹ f, the tip lags x_c by K_p⁻¹ f, the
    wall gives way k_wall⁻¹ f, and the three add up to the gap)."""
    return gap / (1.0 / K_d + 1.0 / K_p + 1.0 / k_wall)


def steady_force_variants(k_wall, K_p, K_d, gap):
    """Exercise 6's typical mistakes at these inputs: {what the student reads: the force it gives}."""
    return {
        "the target's spring alone, K_d × gap: the inner loop and the wall give way too": K_d * gap,
        "the inner loop's own give, K_p⁻¹ f, is missing": gap / (1.0 / K_d + 1.0 / k_wall),
        "the wall's own give, k_wall⁻¹ f, is missing": gap / (1.0 / K_d + 1.0 / K_p),
        "the target's spring K_d is missing: the outer loop's x_c yields too": gap / (1.0 / K_p + 1.0 / k_wall),
        "the springs are added as if side by side; one behind the other, their compliances add":
            gap * (K_d + K_p + k_wall),
    }
