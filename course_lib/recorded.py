"""The exercises' laws at the inputs of the visible self-checks: data, not code.

A self-check compares a student's answer with the lesson's law at fixed inputs (the lesson's
numbers). The laws that are the answer to an exercise live in the grading package
(`course_lib.keys.laws`, and per assignment e.g. `keys.force_feedback`), which the student
release leaves out and which no public module imports, so the self-checks read their values
from `course_lib.recorded_values` instead: every input a self-check uses, with the law's result,
recorded by `python -m course_lib.keys.record` (instructor only; tests/test_recorded.py fails
when the recording is out of date). The hidden checks, in the grading package, pass the law
itself to the same judge.

    law = recorded.law("pi_force_step")          # the recording of keys.laws.pi_force_step
    command, integral = law(F_d, F, integral, dt, K_p, K_i)
    table = recorded.law("force_feedback.pi_law_table")   # of keys.force_feedback.pi_law_table

A name without a dot is a law of `keys.laws`; "module.name" is `keys.<module>.<name>`. The
recorded results are numbers, arrays, tuples and dicts of them.
"""

from __future__ import annotations

import sys

import numpy as np

from . import recorded_values as _values
from .checks import CheckFailed



class NotRecorded(CheckFailed):
    """A self-check asked for a law's value at inputs that were not recorded: it says which
    self-check, which example inputs it knows, and what to do."""


def _key(value):
    if value is None:
        return None
    a = np.asarray(value, dtype=float)
    return [list(a.shape), a.reshape(-1).tolist()]


def _same_key(a, b):
    if a is None or b is None:
        return a is b
    return a[0] == b[0] and np.allclose(a[1], b[1], rtol=1e-9, atol=1e-12)


def _result(stored):
    if isinstance(stored, dict):
        if "dict" in stored:
            return {name: _result(v) for name, v in stored["dict"].items()}
        return tuple(_result(v) for v in stored["tuple"])
    if isinstance(stored, list):
        return np.array(stored[1], dtype=float).reshape(stored[0])
    return stored


def shown(value, limit=4):
    """An input as a self-check's message shows it: numbers and short arrays in full, a longer
    array by its shape."""
    if value is None:
        return "None"
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return f"{float(a):.6g}"
    if a.size <= limit:
        return str(np.round(a, 6).tolist())
    return f"<{' x '.join(str(n) for n in a.shape)} numbers>"


def _calling_check():
    """The notebook's name of the self-check that is running (e.g. "ff.check_pi_step"), from the
    call stack: the innermost `check_*` function of a course_lib module."""
    frame = sys._getframe(1)
    while frame is not None:
        module = frame.f_globals.get("__name__", "")
        if frame.f_code.co_name.startswith("check_") and module.startswith(f"{__package__}."):
            short = module.split(".")[1]   # the assignment: its module, or its package's name
            return f"{_values.ALIASES.get(short, short)}.{frame.f_code.co_name}"
        frame = frame.f_back
    return None


class Recorded:
    """The law `name` where the self-checks evaluate it."""

    def __init__(self, name, entries=None):
        self.__name__ = name
        self.entries = _values.LAWS.get(name, []) if entries is None else entries

    def __call__(self, *args):
        key = [_key(a) for a in args]
        for inputs, result in self.entries:
            if len(inputs) == len(key) and all(_same_key(a, b) for a, b in zip(inputs, key)):
                return _result(result)
        raise NotRecorded(self.message(args))

    def message(self, args):
        """What the student reads when this self-check meets inputs it never recorded."""
        known = _values.SELF_CHECKS.get(self.__name__, {})
        check = _calling_check() or " or ".join(known.get("checks", [])) or "This self-check"
        examples = known.get("examples", [])
        listed = "; ".join(examples[:3]) + (f"; and {len(examples) - 3} more" if len(examples) > 3 else "")
        law = self.__name__.rpartition(".")[2]
        names = known.get("parameters", [])
        given = ", ".join(f"{names[k]}={shown(a)}" if k < len(names) else shown(a) for k, a in enumerate(args))
        return (f"{check} cannot judge this answer: a self-check knows the course's results only at the "
                f"notebook's example inputs ({listed or 'the ones in its cell'}), and here it was asked about "
                f"{law}({given}). If you changed the self-check cell "
                f"or the example values it uses, restore them and run the cell as it was given. Otherwise your "
                f"answer already differs from the expected result at the example: compare it with the formula by "
                f"hand there. The hidden tests try other inputs when your work is graded.")


def law(name):
    """The recording of the law `name` at the self-checks' inputs (see the module's docstring)."""
    return Recorded(name)


def stored(value):
    """A law's result as `recorded_values` holds it."""
    if isinstance(value, dict):
        return {"dict": {name: stored(v) for name, v in value.items()}}
    if isinstance(value, tuple):
        return {"tuple": [stored(v) for v in value]}
    if isinstance(value, np.ndarray) or isinstance(value, (list,)):
        return _key(value)
    return float(value)
