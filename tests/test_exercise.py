"""course_lib.exercise: the one way every assignment writes a check."""

from __future__ import annotations

import numpy as np
import pytest

import course_lib as cl
from course_lib import checks, exercise
from course_lib.checks import CheckFailed


def test_check_turns_a_stub_into_the_courses_message():
    @exercise.check
    def judge(answer):
        return answer()

    def stub():
        raise NotImplementedError()

    with pytest.raises(CheckFailed, match=r"still raises NotImplementedError.*raise NotImplementedError\(\)"):
        judge(stub)
    assert judge(lambda: 3) == 3


def test_check_explains_a_stopped_simulation_and_a_stub_inside_one():
    plant = cl.planar_arm()

    @exercise.check
    def judge(controller):
        return cl.simulate(plant, controller, 0.01, q0=[0.3, 0.8], progress=False)

    def stub(state, model):
        raise NotImplementedError()

    with pytest.raises(CheckFailed, match="Your controller still raises NotImplementedError"):
        judge(stub)
    with pytest.raises(CheckFailed, match="The simulation of your code stopped"):
        judge(lambda state, model: np.array([np.nan, 0.0]))


def test_simulated_names_where_and_the_hint():
    plant = cl.planar_arm()
    stopped = r"^run 2: the simulation stopped\. .*Hint: lower the gains\.\n\[diagnosis: simulation-stopped\]$"
    with pytest.raises(CheckFailed, match=stopped):
        exercise.simulated("run 2", cl.simulate, plant, lambda s, m: [np.inf, 0.0], 0.01, q0=[0.3, 0.8],
                           progress=False, hint="lower the gains.")


def test_refuse_judges_by_identity_not_by_name():
    def course_law(x):
        return 2 * x

    def uses_it(x):
        return course_law(x)

    def own(x):          # the student's own, with no tie to course_law
        return x + x

    own.__name__ = "course_law"
    exercise.refuse("f(1)", own, {"the course's law": course_law}, "Write it yourself.")
    with pytest.raises(CheckFailed, match=r"^f\(1\) runs the course's law, the course's .*Write it yourself\."):
        exercise.refuse("f(1)", uses_it, {"the course's law": course_law}, "Write it yourself.")
    with pytest.raises(CheckFailed, match=r"^f\(1\) runs the course's simulation, the course's"):
        exercise.refuse("f(1)", uses_it, {"the course's simulation": [len, course_law]}, "Write it yourself.")


def test_expect_names_a_typical_mistake_and_otherwise_says_what_was_expected():
    J, F = np.array([[1.0, 2.0], [0.0, 1.0]]), np.array([3.0, 1.0])
    variants = [(J @ F, "returned J @ F: use the transpose.")]
    exercise.expect("tau", J.T @ F, J.T @ F, variants)
    with pytest.raises(CheckFailed, match=r"^tau returned J @ F: use the transpose\.\n\[diagnosis: returned-j-f\]$"):
        exercise.expect("tau", J @ F, J.T @ F, variants)
    with pytest.raises(AssertionError, match="expected"):
        exercise.expect("tau", [0.0, 0.0], J.T @ F, variants)
    assert exercise.diagnose([5.0, 1.0], variants) == "returned J @ F: use the transpose."
    assert exercise.diagnose([9.0, 9.0], variants) is None


def test_choice_checks_the_form_without_a_key_and_scores_with_one(capsys):
    options = {"a": "one", "b": "two"}
    exercise.choice("b", options)
    with pytest.raises(AssertionError):
        exercise.choice("z", options)
    assert exercise.choice("b", options, key="b", points=2) == 2
    capsys.readouterr()
    assert exercise.choice("a", options, key="b", points=2) == 0
    assert "'b'" not in capsys.readouterr().out                        # never prints the right letter


def test_hidden_rng_is_the_given_one_or_the_students():
    rng = np.random.default_rng(3)
    assert exercise.hidden_rng(rng) is rng
    assert isinstance(exercise.hidden_rng(), np.random.Generator)
    assert checks.random_generator is exercise.checks.random_generator


