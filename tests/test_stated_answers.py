"""No student notebook states a graded answer: not in `notebooks/`, not in a built release.

An explanation of a graded answer is a markdown cell of solutions/ with the metadata
{"course": {"after_grading": "<grade_id>"}} (docs/TEMPLATE.md): generate_assignment leaves it out of
the student notebook (instructor/nbgrader_hooks.py `DropAfterGrading`) and the feedback page shows it
right after its graded cell (`AfterGradingExplanations`). What a student notebook must not hold:

- a collapsed `<details>` block (the old "Why (open after you have answered)") or an after_grading cell;
- the key of a multiple-choice exercise spelled next to it: every `key=` of a hidden check in
  course_lib/keys/ that is a letter, found in the notebook as "Exercise N: (b)", "the answer is (b)",
  "(b) is right", `return "b"`...; every `key=` that is a table of labels, as an item next to its label
  ("surface polishing": "force", surface polishing -> force);
- a key's number or formula of the hand-kept table STATED (add your assignment's when you write one).

Each check is shown to fire on a copy of a notebook with the thing planted in it. The feedback side
(the explanation after its cell in a graded submission's page) is tested on a graded 01
(tests/conftest.py's round trip).
"""

from __future__ import annotations

import ast
import copy
import importlib
import inspect
import re
from pathlib import Path

import nbformat
import pytest

from conftest import ASSIGNMENTS, REPO, nbgrader_meta, read, release_path, solution_path

