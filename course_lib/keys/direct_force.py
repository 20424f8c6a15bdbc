"""Answer key of assignment 05 (direct force control), read only by the hidden tests of
`course_lib.direct_force` (the exercises' laws are compared with `course_lib.laws`)."""

# Exercise 4, why x_com ends beyond the foot: the notebook's inner loop is PD, so it needs the
# lead f_d / K_p^in to push; a PID inner loop's integral would push instead, with x_com = x.
INNER_LOOP_QUESTION = "b"


def command_beyond_wall(f_d, k_w, K_in):
    """Exercise 3: at the steady state the wall is pushed in by f_d / k_w (the foot, x, is there)
    and the PD inner loop pushes with K_in (x_com - x) = f_d: x_com - x_wall = f_d / k_w + f_d / K_in (m)."""
    return f_d / k_w + f_d / K_in


def command_beyond_wall_mistakes(f_d, k_w, K_in):
    """(value, what went wrong) of the usual wrong predictions, for the hidden test's messages."""
    return [
        (f_d / k_w, "that is only how far the yielding wall lets the foot in, f_d / k_w; the command is further "
                    "still, by the lead the inner loop needs to push with f_d."),
        (f_d / K_in, "that is only the inner loop's lead x_com - x = f_d / K_in; the foot itself is already "
                     "f_d / k_w beyond the unloaded surface."),
        (f_d / (k_w + K_in), "the wall and the inner loop are not springs side by side (f_d / (k_w + K_in)): the "
                             "force goes through both, one after the other, and their displacements add."),
        (f_d / k_w - f_d / K_in, "the command is beyond the foot, not short of it: the inner loop pushes down "
                                 "only while x_com > x."),
        (0.005 + f_d / k_w + f_d / K_in, "that is measured from the leg's zero, x = 0; measure from the "
                                         "unloaded wall surface (5 mm further down)."),
        (1000 * (f_d / k_w + f_d / K_in), "that is in mm: return metres."),
    ]
