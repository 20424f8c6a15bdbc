"""Collecting and bookkeeping against hostile input (instructor/collect.py, grading_paths.py, instructor_lock.py, gradebook_safety.py, failure_rules.py).

- LMS zips (Canvas and Moodle: tests/test_lms_collect.py): path traversal, symbolic links, a zip bomb, a nested zip, odd student ids and
  resubmissions (`NN (2).ipynb`): each refused or resolved, and named in the report;
- zip times: a zip entry's time, read in the course time zone, becomes timestamp.txt with
  its offset (a student's own timestamp.txt wins);
- folders: symbolic links (to the solutions) refused, odd ids refused, resubmissions
  resolved per student with the latest winning;
- bookkeeping: one lock for every instructor command that writes; a corrupt gradebook is
  one line that says how to restore the backup taken before each run; markers whose grade
  is missing from the gradebook are not believed; FAILED names the real cause; a student's
  literal "### BEGIN HIDDEN TESTS" does not crash feedback, and feedback is checked
  against every assignment's hidden tests, also base64-encoded.
"""

from __future__ import annotations

import base64
import os
import stat
import sys
import time
import zipfile
from pathlib import Path

import nbformat
import pytest

from conftest import cell_by_id, copy_course, read, release_path, solution_path, solved, with_answers

A1 = "01_interaction_control"


@pytest.fixture
def course(tmp_path):
    return copy_course(tmp_path / "course")


def submitted(root: Path, student: str) -> list[str]:
    """The notebooks filed for a student (a zip's times are in timestamp.txt beside them)."""
    folder = root / "grading" / "submitted" / student / A1
    return sorted(p.name for p in folder.glob("*.ipynb")) if folder.is_dir() else []


def notebook_text(root: Path, marker: str) -> str:
    nb = read(release_path(A1, root))
    nb.metadata["marker"] = marker
    return nbformat.writes(nb)


def symlink_entry(z: zipfile.ZipFile, name: str, target: str) -> None:
    info = zipfile.ZipInfo(name)
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    z.writestr(info, target)


# --- zips -------------------------------------------------------------------------------------
def test_zip_traversal_is_refused(course, tmp_path):
    from instructor.collect import collect_zip

    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr(f"class/alice/{A1}.ipynb", notebook_text(course, "alice"))
        z.writestr(f"../../escaped/{A1}.ipynb", "x")
        z.writestr("/tmp/absolute.ipynb", "x")
        z.writestr(f"class/bob/../../../../nbgrader_config.py", "print('pwned')")
    report = {}
    assert collect_zip(A1, archive, course, report=report) == 0
    assert submitted(course, "alice") == [f"{A1}.ipynb"]
    refused = [k for k, v in report.items() if "outside the zip" in v]
    assert len(refused) == 3, report
    assert not (course / "grading" / "escaped").exists() and not Path("/tmp/absolute.ipynb").exists()
    assert "pwned" not in (course / "nbgrader_config.py").read_text()


def test_zip_symlinks_are_refused(course, tmp_path):
    from instructor.collect import collect_zip

    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        symlink_entry(z, f"class/mallory/{A1}.ipynb", str(course / "solutions" / A1 / f"{A1}.ipynb"))
        z.writestr(f"class/alice/{A1}.ipynb", notebook_text(course, "alice"))
    report = {}
    collect_zip(A1, archive, course, report=report)
    assert submitted(course, "mallory") == []
    assert report[f"class/mallory/{A1}.ipynb"] == "refused, a symbolic link", report
    assert submitted(course, "alice") == [f"{A1}.ipynb"]


def test_zip_bomb_is_refused(course, tmp_path):
    from instructor.collect import collect_zip
    from instructor.safe_unzip import unpack

    archive = tmp_path / "bomb.zip"
    with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for i in range(4):
            z.writestr(f"class/s{i}/{A1}.ipynb", b"\0" * (40 << 20))      # 40 MiB each, a few KiB packed
    assert archive.stat().st_size < 1 << 20
    notes = unpack(archive, tmp_path / "out", max_file=10 << 20)
    assert len(notes) == 4 and all("refused" in n for n in notes), notes
    report = {}
    with pytest.raises(Exception):
        unpack(archive, tmp_path / "out2", max_total=64 << 20)
    assert collect_zip(A1, archive, course, report=report) == 0 or any("refused" in v for v in report.values())
    # the limits are counted while unpacking: a member that lies about its size is cut off too
    from instructor import safe_unzip
    assert safe_unzip.MAX_TOTAL <= 1 << 30 and safe_unzip.MAX_FILE <= 50 << 20


