"""The student build's self-checks read the exercises' laws from course_lib/recorded_values.py (data:
the laws at the self-checks' inputs). It must be what `python -m course_lib.keys.record` records
from course_lib.keys.laws now, and the self-checks must pass the instructor's answers without
course_lib.keys (as in the student release)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from course_lib import recorded
from course_lib.keys import record

REPO = Path(__file__).resolve().parents[1]


def test_recorded_values_are_what_the_keys_give_now():
    assert record.source(record.record()) == record.TARGET.read_text(), (
        "course_lib/recorded_values.py is out of date: run .venv/bin/python -m course_lib.keys.record")


def test_recorded_law_finds_the_self_check_inputs_and_refuses_others():
    law = recorded.law("jacobian_transpose_torques")
    assert law([[1.0, 2.0], [0.0, 1.0]], [3.0, 1.0], None).tolist() == [3.0, 7.0]
    try:
        law([[1.0, 2.0], [0.0, 1.0]], [3.0, 2.0], None)
    except recorded.NotRecorded as error:
        assert "did not record" in str(error)
    else:
        raise AssertionError("an input that was not recorded gave a value")


def test_self_checks_pass_the_instructor_answers_without_the_keys():
    # the answers come from the solution cells, read here with the keys; the checks then run without them
    answers_code = textwrap.dedent(f"""
        import sys, importlib
        sys.path.insert(0, {str(REPO)!r})
        from course_lib.keys import record
        jobs = []
        for assignment, (module_name, alias, checks) in record.CHECKS.items():
            module = importlib.import_module("course_lib." + module_name)
            answers = record.solution_answers(assignment, alias, module)
            jobs.append((module, checks, answers))
        for name in [m for m in sys.modules if m.startswith("course_lib.keys")]:
            sys.modules[name] = None                   # from here on, as in the student release
        import course_lib.laws as laws
        assert not hasattr(laws, "pi_force_step")
        for module, checks, answers in jobs:
            for check, names in checks:
                getattr(module, check)(*[answers[n] for n in names])
        print("ok")
    """)
    result = subprocess.run([sys.executable, "-c", answers_code], capture_output=True, text=True, timeout=600,
                            cwd=REPO)
    assert result.returncode == 0 and result.stdout.strip().endswith("ok"), result.stdout[-2000:] + result.stderr[-4000:]
