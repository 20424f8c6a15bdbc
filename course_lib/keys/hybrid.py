"""Answer keys of assignment 06 (hybrid force/motion control), read only by the hidden tests of
`course_lib.hybrid` (`check_<exercise>(answer, rng=...)`); the self-checks never need them.

    CONSTRAINT_KEY   exercise 1: "natural" or "artificial" for the 12 components of each task's
                     contact frame (COURSE.md section 06, the lesson's frames)
    SUMMARY_KEY      exercise 4: the lesson's closing table, one label per scheme and column

The per-axis errors and the stroke controller are compared with `course_lib.laws`.
"""

_SPLIT = {  # task -> (natural, artificial), as in COURSE.md
    "sliding on a flat surface": ("vz wx wy fx fy mz", "vx vy wz fz mx my"),
    "peg in a hole": ("vx vy wx wy fz mz", "vz wz fx fy mx my"),
    "crank rotation": ("vx vz wx wy fy mz", "vy wz fx fz mx my"),
}

CONSTRAINT_KEY = {
    task: {**{c: "natural" for c in natural.split()}, **{c: "artificial" for c in artificial.split()}}
    for task, (natural, artificial) in _SPLIT.items()
}

SUMMARY_KEY = {
    "position": {"work space": "task space", "measured variables": "position",
                 "applied situations": "free motion", "control objectives": "desired position"},
    "force": {"work space": "task space", "measured variables": "contact force",
              "applied situations": "constrained motion", "control objectives": "desired contact force"},
    "impedance": {"work space": "task space", "measured variables": "position, contact force",
                  "applied situations": "all kinds of motion", "control objectives": "impedance"},
    "hybrid": {"work space": "position subspace, force subspace", "measured variables": "position, contact force",
               "applied situations": "all kinds of motion",
               "control objectives": "desired position, desired contact force"},
}