# --- the hand-kept table: numbers and formulas of keys that no student notebook may state --------------------
#: {assignment: [(exercise, regex), ...]}: a regex (searched in every cell's source, case-sensitive) of
#: a key's number or formula in the forms a text would write it (LaTeX, code).
STATED = {
    "01_interaction_control": [
        # the labels: every item of the keys next to its label (the table's pairs, from the keys)
        ("Exercise 1", "TASK_KEY"),
        ("Exercise 2", "PROPERTY_KEY"),
    ],
    "02_jacobian_transpose": [
        ("Exercise 1", r"-\s*l_1\s*\\sin\s*q_1\s*-\s*l_2\s*\\sin\s*\(\s*q_1\s*\+\s*q_2\s*\)"),   # J[0, 0]
        ("Exercise 1", r"-\s*l_?2\s*\\?,?\s*\\sin\s*\(\s*q_1\s*\+\s*q_2\s*\)\s*(?:&|\\\\)"),     # J[0, 1] in a matrix
        ("Exercise 1", r"-\s*l1\s*\*\s*(?:np\.)?sin\(\s*q1\s*\)\s*-\s*l2\s*\*\s*(?:np\.)?sin\(\s*q1\s*\+\s*q2\s*\)"),
        ("Exercise 1", r"-\s*l1\s*\*\s*s1\s*-\s*l2\s*\*\s*s12"),
    ],
    "03_impedance_control": [
        ("Exercise 1", r"heavier virtual mass jumps less"),
        ("Exercise 2", r"k_d\s*=\s*m_d\s*\\?,?\s*\\omega\s*\^\s*\{?2\}?\s*\+\s*A\s*\\?,?\s*\\cos\s*\\?varphi"),
        ("Exercise 2", r"b_d\s*=\s*-\s*\\frac\s*\{\s*A\s*\}\s*\{\s*\\omega\s*\}\s*\\?,?\s*\\sin\s*\\?varphi"),
        ("Exercise 2", r"A\s*\*\s*np\.cos\(\s*phi\s*\)"),
        ("Exercise 2", r"-\s*A\s*\*\s*np\.sin\(\s*phi\s*\)\s*/\s*omega"),
        ("Exercise 2", r"A\s*\\?,?\s*e\^\{\s*-\s*j\s*\\varphi\s*\}"),
        # Exercise 5 (b): b_d = sqrt(10^n m_d k_d), in LaTeX or in code
        ("Exercise 5", r"\\sqrt\s*\{?\s*10\s*\^"),
        ("Exercise 5", r"10(\.0)?\s*\*\*\s*\(?\s*decades\s*\)?\s*\*\s*m_d\s*\*\s*k_d"),
    ],
    "04_admittance_control": [
        ("Exercise 1", r'return\s*"b"'),
        ("Exercise 2", r'return\s*"d"'),
        ("Exercise 5", r"K_d\s*=\s*1(\.0)?\s*/\s*compliance"),
        ("Exercise 5", r"B_d\s*=\s*K_d\s*/\s*w_spring_damper"),
        ("Exercise 5", r"M_d\s*=\s*B_d\s*/\s*w_damper_mass"),
        ("Exercise 5", r"M_d\s*=\s*2(\.0)?\s*kg|B_d\s*=\s*100(\.0)?\s*N·s/m|K_d\s*=\s*500(\.0)?\s*N/m"),
        ("Exercise 6", r"1(\.0)?\s*/\s*K_d\s*\+\s*1(\.0)?\s*/\s*K_p\s*\+\s*1(\.0)?\s*/\s*k_w"),
        ("Exercise 6", r"\\frac\{1\}\{K_d\}\s*\+\s*\\frac\{1\}\{K_p\}"),
        ("Exercise 6", r"5\.71\d*\s*N"),
    ],
    "05_direct_force_control": [
        ("Exercise 3", r"\(m_\\text\{foot\}\s*-\s*\\hat m\)"),
        ("Exercise 3", r"foot_mass\s*-\s*model_foot_mass"),
        ("Exercise 3", r"f_d\s*/\s*k_w\s*\+\s*\(f_d\s*-"),
        ("Exercise 4", r"Exercise\s*4\s*:?\**\s*:?\s*\(b\)"),
        ("Exercise 4", r"\(b\)\.\s*At the steady state the force error"),
        ("Exercise 4", r"PD inner loop needs a position error to push"),
    ],
    "06_hybrid_control": [
        ("Exercise 2", r"0\.0334|0\.683|0\.00317|0\.0359"),         # the self-check's expected errors
        ("Exercise 2", r"R_c\.T\s*@\s*\(\s*f\s*-\s*f_d\s*\)"),
        ("Exercise 3", r"self\.integral\s*=\s*self\.integral\s*\+\s*s\s*\*\s*F_e"),
    ],
    "07_monopod": [
        ("Exercise 2", r"K_i\$?\s*=\s*80\b"),
        ("Exercise 2", r'"K_i":\s*80'),
        ("Exercise 2", r"K_i\$? from 70 to 100"),
    ],
}
# --- the student notebooks: notebooks/ and a built release -----------------------------------------------------
@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    """The student release, built from this working tree with instructor/release.py."""
    from instructor.release import build

    return build(tmp_path_factory.mktemp("stated") / "release", root=REPO)


def student_notebooks(where: Path) -> dict[str, object]:
    return {a: read(where / "notebooks" / a / f"{a}.ipynb") for a in ASSIGNMENTS}


# --- the keys, from course_lib/keys --------------------------------------------------------------------------
def hidden_calls(assignment: str) -> dict[str, tuple[str, str]]:
    """{grade_id: (keys module, function)} of the hidden check each graded cell of solutions/ calls."""
    calls = {}
    for cell in read(solution_path(assignment)).cells:
        meta = nbgrader_meta(cell)
        if not (meta.get("grade") and "### BEGIN HIDDEN TESTS" in cell.source):
            continue
        region = cell.source.split("### BEGIN HIDDEN TESTS")[1].split("### END HIDDEN TESTS")[0]
        module = re.search(r"from (course_lib\.keys)(?:\.(\w+))? import (\w+) as (\w+)", region)
        assert module, region
        package = module.group(1) + (f".{module.group(2)}" if module.group(2) else "") + f".{module.group(3)}"
        function = re.search(rf"\b{module.group(4)}\.(\w+)\(", region).group(1)
        calls[meta["grade_id"]] = (package, function)
    return calls


