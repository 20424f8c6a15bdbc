"""How every assignment writes a check: one decorator, one refusal, one table of wrong variants.

A check judges one graded cell. The self-check (in the assignment's package, shipped to
students) and the hidden test (in `course_lib.keys`, on the grading machine only) share one
*judge*: a function that takes the answer, the cases to try and the law to compare with. The
self-check passes the lesson's fixed inputs and the recorded law (`course_lib.recorded`); the
hidden test passes random cases and the law itself. So the answers depend on the course, never
the reverse.

    @exercise.check
    def judge_joint_torques(joint_torques, cases, law, refused):
        for J, F, g in cases:
            where = f"joint_torques(J={shown(J)}, F={shown(F)})"
            got = checks.call(joint_torques, J, F, name="joint_torques")
            exercise.refuse(where, joint_torques, refused, "Write tau = g + J^T F yourself.")
            exercise.expect(where, got, law(J, F, g), variants=[(J @ F, "returned J @ F: ...")])

    check(function)                       decorator: the guard before and after, stubs and stopped runs explained
    fail(message, code=None)              put back what student code changed, then fail with `message` (and its code)
    complain(message, code="format")      a format problem: fails, or only prints while nbgrader autogrades
    simulated(where, run, *args, hint=)   run a simulation of the student's code; its failures become a check's
    refuse(where, answer, refused, task)  0 points if the answer is, or runs, the course's own code (by identity)
    watched_call(function, refused, *args)   call the student; which of `refused` ran inside (for refuse's ran=)
    construct(name, factory, *args, ...)  the student's controller object: refused, callable, reset once
    transfer_function_values(...)        the student's Y(s) or Z(s), checked to be one, at the frequencies given
    expect(where, got, expected, variants=...)   numbers; a typical mistake is named instead of "expected ..."
    diagnose(got, variants)               the message of the first wrong variant `got` agrees with, or None
    diagnosis(got, variants)              the same as (code, message), or None
    diagnosis_code(text)                  a stable slug of a likely cause ("the force has the wrong sign ...")
    diagnosis_of(text)                    the code in a failure's text (its "[diagnosis: ...]" line), or None
    choice(answer, options, key=None)     a multiple-choice cell: its form (self-check) or its score (key given)
    graded_later()                        a self-check that saw only the form says so (Validate lists its cell)
    hidden_rng(rng)                       a hidden test's random inputs: `rng`, or the student's seeded generator
    standing({label: self_check, ...})    per exercise: checked and right, format only — graded later, or not done

Diagnosis codes. Every failure of a check ends with one line `[diagnosis: <code>]`, a short stable slug
that `instructor/stats.py` counts (it never reads the prose): the code of the `diagnose`/`expect` table
entry that matched (a third element of the entry, else the slug of the table's key when the entry's
message is a value of a dict of the judge's module, e.g. VARIANT_MESSAGES["force_sign"] -> force-sign,
else `diagnosis_code` of the message), `fail(..., code=...)`'s own, the slug of the cause a judge names
after "Likely cause: " in its message, or one of NOT_ATTEMPTED (a stub),
ERROR (the student's code raised), SIMULATION_STOPPED, FORMAT (a `complain`) and WRONG (any other
failure). A multiple-choice cell scored 0 prints `[diagnosis: chose-<letter>]` (or invalid-choice) on
stdout. Nothing of it goes to stderr (nbgrader scores a test cell with stderr 0).
"""

from __future__ import annotations

import functools
import re
import sys

from . import checks
from .checks import CheckFailed
from .identity import reaches
from .sim import SimulationError

__all__ = ["check", "fail", "complain", "simulated", "refuse", "watched_call", "construct", "transfer_function_values",
           "expect", "diagnose", "diagnosis", "diagnosis_code", "diagnosis_of", "choice", "hidden_rng", "graded_later",
           "standing", "STANDING_WORDS"]

STUB = "`raise NotImplementedError()`"
#: the diagnosis codes of failures that no table names
NOT_ATTEMPTED, WRONG, ERROR, FORMAT = "not-attempted", "wrong", "error", "format"
SIMULATION_STOPPED = "simulation-stopped"
#: how a failure's text carries its code: one last line, harmless for the student to read
DIAGNOSIS_LINE = "[diagnosis: {}]"
#: how a judge that diagnoses by itself (not with `diagnose`) introduces the cause it found
LIKELY_CAUSE = "Likely cause: "
DIAGNOSIS_PATTERN = re.compile(r"^\[diagnosis: ([a-z0-9][a-z0-9-]*)\]\s*$", re.MULTILINE)
#: a number as a message prints it (-0.00023, 6e-05, 1.5E+03, inf, nan): never part of a code
_NUMBER = re.compile(r"(?<![a-z_])[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|inf|nan)(?![a-z_])", re.IGNORECASE)
_SLUG_SKIP = {"the", "a", "an", "is", "are", "it", "its", "of", "to", "in", "on", "and", "with", "your", "you",
              "that", "this", "be", "as", "by", "for", "was"}
