"""Answer keys of assignment 01 (interaction control), for its hidden tests only.

`course_lib.interaction`'s checks read these when they are given an `rng` (the hidden
tests); the visible self-checks only look at the format. The student release of the
course leaves this package out.

    TASK_KEY            exercise 1: "force" or "motion" for each of the 7 tasks
    PROPERTY_KEY        exercise 2: "passive" or "active" for each of the 12 statements
    EXERCISE_3_ANSWER   exercise 3: the letter of the right statement
"""

TASK_KEY = {
    "peg-in-hole assembly": "force",
    "surface polishing": "force",
    "human handshaking robot": "force",
    "wiping a table or window": "force",
    "pick-and-place in free space": "motion",
    "3D printing": "motion",
    "flying a drone for inspection": "motion",
}

PROPERTY_KEY = {
    "does not measure force": "passive",
    "simple and inexpensive": "passive",
    "performance limited by mechanical design": "passive",
    "cannot adapt the trajectory, only tolerates small deviations": "passive",
    "deforms passively under contact": "passive",
    "fast response but limited adaptability": "passive",
    "cannot guarantee prevention of high contact forces": "passive",
    "measures contact force and moment with sensors": "active",
    "uses feedback to actively regulate force": "active",
    "can be programmed for precise and variable force outputs": "active",
    "typically more complex and costly": "active",
    "slower due to sensing and computation": "active",
}

EXERCISE_3_ANSWER = "c"