def test_nested_zip_is_not_unpacked(course, tmp_path):
    import io

    from instructor.collect import collect_zip

    inner = io.BytesIO()
    with zipfile.ZipFile(inner, "w") as z:
        z.writestr(f"eve/{A1}.ipynb", notebook_text(course, "eve"))
    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("class/eve/inner.zip", inner.getvalue())
        z.writestr(f"class/alice/{A1}.ipynb", notebook_text(course, "alice"))
    report = {}
    collect_zip(A1, archive, course, report=report)
    assert "not unpacked" in report["class/eve/inner.zip"], report
    assert submitted(course, "eve") == [] and submitted(course, "alice") == [f"{A1}.ipynb"]


def test_zip_odd_ids_are_refused_and_bystanders_collected(course, tmp_path):
    from instructor.collect import collect_zip

    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        for student in ("*", "a?ice", "alice", "bo b", "[x]"):
            z.writestr(f"class/{student}/{A1}.ipynb", notebook_text(course, student))
    report = {}
    collect_zip(A1, archive, course, report=report)
    for odd in ("*", "a?ice", "bo b", "[x]"):
        assert report[odd].startswith("refused: unsafe student id"), report
    assert report["alice"].startswith("collected")
    assert sorted(p.name for p in (course / "grading" / "submitted").iterdir()) == ["alice"]


def test_zip_resubmission_latest_wins_per_student(course, tmp_path):
    from instructor.collect import collect_zip

    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr(f"class/alice/{A1}.ipynb", notebook_text(course, "alice first"))
        z.writestr(f"class/alice/{A1} (2).ipynb", notebook_text(course, "alice second"))
        z.writestr(f"class/alice/{A1} (3).ipynb", notebook_text(course, "alice third"))
        z.writestr(f"class/bob/{A1}.ipynb", notebook_text(course, "bob"))
    report = {}
    assert collect_zip(A1, archive, course, report=report) == 0
    kept = read(course / "grading" / "submitted" / "alice" / A1 / f"{A1}.ipynb")
    assert kept.metadata["marker"] == "alice third"
    assert "resubmitted 3 versions" in report["alice"] and f"{A1} (3).ipynb" in report["alice"], report
    assert report["bob"] == "collected"


def test_zip_times_become_timestamp_txt_in_the_course_zone(course, tmp_path):
    """A zip entry's time is a wall-clock time: read in term.toml's time zone, written with the
    offset (nbgrader would take a time without one as UTC); a student's own timestamp.txt wins."""
    from datetime import datetime

    from instructor.collect import collect_zip

    (course / "term.toml").write_text('timezone = "Asia/Kolkata"\n')
    archive = tmp_path / "lms.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr(zipfile.ZipInfo(f"class/alice/{A1}.ipynb", (2027, 3, 1, 23, 58, 0)), notebook_text(course, "a"))
        z.writestr(zipfile.ZipInfo(f"class/bob/{A1}/{A1}.ipynb", (2027, 3, 1, 10, 0, 0)), notebook_text(course, "b"))
        z.writestr(f"class/bob/{A1}/timestamp.txt", "2027-03-01 09:00:00 UTC")
    assert collect_zip(A1, archive, course) == 0
    folder = course / "grading" / "submitted"
    assert (folder / "alice" / A1 / "timestamp.txt").read_text() == "2027-03-01T23:58:00+05:30"
    assert (folder / "bob" / A1 / "timestamp.txt").read_text() == "2027-03-01 09:00:00 UTC"
    unpacked = course / "grading" / "downloaded" / A1 / "extracted" / "class" / "alice" / f"{A1}.ipynb"
    assert unpacked.stat().st_mtime == datetime.fromisoformat("2027-03-01T23:58:00+05:30").timestamp()


