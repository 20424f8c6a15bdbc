"""Resubmissions and manual grades, through real nbgrader (instructor/grade_class.py,
instructor/autograde.py, instructor/manual_grade.py) on a small class of 02.

One term, in order (the module's fixture; the tests read what it saw):

1. alice and carol hand in a controller without the gravity term (7/9: test_pi_closed_loop
   lost), bob the instructor's answers (9/9); graded. The instructor gives alice a manual
   1.0 on test_pi_closed_loop with a comment (manual_grade.py), carol a manual 1.0, bob a
   manual 0.5 on test_pi_reset (his current submission).
2. alice and carol resubmit fully correct notebooks; a plain grade_class.py run grades only
   them and WARNS: their manual 1.0 still overrides the new automatic 2.0 (8/9, where 9/9 is
   earned); `stale_manual_notes` says so, bob's grade (given to his current submission) is
   not listed; `submission_notes` says what was replaced and when.
3. The instructor keeps alice's comment (--keep) and gives carol a new manual 1.5 for her
   current submission; `grade_class.py --clear-manual` then clears alice's stale score only:
   9/9, exactly; carol's and bob's grades stay.
4. alice resubmits once more; `autograde.py --student alice --clear-manual` clears what was
   given to her second submission (the kept comment included): 9/9 again, two submissions
   in her history. bob's manual score is taken back with --clear (9/9).

Then manual_grade.py's refusals: unknown assignment, student or grade_id (each listing the
valid ones), a score outside [0, max], not a number, nothing to keep.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

import nbformat
import pytest

from conftest import read, release_path, solution_path, solved, with_mistakes
from graded_class import prepared_course

A2 = "02_jacobian_transpose"
ZONE = "Europe/Zurich"
NO_GRAVITY = [("PIForceController",
               "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))",
               "        return joint_torques(model.jacobian(state.q), F_command)")]
COMMENT = "The gravity torques are missing"


def place(root: Path, student: str, nb) -> None:
    """A (re)submission as collect.py files it: the student's folder replaced."""
    dest = root / "grading" / "submitted" / student / A2
    shutil.rmtree(dest, ignore_errors=True)
    dest.mkdir(parents=True)
    nbformat.write(nb, str(dest / f"{A2}.ipynb"))


def run(root: Path, script: str, *args: str) -> subprocess.CompletedProcess:
    """An instructor command as typed from the course root: .venv/bin/python instructor/<script> ..."""
    return subprocess.run([sys.executable, f"instructor/{script}", *args], cwd=str(root), capture_output=True,
                          text=True, timeout=1800)


def gradebook(root: Path, student: str) -> dict:
    """The student's submission of 02 in the gradebook: total, max, and per graded cell
    (auto, manual, needs manual grading); the manual comments."""
    from nbgrader.api import Gradebook

    from instructor.common import load_config

    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        sub = gb.find_submission(A2, student)
        return {"score": sub.score, "max_score": sub.max_score,
                "cells": {g.name: (g.auto_score, g.manual_score, g.needs_manual_grade)
                          for nb in sub.notebooks for g in nb.grades},
                "comments": {c.name: c.manual_comment for nb in sub.notebooks for c in nb.comments
                             if c.manual_comment}}


def notes(root: Path, student: str) -> dict:
    from nbgrader.api import Gradebook

    from instructor.common import load_config
    from instructor.resubmissions import stale_manual_notes, submission_notes

    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        return {"stale": stale_manual_notes(gb, root, A2, student), "submission": submission_notes(root, A2, student)}


def marker(root: Path, student: str) -> dict:
    return json.loads((root / "grading" / ".grade_class" / A2 / f"{student}.json").read_text())