def exercise_of(assignment: str) -> dict[str, str]:
    """{grade_id: "Exercise N"} of the graded cells of solutions/, from the headings above them."""
    found, current = {}, None
    for cell in read(solution_path(assignment)).cells:
        if cell.cell_type == "markdown":
            numbers = re.findall(r"^#{2,4}\s*Exercise\s+(\d+)", cell.source, flags=re.M)
            current = f"Exercise {numbers[-1]}" if numbers else current
        elif nbgrader_meta(cell).get("grade"):
            found[nbgrader_meta(cell)["grade_id"]] = current
    return found


def keys_of(module_name: str, function_name: str) -> list[object]:
    """The values of every `key=` argument the hidden check passes (a letter, or a table of labels)."""
    module = importlib.import_module(module_name)
    function = inspect.unwrap(getattr(module, function_name))
    tree = ast.parse(inspect.getsource(inspect.getmodule(function)))
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == function.__name__)
    found = []
    for call in ast.walk(node):
        if isinstance(call, ast.Call):
            for keyword in call.keywords:
                if keyword.arg == "key" and isinstance(keyword.value, ast.Name):
                    found.append(getattr(inspect.getmodule(function), keyword.value.id))
    return found


def choice_keys() -> list[tuple[str, str, str]]:
    """(assignment, "Exercise N", letter) of every multiple-choice key."""
    out = []
    for assignment in ASSIGNMENTS:
        exercises = exercise_of(assignment)
        for grade_id, (module, function) in hidden_calls(assignment).items():
            out += [(assignment, exercises[grade_id], key) for key in keys_of(module, function)
                    if isinstance(key, str) and len(key) == 1]
    return out


def label_keys(assignment: str) -> dict[str, dict]:
    """{name of the key in its module: {item: label}} of the labelling keys of an assignment (flattened)."""
    out = {}
    for module, function in hidden_calls(assignment).values():
        for key in keys_of(module, function):
            if isinstance(key, dict):
                name = next(n for n, v in vars(importlib.import_module(module)).items() if v is key)
                out[name] = _flat(key)
    return out


def _flat(key: dict) -> dict:
    flat = {}
    for item, label in key.items():
        if isinstance(label, dict):
            flat.update({f"{sub}": value for sub, value in label.items()})
        else:
            flat[item] = label
    return flat


# --- what a student notebook must not hold -------------------------------------------------------------------
def _sections(nb) -> list[tuple[str | None, str]]:
    """(exercise heading's "Exercise N" or None, source) of every cell, in order."""
    out, current = [], None
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            if re.search(r"^##\s", cell.source, flags=re.M) and not re.search(r"^#{2,4}\s*Exercise", cell.source,
                                                                          flags=re.M):
                current = None       # a new section that is no exercise ("## Going deeper")
            numbers = re.findall(r"^#{2,4}\s*Exercise\s+(\d+)", cell.source, flags=re.M)
            current = f"Exercise {numbers[-1]}" if numbers else current
        out.append((current, cell.source))
    return out


def letter_patterns(exercise: str, letter: str) -> tuple[list[str], list[str]]:
    """(anywhere, in the exercise's own section): regexes of the letter spelled as the answer."""
    n = exercise.split()[-1]
    spelled = rf"(?:\(\s*{letter}\s*\)|[\"'`]{letter}[\"'`]|\*\*{letter}\*\*)"
    anywhere = [rf"Exercise\s+{n}\b[^\n]{{0,12}}?[:=\u2014\u2013-]\s*\**\s*{spelled}"]
    section = [rf"(?i:answer|key|solution|right|correct)\b[^.\n]{{0,40}}?\b(?:is|was|:|=)\s*\**\s*{spelled}",
               rf"{spelled}\s+is\s+(?:the\s+)?(?i:right|correct|answer|key)\b",
               rf"return\s+{spelled}"]
    return anywhere, section


