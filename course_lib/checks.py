"""Grading checks: the visible self-checks and the hidden tests of the notebooks.

Both kinds of test cell call these helpers, so a student sees the same kind of
message before submitting and in the feedback afterwards: what was expected, what
came back, a hint. A check that fails raises AssertionError with that message; a
check that scores (`check_labels`, `check_choice`) prints a short report and
returns the points earned, which nbgrader reads as the cell's partial credit when
it is the cell's last expression.

A graded cell holds the visible self-check first and the hidden test after it, so
that *Validate* shows students a failing self-check. The format checks
(`check_label_format`, `check_choice_format`) therefore only *print* what is wrong
while nbgrader autogrades: one misspelt label must cost that item, not the cell.
A format check that passes says "graded later" (`graded_later`): under Validate it
writes one line to stderr (FORMAT_ONLY_NOTE), so that Validate lists the cell as
format-only instead of "Success! Your notebook passes all the tests."; never while
grading, where stderr would cost the cell its points.

    check_label_format(answers, items, vocabulary)     visible: every item has a valid label
    check_labels(answers, key, vocabulary, points)     hidden: points for the share of right labels
    check_choice_format(answer, options)               visible: one of the offered letters
    graded_later()                                     a self-check that saw the form only says so (Validate too)
    check_choice(answer, correct, options, points)     hidden: all or nothing
    check_array(name, got, expected, rtol, atol, hint) numbers: shape, finiteness, values
    agrees(got, expected, rtol, atol)                  the same, as True or False
    check_siso_tf(name, tf, transfer_function)         one-input, one-output, continuous-time transfer function
    call(function, *args)                              run a student function, report its errors
    random_generator()                                 the hidden tests' random inputs (seeded per student while grading)
    is_grading(), nbgrader_mode()                      is nbgrader running this notebook, and how
    finish(scoring=False)                              put back what student code changed; fail if it was tampering

Why some code here looks defensive: a student's cells run in the same Python
process as the tests. So these checks

- use builtins, `math` and `numpy` functions captured when this module is imported
  (`course_lib.notebook.setup()` imports it in the first cell, before any student
  cell), not whatever `np.allclose` or `float` are by the time a test runs, and
  notice when a public function of NumPy, MuJoCo or course_lib was replaced
  (`cl.simulate = fake`: `course_lib.guard` watches them and puts them back);
- turn answers into plain `str` and `float` values before comparing them, so an
  object whose `__eq__` always says True gains nothing;
- take the student's *function*, call it themselves and report any exception as a
  failed check, so that an exception cannot be swallowed by a custom IPython
  exception handler;
- put IPython's exception and display machinery back before they return, and fail
  with a "flagged for review" message when they find it, the captured libraries or
  this module modified.

That stops the usual tricks, not a determined attacker with full control of the
kernel; `instructor/review.py` also lists submissions whose code touches the
grading machinery, for a person to look at.
"""

import math as _math
import os as _os
import sys as _sys

from hashlib import sha256 as _sha256
from inspect import signature as _signature
from traceback import extract_tb as _extract_tb
from textwrap import wrap as _wrap

import numpy as _np

__all__ = [
    "check_label_format", "check_labels", "check_choice_format", "check_choice",
    "check_array", "call", "random_generator", "normalize", "finish",
    "is_grading", "nbgrader_mode", "CheckFailed", "agrees", "check_siso_tf", "graded_later",
    "FORMAT_ONLY_NOTE",
]

# --- trusted references, captured at import time ---------------------------------
_float, _int, _str, _dict, _list, _tuple, _bool = float, int, str, dict, list, tuple, bool
_len, _isinstance, _type, _abs, _round = len, isinstance, type, abs, round
_enumerate, _zip, _callable, _print, _any, _getattr = enumerate, zip, callable, print, any, getattr
_Exception, _AssertionError, _NotImplementedError = Exception, AssertionError, NotImplementedError
_exception_text = BaseException.__str__
_str_copy = str.__str__          # an exact str copy of any str, even of a str subclass
_str_join, _str_split, _str_strip, _str_lower = str.join, str.split, str.strip, str.lower
_dict_items = dict.items
_isfinite = _math.isfinite
_np_array = _np.array
_COURSE_DIR = _os.path.dirname(_os.path.abspath(__file__))
_STDLIB = _os.path.dirname(_os.__file__)
_np_tolist, _np_ravel, _np_array2string = _np.ndarray.tolist, _np.ravel, _np.array2string
_np_unravel_index = _np.unravel_index
_np_default_rng = _np.random.default_rng

