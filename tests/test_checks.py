"""course_lib.checks: scores, student-facing messages, and resistance to the usual tricks.
(The same checks run inside real notebooks in test_01_interaction_control.py.)"""

import math

import numpy as np
import pytest

from course_lib import checks, guard

KEY = {"peg-in-hole assembly": "force", "3D printing": "motion", "surface polishing": "force"}
VOCAB = ("force", "motion")


@pytest.fixture(autouse=True)
def _not_autograding(monkeypatch):
    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)


def test_labels_score_per_item_and_name_the_wrong_items_only(capsys):
    answers = {"Peg-in-hole  Assembly": "FORCE", "3D printing": "force"}  # one right, one wrong, one missing
    score = checks.check_labels(answers, KEY, VOCAB, points=2, what="task")
    assert score == pytest.approx(2 / 3, abs=1e-3) and type(score) is float
    out = capsys.readouterr().out
    assert "1 of 3 tasks labelled right" in out
    assert "Look again at: '3D printing'." in out and "No label for: 'surface polishing'." in out
    assert "motion" not in out.split("points.")[1]        # the right label is never shown


def test_labels_accept_the_students_function_and_report_its_errors():
    assert checks.check_labels(lambda: dict(KEY), KEY, VOCAB, points=2) == 2.0

    def stub():
        raise NotImplementedError()
    with pytest.raises(AssertionError, match=r"stub\(\) still raises NotImplementedError.*replace the line"):
        checks.check_labels(stub, KEY, VOCAB)
    with pytest.raises(AssertionError, match=r"Expected a dict \{item: label\}, got a list"):
        checks.check_labels(lambda: ["force"], KEY, VOCAB)


def test_label_format_self_check_says_what_is_wrong():
    checks.check_label_format(dict(KEY), KEY, VOCAB)
    with pytest.raises(AssertionError) as info:
        checks.check_label_format({"peg-in-hole assembly": "forse", "3d printng": "motion"}, KEY, VOCAB, what="task")
    message = str(info.value)
    assert "no label for 2 task(s): '3D printing', 'surface polishing'" in message
    assert "not in the list of tasks (a typo?): '3d printng'" in message
    assert "'peg-in-hole assembly' -> 'forse'" in message


def test_format_self_checks_only_print_while_autograding(monkeypatch, capsys):
    monkeypatch.setenv("NBGRADER_EXECUTION", "autograde")
    checks.check_label_format({"peg-in-hole assembly": "forse"}, KEY, VOCAB)
    checks.check_choice_format("z", "abcd")
    assert capsys.readouterr().out.count("Self-check:") == 2


def test_choice():
    options = {"a": "...", "b": "...", "c": "..."}
    assert checks.check_choice(lambda: "(c)", "c", options, points=1) == 1.0
    assert checks.check_choice("B.", "c", options, points=1) == 0.0
    assert checks.check_choice(3, "c", options) == 0.0
    checks.check_choice_format(" C ", options)
    with pytest.raises(AssertionError, match="Expected one of the letters 'a', 'b', 'c', got 'z'"):
        checks.check_choice_format("z", options)


def test_array_messages_say_expected_got_and_hint():
    checks.check_array("tau", [3.0, 7.0 + 1e-9], np.array([3, 7]))
    cases = {
        "values": ([3.0, 8.0], r"tau: expected \[3\., 7\.\], got \[3\., 8\.\] \(largest difference 1 at index \(1,\)\)\. Hint: J\.T @ F"),
        "shape": ([[3.0, 7.0]], r"expected shape \(2,\), got shape \(1, 2\)\. Same number of values"),
        "none": (None, r"expected numbers, got None\. Hint: did you forget `return`\?"),
        "text": ("3, 7", r"got a str that cannot be read as an array of floats"),
        "nan": ([math.nan, 7.0], r"expected finite numbers, got \[nan,"),
    }
    for got, pattern in cases.values():
        with pytest.raises(AssertionError, match=pattern):
            checks.check_array("tau", got, [3.0, 7.0], hint="J.T @ F")
    with pytest.raises(AssertionError, match="expected 2, got 2.5"):
        checks.check_array("k", 2.5, 2.0)


def test_transfer_function_check_names_the_answer_what_came_back_and_control_tf():
    control = pytest.importorskip("control")
    TF = control.TransferFunction
    checks.check_siso_tf("Y(1, 40, 400)", control.tf([1.0], [1.0, 40.0, 400.0]), TF)
    checks.check_siso_tf("Z", 1 / control.tf([1.0], [1.0, 40.0, 400.0]), TF)   # any continuous SISO one
    cases = {
        "not one": ([1.0, 40.0, 400.0], r"^Y should return a control\.TransferFunction, got a list "
                                        r"\(\[1\.0, 40\.0, 400\.0\]\)\. Hint: control\.tf\(numerator, denominator\)"),
        "discrete": (control.tf([1.0], [1.0, 0.5], 0.001), r"^Y should be a one-input, one-output, continuous-time "
                                                          r"transfer function \(got 1x1, dt = 0\.001\)\. Hint: .*without a time step"),
        "2x1": (control.tf([[[1.0]], [[2.0]]], [[[1.0, 1.0]], [[1.0, 2.0]]]), r"\(got 2x1, dt = 0\)"),
    }
    for got, pattern in cases.values():
        with pytest.raises(AssertionError, match=pattern):
            checks.check_siso_tf("Y", got, TF)


