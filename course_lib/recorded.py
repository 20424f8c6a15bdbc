"""The exercises' laws at the inputs of the visible self-checks: data, not code.

A self-check (a check called without `rng`) compares a student's answer with the lesson's
law at fixed inputs (the lesson's numbers). The laws that are the answer to an exercise
live in `course_lib.keys.laws`, which the student release leaves out, so the self-checks
read their values from `course_lib.recorded_values` instead: every input a self-check
uses, with the law's result, recorded by `python -m course_lib.keys.record` (instructor
only; tests/test_recorded.py fails when the recording is out of date). Hidden tests (`rng`
given) call the law itself.

    law = recorded.law("pi_force_step", rng)     # keys.laws.pi_force_step with rng, else the recording
    command, integral = law(F_d, F, integral, dt, K_p, K_i)
"""

from __future__ import annotations

import numpy as np

from . import recorded_values as _values
from .checks import CheckFailed


class NotRecorded(CheckFailed):
    """A self-check asked for a value that was not recorded: only the usual mistakes on the
    self-check's own inputs are named; the answer differs from the expected value anyway."""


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
        return tuple(_result(v) for v in stored["tuple"])
    if isinstance(stored, list):
        return np.array(stored[1], dtype=float).reshape(stored[0])
    return stored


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
        raise NotRecorded(f"this self-check cannot tell more than that the answer differs from the expected "
                          f"value ({self.__name__} at inputs it did not record); run the cell's earlier "
                          f"example by hand and compare with the formula.")


def law(name, rng=None):
    """The law `name`: `course_lib.keys.laws.<name>` for a hidden test (rng given), else its recording."""
    if rng is not None:
        from .keys import laws as _keys_laws
        return getattr(_keys_laws, name)
    return Recorded(name)


def stored(value):
    """A law's result as `recorded_values` holds it."""
    if isinstance(value, tuple):
        return {"tuple": [stored(v) for v in value]}
    if isinstance(value, np.ndarray) or isinstance(value, (list,)):
        return _key(value)
    return float(value)
