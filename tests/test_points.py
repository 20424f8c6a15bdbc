"""Points in one place: the graded cells' nbgrader metadata. Every statement of points in a notebook's
text (tests/notebook_points.py: the title's and the introduction's totals, each exercise heading, the
parts listed under it, each hidden test's comment) must agree with the metadata, in every instructor
and student notebook; and the tests that depend on points read them from the metadata, so that the
guide's recipe (change a cell's points, regenerate) keeps them passing once the text says the same.

On a copy of the repository: 04's Exercise 1 is made worth 2 points instead of 1. With the text left as
it is, the statements test fails naming each statement that now disagrees (the title's and the
introduction's "10 points", the heading's "(1 point)", the hidden test's "1 point"); with the text
changed too, it passes, and so do 04's points test and the expectations of tests/test_report.py and
tests/test_deadlines.py (read from the metadata of 01, changed in the copy likewise).
"""

from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from conftest import ASSIGNMENTS, REPO, cell_by_id, nbgrader_meta, read, release_path, solution_path
from notebook_points import point_statements, points_of

A4 = "04_admittance_control"
A1 = "01_interaction_control"


@pytest.mark.parametrize("version", ["solutions", "notebooks"])
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_every_statement_of_points_agrees_with_the_metadata(assignment, version):
    nb = read(solution_path(assignment) if version == "solutions" else release_path(assignment))
    statements = point_statements(nb)
    wrong = [f"cell {s.cell}: {s.text} -- states {s.stated:g}, the metadata gives "
             + (f"{s.expected:g} ({s.what})" if s.expected is not None else "nothing (no rule covers it)")
             for s in statements if s.stated != s.expected]
    assert not wrong, "points stated in the text and the metadata disagree:\n" + "\n".join(wrong)
    assert [s for s in statements if s.what == "the assignment"], "the notebook states no total"
    graded = [i for i, c in enumerate(nb.cells) if nbgrader_meta(c).get("grade")]
    stated_cells = {s.cell for s in statements if s.what == "this test cell"}
    assert stated_cells == set(graded), "every hidden test states its points in its comment"


def with_points(nb, grade_id: str, points: float):
    nb = copy.deepcopy(nb)
    cell_by_id(nb, grade_id).metadata["nbgrader"]["points"] = points
    return nb


def test_a_changed_cell_makes_its_statements_disagree():
    nb = with_points(read(solution_path(A4)), "test_exercise_1", 2)
    wrong = [s for s in point_statements(nb) if s.stated != s.expected]
    assert {(s.stated, s.expected) for s in wrong} == {(10.0, 11.0), (1.0, 2.0)}
    texts = [s.text for s in wrong]
    assert sum("10 points" in t for t in texts) == 2 and len(wrong) == 4, texts
    assert any(t.startswith("### Exercise 1") and t.endswith("(1 point)") for t in texts), texts
    assert "# Hidden tests: 1 point." in texts


def test_a_statement_no_rule_covers_fails():
    nb = read(solution_path(A4))
    nb = copy.deepcopy(nb)
    nb.cells.append(nbformat.v4.new_markdown_cell("A bonus of 3 points for the tidiest plot."))
    unmatched = [s for s in point_statements(nb) if s.expected is None]
    assert [s.text for s in unmatched] == ["A bonus of 3 points for the tidiest plot."]


# --- the guide's recipe on a copy ---------------------------------------------------------------------
def raise_points(root: Path, assignment: str, grade_id: str) -> None:
    """The cell's points 1 -> 2 in solutions/ and notebooks/ of the copy (the Create Assignment panel,
    then regenerate.py)."""
    for path in (solution_path(assignment, root), release_path(assignment, root)):
        nb = read(path)
        meta = nbgrader_meta(cell_by_id(nb, grade_id))
        assert meta["points"] == 1
        meta["points"] = 2
        nbformat.write(nb, str(path))


def restate(root: Path, assignment: str, grade_id: str, markdown: dict[str, str]) -> None:
    """The instructor's edit of the text: `markdown` {old: new} in the markdown cells, and the cell's
    own comment "# Hidden tests: 1 point." -> "2 points."."""
    for path in (solution_path(assignment, root), release_path(assignment, root)):
        nb = read(path)
        for cell in nb.cells:
            if nbgrader_meta(cell).get("grade_id") == grade_id:
                cell.source = cell.source.replace("# Hidden tests: 1 point.", "# Hidden tests: 2 points.")
            elif cell.cell_type == "markdown":
                for old, new in markdown.items():
                    cell.source = cell.source.replace(old, new)
        nbformat.write(nb, str(path))


def repo_copy(dest: Path) -> Path:
    for name in ("tests", "solutions", "notebooks", "instructor", "nbgrader_config.py", "pyproject.toml"):
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", ".ipynb_checkpoints"))
        else:
            shutil.copy2(src, dest / name)
    return dest


def pytest_in(root: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
                          cwd=str(root), capture_output=True, text=True, timeout=600)


TEXT_04 = {"· 10 points ·": "· 11 points ·", "10 points in all": "11 points in all",
           "### Exercise 1 — the outer loop's job (1 point)": "### Exercise 1 — the outer loop's job (2 points)"}
TEXT_01 = {"· 5 points ·": "· 6 points ·", "5 points in all": "6 points in all", "(1 point)": "(2 points)"}


@pytest.fixture(scope="module")
def recipe(tmp_path_factory):
    root = repo_copy(tmp_path_factory.mktemp("points") / "repo")
    seen = {"root": root}
    raise_points(root, A4, "test_exercise_1")
    seen["text_left"] = pytest_in(root, "tests/test_points.py", "-k", f"agrees and {A4}")
    restate(root, A4, "test_exercise_1", TEXT_04)
    raise_points(root, A1, "test_exercise_3")
    restate(root, A1, "test_exercise_3", TEXT_01)
    seen["text_changed"] = pytest_in(root, "tests/test_points.py", f"tests/test_{A4}.py", "-k",
                                     f"(agrees and ({A4} or {A1})) or graded_cells")
    probe = ("import json, sys; sys.path[:0] = ['tests', '.']; import conftest, test_report, test_deadlines; "
             "print(json.dumps({'report': test_report.POINTS, 'max': test_deadlines.MAX, "
             "'full': test_report.full('test_exercise_3')}))")
    seen["expectations"] = subprocess.run([sys.executable, "-c", probe], cwd=str(root), capture_output=True,
                                          text=True, timeout=300)
    return seen


def test_the_recipe_without_the_text_fails_naming_the_statements(recipe):
    done = recipe["text_left"]
    assert done.returncode == 1, done.stdout[-3000:]
    assert "2 failed" in done.stdout, done.stdout[-3000:]
    assert "### Exercise 1 — the outer loop's job (1 point) -- states 1, the metadata gives 2" in done.stdout
    assert "states 10, the metadata gives 11 (the assignment)" in done.stdout
    assert "# Hidden tests: 1 point." in done.stdout


def test_the_recipe_with_the_text_passes_the_point_dependent_tests(recipe):
    done = recipe["text_changed"]
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert re.search(r"\b5 passed\b", done.stdout), done.stdout[-2000:]
    assert points_of(A4, recipe["root"])["test_exercise_1"] == 2


def test_the_report_and_deadline_expectations_follow_the_metadata(recipe):
    done = recipe["expectations"]
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["report"]["test_exercise_3"] == 2 and seen["max"] == 6.0
    assert seen["full"] == "test_exercise_3: 2/2"
