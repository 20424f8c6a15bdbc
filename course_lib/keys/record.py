"""Record the exercises' laws at the inputs of the visible self-checks (instructor only).

    python -m course_lib.keys.record            # rewrite course_lib/recorded_values.py
    python -m course_lib.keys.record --check    # exit 1 if it is out of date (tests/test_recorded.py)

Every self-check that needs a law of `course_lib.keys.laws` (`recorded.law(name)` without
`rng`) is run with the instructor's answers (the solution cells of solutions/) and with
answers that are off at one call after the other (so the diagnoses of every step are noted), while each law is
wrapped to note its inputs and result. What was noted is the data the student build's
self-checks use: the expected values and the usual mistakes on the self-checks' inputs. The
laws are those `course_lib.recorded.law(name)` names: `keys.laws.<name>`, or for a dotted name
`keys.<module>.<name>` (e.g. the expected torques of 02's and 06's controllers over the
self-checks' fixed states, `force_feedback.pi_law_table`, `hybrid.stroke_law_table`). With them
it writes which self-checks use each law and the inputs the instructor's answers met there (the
examples a `recorded.NotRecorded` message lists).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import inspect
import json
import math
import sys
from pathlib import Path

import numpy as np

from .. import recorded

ROOT = Path(__file__).resolve().parents[2]
TARGET = ROOT / "course_lib" / "recorded_values.py"
#: assignment -> (module, alias in the notebook, [(check, answer names)])
CHECKS = {
    "02_jacobian_transpose": ("force_feedback", "ff", [("check_joint_torques", ["joint_torques"]),
                                                       ("check_pi_step", ["pi_force_step"]),
                                                       ("check_pi_controller", ["PIForceController"]),
                                                       ("check_pi_reset", ["PIForceController"])]),
    "04_admittance_control": ("admittance", "adm", [("check_admittance_controller", ["AdmittanceController",
                                                                                  "admittance_step"]),
                                                    ("check_steady_force", ["steady_force"])]),
    "05_direct_force_control": ("direct_force", "df", [("check_force_to_position", ["force_to_position"]),
                                                       ("check_direct_force_law", ["DirectForceLaw"])]),
    "06_hybrid_control": ("hybrid", "hyb", [("check_hybrid_errors", ["selection_vector", "hybrid_errors"]),
                                            ("check_stroke_controller", ["StrokeController"])]),
}


def solution_answers(assignment: str, alias: str, module) -> dict:
    """The names the solution cells of solutions/<assignment> define (run in a fresh namespace)."""
    import control
    import nbformat

    import course_lib as cl

    path = ROOT / "solutions" / assignment / f"{assignment}.ipynb"
    namespace = {"np": np, "cl": cl, "control": control, alias: module}
    for cell in nbformat.read(str(path), as_version=4).cells:
        if cell.cell_type == "code" and "### BEGIN SOLUTION" in cell.source:
            exec(compile(cell.source, f"<{assignment}>", "exec"), namespace)
    return namespace


def keys_law(name):
    """The law `name` of the grading package: `keys.laws.<name>`, or for "module.name"
    `keys.<module>.<name>` (as `recorded.law` names it)."""
    module, _, attr = name.rpartition(".")
    return getattr(importlib.import_module(f"course_lib.keys.{module or 'laws'}"), attr)


def wrong_at(answer, k):
    """The answer, but off at its k-th call (counted over every object of a class): so that the
    self-check's diagnoses are recorded at every step it checks."""
    calls = [0]

    def off(value):
        calls[0] += 1
        if calls[0] != k + 1:
            return value
        return tuple(np.asarray(v, dtype=float) + 1e-3 for v in value) if isinstance(value, tuple) \
            else np.asarray(value, dtype=float) + 1e-3

    if isinstance(answer, type):
        class Wrong(answer):
            def __call__(self, *args, **kwargs):
                return off(super().__call__(*args, **kwargs))
        return Wrong
    return lambda *args, **kwargs: off(answer(*args, **kwargs))