def test_construct_makes_refuses_and_resets_the_students_object():
    class Law:
        resets = 0

        def __init__(self, gain):
            self.gain = gain

        def reset(self):
            Law.resets += 1

        def __call__(self, x):
            return self.gain * x

    law = exercise.construct("Law(2)", Law, 2.0, refused={}, task="", usage="law(x)")
    assert law(3.0) == 6.0 and Law.resets == 1
    not_callable = r"^Law\(2\) should make an object you can call as law\(x\), got a float\.\n\[diagnosis: wrong\]$"
    with pytest.raises(CheckFailed, match=not_callable):
        exercise.construct("Law(2)", lambda gain: gain, 2.0, refused={}, task="", usage="law(x)")
    with pytest.raises(CheckFailed, match=r"^Law\(2\) runs the course's law, .*Write it yourself\."):
        exercise.construct("Law(2)", Law, 2.0, refused={"the course's law": Law}, task="Write it yourself.",
                           usage="law(x)")


def test_transfer_function_values_are_the_students_tf_at_the_frequencies():
    import control

    omega = np.array([1.0, 10.0])
    values = exercise.transfer_function_values("Y(1, 2, 3)", lambda m, b, k: control.tf([1], [m, b, k]),
                                               (1.0, 2.0, 3.0), omega, call_name="admittance_tf")
    np.testing.assert_allclose(values, 1 / (3.0 - omega ** 2 + 2j * omega), rtol=1e-9)
    with pytest.raises(CheckFailed, match="Y\\(1, 2, 3\\) should return a control.TransferFunction, got a list"):
        exercise.transfer_function_values("Y(1, 2, 3)", lambda m, b, k: [1, 2], (1.0, 2.0, 3.0), omega,
                                          call_name="admittance_tf")


# --- the standing: per exercise, what its self-check found ------------------------------------------------
def test_standing_says_right_format_only_or_not_done(capsys, monkeypatch):
    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)

    @exercise.check
    def check_numbers(answer):
        exercise.expect("answer()", checks.call(answer), 2.0)

    @exercise.check
    def check_letter(answer):
        return exercise.choice(answer, {"a": "one", "b": "two"})

    @exercise.check
    def check_unrun(answer):
        return None

    check_numbers(lambda: 2.0)
    check_letter(lambda: "a")
    exercises = {"Exercise 1 (numbers)": check_numbers, "Exercise 2": check_letter, "Exercise 3": check_unrun}
    assert exercise.standing(exercises) == {"Exercise 1 (numbers)": "right", "Exercise 2": "format",
                                            "Exercise 3": None}
    out = capsys.readouterr().out
    assert "Exercise 1 (numbers)  checked and right" in out
    assert "Exercise 2            format only \u2014 graded later" in out
    assert "Exercise 3            not done (its self-check has not run)" in out
    with pytest.raises(CheckFailed):
        check_numbers(lambda: 3.0)                       # now wrong: the last run counts
    with pytest.raises(CheckFailed):
        check_letter(lambda: "z")
    assert set(exercise.standing(exercises).values()) == {"failed", None}
    assert "not done (its self-check fails)" in capsys.readouterr().out
    with pytest.raises(TypeError, match="not a course self-check"):
        exercise.standing({"Exercise 4": lambda answer: None})


def test_a_check_inside_a_check_does_not_count_for_the_standing():
    @exercise.check
    def inner(answer):
        return exercise.choice(answer, {"a": "one"})

    @exercise.check
    def outer(answer):
        inner(answer)
        exercise.expect("x", 1.0, 1.0)

    outer(lambda: "a")
    assert exercise.standing({"outer": outer, "inner": inner}) == {"outer": "format", "inner": None}