#: The grading seed of this student and assignment, set by the instructor's grader in the
#: kernel's environment (derived there from the course secret, which the kernel never sees).
#: Read once, when setup() imports this module in the first cell, before any student code.
SEED_ENV = "COURSE_GRADING_SEED"
_GRADING_SEED = _os.environ.pop(SEED_ENV, None) or None   # taken out: student code need not see it

from . import guard as _guard


class CheckFailed(_AssertionError):
    """A check's verdict for the student: what was expected, what came back, a hint.

    In a notebook it shows as its message alone, wrapped to fit the page and the
    Validate dialog, without the traceback through the course's checks (IPython asks
    an exception for `_render_traceback_`). It is an AssertionError, so nbgrader scores
    the cell 0 and `except AssertionError` catches it.
    """

    def _render_traceback_(self):
        lines = []
        for paragraph in _str_copy(_exception_text(self)).splitlines() or [""]:
            lines += _wrap(paragraph, 96, subsequent_indent="    ") or [""]
        lines[0] = "\x1b[0;31mCheck failed:\x1b[0m " + lines[0]
        return lines


# --- visible self-checks ------------------------------------------------------------
#: What a self-check that looks only at the form of an answer writes to stderr under Validate:
#: nbgrader's Validate then lists its cell (with this line) instead of reporting success.
FORMAT_ONLY_NOTE = ("Format OK \u2014 not graded yet: this answer is checked after the deadline "
                    "(Validate lists it for that reason, not because it is wrong).")
_format_only = [False]   # set by graded_later(); course_lib.exercise.check reads it for the standing


def graded_later():
    """The self-check that is running looked only at the form of the answer, and it is fine.

    Notes it for the standing (`course_lib.exercise.standing`) and, under nbgrader's Validate, writes
    FORMAT_ONLY_NOTE to stderr: Validate then lists the cell as format-only, never "passes all the
    tests". Never while the instructor grades (nbgrader autograde, the course's scripts: the grading
    seed is set, or NBGRADER_EXECUTION is "autograde"), where any stderr scores a test cell 0.
    """
    _format_only[0] = True
    if nbgrader_mode() == "validate" and _GRADING_SEED is None:
        _print(FORMAT_ONLY_NOTE, file=_sys.stderr)


def check_label_format(answers, items, vocabulary, *, what="item"):
    """Visible self-check: every item of `items` has one label from `vocabulary`.

    Prints a one-line note when the format is right; says nothing about which labels
    are right. `answers` is a dict {item: label} or a function returning one. A
    wrong format raises AssertionError, except while nbgrader autogrades, when it is
    printed and the hidden test scores the items one by one.
    """
    labels = _plain_labels(_value(answers), what)
    vocab = _tuple(normalize(v) for v in vocabulary)
    wanted = {normalize(i): i for i in items}
    problems = []
    missing = [wanted[i] for i in wanted if i not in labels]
    if missing:
        problems.append(f"no label for {_len(missing)} {what}(s): {_quoted(missing)}")
    unknown = [i for i in labels if i not in wanted]
    if unknown:
        problems.append(f"not in the list of {what}s (a typo?): {_quoted(unknown)}")
    bad = [f"{wanted[i]!r} -> {_shown(labels[i])}" for i in wanted
           if i in labels and labels[i] not in vocab]
    if bad:
        problems.append("labels must be one of " + _quoted(vocab) + "; got " + "; ".join(bad))
    finish()
    if problems:
        _complain("\n".join(
            [f"Your answer does not have the expected format ({_len(wanted)} {what}s, "
             f"each labelled {_quoted(vocab, ' or ')}):"] + ["  - " + p for p in problems]
            + ["Hint: copy the template from the function's docstring and replace every `...`."]))
        return
    _print(f"Format OK: all {_len(wanted)} {what}s carry a label from {_quoted(vocab, ' / ')}. "
           "Whether they are right is checked by the hidden tests.")
    graded_later()


