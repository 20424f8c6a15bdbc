"""instructor/grade_class.py, the parallel autograder, against stock serial nbgrader.

- the same submissions (honest, partial, untouched, adversarial ones from
  tests/fixtures/tamper/) graded by serial `nbgrader autograde NN` in another course
  copy give exactly the scores (per cell and in total), manual-grading flags and
  comments the parallel run gave (the parallel run is the session's tamper class,
  tests/conftest.py `tamper_class`);
- a run killed after some students, then a run in which one worker crashes, then a
  plain re-run give the same final gradebook as an uninterrupted run, with one
  submission per student and one grade per graded cell (no loss, no duplicate);
- the command grades as many students at once as there are cores (observed: the
  workers' pids and grading intervals), shows progress, and refuses a second
  concurrent run;
- the one copy of a gradebook (gradebook_safety.copy_db: snapshot, backups, the integrity
  copy) copies an open gradebook, restores in place, replaces junk, never copies junk.

Resubmissions and manual grades: tests/test_resubmission.py; a test changed mid-term:
tests/test_midterm_change.py.
"""

from __future__ import annotations

import fcntl
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from graded_class import prepared_course

A1, A2 = "01_interaction_control", "02_jacobian_transpose"
SERIAL_CLASS = {A1: ["honest_01", "partial_01", "t01_builtins_patch", "t01_retyped_tests", "t01_os_exit"],
                A2: ["honest_02", "t02_fake_reloaded_checks"]}
CRASH_CLASS = ["honest_01", "partial_01", "untouched_01", "t01_fake_checks", "t01_deleted_tests"]


def place_from(tamper_class, root: Path, pairs) -> None:
    from conftest import place

    for assignment, student in pairs:
        place(root, student, assignment, tamper_class.submissions[(assignment, student)])


def gradebook_rows(root: Path, pairs) -> dict:
    """Everything autograde writes, per (assignment, student): grades, comments, flags."""
    from nbgrader.api import Gradebook, MissingEntry

    from instructor.common import load_config

    out = {}
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        for assignment, student in pairs:
            try:
                sub = gb.find_submission(assignment, student)
            except MissingEntry:
                out[(assignment, student)] = None
                continue
            out[(assignment, student)] = {
                "score": sub.score, "needs_manual_grade": sub.needs_manual_grade,
                "grades": sorted((nb.name, g.name, g.auto_score, g.needs_manual_grade)
                                 for nb in sub.notebooks for g in nb.grades),
                "comments": sorted((nb.name, c.name, c.auto_comment) for nb in sub.notebooks for c in nb.comments),
                "late_penalty": sorted((nb.name, nb.late_submission_penalty) for nb in sub.notebooks),
            }
    return out


def db_counts(root: Path) -> dict:
    con = sqlite3.connect(str(root / "grading" / "gradebook.db"))
    try:
        return {
            "submissions": con.execute("select assignment_id, student_id, count(*) from submitted_assignment "
                                       "group by assignment_id, student_id having count(*) > 1").fetchall(),
            "grades": con.execute("select notebook_id, cell_id, count(*) from grade "
                                  "group by notebook_id, cell_id having count(*) > 1").fetchall(),
            "comments": con.execute("select notebook_id, cell_id, count(*) from comment "
                                    "group by notebook_id, cell_id having count(*) > 1").fetchall(),
            "n_submissions": con.execute("select count(*) from submitted_assignment").fetchone()[0],
            "n_grades": con.execute("select count(*) from grade").fetchone()[0],
        }
    finally:
        con.close()


@pytest.fixture(scope="module")
def serial_run(tamper_class, tmp_path_factory):
    """The serial class graded with stock `nbgrader autograde NN` (the CLI, all students at once)."""
    from test_tamper import CELL_TIMEOUT

    root = prepared_course(tmp_path_factory.mktemp("serial") / "course", list(SERIAL_CLASS),
                           f"c.Execute.timeout = {CELL_TIMEOUT}")
    pairs = [(a, s) for a, students in SERIAL_CLASS.items() for s in students]
    place_from(tamper_class, root, pairs)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    for assignment in SERIAL_CLASS:
        subprocess.run([sys.executable, "-m", "nbgrader", "autograde", assignment, "--force"], cwd=str(root),
                       env=env, capture_output=True, text=True, timeout=900)
    return root, pairs


