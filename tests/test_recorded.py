"""The student build's self-checks read the exercises' laws from course_lib/recorded_values.py (data:
the laws at the self-checks' inputs). It must be what `python -m course_lib.keys.record` records
from course_lib.keys.laws now, and the self-checks must pass the instructor's answers without
course_lib.keys (as in the student release)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from course_lib import recorded
from course_lib.keys import record

REPO = Path(__file__).resolve().parents[1]


def test_recorded_values_are_what_the_keys_give_now():
    assert record.current_source() == record.TARGET.read_text(), (
        "course_lib/recorded_values.py is out of date: run .venv/bin/python -m course_lib.keys.record")


def test_recorded_law_finds_the_self_check_inputs_and_refuses_others():
    law = recorded.law("jacobian_transpose_torques")
    assert law([[1.0, 2.0], [0.0, 1.0]], [3.0, 1.0], None).tolist() == [3.0, 7.0]
    try:
        law([[1.0, 2.0], [0.0, 1.0]], [3.0, 2.0], None)
    except recorded.NotRecorded as error:
        assert "jacobian_transpose_torques(J=[[1.0, 2.0], [0.0, 1.0]], F=[3.0, 2.0], g=None)" in str(error)
    else:
        raise AssertionError("an input that was not recorded gave a value")


def test_a_self_check_at_inputs_it_never_recorded_says_which_what_it_knows_and_what_to_do(monkeypatch):
    """The student reads which self-check, the example inputs it knows, and what to do."""
    from course_lib import force_feedback as ff
    from course_lib import recorded_values

    def pi_force_step(F_d, F_tip, integral, dt, K_p, K_i):   # a right answer
        F_e = np.asarray(F_d, dtype=float) - F_tip
        integral = integral + F_e * dt
        K_p, K_i = (K * np.eye(len(F_e)) if np.ndim(K) == 0 else np.asarray(K) for K in (K_p, K_i))
        return F_d + K_p @ F_e + K_i @ integral, integral

    ff.check_pi_step(pi_force_step)
    known = recorded_values.LAWS["pi_force_step"]
    monkeypatch.setitem(recorded_values.LAWS, "pi_force_step", known[:1])   # as if the check had changed
    try:
        ff.check_pi_step(pi_force_step)
    except recorded.NotRecorded as error:
        text = str(error)
    else:
        raise AssertionError("the self-check judged an input it did not record")
    assert text.startswith("ff.check_pi_step cannot judge this answer"), text
    assert "pi_force_step(F_d=[10.0, 0.0], F=[9.0, 0.5], integral=[0.1, -0.2], dt=0.001, K_p=0.5, K_i=20)" in text
    assert "restore them" in text and "hidden tests try other inputs" in text
    assert issubclass(recorded.NotRecorded, recorded.CheckFailed)   # shown as the message alone


def test_a_hidden_test_without_the_keys_says_so(monkeypatch):
    """In the student build (no course_lib.keys) a check called with rng says it is a hidden test."""
    from course_lib import force_feedback as ff

    for name in [m for m in sys.modules if m == "course_lib.keys" or m.startswith("course_lib.keys.")]:
        monkeypatch.setitem(sys.modules, name, None)
    try:
        ff.check_joint_torques(lambda J, F, g=None: np.asarray(J).T @ F, rng=np.random.default_rng(0))
    except recorded.CheckFailed as error:
        assert "ff.check_joint_torques(..., rng=...) is a hidden test" in str(error)
        assert "without rng" in str(error)
    else:
        raise AssertionError("a hidden test ran without the keys")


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
