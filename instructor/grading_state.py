"""The one description of grading state on disk, and of what counts as a failed student.

Every instructor script (grade_class.py, autograde.py, report.py) reads and writes
grading state through these functions only:

    grading/downloaded/<NN>/                        an LMS zip, for nbgrader zip_collect
    grading/submitted/<student>/<NN>/               what the student handed in
    grading/autograded/<student>/<NN>/              nbgrader's executed copy
    grading/feedback/<student>/<NN>/*.html          the feedback pages
    grading/grades.csv                              nbgrader's export of the gradebook
    grading/.grade_class/lock                       one instructor command that writes at a time
    grading/backups/gradebook-<time>.db             the gradebook as it was before each grading run
    grading/.grade_class/<NN>/<student>.json        the marker: hash of the graded submission,
                                                    status, seconds, worker, ...
    grading/.grade_class/<NN>/work/                 gradebook snapshot and private copies
    grading/reports/logs/<NN>/<student>.log         nbgrader's log of that student
    grading/reports/<NN>_autograde.csv              the short table (student, score, status, review)
    grading/reports/report.csv, report.json         the instructor report

and the failure rules: a student whose grading took longer than the limit, whose
kernel or grader died, or whom nbgrader could not grade is `FAILED: <why>`; a cell
that raised a timeout error timed out; a cell that raised anything but a failed
check or a stub crashed.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import sqlite3
import sys
import time
from pathlib import Path

from instructor.common import ROOT

GRADED = "graded"
FAILED = "FAILED"
NEEDS_MANUAL = "graded, needs manual grading"
#: What the checks print (or raise) when they refuse points because something was tampered with.
FLAGGED = "Flagged for review"
#: Exceptions of a cell interrupted at the cell timeout.
TIMEOUT_ERRORS = frozenset({"CellTimeoutError", "KeyboardInterrupt", "TimeoutError"})
#: Exceptions of a cell that simply lost its points: a failed check (course_lib.checks raises
#: CheckFailed, an AssertionError), a stub left in place.
EXPECTED_ERRORS = frozenset({"AssertionError", "CheckFailed", "NotImplementedError"})
_KERNEL_DIED_IN_LOG = ("DeadKernelError", "Kernel died", "kernel died")


# --- paths ---------------------------------------------------------------------------------
def grading_dir(root: Path = ROOT) -> Path:
    """grading/ (git-ignored): everything grading writes, the gradebook included."""
    return Path(root) / "grading"


def submitted_dir(root: Path, assignment: str, student: str) -> Path:
    return grading_dir(root) / "submitted" / student / assignment


def autograded_dir(root: Path, assignment: str, student: str) -> Path:
    return grading_dir(root) / "autograded" / student / assignment


def submitted_students(assignment: str, root: Path = ROOT) -> list[str]:
    """The students with a folder grading/submitted/<student>/<assignment>/."""
    submitted = grading_dir(root) / "submitted"
    if not submitted.is_dir():
        return []
    return sorted(p.name for p in submitted.iterdir() if (p / assignment).is_dir())


def submitted_notebooks(root: Path, assignment: str, student: str) -> list[Path]:
    return sorted(submitted_dir(root, assignment, student).glob("*.ipynb"))


def autograded_notebooks(root: Path, assignment: str, student: str) -> list[Path]:
    return sorted(autograded_dir(root, assignment, student).glob("*.ipynb"))


def downloaded_dir(root: Path, assignment: str) -> Path:
    """Where an LMS download is unpacked for `nbgrader zip_collect`."""
    return grading_dir(root) / "downloaded" / assignment


def feedback_pages(root: Path, assignment: str) -> list[Path]:
    """grading/feedback/<student>/<assignment>/*.html"""
    return sorted((grading_dir(root) / "feedback").glob(f"*/{assignment}/*.html"))


def grades_csv_path(root: Path = ROOT) -> Path:
    return grading_dir(root) / "grades.csv"


def lock_path(root: Path) -> Path:
    return grading_dir(root) / ".grade_class" / "lock"


def gradebook_path(root: Path = ROOT) -> Path:
    return grading_dir(root) / "gradebook.db"


def backups_dir(root: Path = ROOT) -> Path:
    return grading_dir(root) / "backups"


# --- one instructor command that writes at a time ------------------------------------------
_HELD: dict[str, list] = {}   # lock file -> [open file, depth]: re-entrant within one process


@contextlib.contextmanager
def instructor_lock(root: Path, command: str = ""):
    """Hold the course's one lock for instructor commands that write grading state
    (collect, grade_class, autograde, feedback, report, export); SystemExit naming the
    command that holds it. Re-entrant: a command may call another inside."""
    path = lock_path(Path(root).resolve())
    key = str(path)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    held = open(path, "a+")
    try:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        held.seek(0)
        who = held.read().strip() or "another instructor command"
        held.close()
        raise SystemExit(f"another instructor command is writing this course's grading state ({who}); "
                         "wait for it to finish") from None
    held.seek(0)
    held.truncate()
    held.write(f"{command or Path(sys.argv[0]).name} (pid {os.getpid()}, since {time.strftime('%H:%M:%S')})\n")
    held.flush()
    _HELD[key] = [held, 1]
    try:
        yield
    finally:
        del _HELD[key]
        held.close()


# --- the gradebook: corrupt, backed up ------------------------------------------------------
def gradebook_problem(db: Path) -> str:
    """'' when the sqlite file can be read (or does not exist yet), else what is wrong with it."""
    db = Path(db)
    if not db.exists():
        return ""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            result = con.execute("pragma quick_check").fetchone()
            con.execute("select count(*) from sqlite_master").fetchone()
        finally:
            con.close()
    except sqlite3.Error as exc:
        return str(exc)
    return "" if result and result[0] == "ok" else f"integrity check: {result[0] if result else 'no answer'}"


def latest_backup(root: Path = ROOT) -> Path | None:
    backups = sorted(backups_dir(root).glob("gradebook-*.db"))
    return backups[-1] if backups else None


def check_gradebook(root: Path = ROOT, db: Path | None = None) -> None:
    """SystemExit with ONE line when the gradebook is damaged: how to restore the backup."""
    db = Path(db) if db else gradebook_path(root)
    why = gradebook_problem(db)
    if not why:
        return
    backup = latest_backup(root)
    how = (f"restore the automatic backup taken before the last grading run: cp {backup} {db}" if backup else
           f"no backup exists: move it away (mv {db} {db}.damaged) and regrade everyone with --force")
    raise SystemExit(f"the gradebook {db} is damaged ({why.splitlines()[0][:120]}); {how}")


def backup_gradebook(root: Path = ROOT, keep: int = 20) -> Path | None:
    """A copy of the gradebook in grading/backups/ (sqlite's backup API), before a grading run;
    the `keep` newest copies are kept."""
    db = gradebook_path(root)
    if not db.exists():
        return None
    folder = backups_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    dest = folder / f"gradebook-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.db"
    src, out = sqlite3.connect(f"file:{db}?mode=ro", uri=True), sqlite3.connect(str(dest))
    try:
        with out:
            src.backup(out)
    finally:
        out.close()
        src.close()
    for old in sorted(folder.glob("gradebook-*.db"))[:-keep]:
        old.unlink(missing_ok=True)
    return dest


# --- student ids and submitted files ----------------------------------------------------------
#: A student id the scripts accept: letters, digits and . _ @ - (nbgrader matches ids as glob
#: patterns and paths: `*`, `?`, `[`, `/`, spaces would grade or hit other students).
SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,99}$")


def unsafe_id(student: str) -> str:
    """'' for a usable student id, else why it is refused."""
    if SAFE_ID.match(student) and ".." not in student:
        return ""
    return (f"unsafe student id {student!r}: only letters, digits and . _ @ - are accepted "
            "(rename the folder)")


def symlinks_in(folder: Path) -> list[str]:
    """The symbolic links in a student's folder (names relative to it)."""
    folder = Path(folder)
    if folder.is_symlink():
        return ["."]
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_symlink())


def state_dir(root: Path, assignment: str) -> Path:
    return grading_dir(root) / ".grade_class" / assignment


def work_dir(root: Path, assignment: str) -> Path:
    """Where the gradebook snapshot and the students' private gradebooks are kept while grading."""
    return state_dir(root, assignment) / "work"


def marker_path(root: Path, assignment: str, student: str) -> Path:
    return state_dir(root, assignment) / f"{student}.json"


def reports_dir(root: Path = ROOT) -> Path:
    return grading_dir(root) / "reports"


def log_path(root: Path, assignment: str, student: str) -> Path:
    return reports_dir(root) / "logs" / assignment / f"{student}.log"


def autograde_table_path(root: Path, assignment: str) -> Path:
    return reports_dir(root) / f"{assignment}_autograde.csv"


def read_log(root: Path, assignment: str, student: str) -> str:
    path = log_path(root, assignment, student)
    return path.read_text(errors="replace") if path.is_file() else ""


def write_log(root: Path, assignment: str, student: str, text: str = "") -> Path:
    path = log_path(root, assignment, student)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- markers: what has been graded ---------------------------------------------------------
def submission_hash(root: Path, assignment: str, student: str) -> str:
    """A hash of every file the student submitted for the assignment (names and contents)."""
    digest = hashlib.sha256()
    folder = submitted_dir(root, assignment, student)
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def read_marker(root: Path, assignment: str, student: str) -> dict | None:
    """The recorded grading of this student (None when there is none or it is unreadable)."""
    path = marker_path(root, assignment, student)
    try:
        marker = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) else None


def write_marker(root: Path, assignment: str, student: str, marker: dict) -> Path:
    path = marker_path(root, assignment, student)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(marker))
    return path


def is_up_to_date(marker: dict | None, digest: str) -> bool:
    """The recorded grading is of this very submission and did not fail: no need to grade again."""
    return bool(marker) and marker.get("submission") == digest and not is_failed(marker.get("status", ""))


def recorded_status(root: Path, assignment: str, student: str) -> dict:
    """The marker of the student, or (graded serially before markers existed, or never)
    a status derived from whether nbgrader left an autograded notebook."""
    marker = read_marker(root, assignment, student)
    if marker is not None:
        return marker
    if autograded_notebooks(root, assignment, student):
        return {"status": GRADED}
    return {"status": f"{FAILED}: no autograded notebook (see nbgrader's log)"}


# --- failure rules ---------------------------------------------------------------------------
def is_failed(status: str) -> bool:
    return status.startswith(FAILED)


def submission_score(gb, assignment: str, student: str, status: str = GRADED):
    """`(score, max_score, status)` of a student's submission in gradebook `gb`; the scores
    are None when it is not there, and the status says when manual grading is still due."""
    from nbgrader.api import MissingEntry
    try:
        submission = gb.find_submission(assignment, student)
    except MissingEntry:
        return None, None, status
    if submission.needs_manual_grade and status == GRADED:
        status = NEEDS_MANUAL
    return round(submission.score, 3), submission.max_score, status


def log_says_kernel_died(log_text: str) -> bool:
    return any(text in log_text for text in _KERNEL_DIED_IN_LOG)


def failure_status(log_text: str, returncode: int = 0, timed_out: bool = False, seconds: float = 0.0) -> str:
    """Why a student could not be graded ('' if it was), from nbgrader's log and how the
    grading ended: `returncode` 0 graded, 1 nbgrader reported a failure, negative: the
    grading process was killed by that signal; `timed_out`: stopped at the per-student limit."""
    if timed_out:
        return f"{FAILED}: grading took longer than the limit ({seconds:.0f} s); the worker was stopped"
    if log_says_kernel_died(log_text):
        return f"{FAILED}: the kernel died (the notebook stops or kills its own process)"
    if returncode and returncode < 0:
        return f"{FAILED}: the grader process was killed (signal {-returncode}), e.g. by the student's code"
    if returncode:
        cause = real_cause(log_text)
        if cause:
            return f"{FAILED}: {cause}"[:240]
        errors = [line for line in log_text.splitlines() if ("ERROR" in line or "Error" in line)
                  and not _GENERIC.search(line)]
        return f"{FAILED}: " + (errors[-1] if errors else f"nbgrader exited with status {returncode}")[:200]
    return ""


_EXCEPTION_LINE = re.compile(r"^\s*(?:[A-Za-z_][\w]*\.)*([A-Za-z_]\w*(?:Error|Exception|Exit|Interrupt)):\s*(.*)$")
_GENERIC = re.compile(r"see the( the)? above traceback|NbGraderException|There was an error processing", re.I)


def real_cause(log_text: str) -> str:
    """The exception that made nbgrader fail (e.g. "NotJSONError: Notebook does not appear to be
    JSON: ..."), not nbgrader's generic "see the above traceback" ('' if the log names none)."""
    found = ""
    for line in log_text.splitlines():     # the last one: the exception the others led to
        match = _EXCEPTION_LINE.match(line)
        if match and not _GENERIC.search(line):
            found = f"{match.group(1)}: {match.group(2).strip()}".rstrip(": ")
    return found


def kernel_died(status: str, log_text: str) -> bool:
    """The notebook's kernel, or the process grading it, died (os._exit, a signal, a crash)."""
    return "kernel died" in status or "killed" in status or log_says_kernel_died(log_text)


def nbgrader_meta(cell) -> dict:
    """A cell's nbgrader metadata ({} when it has none, or a student broke it)."""
    meta = cell.get("metadata", {}).get("nbgrader", {})
    return meta if isinstance(meta, dict) else {}


def cell_name(index: int, cell) -> str:
    """A cell by its grade_id, or `cell N` (1-based)."""
    return nbgrader_meta(cell).get("grade_id") or f"cell {index + 1}"


def code_outputs(nb):
    """(cell name, output) of every output of the code cells of an executed notebook, in order."""
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            for output in cell.get("outputs", []):
                yield cell_name(index, cell), output


def cell_failures(nb) -> dict[str, list[str]]:
    """The cells of an executed notebook that timed out, and those that crashed (raised
    something other than a failed check, a stub or a refusal of the checks)."""
    found = {"timed_out_cells": [], "crashed_cells": []}
    for name, output in code_outputs(nb):
        if output.get("output_type") != "error":
            continue
        ename, evalue = output.get("ename", ""), str(output.get("evalue", ""))
        if ename in TIMEOUT_ERRORS:
            found["timed_out_cells"].append(name)
        elif FLAGGED not in evalue and ename not in EXPECTED_ERRORS:
            found["crashed_cells"].append(f"{name}: {ename}")
    return found