def standing_source(nb) -> str:
    """The standing cell a notebook ends with: one row per graded cell, labelled by its exercise (the
    heading "### Exercise N" above it) and, where an exercise has several graded cells, by the name of
    its self-check (the first `alias.check_...(answer, ...)` call before the hidden tests)."""
    import ast
    import re

    rows, number = [], "?"
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            found = re.findall(r"^#{2,4}\s*Exercise\s+(\d+)", cell.source, flags=re.M)
            number = found[-1] if found else number
            continue
        meta = cell.metadata.get("nbgrader", {})
        if not (meta.get("grade") and cell.cell_type == "code"):
            continue
        visible = cell.source.split("### BEGIN HIDDEN TESTS")[0]
        call = next(node for node in ast.walk(ast.parse(visible))
                    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr.startswith("check_") and isinstance(node.func.value, ast.Name))
        rows.append([f"Exercise {number}", f"{call.func.value.id}.{call.func.attr}"])
    labels = [label for label, _ in rows]
    for row in rows:
        if labels.count(row[0]) > 1:
            row[0] += f" ({row[1].split('.check_')[1].replace('_', ' ')})"
    lines = ["# Your standing: per exercise, what its self-check found when you last ran it (nothing here is a grade).",
             "from course_lib.exercise import standing", "", "standing({"]
    lines += [f"    {label!r}: {check}," for label, check in rows]
    lines.append("});")
    return "\n".join(lines)


# --- Validate tells the truth -----------------------------------------------------------------------------
def test_format_checks_write_the_note_to_stderr_under_validate_only(capsys, monkeypatch):
    options = {"a": "one", "b": "two"}
    for mode, written in ((None, False), ("autograde", False), ("validate", True)):
        if mode is None:
            monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
        else:
            monkeypatch.setenv("NBGRADER_EXECUTION", mode)
        exercise.choice("b", options)
        checks.check_label_format({"x": "force"}, ["x"], ["force", "motion"])
        captured = capsys.readouterr()
        assert "Format OK: you chose 'b'" in captured.out
        assert captured.err == (checks.FORMAT_ONLY_NOTE + "\n") * 2 * written, (mode, captured.err)
    # while the instructor grades (the grading seed is in the kernel), never, whatever nbgrader's mode says
    monkeypatch.setattr(checks, "_GRADING_SEED", "seed-of-a-student")
    exercise.choice("b", options)
    assert capsys.readouterr().err == ""
    # a wrong form is a failed check, not a note; a scored choice writes no note either
    monkeypatch.setattr(checks, "_GRADING_SEED", None)
    with pytest.raises(CheckFailed):
        exercise.choice("z", options)
    exercise.choice("a", options, key="b")
    assert capsys.readouterr().err == ""
    assert "not because it is wrong" in checks.FORMAT_ONLY_NOTE and "pass" not in checks.FORMAT_ONLY_NOTE


def _every_label_wrong(release):
    """01's student notebook with every label and the letter wrong (the keys flipped)."""
    from conftest import with_answers
    from course_lib.keys import interaction as keys

    flip = {"force": "motion", "motion": "force", "passive": "active", "active": "passive"}

    def returning(name, key):
        body = "".join(f"        {item!r}: {flip[label]!r},\n" for item, label in key.items())
        return f"def {name}():\n    return {{\n{body}    }}\n"

    wrong_letter = next(letter for letter in keys.ic.EXERCISE_3_OPTIONS if letter != keys.EXERCISE_3_ANSWER)
    return with_answers(release, {
        "classify_tasks": returning("classify_tasks", keys.TASK_KEY),
        "classify_properties": returning("classify_properties", keys.PROPERTY_KEY),
        "answer_exercise_3": f"def answer_exercise_3():\n    return {wrong_letter!r}\n"})


