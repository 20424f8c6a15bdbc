"""The results of the demos' longest simulations, recorded once, so that Run All reaches the
exercises in seconds.

Only small results are recorded (a map of booleans, a table of numbers), never a figure: the
notebook still draws every plot from them, as it would from a fresh computation. A function
that has an entry here returns the recorded value when it is called with exactly the recorded
arguments (`recorded(name, arguments, compute)`), and computes it otherwise (other walls,
another sweep: a student's own call always simulates).

    .venv/bin/python -m course_lib.precomputed      # compute every entry again and record it

rewrites `course_lib/precomputed_values.py`. `tests/test_precomputed.py` recomputes every entry
with the code as it is and compares it with the record, so a change of the physics, a scene or
a controller that would change a recorded result fails that test until it is recorded again.
"""

from __future__ import annotations

import importlib
import pprint
from pathlib import Path

import numpy as np

#: name -> (module, function, keyword arguments): what is recorded, and how it is computed afresh
ENTRIES = {
    "admittance.ringing_grid": ("course_lib.admittance.scenes", "compute_ringing_grid",
                                {"quick": False, "delay": 0.002}),
    "admittance.pressed_force": ("course_lib.admittance.scenes", "compute_pressed_force",
                                 {"k_wall": 20000.0, "K_p": 30000.0, "K_d": 600.0, "x_r": (0.59, 0.0), "duration": 2.0}),
    "monopod.hop_sweep": ("course_lib.monopod.scenes", "compute_hop_sweep",
                          {"ks": (80.0, 120.0, 150.0, 180.0), "thrusts": tuple(np.linspace(0.0, 0.1, 6).tolist()),
                           "duration": 3.0}),
    "hybrid.landings": ("course_lib.hybrid.scenes", "compute_landings", {"K_ds": (0.0, 60.0), "lift": 0.03}),
    "hybrid.told_stroke": ("course_lib.hybrid.scenes", "compute_told_stroke", {"tilt": 0.03}),
}

_FILE = Path(__file__).with_name("precomputed_values.py")


def _same(a, b):
    """Arguments as a call gives them against the recorded ones (numbers compared as floats)."""
    if isinstance(a, (list, tuple, np.ndarray)) or isinstance(b, (list, tuple, np.ndarray)):
        try:
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        except (TypeError, ValueError):
            return False
        return a.shape == b.shape and bool(np.all(a == b))
    return a == b


def recorded(name, arguments, compute):
    """The recorded result of entry `name` if `arguments` are the recorded ones, else `compute()`."""
    from . import precomputed_values

    module, function, wanted = ENTRIES[name]
    if name in precomputed_values.VALUES and arguments.keys() == wanted.keys() and all(
            _same(arguments[k], wanted[k]) for k in wanted):
        return _decode(name, precomputed_values.VALUES[name])
    return compute()


def fresh(name):
    """Entry `name` computed now, with the code as it is."""
    module, function, arguments = ENTRIES[name]
    return getattr(importlib.import_module(module), function)(**arguments)


def _encode(value):
    if isinstance(value, dict):
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _decode(name, value):
    if name == "monopod.hop_sweep":
        return {k: np.array(v, dtype=float) for k, v in value.items()}
    return dict(value)


def record():
    values = {name: _encode(fresh(name)) for name in ENTRIES}
    _FILE.write_text('"""Written by `python -m course_lib.precomputed`: do not edit by hand."""\n\n'
                     f"VALUES = {pprint.pformat(values, width=110, sort_dicts=True)}\n")
    return values


if __name__ == "__main__":
    for name in record():
        print(f"recorded {name}")
