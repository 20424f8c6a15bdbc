"""The one description of grading state on disk, and of what counts as a failed student.

Every instructor script (grade_class.py, autograde.py, report.py) reads and writes
grading state through these functions only:

    grading/downloaded/<NN>/                        an LMS zip, for nbgrader zip_collect
    grading/submitted/<student>/<NN>/               what the student handed in
    grading/autograded/<student>/<NN>/              nbgrader's executed copy
    grading/feedback/<student>/<NN>/*.html          the feedback pages
    grading/grades.csv                              nbgrader's export of the gradebook
    grading/.grade_class/lock                       one grading run at a time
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

import hashlib
import json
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
        errors = [line for line in log_text.splitlines() if "ERROR" in line or "Error" in line]
        return f"{FAILED}: " + (errors[-1] if errors else f"nbgrader exited with status {returncode}")[:200]
    return ""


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