@pytest.mark.integration
def test_validate_on_01_with_every_label_wrong_names_the_cells_format_only(tmp_path):
    """nbgrader's Validator, as the server runs it for the Validate button: with every label wrong the
    format is fine, and the result is no success but the three graded cells, each with the note."""
    from nbgrader.validator import Validator

    from conftest import ASSIGNMENTS, copy_course, read, release_path
    from course_lib.keys import interaction as keys
    from instructor.common import load_config

    assignment = ASSIGNMENTS[0]
    root = copy_course(tmp_path)
    path = release_path(assignment, root)
    wrong = _every_label_wrong(read(path))
    nbformat_write(wrong, path)
    results = Validator(config=load_config(root)).validate(str(path))
    assert set(results) == {"failed"}, results           # not a success
    failed = results["failed"]
    assert len(failed) == 3, [cell["source"][:80] for cell in failed]
    for cell, check in zip(failed, ("check_classify_tasks", "check_classify_properties", "check_exercise_3")):
        assert f"ic.{check}(" in cell["source"]
        assert cell["raw_error"].strip().endswith(checks.FORMAT_ONLY_NOTE), cell["raw_error"]
        assert "Traceback" not in cell["raw_error"] and "passes" not in cell["raw_error"]
    # what 01's text tells the student Validate shows
    said = next(c.source for c in read(path).cells if c.get("id") == "exercises")
    assert '"Format OK \u2014 not graded yet"' in " ".join(said.split())
    assert checks.FORMAT_ONLY_NOTE.startswith("Format OK \u2014 not graded yet")
    # and the same notebook, graded, loses exactly the points of its wrong labels, with no note in stderr
    from in_process import grade_in_process

    result = grade_in_process(assignment, wrong)
    assert result.scores == {"test_classify_tasks": 0.0, "test_classify_properties": 0.0, "test_exercise_3": 0.0}
    assert all(checks.FORMAT_ONLY_NOTE not in text for text in result.texts.values())


def nbformat_write(nb, path):
    import nbformat

    nbformat.write(nb, str(path))


def test_every_notebook_ends_with_its_standing():
    """The last cell of every solution (and so student) notebook is the standing, one row per graded cell,
    labelled by its exercise; every self-check it names is a course check. (After changing the graded cells,
    replace the last cell's source by the one this test prints.)"""
    from conftest import ASSIGNMENTS, read, release_path, solution_path

    for assignment in ASSIGNMENTS:
        for path in (solution_path(assignment), release_path(assignment)):
            nb = read(path)
            assert nb.cells[-1].cell_type == "code" and nb.cells[-1].get("id") == "standing", path
            assert nb.cells[-1].source == standing_source(nb), (
                f"{path}: the standing is not the one of its graded cells; it should be:\n{standing_source(nb)}")


def test_every_standing_names_course_self_checks(monkeypatch):
    import importlib
    import re

    from conftest import ASSIGNMENTS, read, solution_path

    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
    for assignment in ASSIGNMENTS:
        setup = next(c.source for c in read(solution_path(assignment)).cells if c.get("id") == "setup")
        aliases = {alias: module for module, alias in re.findall(r"from course_lib import (\w+) as (\w+)", setup)}
        aliases.update({m: m for m in re.findall(r"from course_lib import (\w+)$", setup, flags=re.M)})
        for alias, name in re.findall(r"(\w+)\.(check_\w+),", read(solution_path(assignment)).cells[-1].source):
            check = getattr(importlib.import_module(f"course_lib.{aliases[alias]}"), name)
            assert getattr(check, "course_check", None), (assignment, name)


# --- diagnosis codes: every failure ends with "[diagnosis: <code>]" (instructor/stats.py counts them) -----------
#: a judge module's table of typical mistakes, keyed: the keys become the codes
CODED_MISTAKES = {"force_sign": "the force has the wrong sign: f_e = -state.F",
                  "dt_1ms": "the step uses dt = 0.001 s instead of dt = {dt!r} s"}


@exercise.check
def _coded_judge(answer):
    got = checks.call(answer, name="answer")
    why = exercise.diagnose(got, [(1.0, CODED_MISTAKES["force_sign"]), (2.0, CODED_MISTAKES["dt_1ms"].format(dt=0.002)),
                                  (3.0, "the spring has the wrong sign (k < 0): it pushes away"),
                                  (4.0, "an entry with its own code", "own-code")])
    if why is not None:
        exercise.fail(f"answer() returned {got}: {why}")
    exercise.expect("answer()", got, 0.0, variants=[(5.0, "left out the gravity torques.", "no-gravity")])


def _stub():
    raise NotImplementedError()


def _crash():
    return 1 / 0


@pytest.mark.parametrize("answer, code", [
    (lambda: 0.0, None), (lambda: 1.0, "force-sign"), (lambda: 2.0, "dt-1ms"), (lambda: 3.0, "spring-has-wrong-sign"),
    (lambda: 4.0, "own-code"), (lambda: 5.0, "no-gravity"), (lambda: 6.0, "wrong"), (_stub, "not-attempted"),
    (_crash, "error")])