graded_later = checks.graded_later

#: What the standing says of a self-check, by what it found when it last ran in this kernel.
STANDING_WORDS = {"right": "checked and right (on the self-check's own cases)",
                  "format": "format only \u2014 graded later",
                  "failed": "not done (its self-check fails)",
                  None: "not done (its self-check has not run)"}
_standing = {}        # "module.name" of a self-check (the outermost check of a call) -> "right", "format", "failed"
_depth = [0]          # how many checks are running, one inside the other
_diagnosed = [None]   # (code, message) of the table entry the last `diagnose` of this check matched


def diagnosis_code(text, words=5):
    """A stable slug of a likely cause: its first clause (up to ": ", "; ", ", " or ". "), lower case, numbers,
    symbols and small words left out, at most `words` words joined by "-" ("the force has the wrong
    sign: ..." -> "force-has-wrong-sign"; the same for every student whatever numbers the text holds)."""
    clause = re.split(r"[:;,]\s|\.\s|\.$|\s\(", str(text).strip(), maxsplit=1)[0]
    clause = _NUMBER.sub(" ", re.sub(r"['\u2019]s\b", "", clause.lower()))     # 6e-05 is a number, not the word "e"
    found = [w for w in re.findall(r"[a-z]+", clause) if w not in _SLUG_SKIP]
    return "-".join(found[:words]) or WRONG


def diagnosis_of(text):
    """The diagnosis code a failure's text carries (its last "[diagnosis: ...]" line), or None."""
    found = DIAGNOSIS_PATTERN.findall(str(text))
    return found[-1] if found else None


def _coded(error, code):
    """`error` (a CheckFailed) with its diagnosis code: attribute `diagnosis` and the text's last line."""
    if getattr(error, "diagnosis", None) is None:
        error.diagnosis = code
        text = BaseException.__str__(error)
        if diagnosis_of(text) is None:
            error.args = (f"{text}\n{DIAGNOSIS_LINE.format(code)}",) + tuple(error.args[1:])
    return error


def _uncoded_code(error):
    """The code of a failure raised without one: what the student's code raised, if it did."""
    cause = error.__cause__ or error.__context__
    if isinstance(cause, NotImplementedError):
        return NOT_ATTEMPTED
    if isinstance(cause, Exception) and not isinstance(cause, AssertionError):
        return ERROR
    return WRONG


def fail(message, code=None):
    """Put back what student code may have changed (and flag tampering), then fail with `message`
    and the diagnosis code `code` (a slug; none given: the code of the table entry `diagnose` matched
    in this check, if `message` tells its message; else the slug of what follows "Likely cause: " in
    `message`; else WRONG)."""
    checks.finish()
    if code is None and _diagnosed[0] is not None and _diagnosed[0][1] in str(message):
        code = _diagnosed[0][0]
    if code is None and LIKELY_CAUSE in str(message):       # a judge that names the cause in its own words
        code = diagnosis_code(str(message).split(LIKELY_CAUSE, 1)[1])
    raise _coded(CheckFailed(message), code or WRONG)


def complain(message, code=FORMAT):
    """A problem of form (a missing label, a letter that is not offered): a failed check for the
    student, but only a printed note while nbgrader autogrades, so that the hidden test, not the
    self-check, decides the points of a partly scored cell."""
    checks.finish()
    try:
        checks._complain(message)
    except CheckFailed as error:
        raise _coded(error, code) from None


def check(function):
    """Decorate every check and judge: the guard runs before the check and after it (pass or
    fail), and a student's stub that still raises NotImplementedError, met anywhere in the check,
    becomes the course's one message for it."""
    name = f"{function.__module__}.{function.__qualname__}"

    @functools.wraps(function)
    def checked(*args, **kwargs):
        outermost, done = _depth[0] == 0, False
        if outermost:
            checks._format_only[0] = False
            _diagnosed[0] = None
        _depth[0] += 1
        try:
            checks.finish()
            try:
                result = function(*args, **kwargs)
            except NotImplementedError:
                fail(f"Your code still raises NotImplementedError. Hint: replace the line {STUB} with your answer.",
                     code=NOT_ATTEMPTED)
            except SimulationError as error:
                if isinstance(error.__cause__, NotImplementedError):
                    fail(f"Your controller still raises NotImplementedError. Hint: replace the line {STUB} with "
                         f"your code.", code=NOT_ATTEMPTED)
                fail(f"The simulation of your code stopped: {error}", code=_stopped_code(error))
            checks.finish(scoring=True)
            done = True
            return result
        except CheckFailed as error:
            raise _coded(error, _uncoded_code(error))
        finally:
            _depth[0] -= 1
            if outermost:
                _standing[name] = ("format" if checks._format_only[0] else "right") if done else "failed"
    checked.course_check = name
    return checked


