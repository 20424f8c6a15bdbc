"""Answer keys and reference answers of the graded exercises, one module per assignment module.

Only the hidden tests read these (through the assignment modules' `check_<exercise>`
functions with an `rng`); the visible self-checks never do. The student release of the
course leaves this package out.
"""