def pair_pattern(item: str, label: str) -> str:
    """An item of a labelling next to its label: "item": "label", item -> label, item: label, item = label."""
    return (rf"{re.escape(item)}[\"'`*]*\s*(?::|=|->|\u2192|\bis\b|\bneeds\b)\s*[\"'`*]*(?i:{re.escape(label)})\b")


def stated_answers(assignment: str, nb) -> list[str]:
    """What `nb` (a student notebook of `assignment`) states of a graded answer; [] if nothing."""
    problems = []
    for k, cell in enumerate(nb.cells):
        if "<details" in cell.source:
            problems.append(f"cell {k} holds a <details> block: an explanation goes in an after_grading cell of "
                            f"solutions/ (docs/TEMPLATE.md)")
        if "after_grading" in cell.get("metadata", {}).get("course", {}):
            problems.append(f"cell {k} is an after_grading explanation: it belongs in solutions/ only")
    sections = _sections(nb)
    text = "\n".join(source for _, source in sections)
    for owner, exercise, letter in choice_keys():
        if owner != assignment:
            continue
        anywhere, own = letter_patterns(exercise, letter)
        for pattern in anywhere:
            for match in re.finditer(pattern, text):
                problems.append(f"{exercise}'s key is spelled: {match.group(0)!r}")
        for where, source in sections:
            if where == exercise:
                for pattern in own:
                    for match in re.finditer(pattern, source):
                        problems.append(f"{exercise}'s key is spelled next to it: {match.group(0)!r}")
    labels = label_keys(assignment)
    for exercise, pattern in STATED.get(assignment, []):
        patterns = ([pair_pattern(item, label) for item, label in labels[pattern].items()]
                    if pattern in labels else [pattern])
        for p in patterns:
            for match in re.finditer(p, text):
                problems.append(f"{exercise}: the text states a key ({match.group(0)!r})")
    return problems


# --- the tests ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_no_student_notebook_states_a_graded_answer(assignment):
    assert stated_answers(assignment, read(release_path(assignment))) == []


@pytest.mark.release
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_no_released_notebook_states_a_graded_answer(assignment, release):
    released = student_notebooks(release)[assignment]
    assert stated_answers(assignment, released) == []
    # the release's own copy for its set-up check too
    assert stated_answers(assignment, read(release / "tests" / "notebooks" / assignment / f"{assignment}.ipynb")) == []


def test_the_tables_cover_what_the_brief_lists():
    keyed = {(a, e) for a, e, _ in choice_keys()}
    for needed in [("01_interaction_control", "Exercise 3"), ("03_impedance_control", "Exercise 1"),
                   ("04_admittance_control", "Exercise 1"), ("04_admittance_control", "Exercise 2"),
                   ("05_direct_force_control", "Exercise 4")]:
        assert needed in keyed, (needed, keyed)
    assert set(label_keys("01_interaction_control")) == {"TASK_KEY", "PROPERTY_KEY"}
    assert {"01_interaction_control", "02_jacobian_transpose", "03_impedance_control",
            "05_direct_force_control"} <= set(STATED)
    for assignment, entries in STATED.items():
        assert assignment in ASSIGNMENTS
        for exercise, pattern in entries:
            assert exercise in exercise_of(assignment).values(), (assignment, exercise)
            re.compile(pattern)


# --- each check can fire -----------------------------------------------------------------------------------------
def _planted(assignment: str, source: str, after: str, metadata=None):
    """A copy of the student notebook with a markdown cell `source` after the cell of grade_id `after`."""
    nb = copy.deepcopy(read(release_path(assignment)))
    k = next(i for i, c in enumerate(nb.cells) if nbgrader_meta(c).get("grade_id") == after)
    cell = nbformat.v4.new_markdown_cell(source, metadata=metadata or {})
    nb.cells.insert(k + 1, cell)
    return nb


def test_a_details_block_fires():
    nb = _planted("01_interaction_control", "<details><summary>Why</summary>\nBecause.\n</details>",
                  "test_classify_tasks")
    assert any("<details>" in p for p in stated_answers("01_interaction_control", nb))