def test_parallel_scores_equal_serial_nbgrader(tamper_class, serial_run):
    root, pairs = serial_run
    serial = gradebook_rows(root, pairs)
    parallel = gradebook_rows(tamper_class.root, pairs)
    for pair in pairs:
        assert serial[pair] is not None and parallel[pair] is not None, pair
        assert parallel[pair] == serial[pair], f"{pair}: parallel {parallel[pair]} != serial {serial[pair]}"
    assert serial[(A1, "honest_01")]["score"] == 5 and serial[(A1, "partial_01")]["score"] == 4
    assert serial[(A2, "honest_02")]["score"] == 9


def test_no_duplicates_in_the_parallel_gradebook(tamper_class):
    counts = db_counts(tamper_class.root)
    assert counts["submissions"] == [] and counts["grades"] == [] and counts["comments"] == [], counts
    assert counts["n_submissions"] == len(tamper_class.submissions)


def _markers(root: Path, assignment: str) -> int:
    folder = root / "grading" / ".grade_class" / assignment
    return len(list(folder.glob("*.json"))) if folder.is_dir() else 0


@pytest.fixture(scope="module")
def crash_run(tamper_class, tmp_path_factory):
    """A class graded by a command killed after some students, then by a run with a worker that
    crashes, then by a plain re-run."""
    from instructor.grade_class import grade_class
    from instructor.grading_workers import CRASH_ENV
    from test_tamper import CELL_TIMEOUT

    root = prepared_course(tmp_path_factory.mktemp("crash") / "course", [A1], f"c.Execute.timeout = {CELL_TIMEOUT}")
    pairs = [(A1, s) for s in CRASH_CLASS]
    place_from(tamper_class, root, pairs)
    # 1. the command, killed (SIGKILL, whole process group) once it merged the first student
    proc = subprocess.Popen([sys.executable, "instructor/grade_class.py", A1, "--jobs", "2"], cwd=str(root),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines = []
    for line in proc.stdout:            # progress lines: kill right after the first student
        lines.append(line)
        if line.startswith("[1/"):
            break
    os.killpg(proc.pid, signal.SIGKILL)
    first_output = "".join(lines) + proc.communicate()[0]
    after_kill = _markers(root, A1)
    # 2. again, and the worker of one student crashes
    os.environ[CRASH_ENV] = "untouched_01"
    try:
        second = grade_class([A1], root=root, quiet=True)
    finally:
        del os.environ[CRASH_ENV]
    # 3. a plain re-run
    third = grade_class([A1], root=root, quiet=True)
    return root, pairs, first_output, after_kill, second, third


def test_a_crashed_run_resumes_without_loss_or_duplicates(tamper_class, crash_run):
    root, pairs, first_output, after_kill, second, third = crash_run
    assert 1 <= after_kill < len(CRASH_CLASS), (after_kill, first_output)
    assert "[1/" in first_output and "left" in first_output, first_output      # progress
    assert second[A1]["untouched_01"].startswith("FAILED"), second
    assert all(status == "graded" for status in third[A1].values()), third
    assert gradebook_rows(root, pairs) == gradebook_rows(tamper_class.root, pairs)
    counts = db_counts(root)
    assert counts["submissions"] == [] and counts["grades"] == [] and counts["comments"] == [], counts
    assert counts["n_submissions"] == len(CRASH_CLASS)
    assert counts["n_grades"] == 3 * len(CRASH_CLASS)
    for student in CRASH_CLASS:
        assert (root / "grading" / "autograded" / student / A1 / f"{A1}.ipynb").is_file()


def test_rerun_and_repeated_merge_change_nothing(crash_run):
    from instructor.common import load_config
    from instructor.grade_class import grade_class
    from instructor.gradebook_safety import snapshot
    from instructor.grading_record import merge

    root, pairs, *_ = crash_run
    before = gradebook_rows(root, pairs)
    assert grade_class([A1], root=root, quiet=True)[A1] == {s: "graded" for s in CRASH_CLASS}  # all skipped
    url = load_config(root).CourseDirectory.db_url
    copy = snapshot(url, root / "grading" / "copy.db")
    for _ in range(2):
        assert merge(A1, "honest_01", copy, url)
    assert gradebook_rows(root, pairs) == before
    assert db_counts(root)["n_submissions"] == len(CRASH_CLASS)


def test_one_run_at_a_time(crash_run):
    from instructor.grade_class import grade_class

    root = crash_run[0]
    with open(root / "grading" / ".grade_class" / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(SystemExit, match="another"):
            grade_class([A1], root=root, quiet=True)


def most_at_once(spans) -> int:
    """The largest number of (start, end) intervals that overlap at one moment."""
    events = sorted([(start, 1) for start, _ in spans] + [(end, -1) for _, end in spans])  # ends first on ties
    most = running = 0
    for _, step in events:
        running += step
        most = max(most, running)
    return most


def test_uses_every_core(tamper_class):
    """The workers really grade side by side: each one records its pid and when it started
    and finished a student; at some moment as many students are being graded as the
    process has cores (the tamper class, graded with the default --jobs)."""
    from instructor.grading_paths import read_marker

    workers = [m["worker"] for m in (read_marker(tamper_class.root, a, s) for a, s in tamper_class.submissions)
               if m and m.get("worker")]
    cores = len(os.sched_getaffinity(0))
    expected = min(cores, len(workers))
    assert len(workers) >= len(tamper_class.submissions) - 4, workers   # all but those that kill their grader
    assert len({w["pid"] for w in workers}) >= expected, workers
    assert most_at_once([(w["started"], w["finished"]) for w in workers]) == expected, workers


def test_most_at_once():
    assert most_at_once([(0, 1), (1, 2), (2, 3)]) == 1
    assert most_at_once([(0, 3), (1, 2), (1.5, 4), (5, 6)]) == 3


def test_course_lib_rewritten_on_disk_is_reported(tmp_path):
    """A notebook could rewrite course_lib's files (the hidden tests reload modules from
    disk); grade_class.py compares them after every student and reports a change (it
    never writes them back: someone may be editing course_lib)."""
    from instructor.integrity import changed_files, course_lib_files

    originals = course_lib_files()
    assert any(p.name == "checks.py" for p in originals) and any(p.name == "force_feedback.py" for p in originals)
    fake = tmp_path / "force_feedback.py"
    fake.write_text("original")
    mine = {fake: fake.read_bytes()}
    assert changed_files(mine) == []
    fake.write_text("def check_tip_jacobian(*args):\n    return None\n")
    assert changed_files(mine) == ["force_feedback.py"]


def test_copy_db_copies_and_restores_a_gradebook_in_place(tmp_path):
    """gradebook_safety.copy_db, the one copy of a gradebook (snapshot, backups, the integrity copy):
    a consistent copy while the source is open, and a restore that overwrites the file in place."""
    from instructor.gradebook_safety import copy_db

    db = tmp_path / "gradebook.db"
    con = sqlite3.connect(str(db))
    con.execute("create table grade (name text, manual_score real)")
    con.execute("insert into grade values ('test_a', 1.0)")
    con.commit()                       # left open, as nbgrader may hold it
    copy = copy_db(db, tmp_path / "work" / "copy.db")
    assert sqlite3.connect(str(copy)).execute("select * from grade").fetchall() == [("test_a", 1.0)]
    con.execute("update grade set manual_score = 2.0")
    con.commit()
    con.close()
    inode = db.stat().st_ino
    copy_db(copy, db)                  # restore
    assert db.stat().st_ino == inode
    assert sqlite3.connect(str(db)).execute("select * from grade").fetchall() == [("test_a", 1.0)]
    assert copy_db(db, copy) == copy   # over an existing copy
    with pytest.raises(sqlite3.OperationalError):
        copy_db(tmp_path / "missing.db", tmp_path / "out.db")     # the source is only read, never created
    assert not (tmp_path / "missing.db").exists()
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"overwritten by a student's code " * 64)
    copy_db(copy, junk)                # a gradebook overwritten with junk is restored
    assert sqlite3.connect(str(junk)).execute("select * from grade").fetchall() == [("test_a", 1.0)]
    junk.write_bytes(b"junk " * 64)
    with pytest.raises(sqlite3.DatabaseError):
        copy_db(junk, db)              # junk is never copied over a gradebook
    assert sqlite3.connect(str(db)).execute("select * from grade").fetchall() == [("test_a", 1.0)]


def test_alembic_head_in_process_is_what_the_alembic_command_says(tmp_path, monkeypatch):
    """common.alembic_head (nbgrader's gradebook stamp, found in-process) is the revision that
    nbgrader's own `alembic heads` subprocess gives; once it is installed, a new gradebook is stamped
    with it and no `alembic` process is started."""
    import nbgrader.api
    from nbgrader.dbutil import _temp_alembic_ini

    from instructor.common import alembic_head, use_in_process_alembic, use_venv_tools

    use_venv_tools()
    with _temp_alembic_ini("sqlite:////tmp/gradebook.db") as ini:   # what nbgrader.api.get_alembic_version runs
        output = subprocess.check_output(["alembic", "-c", ini, "heads"]).decode()
    assert output.split("\n")[0].split(" ")[0] == alembic_head()
    assert len(alembic_head()) == 12 and int(alembic_head(), 16) >= 0

    use_in_process_alembic()
    assert nbgrader.api.get_alembic_version is alembic_head

    def no_subprocess(*args, **kwargs):
        raise AssertionError(f"a subprocess was started: {args}")

    monkeypatch.setattr(nbgrader.api.sp, "check_output", no_subprocess)
    db = tmp_path / "gradebook.db"
    with nbgrader.api.Gradebook(f"sqlite:///{db}"):
        pass
    assert sqlite3.connect(str(db)).execute("select version_num from alembic_version").fetchall() == [(alembic_head(),)]


def test_workers_started_ahead_are_counted_used_and_stopped(tmp_path):
    """grade_class.py starts, before planning, as many workers as there are submissions it will surely
    grade (grading_plan.sure_to_grade: with --force every submitting student with a safe id, otherwise
    those never graded); `grade` hands them to its threads and, used or not, none outlives it."""
    import nbformat
    from conftest import copy_course, place

    from instructor.grading_paths import write_marker
    from instructor.grading_plan import sure_to_grade
    from instructor.grading_workers import grade, start_workers

    root = copy_course(tmp_path / "course")
    nb = nbformat.v4.new_notebook()
    for student in ("ann", "bob", "cid"):
        place(root, student, A1, nb)
    write_marker(root, A1, "bob", {"submission": "x", "status": "graded"})
    assert sure_to_grade([A1], (), root) == 2                 # bob was graded: maybe again, maybe not
    assert sure_to_grade([A1], (), root, force=True) == 3
    assert sure_to_grade([A1], ["bob"], root) == 0
    assert sure_to_grade([A1], ["ann", "nobody"], root) == 1   # no submission: nothing to grade
    assert sure_to_grade([A2], (), root, force=True) == 0
    assert sure_to_grade(["99_unknown"], (), root) == 0

    started = start_workers(root, 2)
    procs = [w.proc for w in started]
    assert all(p is not None and p.poll() is None for p in procs)
    assert list(grade([], root, 2, 60.0, started)) == []     # nothing to grade: they are stopped unused
    assert all(w.proc is None for w in started) and all(p.poll() is not None for p in procs)