def standing(exercises):
    """Print, per exercise, what its self-check found when it last ran in this kernel: "checked and
    right" (on the self-check's own cases; the hidden tests still grade it), "format only — graded
    later" (a labelling or a letter: only its form can be checked before grading) or "not done" (the
    self-check fails, or has not run). `exercises` is {label: self-check}, e.g. {"Exercise 1":
    ic.check_classify_tasks}; the last cell of every notebook calls it. Grades
    nothing; returns {label: "right" | "format" | "failed" | None}."""
    found = {}
    for label, self_check in dict(exercises).items():
        name = getattr(self_check, "course_check", None)
        if name is None:
            raise TypeError(f"standing: {label!r} is not a course self-check (one decorated with @exercise.check)")
        found[label] = _standing.get(name)
    width = max([len(label) for label in found] + [8])
    lines = ["Your standing, from the self-checks as you last ran them (nothing here is a grade):"]
    lines += [f"  {label:<{width}}  {STANDING_WORDS[state]}" for label, state in found.items()]
    if any(state == "format" for state in found.values()):
        lines.append("Format only: a self-check cannot tell a right label or letter from a wrong one; the hidden "
                     "tests score it when your work is graded.")
    print("\n".join(lines))
    return found


def _stopped_code(error):
    """A stopped simulation's code: ERROR when the student's code raised, else SIMULATION_STOPPED."""
    cause = error.__cause__
    return ERROR if isinstance(cause, Exception) and not isinstance(cause, SimulationError) else SIMULATION_STOPPED


def simulated(where, run, *args, hint="", **kwargs):
    """`run(*args, **kwargs)`, a simulation of the student's code. A stopped run fails the check
    with `where`, what stopped it and `hint`; a stub with the course's message for it."""
    try:
        return run(*args, **kwargs)
    except SimulationError as error:
        if isinstance(error.__cause__, NotImplementedError):
            fail(f"{where}: your controller still raises NotImplementedError. Hint: replace the line {STUB} "
                 f"with your code.", code=NOT_ATTEMPTED)
        fail(f"{where}: the simulation stopped. {error}" + (f" Hint: {hint}" if hint else ""),
             code=_stopped_code(error))
    finally:
        checks.finish()


def refuse(where, answer, refused, task, ran=()):
    """Fail (0 points for the cell) if `answer` is, or runs, one of `refused` ({label: object, or a
    list of objects named together}: the course's or MuJoCo's own implementation of what the exercise
    asks for). Judged by identity (`identity.reaches`: what the answer's code names) and, with `ran`
    (from `watched_call`), by what ran inside the call: a helper of the student's own that shares a
    name is never refused."""
    found = [label for label, target in refused.items()
             if label in ran or reaches(answer, list(target) if isinstance(target, (list, tuple)) else [target])]
    if found:
        fail(f"{where} runs {' and '.join(found)}, the course's (or MuJoCo's) own implementation: 0 points for "
             f"this part. {task} Helper functions of your own are fine, whatever their names.")


def construct(name, factory, *args, refused, task, usage, call_name=None):
    """The student's controller (or law object) `factory(*args)`: 0 points if it is the course's own
    (`refuse`), a failed check if it cannot be called as `usage` (e.g. "controller(state, model)"),
    and reset once if it has a `reset()`. `name` is how messages show the call."""
    made = checks.call(factory, *args, name=call_name or name)
    refuse(name, made, refused, task)
    if not callable(made):
        fail(f"{name} should make an object you can call as {usage}, got a {type(made).__name__}.")
    if callable(getattr(made, "reset", None)):
        checks.call(made.reset, name=f"{name}.reset")
    return made


def transfer_function_values(name, make_tf, args, omega, call_name):
    """What the student's `make_tf(*args)` returns, checked to be a one-input, one-output, continuous-time
    `control.TransferFunction`, evaluated at the frequencies `omega` (rad/s): complex values. (python-control
    is imported here, when a check needs it, not by every assignment; the guard watches it once the
    notebook has imported it.)"""
    import control
    import numpy as np

    tf = checks.call(make_tf, *args, name=call_name)
    checks.check_siso_tf(name, tf, control.TransferFunction)
    response = control.frequency_response(tf, omega)
    return response.magnitude.ravel() * np.exp(1j * response.phase.ravel())