# --- folders -----------------------------------------------------------------------------------
def test_folder_symlinks_and_odd_ids_are_refused(course, tmp_path):
    from instructor.collect import collect_folder

    incoming = tmp_path / "incoming"
    (incoming / "mallory").mkdir(parents=True)
    os.symlink(course / "solutions" / A1 / f"{A1}.ipynb", incoming / "mallory" / f"{A1}.ipynb")
    (incoming / "alice").mkdir()
    (incoming / "alice" / f"{A1}.ipynb").write_text(notebook_text(course, "alice"))
    os.symlink(incoming / "alice", incoming / "trudy")                 # a student folder that is a link
    (incoming / "a?ice").mkdir()
    (incoming / "a?ice" / f"{A1}.ipynb").write_text(notebook_text(course, "odd"))
    report = collect_folder(A1, incoming, course)
    assert report["mallory"].startswith("refused: symbolic link"), report
    assert report["trudy"].startswith("refused: a symbolic link"), report
    assert report["a?ice"].startswith("refused: unsafe student id"), report
    assert report["alice"] == "collected"
    assert sorted(p.name for p in (course / "grading" / "submitted").iterdir()) == ["alice"]


def test_folder_resubmission_latest_wins(course, tmp_path):
    from instructor.collect import collect_folder

    incoming = tmp_path / "incoming"
    (incoming / "alice").mkdir(parents=True)
    (incoming / "alice" / f"{A1} (2).ipynb").write_text(notebook_text(course, "second"))
    (incoming / "alice" / f"{A1}.ipynb").write_text(notebook_text(course, "first"))
    report = collect_folder(A1, incoming, course)
    assert read(course / "grading" / "submitted" / "alice" / A1 / f"{A1}.ipynb").metadata["marker"] == "second"
    assert "resubmitted 2 versions" in report["alice"], report
    assert submitted(course, "alice") == [f"{A1}.ipynb"]


# --- bookkeeping ----------------------------------------------------------------------------------
def test_every_writing_command_takes_the_one_lock(course):
    import subprocess

    from instructor.instructor_lock import instructor_lock

    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    commands = [["instructor/grade_class.py", A1], ["instructor/autograde.py", A1], ["instructor/feedback.py", A1],
                ["instructor/collect.py", A1, "notebooks"], ["instructor/report.py"],
                ["instructor/export_grades.py"]]
    with instructor_lock(course, "the test"):
        # all at once (each one starts Python and nbgrader: seconds), each must meet the lock
        running = [(command, subprocess.Popen([sys.executable, *command], cwd=str(course), env=env, text=True,
                                              stdout=subprocess.PIPE, stderr=subprocess.PIPE))
                   for command in commands]
        for command, proc in running:
            _, stderr = proc.communicate(timeout=300)
            assert proc.returncode != 0 and "another instructor command" in stderr, (command, stderr)
            assert "the test" in stderr


