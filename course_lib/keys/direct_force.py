"""Answer key of assignment 05 (direct force control), read only by the hidden tests of
`course_lib.direct_force` (the exercises' laws are compared with `course_lib.laws`)."""

# Exercise 3, why the command ends beyond the wall: the inner loop needs the lead f_d / K_p to
# push, and the yielding wall lets the foot in by f_d / k_w.
COMMAND_BEYOND_WALL = "b"
