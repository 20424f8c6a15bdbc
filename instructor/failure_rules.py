"""The statuses of a student's grading and the failure rules: a student whose grading took
longer than the limit, whose kernel or grader died, or whom nbgrader could not grade is
`FAILED: <why>` (read from nbgrader's log and how the grading ended); a cell that raised a
timeout error timed out; a cell that raised anything but a failed check or a stub crashed."""

from __future__ import annotations

import re
from pathlib import Path

from instructor.common import find_submission
from instructor.grading_paths import autograded_notebooks, read_marker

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


def is_failed(status: str) -> bool:
    return status.startswith(FAILED)


def submission_score(gb, assignment: str, student: str, status: str = GRADED):
    """`(score, max_score, status)` of a student's submission in gradebook `gb`; the scores
    are None when it is not there, and the status says when manual grading is still due."""
    submission = find_submission(gb, assignment, student)
    if submission is None:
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


def recorded_status(root: Path, assignment: str, student: str) -> dict:
    """The marker of the student, or (graded serially before markers existed, or never)
    a status derived from whether nbgrader left an autograded notebook."""
    marker = read_marker(root, assignment, student)
    if marker is not None:
        return marker
    if autograded_notebooks(root, assignment, student):
        return {"status": GRADED}
    return {"status": f"{FAILED}: no autograded notebook (see nbgrader's log)"}


