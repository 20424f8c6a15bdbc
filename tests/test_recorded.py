"""The student build's self-checks read the exercises' laws from course_lib/recorded_values.py (data:
the laws at the self-checks' inputs). It must be what `python -m course_lib.keys.record` records
from course_lib.keys.laws now, and the self-checks must pass the instructor's answers without
course_lib.keys (as in the student release)."""

from __future__ import annotations

import copy
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from course_lib import recorded
from course_lib.keys import record

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fresh():
    """What the keys and the self-checks record now, recorded in a process of its own as the instructor's
    `python -m course_lib.keys.record` does (in this one, an earlier test may have armed the grading guard,
    which would flag the recorder's stand-in for recorded.law)."""
    code = ("import contextlib, io, sys\nfrom course_lib.keys import record\n"
            "with contextlib.redirect_stdout(io.StringIO()):   # the self-checks' own messages\n"
            "    text = record.current_source()\nsys.stdout.write(text)\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return record.values(done.stdout)


def test_recorded_values_are_what_the_keys_give_now(fresh):
    stale = record.out_of_date(record.values(record.TARGET.read_text()), fresh)
    assert not stale, ("course_lib/recorded_values.py is out of date: run .venv/bin/python -m course_lib.keys.record\n"
                       + "\n".join(stale[:10]))


def _map_floats(value, change):
    if isinstance(value, float):
        return change(value)
    if isinstance(value, list):
        return [_map_floats(v, change) for v in value]
    if isinstance(value, dict):
        return {k: _map_floats(v, change) for k, v in value.items()}
    return value


def test_a_recording_from_another_machine_is_up_to_date(fresh):
    """Two CPUs' floating-point kernels differ in the last bits: every recorded number moved by a
    relative 1e-12 (far more than the 8.9e-16 seen between two machines) is still up to date."""
    moved = dict(fresh, LAWS=_map_floats(fresh["LAWS"], lambda v: v * (1 + 1e-12)))
    assert moved["LAWS"] != fresh["LAWS"]
    assert record.out_of_date(moved, fresh) == []


def test_a_number_off_by_1e_3_is_out_of_date_and_named(fresh):
    laws = copy.deepcopy(fresh["LAWS"])
    inputs, result = laws["pi_force_step"][2]
    result["tuple"][0][1][0] += 1e-3               # the command's first entry
    stale = record.out_of_date(dict(fresh, LAWS=laws), fresh)
    assert len(stale) == 1, stale
    assert stale[0].startswith("LAWS['pi_force_step'] entry 2 (pi_force_step(") and "['tuple'][0][1][0]" in stale[0]


def test_structure_must_be_the_same_exactly(fresh):
    """Names, entries and shapes are not numbers: any change there is out of date."""
    laws = copy.deepcopy(fresh["LAWS"])
    laws["pi_force_step"].pop()
    del laws["direct_force_offset"]
    checks = copy.deepcopy(fresh["SELF_CHECKS"])
    checks["pi_force_step"]["checks"].append("ff.check_other")
    stale = record.out_of_date(dict(fresh, LAWS=laws, SELF_CHECKS=checks), fresh)
    assert any(line.startswith("LAWS['pi_force_step'] has ") for line in stale), stale
    assert "LAWS['direct_force_offset'] is missing" in stale
    assert any(line.startswith("SELF_CHECKS['pi_force_step'] is ") for line in stale), stale
    shape = copy.deepcopy(fresh["LAWS"])
    shape["jacobian_transpose_torques"][0][1][0] = [1, 2]       # the result's shape (2,) read as (1, 2)
    assert record.out_of_date(dict(fresh, LAWS=shape), fresh)


def test_the_check_command_uses_the_same_comparison(tmp_path, monkeypatch, fresh):
    text = record.TARGET.read_text()
    target = tmp_path / "recorded_values.py"
    monkeypatch.setattr(record, "TARGET", target)
    monkeypatch.setattr(record, "current_source", lambda: text)
    target.write_text(text.replace("-5.999999999999999e-05", "-5.999999999999998e-05", 1))   # a last-bit change
    assert record.main(["--check"]) == 0
    target.write_text(text.replace("-5.999999999999999e-05", "-6.1e-05", 1))
    assert record.main(["--check"]) == 1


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
    """In the student build (no course_lib.keys) a hidden test cannot run by mistake: the public
    self-check takes no rng (it never draws random inputs it has no law for), and the hidden checks
    live in the grading package alone, whose import fails naming it."""
    import inspect

    from course_lib import force_feedback as ff

    for name in ("check_tip_jacobian", "check_joint_torques", "check_pi_step", "check_pi_controller", "check_pi_reset"):
        assert "rng" not in inspect.signature(getattr(ff, name)).parameters, name
    with pytest.raises(TypeError, match="rng"):
        ff.check_joint_torques(lambda J, F, g=None: np.asarray(J).T @ F, rng=np.random.default_rng(0))
    for name in [m for m in sys.modules if m == "course_lib.keys" or m.startswith("course_lib.keys.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "course_lib.keys", None)
    with pytest.raises(ImportError) as error:
        from course_lib.keys import force_feedback as hidden  # noqa: F401
    assert "course_lib.keys" in str(error.value)
    ff.check_joint_torques(lambda J, F, g=None: np.asarray(J).T @ F)   # the self-check runs without them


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