def example(name, args) -> str:
    """How a NotRecorded message lists one input of the law `name`: its parameters by name."""
    parameters = list(inspect.signature(keys_law(name)).parameters)
    return f"{name.rpartition('.')[2]}({', '.join(f'{p}={recorded.shown(a)}' for p, a in zip(parameters, args))})"


@contextlib.contextmanager
def recording(tables, uses=None, now=None):
    """recorded.law(name) without rng, noting every input and result of the real law in `tables`; and
    in `uses` (law -> {"checks", "examples"}) the self-check `now["check"]` that asked, and the input
    as an example while `now["examples"]` (the instructor's answers are being checked), and the law's
    parameter names."""
    real = recorded.law
    uses = {} if uses is None else uses
    now = {} if now is None else now

    def law(name):
        function = keys_law(name)

        def noted(*args):
            result = function(*args)
            entry = [[recorded._key(a) for a in args], recorded.stored(result)]
            if entry not in tables.setdefault(name, []):
                tables[name].append(entry)
            use = uses.setdefault(name, {"checks": [], "examples": [],
                                         "parameters": list(inspect.signature(function).parameters)})
            if now.get("check") and now["check"] not in use["checks"]:
                use["checks"].append(now["check"])
            if now.get("examples") and example(name, args) not in use["examples"]:
                use["examples"].append(example(name, args))
            return result
        return noted

    recorded.law = law
    try:
        yield tables
    finally:
        recorded.law = real


def record(uses=None) -> dict:
    """{law: [[inputs], result], ...} of every law the self-checks ask for; `uses` (a dict) gets, per
    law, the self-checks that use it and the inputs the instructor's answers met there."""

    tables: dict = {}
    now: dict = {}
    with recording(tables, uses, now):
        for assignment, (module_name, alias, checks) in CHECKS.items():
            module = importlib.import_module(f"course_lib.{module_name}")
            answers = solution_answers(assignment, alias, module)
            for check, names in checks:
                right = [answers[n] for n in names]
                now.update(check=f"{alias}.{check}", examples=True)
                getattr(module, check)(*right)
                now["examples"] = False
                for i in range(len(right)):          # each answer off at its 1st, 2nd, ... call
                    for k in range(100):
                        given = [wrong_at(a, k) if j == i else a for j, a in enumerate(right)]
                        try:
                            getattr(module, check)(*given)
                            break                    # off beyond its last call: nothing more to record
                        except AssertionError:
                            pass
    return {name: tables[name] for name in sorted(tables)}


def source(tables: dict, uses: dict | None = None) -> str:
    uses = uses or {}
    lines = ['"""Generated by `python -m course_lib.keys.record`: do not edit. The exercises\' laws at the inputs',
             'of the visible self-checks, as [[inputs], result] (arrays as [shape, values]); see course_lib.recorded."""',
             "", "LAWS = {"]
    for name, entries in tables.items():
        lines.append(f"    {name!r}: [")
        lines.extend(f"        {json.dumps(entry)}," for entry in entries)
        lines.append("    ],")
    lines.append("}")
    lines += ["", "#: law -> the self-checks that ask for it (as the notebooks call them) and the inputs the",
              "#: instructor's answers met there (what a NotRecorded message lists)", "SELF_CHECKS = {"]
    lines.extend(f"    {name!r}: {json.dumps(uses[name], ensure_ascii=False)}," for name in sorted(uses))
    lines.append("}")
    aliases = {module: alias for module, alias, _ in CHECKS.values()}
    lines += ["", "#: assignment module -> its name in the notebooks", f"ALIASES = {json.dumps(aliases)}"]
    return "\n".join(lines).replace("null", "None") + "\n"


def current_source() -> str:
    """recorded_values.py as the keys and the self-checks give it now."""
    uses: dict = {}
    tables = record(uses)
    return source(tables, uses)