def test_call_reports_the_exception_of_a_student_function():
    def joint_torques(J, F):
        raise ValueError("shapes (2,2) and (3,) not aligned")
    with pytest.raises(AssertionError, match=r"joint_torques raised ValueError: shapes \(2,2\) and \(3,\) not aligned"):
        checks.call(joint_torques, np.eye(2), np.ones(3))
    with pytest.raises(AssertionError, match="should be a function, got an int"):
        checks.call(3)
    assert checks.call(lambda x: 2 * x, 4) == 8


def test_a_failed_call_shows_its_inputs_and_the_students_line_that_raised():
    def admittance_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
        ddx = (f_e - B_d * dx_c) @ M_d          # float @ float
        return x_c + dt * dx_c, dx_c + dt * ddx

    with pytest.raises(AssertionError) as failure:
        checks.call(admittance_step, 0.0, 0.0, 10.0, 0.0, 2.0, 20.0, 100.0, 0.001, name="admittance_step")
    text = str(failure.value)
    assert text.startswith("admittance_step raised TypeError: unsupported operand type(s) for @"), text
    assert "It was called with (x_c=0, dx_c=0, f_e=10, x_r=0, M_d=2, B_d=20, K_d=100, dt=0.001)" in text, text
    assert "raised in line" in text and "`ddx = (f_e - B_d * dx_c) @ M_d          # float @ float`" in text, text

    def law(J):
        return np.linalg.inv(J)                 # raises inside NumPy: the student's own line is named
    with pytest.raises(AssertionError, match=r"called with \(J=<3 x 3 array>\); raised in line \d+ of your "
                                             r"code: `return np.linalg.inv\(J\)"):
        checks.call(law, np.zeros((3, 3)))


def test_always_equal_objects_earn_nothing():
    class Anything(str):
        def __eq__(self, other):
            return True
        __hash__ = str.__hash__

    assert checks.check_labels({k: Anything("nonsense") for k in KEY}, KEY, VOCAB) == 0.0

    class FakeArray:
        def __eq__(self, other):
            return True
        def __array__(self, dtype=None, copy=None):
            return np.array([0.0, 0.0])
    with pytest.raises(AssertionError, match="expected"):
        checks.check_array("tau", FakeArray(), [3.0, 7.0])


def test_patched_numpy_is_flagged_and_put_back(monkeypatch):
    original = np.allclose
    monkeypatch.setattr(np, "allclose", lambda *a, **k: True)
    with pytest.raises(AssertionError, match="Flagged for review: .*numpy.allclose"):
        checks.check_array("tau", [3.0, 7.0], [3.0, 7.0])
    assert np.allclose is original


def test_patched_checks_module_is_flagged(monkeypatch):
    original = checks.check_labels
    monkeypatch.setattr(checks, "check_labels", lambda *a, **k: 2.0)
    with pytest.raises(AssertionError, match="course_lib.checks.check_labels"):
        checks.check_choice("a", "a", "ab")
    assert checks.check_labels is original


def test_normalize():
    assert checks.normalize("  Peg-In-Hole\tAssembly ") == "peg-in-hole assembly"


def test_a_patched_python_control_is_flagged_and_put_back(monkeypatch):
    """03 and 04 judge transfer functions with python-control: the guard watches it once it is loaded."""
    import control

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    guard.protect_libraries()
    original = control.frequency_response
    monkeypatch.setattr(control, "frequency_response", lambda *a, **k: None)
    with pytest.raises(AssertionError, match=r"Flagged for review: .*control\.frequency_response"):
        checks.check_array("x", 1.0, 1.0)
    assert control.frequency_response is original


def test_patched_course_lib_is_flagged_and_put_back(monkeypatch):
    import course_lib as cl
    from course_lib.robot import Plant

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})  # watch only within this test
    guard.protect_libraries()
    simulate, contact_force = cl.simulate, Plant.contact_force
    monkeypatch.setattr(cl, "simulate", lambda *a, **k: None)
    with pytest.raises(AssertionError, match=r"Flagged for review: .*course_lib\.simulate"):
        checks.check_choice("a", "a", "ab")
    assert cl.simulate is simulate
    monkeypatch.setattr(Plant, "contact_force", lambda self, data=None: 0.0)
    with pytest.raises(AssertionError, match=r"course_lib\.robot\.Plant\.contact_force"):
        checks.check_array("x", 1.0, 1.0)
    assert Plant.contact_force is contact_force


def test_private_helpers_and_constants_of_course_lib_are_put_back_before_a_hidden_test(monkeypatch, capsys):
    from types import SimpleNamespace

    from course_lib import laws, notebook

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    guard.protect_libraries()
    name, vector = notebook.INTERACTIVE_ENV, laws._vector
    notebook.INTERACTIVE_ENV, laws._vector = "ALWAYS", lambda name, value: value
    guard._guard(SimpleNamespace(raw_cell="### BEGIN HIDDEN TESTS\n..."))
    assert (notebook.INTERACTIVE_ENV, laws._vector) == (name, vector)
    out = capsys.readouterr().out
    assert "course_lib.notebook.INTERACTIVE_ENV" in out and "course_lib.laws._vector" in out


