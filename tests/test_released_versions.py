"""Review notes compare a submission with what the student RECEIVED (instructor/review.py).

A course copy is made a git repository and its release committed; then, mid-term, the
instructor changes a test cell of 01 (its visible comment, its hidden test and its points)
and adds a test cell, regenerates with instructor/regenerate.py (real nbgrader) and commits
again. Submissions made from the OLD release are graded by instructor/grade_class.py: as
received, they get no "edited" / "metadata changed" / "deleted" note and full marks under
the new test; a really edited cell, or changed points, still gets its note. Without the
git history (the current release only) the old release's cells would be notes, which is
what the history prevents.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import nbformat
import pytest

from conftest import cell_by_id, nbgrader_meta, read, release_path, solution_path, solved
from graded_class import prepared_course

A1 = "01_interaction_control"
GIT = ["git", "-c", "user.name=Instructor", "-c", "user.email=instructor@example.org"]


#: where the review finds test_exercise_3 in 01's student notebook (1-based, as its notes count cells)
CELL = 1 + next(i for i, c in enumerate(read(release_path("01_interaction_control")).cells)
                if nbgrader_meta(c).get("grade_id") == "test_exercise_3")


def git(root, *args):
    subprocess.run([*GIT, "-C", str(root), *args], check=True, capture_output=True, text=True)


def commit_course(root, message: str) -> None:
    git(root, "add", "nbgrader_config.py", "instructor", "solutions", "notebooks")
    git(root, "commit", "-q", "-m", message)


def change_mid_term(root) -> None:
    """The instructor's mid-term change in solutions/01: test_exercise_3's comment, hidden test
    and points (1 -> 2), and a new test cell test_exercise_3_format (1 point)."""
    path = solution_path(A1, root)
    nb = read(path)
    cell = cell_by_id(nb, "test_exercise_3")
    assert "# Hidden tests: 1 point." in cell.source
    cell.source = cell.source.replace("# Hidden tests: 1 point.", "# Hidden tests: 2 points.").replace(
        "### END HIDDEN TESTS", "assert answer_exercise_3() in EXERCISE_3_OPTIONS\n### END HIDDEN TESTS")
    nbgrader_meta(cell)["points"] = 2
    added = copy.deepcopy(cell)
    added.id = "test-exercise-3-format"
    nbgrader_meta(added)["grade_id"] = "test_exercise_3_format"
    nbgrader_meta(added)["points"] = 1
    added.source = "# Self-check: one of the letters.\nassert answer_exercise_3() in EXERCISE_3_OPTIONS\n"
    nb.cells.insert(nb.cells.index(cell) + 1, added)
    nbformat.write(nb, str(path))


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """The committed course, changed mid-term: (root, the old release, the new release)."""
    root = prepared_course(tmp_path_factory.mktemp("versions") / "course", [A1], "c.Execute.timeout = 20")
    git(root, "init", "-q")
    commit_course(root, "release 01")
    old = read(release_path(A1, root))
    change_mid_term(root)
    done = subprocess.run([sys.executable, "instructor/regenerate.py", A1], cwd=str(root),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    git(root, "add", f"solutions/{A1}", f"notebooks/{A1}")          # as docs/INSTRUCTOR.md says
    git(root, "commit", "-q", "-m", "01: exercise 3 worth 2 points")
    new = read(release_path(A1, root))
    assert nbgrader_meta(cell_by_id(new, "test_exercise_3"))["points"] == 2
    assert cell_by_id(new, "test_exercise_3").source != cell_by_id(old, "test_exercise_3").source
    return root, old, new


def submissions(old, new, solution) -> dict:
    as_received = solved(old, solution)
    edited = solved(old, solution)
    cell_by_id(edited, "test_exercise_3").source += "\nprint('my own test')\n"
    points = solved(old, solution)
    nbgrader_meta(cell_by_id(points, "test_exercise_3"))["points"] = 5
    return {"old_release": as_received, "old_edited": edited, "old_points": points,
            "new_release": solved(new, solution)}


@pytest.fixture(scope="module")
def graded(course):
    from instructor.grade_class import grade_class

    root, old, new = course
    for student, nb in submissions(old, new, read(solution_path(A1, root))).items():
        dest = root / "grading" / "submitted" / student / A1
        dest.mkdir(parents=True)
        nbformat.write(nb, str(dest / f"{A1}.ipynb"))
    statuses = grade_class([A1], root=root, quiet=True)
    assert set(statuses[A1].values()) == {"graded"}, statuses
    return {r["student"]: r for r in json.loads((root / "grading" / "reports" / "report.json").read_text())}


def test_a_submission_of_the_old_release_is_as_received(graded):
    for student in ("old_release", "new_release"):
        assert graded[student]["flags"] == [], graded[student]
        assert "test_exercise_3: 2/2" in graded[student]["cells"], graded[student]   # graded by the new test
        # nbgrader puts the test cell the old release lacks back in, and grades it
        assert graded[student]["score"] == graded[student]["max_score"] == 7.0, graded[student]


def test_a_really_edited_cell_of_the_old_release_is_still_noted(graded):
    assert f"cell {CELL}: edited the read-only or test cell test_exercise_3" in graded["old_edited"]["flags"], graded
    assert f"cell {CELL}: nbgrader metadata of test_exercise_3 changed (points)" in graded["old_points"]["flags"], graded
    for student in ("old_edited", "old_points"):
        assert len(graded[student]["flags"]) == 1, graded[student]


def test_each_released_version_is_read_from_the_history(course):
    from instructor.review import released_versions

    root, old, new = course
    versions = released_versions(root, A1, f"{A1}.ipynb")
    assert len(versions) == 3          # the file as it is, and its two commits
    assert versions[0] == new and versions[1] == new and versions[2] == old


def notes_of(root, nb, tmp_path):
    from instructor.review import restored_cells, review_notes

    path = tmp_path / f"{A1}.ipynb"
    nbformat.write(nb, str(path))
    return review_notes(path, restored_cells(A1, path.name, root), A1, root)


def test_a_test_cell_added_later_is_not_deleted_by_old_students(course, tmp_path):
    root, old, new = course
    solution = read(solution_path(A1, root))
    assert notes_of(root, solved(old, solution), tmp_path) == []
    deleted = solved(new, solution)
    deleted.cells.remove(cell_by_id(deleted, "test_exercise_3_format"))
    assert notes_of(root, deleted, tmp_path) == ["deleted (or stripped the metadata of) test cell "
                                                 "test_exercise_3_format"]
    mixed = solved(old, solution)             # the old cell with the new points matches no one version
    nbgrader_meta(cell_by_id(mixed, "test_exercise_3"))["points"] = 2
    assert [n for n in notes_of(root, mixed, tmp_path) if "test_exercise_3" in n], "a mix of versions is noted"


def test_without_the_history_the_old_release_would_be_noted(course, tmp_path):
    root, old, _ = course
    (root / ".git").rename(root / ".git-away")
    try:
        notes = notes_of(root, solved(old, read(solution_path(A1, root))), tmp_path)
    finally:
        (root / ".git-away").rename(root / ".git")
    assert f"cell {CELL}: edited the read-only or test cell test_exercise_3" in notes, notes
    assert f"cell {CELL}: nbgrader metadata of test_exercise_3 changed (points)" in notes, notes