#: How far a recorded number may be from what the keys give now. Two machines' floating-point
#: kernels differ in the last bits (seen: 8.9e-16 relative); a changed law moves far more.
RTOL, ATOL = 1e-9, 1e-12


def values(text: str) -> dict:
    """The data of a recorded_values.py source: {"LAWS": ..., "SELF_CHECKS": ..., "ALIASES": ...}."""
    namespace: dict = {}
    exec(compile(text, str(TARGET), "exec"), namespace)
    return {name: namespace[name] for name in ("LAWS", "SELF_CHECKS", "ALIASES")}


def out_of_date(recorded_data: dict, fresh: dict) -> list[str]:
    """Where `recorded_data` (what recorded_values.py holds) is not what the keys give now (`fresh`):
    one line per entry that differs. The structure (laws, entries, shapes, the self-checks' names and
    examples) must be the same exactly; numbers within RTOL and ATOL, so that two machines agree."""
    found: list[str] = []
    for part in ("LAWS", "SELF_CHECKS", "ALIASES"):
        old, new = recorded_data.get(part, {}), fresh.get(part, {})
        for name in sorted(set(old) | set(new), key=str):
            where = f"{part}[{name!r}]"
            if name not in new:
                found.append(f"{where} is recorded but no self-check asks for it any more")
            elif name not in old:
                found.append(f"{where} is missing")
            elif part == "LAWS":
                if len(old[name]) != len(new[name]):
                    found.append(f"{where} has {len(old[name])} recorded inputs, the self-checks now use "
                                 f"{len(new[name])}")
                    continue
                for k, (was, now) in enumerate(zip(old[name], new[name])):
                    difference = _difference(was, now)
                    if difference:
                        found.append(f"{where} entry {k} ({_shown_inputs(name, now[0])}): {difference}")
            elif old[name] != new[name]:
                found.append(f"{where} is {old[name]!r}, now {new[name]!r}")
    return found


def _shown_inputs(name, inputs) -> str:
    args = [None if key is None else np.array(key[1], dtype=float).reshape(key[0]) for key in inputs]
    return f"{name.rpartition('.')[2]}({', '.join(recorded.shown(a) for a in args)})"


def _difference(was, now, at="") -> str:
    """'' if `was` and `now` agree (structure exactly, numbers within tolerance), else where not."""
    if isinstance(was, bool) or isinstance(now, bool) or was is None or now is None or isinstance(was, str):
        return "" if was == now and type(was) is type(now) else f"{at or 'value'} was {was!r}, now {now!r}"
    if isinstance(was, (int, float)) and isinstance(now, (int, float)):
        if isinstance(was, int) and isinstance(now, int):
            return "" if was == now else f"{at or 'value'} was {was}, now {now}"
        close = math.isclose(was, now, rel_tol=RTOL, abs_tol=ATOL) or (math.isnan(was) and math.isnan(now))
        return "" if close else f"{at or 'value'} was {was!r}, now {now!r}"
    if isinstance(was, dict) and isinstance(now, dict):
        if list(was) != list(now):
            return f"{at or 'value'} has the keys {list(was)}, now {list(now)}"
        return next((d for d in (_difference(was[k], now[k], f"{at}[{k!r}]") for k in was) if d), "")
    if isinstance(was, list) and isinstance(now, list):
        if len(was) != len(now):
            return f"{at or 'value'} has {len(was)} items, now {len(now)}"
        return next((d for d in (_difference(a, b, f"{at}[{i}]") for i, (a, b) in enumerate(zip(was, now))) if d),
                    "")
    return f"{at or 'value'} was {was!r}, now {now!r}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if recorded_values.py is out of date")
    args = parser.parse_args(argv)
    text = current_source()
    if args.check:
        stale = out_of_date(values(TARGET.read_text()), values(text))
        if stale:
            print(f"{TARGET} is out of date ({'; '.join(stale[:5])}): run "
                  f".venv/bin/python -m course_lib.keys.record", file=sys.stderr)
            return 1
        return 0
    TARGET.write_text(text)
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