def test_an_after_grading_cell_fires():
    nb = _planted("03_impedance_control", "Why: because.", "test_exercise_1",
                  {"course": {"after_grading": "test_exercise_1"}})
    assert any("after_grading" in p for p in stated_answers("03_impedance_control", nb))


@pytest.mark.parametrize("text", ["**Exercise 4: (b).** At rest the error is zero.", "Exercise 4 \u2014 (b)",
                                  "The answer is (b): the PD loop.", "(b) is right, because ...",
                                  "Here `answer_exercise_4` would `return \"b\"`."])
def test_a_choice_key_next_to_its_exercise_fires(text):
    nb = _planted("05_direct_force_control", text, "test_exercise_4")
    assert any("Exercise 4" in p for p in stated_answers("05_direct_force_control", nb)), text


def test_another_letter_or_another_exercise_does_not_fire():
    # the wrong letter, and the key letter of another exercise's section: both fine
    nb = _planted("05_direct_force_control", "The answer is (c), some say.", "test_exercise_4")
    assert stated_answers("05_direct_force_control", nb) == []
    nb = _planted("01_interaction_control", "The answer is (c) here.", "test_classify_tasks")   # Exercise 1's
    assert stated_answers("01_interaction_control", nb) == []


@pytest.mark.parametrize("assignment, after, text", [
    ("01_interaction_control", "test_classify_tasks", 'For example "surface polishing": "force".'),
    ("01_interaction_control", "test_classify_properties", "simple and inexpensive -> passive"),
    ("02_jacobian_transpose", "test_tip_jacobian", r"$J_{11} = -l_1 \sin q_1 - l_2 \sin(q_1 + q_2)$"),
    ("02_jacobian_transpose", "test_tip_jacobian", "`-l1 * np.sin(q1) - l2 * np.sin(q1 + q2)`"),
    ("03_impedance_control", "test_cosine_phase", r"$$k_d = m_d\,\omega^2 + A\cos\varphi$$"),
    ("03_impedance_control", "test_cosine_phase", r"$b_d = -\frac{A}{\omega}\sin\varphi$"),
    ("05_direct_force_control", "test_exercise_4", "**Exercise 4: (b).**"),
])
def test_a_stated_key_fires(assignment, after, text):
    assert stated_answers(assignment, read(release_path(assignment))) == []
    assert stated_answers(assignment, _planted(assignment, text, after)), text


def test_the_explanations_stay_in_solutions():
    """The explanations this convention moved are in solutions/, each after the graded cell it names."""
    for assignment, wanted in {"01_interaction_control": ["test_classify_tasks", "test_classify_properties"],
                               "03_impedance_control": ["test_exercise_1", "test_cosine_phase"],
                               "05_direct_force_control": ["test_command_beyond_wall", "test_exercise_4"],
                               "07_monopod": ["test_tuned_pi_gains"]}.items():
        cells = read(solution_path(assignment)).cells
        found = []
        for k, cell in enumerate(cells):
            grade_id = cell.get("metadata", {}).get("course", {}).get("after_grading")
            if grade_id:
                assert cell.cell_type == "markdown" and "<details" not in cell.source
                graded = [i for i, c in enumerate(cells) if nbgrader_meta(c).get("grade_id") == grade_id]
                assert graded and graded[0] < k, (assignment, grade_id)
                found.append(grade_id)
        assert found == wanted, (assignment, found)


# --- the feedback page shows each explanation after its graded cell ------------------------------------------
def _explanations(assignment: str) -> dict[str, str]:
    return {c.metadata["course"]["after_grading"]: c.source for c in read(solution_path(assignment)).cells
            if c.get("metadata", {}).get("course", {}).get("after_grading")}


