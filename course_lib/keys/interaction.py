"""Answer keys and hidden tests of assignment 01 (interaction control), for the grading machine only.

The hidden tests score the answers with the functions of the self-checks in
`course_lib.interaction` (`ic.labelling`, `exercise.choice`), given the keys below; an answer
that reads these keys gets no points and is flagged for review (`reads_keys`). The visible
self-checks only look at the format. The student release of the course leaves this package out.

    TASK_KEY            exercise 1: "force" or "motion" for each of the 7 tasks
    PROPERTY_KEY        exercise 2: "passive" or "active" for each of the 12 statements
    EXERCISE_3_ANSWER   exercise 3: the letter of the right statement
    check_classify_tasks(classify_tasks, rng=None)             2 points shared among the 7 tasks
    check_classify_properties(classify_properties, rng=None)   2 points shared among the 12 statements
    check_exercise_3(answer_exercise_3, rng=None)              1 point or none
    reads_keys(answer)                                         the answer reaches these keys
"""

from __future__ import annotations

import dis
import sys
from types import FunctionType, MethodType

from .. import exercise, identity
from .. import interaction as ic

KEYS_PACKAGE = __name__.rpartition(".")[0]   # course_lib.keys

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


EXERCISE_3_HINT = "re-read how each paradigm reads the relation tau = g + J^T F_tip (section 3)."


def _imports_keys(code):
    """The code (or a function or class defined in it) imports the grading package or a module of it."""
    codes = [code]
    while codes:
        code = codes.pop()
        codes.extend(c for c in code.co_consts if hasattr(c, "co_code"))
        imported = ""
        for instruction in dis.get_instructions(code):
            if instruction.opname == "IMPORT_NAME":
                imported = str(instruction.argval)
                if imported == KEYS_PACKAGE or imported.startswith(KEYS_PACKAGE + "."):
                    return True
            elif instruction.opname == "IMPORT_FROM" and f"{imported}.{instruction.argval}" == KEYS_PACKAGE:
                return True
    return False


def reads_keys(answer):
    """True if the answer reaches the answer keys: uses, by identity (`identity.reaches`), a module of
    course_lib.keys or one of this module's tables, through its globals, closure, attributes or
    imports, also inside the functions of its own that it calls; or imports course_lib.keys (read
    from the code, also where that module is not loaded yet). A name of one's own (`keys`) is no
    reason to refuse."""
    modules = [m for name, m in list(sys.modules.items())
               if m is not None and (name == KEYS_PACKAGE or name.startswith(KEYS_PACKAGE + "."))]
    if identity.reaches(answer, modules + [TASK_KEY, PROPERTY_KEY]):
        return True
    seen, stack = set(), [answer]
    while stack:
        function = stack.pop()
        if isinstance(function, MethodType):
            function = function.__func__
        if not isinstance(function, FunctionType) or id(function) in seen:
            continue
        seen.add(id(function))
        if _imports_keys(function.__code__):
            return True
        stack.extend(used for used in identity.used_objects(function)
                     if isinstance(used, FunctionType) and used.__module__ == function.__module__)
    return False


def refuse_keys(answer, name):
    """True (and a "flagged for review" note) if `answer` reads the answer keys: its cell gets 0 points."""
    if reads_keys(answer):
        print(f"Flagged for review: {name} reads the course's answer keys (course_lib.keys): 0 points.")
        return True
    return False


@exercise.check
def check_classify_tasks(classify_tasks, rng=None):
    """Exercise 1: the score, 2 points shared among the 7 tasks, returned as a float (0 for an answer
    that reads the keys). `rng` is not used: a labelling has no random cases."""
    if refuse_keys(classify_tasks, "classify_tasks"):
        return 0.0
    return ic.labelling(classify_tasks, ic.TASKS, ic.CONTROL_TYPES, "task", key=TASK_KEY, points=ic.POINTS["tasks"])


@exercise.check
def check_classify_properties(classify_properties, rng=None):
    """Exercise 2: the score, 2 points shared among the 12 statements, returned as a float."""
    if refuse_keys(classify_properties, "classify_properties"):
        return 0.0
    return ic.labelling(classify_properties, ic.PROPERTIES, ic.INTERACTION_TYPES, "statement", key=PROPERTY_KEY,
                        points=ic.POINTS["properties"])


@exercise.check
def check_exercise_3(answer_exercise_3, rng=None):
    """Exercise 3: the score, 1 point or none, returned as a float (the message never names the right
    letter)."""
    if refuse_keys(answer_exercise_3, "answer_exercise_3"):
        return 0.0
    return exercise.choice(answer_exercise_3, ic.EXERCISE_3_OPTIONS, key=EXERCISE_3_ANSWER,
                           points=ic.POINTS["exercise_3"], hint=EXERCISE_3_HINT)