def test_every_failure_of_a_check_carries_one_stable_code(answer, code):
    """A keyed table's key (its message used as is or formatted from a template), an entry's own code, the
    slug of an unkeyed message, a generic wrong answer, a stub and a crash: each its code, on the message's
    last line and as the exception's `diagnosis`; the message before it unchanged."""
    if code is None:
        assert _coded_judge(answer) is None
        return
    with pytest.raises(CheckFailed) as raised:
        _coded_judge(answer)
    text = str(raised.value)
    assert raised.value.diagnosis == code and text.endswith(f"\n[diagnosis: {code}]")
    assert text.count("[diagnosis:") == 1 and exercise.diagnosis_of(text) == code
    body = text.rsplit("\n", 1)[0]
    assert "[diagnosis" not in body and body.strip()
    if code in ("force-sign", "dt-1ms"):
        assert body.startswith("answer() returned") and ("wrong sign" in body or "0.002" in body)


def test_the_code_is_the_same_for_every_student_whatever_the_numbers():
    assert exercise.diagnosis_code("the force has the wrong sign: state.F is ...") == "force-has-wrong-sign"
    assert (exercise.diagnosis_code("the integral used dt = 0.001 s instead of 0.002 s")
            == exercise.diagnosis_code("the integral used dt = 0.004 s instead of 0.01 s"))
    assert exercise.diagnosis_code("42") == "wrong"
    # the numbers as they print, exponents too (6e-05 once gave the word "e": "returned-e-m" beside "returned-m")
    assert {exercise.diagnosis_code(f"returned {v} m, expected 0 m: ...")
            for v in ("6e-05", "-0.00023", "1.5E+03", "nan", "-inf", "7")} == {"returned-m"}
    with pytest.raises(CheckFailed) as raised:
        exercise.fail("12 calls at dt = 0.002 s: off by 3 mm. Likely cause: the step forgets the period dt (x += v).")
    assert raised.value.diagnosis == "step-forgets-period-dt"
    assert exercise.diagnosis_of("no code here") is None
    assert exercise.diagnosis_of("Check failed: x\n[diagnosis: s-inverted]\n") == "s-inverted"


def test_a_failure_from_the_checks_module_gets_a_code_from_the_check_around_it():
    """check_array's own "expected ..., got ..." (raised without exercise.fail) leaves the check with WRONG;
    a nested check's code is kept by the outer one (one line, not two)."""
    @exercise.check
    def inner(x):
        exercise.fail("x is upside down.", code="upside-down")

    @exercise.check
    def outer(x):
        inner(x)

    @exercise.check
    def plain(x):
        checks.check_array("x", x, [1.0])

    with pytest.raises(CheckFailed) as raised:
        plain([2.0])
    assert raised.value.diagnosis == "wrong" and str(raised.value).startswith("x: expected")
    with pytest.raises(CheckFailed) as raised:
        outer(1)
    assert str(raised.value) == "x is upside down.\n[diagnosis: upside-down]"


def test_a_wrong_choice_prints_which_letter_on_stdout_only(capsys):
    options = {"a": "one", "b": "two", "c": "three"}
    assert exercise.choice(lambda: "(c)", options, key="b") == 0.0
    out, err = capsys.readouterr()
    assert out.strip().endswith("[diagnosis: chose-c]") and err == ""
    assert exercise.choice("z", options, key="b") == 0.0
    assert capsys.readouterr().out.strip().endswith("[diagnosis: invalid-choice]")
    assert exercise.choice("b", options, key="b") == 1.0
    assert "[diagnosis" not in capsys.readouterr().out


def test_a_complaint_carries_the_format_code(monkeypatch):
    monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
    with pytest.raises(CheckFailed) as raised:
        exercise.complain("the entry for 'x' should be a dict.")
    assert raised.value.diagnosis == "format"


def test_the_rendered_failure_shows_the_code_as_its_own_last_line():
    with pytest.raises(CheckFailed) as raised:
        exercise.fail("the spring has the wrong sign.", code="spring-sign")
    lines = raised.value._render_traceback_()
    assert lines[-1] == "[diagnosis: spring-sign]" and "wrong sign" in lines[0]