def test_corrupt_gradebook_is_one_line_with_the_backup(course):
    import subprocess

    from instructor.gradebook_safety import backup_gradebook, check_gradebook
    from instructor.grading_paths import gradebook_path

    db = gradebook_path(course)
    db.parent.mkdir(parents=True, exist_ok=True)
    import sqlite3
    con = sqlite3.connect(str(db))
    con.execute("create table t (x)")
    con.commit()
    con.close()
    backup = backup_gradebook(course)
    assert backup.is_file()
    db.write_bytes(b"this is not a database" * 100)
    with pytest.raises(SystemExit) as exc:
        check_gradebook(course)
    message = str(exc.value)
    assert "\n" not in message and f"cp {backup} {db}" in message, message
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    running = [subprocess.Popen([sys.executable, *command], cwd=str(course), env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
               for command in (["instructor/export_grades.py"], ["instructor/report.py"])]     # both at once
    for proc in running:
        _, stderr = proc.communicate(timeout=300)
        assert proc.returncode != 0 and stderr.strip().count("\n") == 0, stderr
        assert "restore the automatic backup" in stderr, stderr


def test_failed_status_names_the_real_cause():
    from instructor.failure_rules import failure_status

    log = ("[ERROR] Traceback (most recent call last):\n"
           "    json.decoder.JSONDecodeError: Expecting value: line 1 column 1 (char 0)\n"
           "    nbformat.reader.NotJSONError: Notebook does not appear to be JSON: 'oops'\n"
           "[ERROR] There was an error processing assignment '01' for student 'x'\n"
           "[ERROR] Please see the the above traceback for details on the specific errors on the above failures.\n"
           "nbgrader.converters.base.NbGraderException: Please see the the above traceback for details\n")
    assert failure_status(log, 1) == "FAILED: NotJSONError: Notebook does not appear to be JSON: 'oops'"
    log2 = "    jsonschema.exceptions.ValidationError: The notebook is invalid: worksheets\n" + log.splitlines()[-1]
    assert failure_status(log2, 1).startswith("FAILED: ValidationError: The notebook is invalid")


def bookkeeping_class(root: Path, release, solution) -> tuple[dict, str]:
    """Three students of 01 {student: notebook, or the raw text of a broken file}: one whose answer holds
    the hidden-test marker text, one that prints another assignment's hidden test (plain and base64),
    one broken file; and that hidden-test line."""
    from instructor.common import all_hidden_test_lines, hidden_test_lines
    other = next(line for line in hidden_test_lines(solution_path("02_jacobian_transpose", root))
                 if line in all_hidden_test_lines(root))
    marker = solved(release, solution)
    cell_by_id(marker, "answer_exercise_3").source = (
        "def answer_exercise_3():\n    # ### BEGIN HIDDEN TESTS\n    print('### BEGIN HIDDEN TESTS')\n"
        "    return 'c'\n")
    leaker = solved(release, solution)
    cell_by_id(leaker, "answer_exercise_3").source += (
        f"\nprint({other!r})\nprint({base64.b64encode(other.encode()).decode()!r})\n")
    return {"marker_text": marker, "leaker": leaker, "broken": "this is not json"}, other


@pytest.fixture(scope="module")
def graded_course(class_of_01, tmp_path_factory):
    """Assignment 01 graded for the three students of `bookkeeping_class` (in the session's class of 01,
    conftest `class_of_01`, with tests/test_report.py's students); this module's copy of it."""
    from graded_class import graded_copy

    root = graded_copy(class_of_01.root, tmp_path_factory.mktemp("bookkeeping") / "course")
    return root, class_of_01.statuses, class_of_01.other


def test_broken_notebook_status_names_the_cause(graded_course):
    root, statuses, _ = graded_course
    assert statuses[A1]["broken"].startswith("FAILED: NotJSONError"), statuses


def test_marker_text_does_not_crash_feedback_and_leaks_are_caught(graded_course):
    from instructor.feedback import generate_feedback

    root, statuses, other = graded_course
    problems = generate_feedback(A1, ["marker_text", "leaker"], root=root)
    page = root / "grading" / "feedback" / "marker_text" / A1 / f"{A1}.html"
    assert page.is_file(), problems
    assert not [p for p in problems if "marker_text" in p], problems
    assert any("leaker" in p and "removed" in p for p in problems), problems       # 02's hidden test, from 01
    assert not (root / "grading" / "feedback" / "leaker" / A1 / f"{A1}.html").exists()


def test_leak_check_reads_base64():
    from instructor.common import leaked_lines

    line = "assert abs(tau[0] - expected_tau[0]) < 1e-9"
    page = f"<pre>{base64.b64encode(line.encode()).decode()}</pre>"
    assert leaked_lines(page, [line]) == [line]


def test_marker_without_grades_is_not_believed(graded_course):
    """A deleted gradebook, markers still in place: everyone is graded again, not skipped."""
    from instructor.grade_class import grade_class
    from instructor.grading_paths import gradebook_path

    root, statuses, _ = graded_course
    gradebook_path(root).unlink()
    again = grade_class([A1], root=root, students=["marker_text"], quiet=True)
    assert again[A1]["marker_text"] == "graded"
    from instructor.report import build_report
    row = build_report([A1], ["marker_text"], root=root)[0]
    assert row["score"] == 5.0, row


def test_a_backup_is_taken_before_each_grading_run(graded_course):
    root = graded_course[0]
    assert list((root / "grading" / "backups").glob("gradebook-*.db"))