def watched_call(function, refused, *args, name=None):
    """`checks.call(function, *args)`, and the labels of the `refused` objects that ran inside it
    (Python functions by their code, C functions such as MuJoCo's by identity): for `refuse(...,
    ran=...)`, where the course's code is reached only at run time (a plant built inside the answer,
    `cl.planar_arm().true_model.jacobian(q)`), which the answer's own code does not name."""
    codes = {getattr(obj, "__code__", None): label for label, obj in _objects(refused)}
    builtin = {id(obj): label for label, obj in _objects(refused) if not hasattr(obj, "__code__")}
    ran = []

    def watch(frame, event, arg):
        label = codes.get(frame.f_code) if event == "call" else builtin.get(id(arg)) if event == "c_call" else None
        if label is not None and label not in ran:
            ran.append(label)

    previous = sys.getprofile()
    sys.setprofile(watch)
    try:
        result = checks.call(function, *args, name=name)
    finally:
        sys.setprofile(previous)
    return result, ran


def _objects(refused):
    for label, target in refused.items():
        for obj in (target if isinstance(target, (list, tuple)) else [target]):
            yield label, getattr(obj, "__func__", obj)


def diagnose(got, variants, rtol=1e-6, atol=1e-9):
    """The message of the first (value, message) in `variants` that `got` agrees with: the value a
    typical mistake gives at these inputs, and what that mistake is. None if it is none of them.
    An entry may be (value, message, code); see `diagnosis` for the code a failure then carries."""
    found = diagnosis(got, variants, rtol=rtol, atol=atol)
    return None if found is None else found[1]


def diagnosis(got, variants, rtol=1e-6, atol=1e-9):
    """(code, message) of the first entry of `variants` ((value, message) or (value, message, code))
    that `got` agrees with, or None. The code: the entry's own; else the slug of the key under which a
    dict of the calling judge's module holds the message (or the template it was formatted from:
    STROKE_MISTAKES["dt_1ms"].format(dt=...) -> dt-1ms); else `diagnosis_code(message)`. The next
    `fail` of this check whose message tells this one carries the code."""
    _diagnosed[0] = None
    for value, message, *code in variants:
        if checks.agrees(got, value, rtol=rtol, atol=atol):
            found = (code[0] if code and code[0] else _table_key(message, sys._getframe(1))
                     or diagnosis_code(message), message)
            _diagnosed[0] = found
            return found
    return None


def _table_key(message, frame):
    """The slug of the key of `message` in a dict of the first module outside this one up the stack."""
    while frame is not None and frame.f_globals.get("__name__") == __name__:
        frame = frame.f_back
    if frame is None or not isinstance(message, str):
        return None
    for table in list(frame.f_globals.values()):
        if not isinstance(table, dict) or not table or not all(isinstance(k, str) for k in table):
            continue
        for key, text in table.items():
            if isinstance(text, str) and (text == message or ("{" in text and _formatted(text, message))):
                return re.sub(r"[^a-z0-9]+", "-", key.lower()).strip("-") or None
    return None


def _formatted(template, text):
    """Whether `text` is `template` with its {fields} filled in."""
    parts = re.split(r"\{[^{}]*\}", template)
    return len(parts) > 1 and re.fullmatch(".*?".join(map(re.escape, parts)), text, re.DOTALL) is not None


def expect(where, got, expected, variants=(), rtol=1e-6, atol=1e-9, hint=""):
    """`got` agrees with `expected` (shape, finite, within tolerance); if not, and it agrees with a
    typical mistake of `variants` ((value, message), see `diagnose`), the check fails with
    "`where` `message`", else with what was expected and what came back."""
    try:
        checks.check_array(where, got, expected, rtol=rtol, atol=atol, hint=hint)
    except AssertionError:
        found = diagnosis(got, variants, rtol=rtol, atol=atol)
        if found is None:
            raise
        fail(f"{where} {found[1]}", code=found[0])


def choice(answer, options, key=None, points=1, hint=""):
    """A multiple-choice cell. Without `key` (the self-check) only its form: one of the letters of
    `options`; it never says whether the letter is right. With `key` (the hidden test, which alone
    knows it) `points` or 0."""
    if key is None:
        return checks.check_choice_format(answer, options)
    answer = checks._value(answer)       # the student's function called once, here
    score = checks.check_choice(answer, key, options, points=points, hint=hint)
    if score < points:
        got = checks._plain_choice(answer)
        letters = [checks.normalize(o) for o in options]
        code = f"chose-{got}" if isinstance(got, str) and got in letters else "invalid-choice"
        checks._print(DIAGNOSIS_LINE.format(re.sub(r"[^a-z0-9-]+", "-", code)))
    return score


def hidden_rng(rng=None):
    """The random generator of a hidden test: `rng` where a test passes one, else the student's
    own (`checks.random_generator()`: seeded per student and cell while grading)."""
    return checks.random_generator() if rng is None else rng