def in_zone(epoch: float) -> str:
    """A time as the notes show it: to the minute, in the course zone, the zone named."""
    local = datetime.fromtimestamp(int(epoch) // 60 * 60, ZoneInfo(ZONE))
    return f"{local:%Y-%m-%d %H:%M} {local.tzname()} ({ZONE})"


@pytest.fixture(scope="module")
def term(tmp_path_factory):
    from instructor.grade_class import grade_class
    root = prepared_course(tmp_path_factory.mktemp("resubmission") / "course", [A2])
    (root / "term.toml").write_text(f'timezone = "{ZONE}"\n')
    release, solution = read(release_path(A2, root)), read(solution_path(A2, root))
    correct, partial = solved(release, solution), with_mistakes(release, solution, {"p": NO_GRAVITY})["p"]
    seen = {"root": root}
    # 1. first submissions, graded; manual grades
    for student, nb in (("alice", partial), ("bob", correct), ("carol", partial)):
        place(root, student, nb)
    seen["first"] = grade_class([A2], root=root, quiet=True)
    seen["first_graded_at"] = marker(root, "alice")["graded_at"]
    seen["give"] = run(root, "manual_grade.py", A2, "alice", "test_pi_closed_loop", "1.0", "--comment", COMMENT)
    seen["give_carol"] = run(root, "manual_grade.py", A2, "carol", "test_pi_closed_loop", "1")
    seen["give_bob"] = run(root, "manual_grade.py", A2, "bob", "test_pi_reset", "0.5")
    seen["after_manual"] = {s: gradebook(root, s) for s in ("alice", "bob", "carol")}
    # 2. alice and carol resubmit, fully correct: a plain re-run
    for student in ("alice", "carol"):
        place(root, student, correct)
    seen["pending_notes"] = notes(root, "alice")
    seen["second"] = run(root, "grade_class.py", A2)
    seen["after_second"] = {s: gradebook(root, s) for s in ("alice", "bob", "carol")}
    seen["notes_second"] = {s: notes(root, s) for s in ("alice", "bob", "carol")}
    seen["list"] = run(root, "manual_grade.py", A2, "alice", "--list")
    # 3. keep alice's comment, re-grade carol for her current submission, clear the rest
    seen["keep"] = run(root, "manual_grade.py", A2, "alice", "--keep", "PIForceController")
    seen["regive_carol"] = run(root, "manual_grade.py", A2, "carol", "test_pi_closed_loop", "1.5")
    seen["notes_kept"] = {s: notes(root, s) for s in ("alice", "carol")}
    seen["third"] = run(root, "grade_class.py", A2, "--clear-manual")
    seen["after_third"] = {s: gradebook(root, s) for s in ("alice", "bob", "carol")}
    seen["notes_third"] = {s: notes(root, s) for s in ("alice", "bob", "carol")}
    # 4. alice's third submission (one more cell), graded serially with --clear-manual
    seen["second_graded_at"] = marker(root, "alice")["graded_at"]
    third = solved(release, solution)
    third.cells.append(nbformat.v4.new_markdown_cell("My last version."))
    place(root, "alice", third)
    seen["fourth"] = run(root, "autograde.py", A2, "--student", "alice", "--clear-manual")
    seen["after_fourth"] = gradebook(root, "alice")
    seen["notes_fourth"] = notes(root, "alice")
    seen["clear_bob"] = run(root, "manual_grade.py", A2, "bob", "--clear", "test_pi_reset")
    seen["after_clear_bob"] = gradebook(root, "bob")
    return seen


def keep_hint(student: str, cell: str) -> str:
    return f"keep it with manual_grade.py {A2} {student} --keep {cell}, or regrade with --clear-manual"


def test_first_grading_and_manual_grades(term):
    assert term["first"][A2] == {"alice": "graded", "bob": "graded", "carol": "graded"}, term["first"]
    for key in ("give", "give_carol", "give_bob"):
        assert term[key].returncode == 0, term[key].stderr
    assert term["give"].stdout.splitlines()[:2] == [
        f"{A2} alice: test_pi_closed_loop manual 1.0 (auto 0.0, max 2.0); total now 8 / 9",
        f"comment on PIForceController: {COMMENT!r}"]          # the answer cell above the test
    alice, bob = term["after_manual"]["alice"], term["after_manual"]["bob"]
    assert alice["score"] == 8 and alice["cells"]["test_pi_closed_loop"] == (0.0, 1.0, False), alice
    assert alice["comments"] == {"PIForceController": COMMENT}
    assert bob["score"] == 8.5 and bob["cells"]["test_pi_reset"] == (1.0, 0.5, False), bob


def test_a_resubmission_is_graded_and_the_stale_manual_grade_warned(term):
    second = term["second"]
    assert second.returncode == 0, second.stdout + second.stderr
    out = second.stdout
    assert f"{A2}: 2 student(s) resubmitted since they were graded: grading the newest submission (alice, carol)" \
        in out, out
    assert f"{A2}: 1 student(s) already graded, skipped" in out            # bob
    warning = out[out.index("WARNING: manual grades given to an earlier submission"):]
    assert f"  {A2} alice: test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): " \
           + keep_hint("alice", "test_pi_closed_loop") in warning
    assert f"  {A2} carol: test_pi_closed_loop: manual 1.0 overrides auto 2.0" in warning
    assert " bob:" not in warning                               # his grade is for his current submission
    # the bug the instructor hit: 8/9 for a fully correct notebook; the gradebook still says so, but now warned
    alice = term["after_second"]["alice"]
    assert (alice["score"], alice["max_score"]) == (8, 9)
    assert alice["cells"]["test_pi_closed_loop"] == (2.0, 1.0, True)      # nbgrader: needs manual grading


def test_stale_manual_notes(term):
    assert term["notes_second"]["alice"]["stale"] == [
        "test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): "
        + keep_hint("alice", "test_pi_closed_loop"),
        f"PIForceController: manual comment {COMMENT!r} is shown in the feedback (given to an earlier submission): "
        + keep_hint("alice", "PIForceController")]
    assert term["notes_second"]["carol"]["stale"] == [
        "test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): "
        + keep_hint("carol", "test_pi_closed_loop")]
    assert term["notes_second"]["bob"]["stale"] == []
    listed = term["list"].stdout
    assert "test_pi_closed_loop    2.0     1.0    2.0  yes" in listed, listed
    assert "given to an earlier submission: test_pi_closed_loop: manual 1.0 overrides auto 2.0" in listed


def test_submission_notes_say_what_was_replaced_and_when(term):
    pending = term["pending_notes"]["submission"]
    assert pending == [f"the submission in grading/submitted/ is newer than the graded one: run "
                       f".venv/bin/python instructor/grade_class.py {A2} to grade it"]
    replaced = f"resubmitted: graded the newest submission; replaced the one graded {in_zone(term['first_graded_at'])}"
    assert term["notes_second"]["alice"]["submission"] == [replaced]
    assert term["notes_second"]["bob"]["submission"] == []
    history = marker(term["root"], "alice")["history"]
    assert [h["score"] for h in history] == [7.0, 9.0]        # 7/9 first, 9/9 (with its manual grades cleared)


def test_a_manual_grade_for_the_current_submission_is_not_stale(term):
    assert term["keep"].stdout.strip() == \
        f"{A2} alice: kept PIForceController comment {COMMENT!r} for the current submission"
    assert term["regive_carol"].returncode == 0, term["regive_carol"].stderr
    assert term["notes_kept"]["carol"]["stale"] == []
    assert term["notes_kept"]["alice"]["stale"] == [
        "test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): "
        + keep_hint("alice", "test_pi_closed_loop")]


def test_clear_manual_lets_the_automatic_score_count(term):
    third = term["third"]
    assert third.returncode == 0, third.stdout + third.stderr
    assert f"{A2} alice: cleared the manual grades given to an earlier submission (--clear-manual): " \
           "test_pi_closed_loop manual 1.0" in third.stdout, third.stdout
    assert "carol: cleared" not in third.stdout and "bob: cleared" not in third.stdout
    assert "WARNING: manual grades" not in third.stdout
    alice, bob, carol = (term["after_third"][s] for s in ("alice", "bob", "carol"))
    assert (alice["score"], alice["max_score"]) == (9, 9)
    assert alice["cells"]["test_pi_closed_loop"] == (2.0, None, False)
    assert alice["comments"] == {"PIForceController": COMMENT}      # kept
    assert carol["score"] == 8.5 and carol["cells"]["test_pi_closed_loop"] == (2.0, 1.5, False)
    assert bob["score"] == 8.5
    assert term["notes_third"]["alice"]["stale"] == []
    assert term["notes_third"]["alice"]["submission"][1].startswith(
        "manual grades given to an earlier submission were cleared (--clear-manual) on ")
    assert term["notes_third"]["alice"]["submission"][1].endswith(": test_pi_closed_loop manual 1.0")


def test_autograde_clears_too_and_the_history_grows(term):
    fourth = term["fourth"]
    assert fourth.returncode == 0, fourth.stdout + fourth.stderr
    assert f"{A2} alice: cleared the manual grades given to an earlier submission (--clear-manual): " \
           f"PIForceController comment {COMMENT!r}" in fourth.stdout, fourth.stdout
    alice = term["after_fourth"]
    assert (alice["score"], alice["max_score"]) == (9, 9) and alice["comments"] == {}
    assert term["notes_fourth"]["submission"][0] == (
        "resubmitted 2 times: graded the newest submission; replaced the ones graded "
        f"{in_zone(term['first_graded_at'])}, {in_zone(term['second_graded_at'])}")
    assert term["clear_bob"].stdout.startswith(f"{A2} bob: test_pi_reset manual 0.5 removed, auto 1.0 counts; "
                                               "total now 9 / 9")
    assert term["after_clear_bob"]["cells"]["test_pi_reset"] == (1.0, None, False)


# --- manual_grade.py's refusals --------------------------------------------------------------------
def manual_grade(term, *argv):
    from instructor.manual_grade import main

    return main(list(argv), root=term["root"])


@pytest.mark.parametrize("argv, message", [
    (("01_interaction_control", "alice", "--list"),
     f"unknown assignment '01_interaction_control': the gradebook has {A2} "),
    ((A2, "zed", "test_pi_reset", "1"), f"no graded submission of {A2} by 'zed'; students with one: alice, bob, carol"),
    ((A2, "alice", "test_pi_rest", "1"),
     f"unknown grade_id 'test_pi_rest' in {A2}; its graded cells: test_joint_torques, test_pi_closed_loop, "
     "test_pi_force_step, test_pi_reset, test_tip_jacobian"),
    ((A2, "alice", "test_pi_reset", "1.5"),
     "SCORE 1.5 for test_pi_reset is outside [0, 1] (0 up to the cell's points)"),
    ((A2, "alice", "test_pi_reset", "-1"), "SCORE -1 for test_pi_reset is outside [0, 1]"),
    ((A2, "alice", "--clear", "test_pi_rest"), "unknown grade_id 'test_pi_rest'"),
    ((A2, "alice", "--keep", "test_pi_reset"),
     "--keep test_pi_reset: alice has no manual grade of test_pi_reset given to an earlier submission; "
     "there is none to keep"),
])
def test_manual_grade_refusals(term, argv, message):
    with pytest.raises(SystemExit) as error:
        manual_grade(term, *argv)
    assert str(error.value).startswith(message), str(error.value)


@pytest.mark.parametrize("argv, message", [
    ((A2, "alice", "test_pi_reset", "abc"), "SCORE must be a number of points, e.g. 1.5 (got 'abc')"),
    ((A2, "alice", "test_pi_reset", "nan"), "SCORE must be a number of points"),
    ((A2, "alice", "test_pi_reset"), "GRADE_ID test_pi_reset needs a SCORE"),
    ((A2, "alice"), "give one of: --list, GRADE_ID SCORE, --clear GRADE_ID, --keep CELL"),
    ((A2, "alice", "--list", "--clear", "test_pi_reset"), "(got --list and --clear)"),
])
def test_manual_grade_usage_errors(term, capsys, argv, message):
    with pytest.raises(SystemExit) as error:
        manual_grade(term, *argv)
    assert error.value.code == 2
    assert message in capsys.readouterr().err


def test_refusals_changed_nothing(term):
    assert gradebook(term["root"], "alice") == term["after_fourth"]