def check_choice_format(answer, options):
    """Visible self-check: `answer` is one of the option letters in `options`.

    Like `check_label_format`, it only prints what is wrong while nbgrader autogrades.
    """
    letters = _tuple(normalize(o) for o in options)
    got = _plain_choice(_value(answer))
    finish()
    if got not in letters:
        _complain(f"Expected one of the letters {_quoted(letters, ', ')}, got {_shown(got)}. "
                  "Hint: return just the letter as a string, e.g. \"a\".")
        return
    _print(f"Format OK: you chose {got!r}. Whether it is right is checked by the hidden tests.")
    graded_later()


# --- hidden tests: scores --------------------------------------------------------------
def check_labels(answers, key, vocabulary, points=1.0, *, what="item"):
    """Score a labelling: `points` times the share of items labelled as in `key`.

    Prints which items are wrong (not what their label should be) and returns the
    points earned as a float. `answers` is a dict or, better in hidden tests, the
    student's function returning it.
    """
    labels = _plain_labels(_value(answers), what)
    vocab = _tuple(normalize(v) for v in vocabulary)
    names = {normalize(i): i for i in key}  # the key's own spelling, for messages
    key = {normalize(i): normalize(label) for i, label in _dict_items(_dict(key))}
    finish(scoring=True)
    wrong, invalid, missing = [], [], []
    for item, label in _dict_items(key):
        if item not in labels:
            missing.append(names[item])
        elif labels[item] not in vocab:
            invalid.append(f"{names[item]!r} ({_shown(labels[item])} is not one of {_quoted(vocab, ' / ')})")
        elif labels[item] != label:
            wrong.append(names[item])
    right = _len(key) - _len(wrong) - _len(invalid) - _len(missing)
    score = _float(points) * right / _len(key)      # exact: nbgrader stores the number the cell returns
    lines = [f"{right} of {_len(key)} {what}s labelled right: {_round(score, 3):g} of {_float(points):g} points."]
    if wrong:
        lines.append(f"Look again at: {_quoted(wrong)}.")
    if invalid:
        lines.append("Not a valid label: " + "; ".join(invalid) + ".")
    if missing:
        lines.append(f"No label for: {_quoted(missing)}.")
    _print("\n".join(lines))
    return _float(score)


def check_choice(answer, correct, options, points=1.0, *, hint=""):
    """Score a multiple-choice answer: all `points` or none. Never prints the right letter."""
    letters = _tuple(normalize(o) for o in options)
    got = _plain_choice(_value(answer))
    finish(scoring=True)
    if got == normalize(correct):
        _print(f"Right: {got!r}. {_float(points):g} of {_float(points):g} points.")
        return _float(points)
    if got not in letters:
        _print(f"Expected one of the letters {_quoted(letters, ', ')}, got {_shown(got)}: 0 points.")
    else:
        _print(f"{got!r} is not the right statement: 0 of {_float(points):g} points."
               + (f" Hint: {hint}" if hint else ""))
    return 0.0


# --- numbers ---------------------------------------------------------------------------
def check_array(name, got, expected, rtol=1e-6, atol=1e-9, hint=""):
    """Check numbers: same shape as `expected`, all finite, equal within tolerance.

    Both are turned into plain float arrays first (lists, tuples, NumPy arrays and
    scalars are fine). Passes silently; otherwise raises AssertionError with
    "expected ..., got ..., hint ...".
    """
    hint = f" Hint: {hint}" if hint else ""
    if got is None:
        finish()
        raise CheckFailed(f"{name}: expected numbers, got None. Hint: did you forget `return`?")
    try:
        g = _np_array(got, dtype=_float)
    except _Exception:
        finish()
        raise CheckFailed(
            f"{name}: expected numbers (shape {_np_array(expected, dtype=_float).shape}), "
            f"got {_a(_type(got).__name__)} that cannot be read as an array of floats.{hint}") from None
    e = _np_array(expected, dtype=_float)
    finish()
    if g.shape != e.shape:
        extra = (" Same number of values: flatten it (np.ravel) or check for a transpose."
                 if g.size == e.size else "")
        raise CheckFailed(f"{name}: expected shape {e.shape}, got shape {g.shape}.{extra}{hint}")
    gl, el = _flat(g), _flat(e)
    if _any(not _isfinite(x) for x in gl):
        raise CheckFailed(f"{name}: expected finite numbers, got {_fmt(g)}.{hint}")
    worst, worst_excess = -1, 0.0
    for k, (x, y) in _enumerate(_zip(gl, el)):
        excess = _abs(x - y) - (atol + rtol * _abs(y))
        if excess > worst_excess:
            worst, worst_excess = k, excess
    if worst >= 0:
        where = "" if e.ndim == 0 else f" at index {_tuple(_int(i) for i in _np_unravel_index(worst, e.shape))}"
        raise CheckFailed(
            f"{name}: expected {_fmt(e)}, got {_fmt(g)} "
            f"(largest difference {_abs(gl[worst] - el[worst]):.3g}{where}).{hint}")