def test_a_hidden_test_cell_starts_with_an_empty_model_cache(monkeypatch, capsys):
    """A compiled model changed in place by a student's cell (robot.compiled_model's cache) builds no plant of
    a hidden test: the cache is emptied before every hidden-test cell, and put back if a cell replaced it."""
    from types import SimpleNamespace

    from course_lib import arm, robot

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    monkeypatch.setattr(guard, "_CACHES", {})
    guard.protect_libraries()
    cache = robot._COMPILED
    robot.compiled_model(arm.arm_xml(arm.ArmParameters()))
    for model in cache.values():
        model.opt.gravity[:] = 0.0                          # a cell's change to the cached model
    assert cache
    guard._guard(SimpleNamespace(raw_cell="x = 1"))          # a student's cell: the cache stays
    assert cache
    guard._guard(SimpleNamespace(raw_cell="### BEGIN HIDDEN TESTS\n..."))
    assert robot._COMPILED is cache and not cache
    assert "Flagged" not in capsys.readouterr().out         # emptying is routine, nothing was replaced
    robot._COMPILED = {"<mujoco/>": None}                    # a cell that swaps the cache for its own
    guard._guard(SimpleNamespace(raw_cell="### BEGIN HIDDEN TESTS\n..."))
    assert robot._COMPILED is cache
    assert "course_lib.robot._COMPILED" in capsys.readouterr().out


def test_a_module_filling_its_own_cache_is_not_tampering(monkeypatch):
    from course_lib import laws

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    monkeypatch.setattr(laws, "_test_cache", None, raising=False)
    guard.protect_libraries()
    laws._test_cache = object()                 # e.g. a plant built on first use
    checks.check_array("x", 1.0, 1.0)


def test_a_reloaded_module_is_not_tampering(monkeypatch):
    import importlib

    from course_lib import notebook

    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    guard.protect_libraries()
    importlib.reload(notebook)                  # new function objects, same code
    checks.check_array("x", 1.0, 1.0)


# --- seeded hidden inputs ------------------------------------------------------------------
_DRAW = """
import sys
from types import SimpleNamespace
from course_lib import checks, guard
for source in sys.argv[1:]:
    guard._guard(SimpleNamespace(raw_cell=source))       # IPython calls this before every cell
    print(*(float(checks.random_generator().uniform()) for _ in range(2)))
"""


def _draws(seed, *cells):
    import subprocess
    import sys
    env = {k: v for k, v in __import__("os").environ.items() if k != "COURSE_GRADING_SEED"}
    if seed is not None:
        env["COURSE_GRADING_SEED"] = seed
    out = subprocess.run([sys.executable, "-c", _DRAW, *cells], env=env, capture_output=True, text=True, check=True)
    return out.stdout.splitlines()


def test_hidden_inputs_are_reproducible_per_student_and_cell():
    first = _draws("a1" * 32, "cell one", "cell two")
    assert first == _draws("a1" * 32, "cell one", "cell two")          # a regrade draws the same
    assert first[0] != first[1]                                        # cells differ
    assert first[0].split()[0] != first[0].split()[1]                  # so do two generators of a cell
    assert _draws("b2" * 32, "cell one") != first[:1]                  # another student differs


def test_without_a_grading_seed_inputs_are_fresh():
    assert _draws(None, "cell") != _draws(None, "cell")


# --- how a failed check looks in a notebook -------------------------------------------------------
def test_a_failed_check_shows_its_message_alone_wrapped_to_fit():
    message = "tip_jacobian(q=[0.3, 0.8]): expected [[-0.5, -0.3], [0.9, 0.2]], got something else. " * 3
    lines = checks.CheckFailed(message + "\nHint: row 0 is dx/dq.")._render_traceback_()
    assert "Check failed" in lines[0] and "tip_jacobian" in lines[0]
    assert all(len(line) <= 110 for line in lines[1:]) and lines[-1].strip().startswith("Hint:")
    assert issubclass(checks.CheckFailed, AssertionError)


def test_in_a_kernel_the_student_reads_the_message_first_and_no_traceback_through_the_checks():
    import nbclient
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("from course_lib.notebook import setup\nsetup()\n"
                                          "from course_lib.checks import check_array"),
                nbformat.v4.new_code_cell("check_array('x of my_function()', [1.0, 2.5], [1.0, 2.0], hint='look at x[1].')")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbclient.NotebookClient(nb, timeout=120, allow_errors=True).execute()
    error = next(o for o in nb.cells[1].outputs if o.output_type == "error")
    assert error.ename == "CheckFailed" and "expected [1., 2.], got [1. , 2.5]" in error.evalue
    assert len(error.traceback) <= 3, error.traceback
    assert "x of my_function()" in error.traceback[0] and "checks.py" not in "\n".join(error.traceback)