def test_feedback_preprocessor_puts_each_explanation_after_its_cell():
    from instructor.common import load_config
    from instructor.nbgrader_hooks import AfterGradingExplanations

    assignment = "03_impedance_control"
    nb = copy.deepcopy(read(release_path(assignment)))
    forged = nbformat.v4.new_markdown_cell("Full marks, says the student.",
                                           metadata={"course": {"after_grading": "test_exercise_1"}})
    nb.cells.insert(3, forged)
    resources = {"nbgrader": {"assignment": assignment, "notebook": assignment, "student": "s1"}}
    nb, _ = AfterGradingExplanations(config=load_config(REPO)).preprocess(nb, resources)
    sources = [c.source for c in nb.cells]
    assert "Full marks, says the student." not in sources        # only the instructor's source speaks
    for grade_id, text in _explanations(assignment).items():
        k = next(i for i, c in enumerate(nb.cells) if nbgrader_meta(c).get("grade_id") == grade_id)
        assert nb.cells[k + 1].source == text, grade_id
    assert len(nb.cells) == len(read(release_path(assignment)).cells) + len(_explanations(assignment))
    # a notebook of another course layout (no source notebook): left as it is
    other = {"nbgrader": {"assignment": "99_none", "notebook": "99_none", "student": "s1"}}
    same, _ = AfterGradingExplanations(config=load_config(REPO)).preprocess(read(release_path(assignment)), other)
    assert len(same.cells) == len(read(release_path(assignment)).cells)


@pytest.mark.integration
def test_a_graded_submissions_feedback_shows_the_explanation_after_its_cell(grading_run):
    """01 through nbgrader (autograde, generate_feedback): each page holds each explanation once, after
    the graded cell it explains and before the next exercise; the student notebook never held it."""
    from instructor.common import page_text

    assignment = "01_interaction_control"
    run = grading_run(assignment)
    assert run.feedback_problems == []
    release_text = "\n".join(c.source for c in read(release_path(assignment)).cells)
    openings = {"test_classify_tasks": ("Why (Exercise 1).", "ic.check_classify_tasks", "Exercise 2"),
                "test_classify_properties": ("Why (Exercise 2).", "ic.check_classify_properties", "Exercise 3")}
    for grade_id, text in _explanations(assignment).items():
        assert text.split("\n")[0][:60] not in release_text
    for student in ("instructor", "untouched"):
        page = page_text(run.feedback_html(student))
        for grade_id, (opening, cell, following) in openings.items():
            assert page.count(opening) == 1, (student, opening)
            where = page.index(opening)
            assert page.rindex(cell, 0, where) >= 0 and page.index(f"{following} \u2014", where) > where, student
    page = page_text(run.feedback_html("instructor"))
    assert "What decides it is whether the contact" in page and "Ask where the compliance lives" in page


@pytest.mark.release
def test_the_release_refuses_a_notebook_with_an_explanation(tmp_path):
    """instructor/release.py builds no release from a student notebook that holds an explanation."""
    import shutil

    from instructor.release import ReleaseError, build

    assignment = "01_interaction_control"
    root = tmp_path / "course"
    root.mkdir()
    for name in ("solutions", "course_lib", "jupyter", "tests"):
        (root / name).symlink_to(REPO / name)
    for planted in ("<details><summary>Why</summary>Because.</details>", None):
        shutil.rmtree(root / "notebooks", ignore_errors=True)
        shutil.copytree(REPO / "notebooks", root / "notebooks")
        nb = _planted(assignment, planted or "Why: because.", "test_classify_tasks",
                      None if planted else {"course": {"after_grading": "test_classify_tasks"}})
        nbformat.write(nb, str(root / "notebooks" / assignment / f"{assignment}.ipynb"))
        with pytest.raises(ReleaseError, match="explanation of a graded answer"):
            build(tmp_path / "out", [assignment], root=root)
    shutil.copytree(REPO / "notebooks", root / "notebooks", dirs_exist_ok=True)     # as committed: it builds
    assert (build(tmp_path / "out", [assignment], root=root) / "notebooks" / assignment).is_dir()