def agrees(got, expected, rtol=1e-6, atol=1e-9):
    """True if `got` passes `check_array` against `expected` (same shape, finite, within tolerance).

    For checks that try several readings of an answer (the right one, a typical mistake)."""
    try:
        check_array("", got, expected, rtol=rtol, atol=atol)
    except _AssertionError:
        return False
    return True


def check_siso_tf(name, tf, transfer_function):
    """Check that `tf`, what the student's `name` returned, is a one-input, one-output,
    continuous-time `transfer_function` (python-control's `control.TransferFunction`, as the
    calling module captured it on import: this module does not import python-control).

    Passes silently; otherwise raises AssertionError naming `name`, what came back and how
    `control.tf` builds one."""
    finish()
    if not _isinstance(tf, transfer_function):
        try:
            text = f" ({tf!r:.60})"
        except _Exception:
            text = ""
        raise CheckFailed(f"{name} should return a control.TransferFunction, got {_a(_type(tf).__name__)}{text}. "
                          "Hint: control.tf(numerator, denominator), coefficients from the highest power of s down.")
    if not (tf.ninputs == 1 and tf.noutputs == 1 and tf.isctime(strict=False)):
        raise CheckFailed(f"{name} should be a one-input, one-output, continuous-time transfer function "
                          f"(got {tf.noutputs}x{tf.ninputs}, dt = {tf.dt}). "
                          "Hint: control.tf(num, den) without a time step.")


def call(function, *args, name=None, **kwargs):
    """Call a student's function; an exception becomes a failed check that says so."""
    name = name or _getattr(function, "__name__", "your function")
    if not _callable(function):
        finish()
        raise CheckFailed(f"{name} should be a function, got {_a(_type(function).__name__)}.")
    try:
        return function(*args, **kwargs)
    except _Exception as exc:
        finish()
        message = _describe_exception(name, exc)
        if not _isinstance(exc, _NotImplementedError):
            message += _where_it_raised(function, args, kwargs, exc)
        raise CheckFailed(message) from None


def random_generator():
    """The random generator of a hidden test.

    While the instructor grades, it is seeded from this student's grading seed (see
    SEED_ENV), the cell's source and how many generators the cell has asked for so
    far: the same student gets the same inputs on every regrade, two students get
    different ones, and a failure message's inputs can be rerun. Anywhere else
    (Validate, your own runs) it draws fresh inputs every time.
    """
    if _GRADING_SEED is None:
        return _np_default_rng()
    cell, draw = _guard.next_draw()
    student = _int.from_bytes(_sha256(_GRADING_SEED.encode()).digest()[:8], "big")
    return _np_default_rng([student, cell, draw])


def nbgrader_mode():
    """"autograde" or "validate" while nbgrader runs this notebook, else None."""
    return _os.environ.get("NBGRADER_EXECUTION") or None


def is_grading():
    """True while nbgrader runs the notebook (autograde or Validate): demos may skip slow parts."""
    return nbgrader_mode() is not None


def normalize(text):
    """Labels and item names compare case- and whitespace-insensitively."""
    return _str_join(" ", _str_split(_str_lower(_str_strip(_str_copy(text)))))


# --- helpers ----------------------------------------------------------------------------
def _complain(message):
    """A format problem: an error for the student, a printed note under autograde."""
    if nbgrader_mode() == "autograde":
        _print("Self-check: " + message)
    else:
        raise CheckFailed(message)


def _value(answer):
    """The student's answer: the value itself, or what their function returns."""
    if _callable(answer) and not _isinstance(answer, (_dict, _str, _type)):
        return call(answer)
    return answer


def _plain_labels(value, what):
    """{normalized item: normalized label} built from plain str copies only."""
    if not _isinstance(value, _dict):
        finish()
        raise CheckFailed(
            f"Expected a dict {{{what}: label}}, got {_a(_type(value).__name__)}. "
            "Hint: return the dict (copy the template in the docstring).")
    out = {}
    for item, label in _dict_items(value):
        if _isinstance(item, _str):
            out[normalize(item)] = normalize(label) if _isinstance(label, _str) else _NotText(label)
    return out


def _plain_choice(value):
    if not _isinstance(value, _str):
        return _NotText(value)
    got = normalize(value)
    if _len(got) == 3 and got[0] == "(" and got[2] == ")":   # "(c)" means "c"
        got = got[1]
    elif _len(got) == 2 and got[1] in ").":                  # "c)" or "c."
        got = got[0]
    return got


class _NotText:
    """Stands in for an answer that is not a string; equal to nothing."""
    __slots__ = ("type_name",)

    def __init__(self, value):
        self.type_name = _type(value).__name__

    def __eq__(self, other):
        return False

    __hash__ = None


def _a(type_name):
    return ("an " if type_name[:1] in "aeiouAEIOU" else "a ") + type_name


def _shown(value):
    return _a(value.type_name) if _isinstance(value, _NotText) else f"{value!r}"


def _quoted(items, sep=", "):
    return sep.join(f"{i!r}" for i in items)


def _flat(a):
    return [_float(x) for x in _np_tolist(_np_ravel(a))]


def _fmt(a):
    if a.ndim == 0:
        return f"{_float(a):.6g}"
    return _np_array2string(a, precision=4, suppress_small=True, separator=", ")


def _describe_exception(name, exc):
    kind = _type(exc).__name__
    if _isinstance(exc, _NotImplementedError):
        return (f"{name}() still raises NotImplementedError. Hint: replace the line "
                "`raise NotImplementedError()` with your answer.")
    try:
        text = _str_strip(_str_copy(_exception_text(exc))).rstrip(".")
    except _Exception:
        text = ""
    return f"{name} raised {kind}{': ' + text if text else ''}. Hint: run it in a cell of its own to see the traceback."


def _where_it_raised(function, args, kwargs, exc):
    """" It was called as name(J=..., F=...); the error is in line N of your code: `...`.", so a
    student sees the inputs and their own line that raised (not only the exception's text)."""
    try:
        names = _list(_signature(function).parameters)
    except _Exception:
        names = []
    shown = [f"{names[k]}={_input(a)}" if k < _len(names) else _input(a) for k, a in _enumerate(args)]
    shown += [f"{key}={_input(value)}" for key, value in _dict_items(kwargs)]
    text = f" It was called with ({', '.join(shown)})" if shown else ""
    own = None
    try:
        for frame in _extract_tb(exc.__traceback__):
            file = _str_copy(frame.filename)
            if not (file.startswith(_COURSE_DIR) or "site-packages" in file or file.startswith(_STDLIB)):
                own = frame
    except _Exception:
        own = None
    if own is not None and own.line:
        where = "your cell" if "ipykernel" in own.filename or own.filename.startswith("<") else "your code"
        text += f"{';' if text else ' It'} raised in line {own.lineno} of {where}: `{own.line.strip()[:100]}`"
    return text + "." if text else ""


def _input(value):
    """One input of a failed call, short: numbers and short arrays in full, longer arrays by shape."""
    if value is None or _isinstance(value, (_bool, _str)):
        return f"{value!r}"[:40]
    try:
        a = _np_array(value, dtype=_float)
    except _Exception:
        return f"<{_type(value).__name__}>"
    if a.ndim == 0:
        return f"{_float(a):.6g}"
    if a.size <= 4:
        return f"{[_round(x, 6) for x in _flat(a)]}" if a.ndim == 1 else _np_array2string(a, precision=6,
                                                                                        separator=", ")
    return f"<{' x '.join(_str(n) for n in a.shape)} array>"


def finish(scoring=False):
    """Put back what student code may have changed; fail if grading was tampered with.

    Called by every check after the student's code has run and before the check
    decides. Restores the captured library functions and IPython's exception and
    display hooks; with `scoring`, also the display of floats, so the score a
    check returns is what nbgrader reads. Raises AssertionError ("flagged for
    review") if any of the watched objects had been replaced (install_guard() also
    puts them back before every hidden-test cell).
    """
    found = _guard.restore(scoring)
    if found:
        raise CheckFailed(
            "Flagged for review: code in this notebook replaced " + ", ".join(_list(_dict.fromkeys(found)))
            + ", which the grading relies on. This check gives no points; "
            "talk to your instructor if you think this is a mistake.")
_guard.watch(_sys.modules[__name__])   # the checks themselves, from their import on
