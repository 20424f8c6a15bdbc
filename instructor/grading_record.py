"""Step 3 of grading (instructor/grade_class.py): a student's results recorded. The rows nbgrader
wrote into the student's private gradebook are merged into the main one (values set, never added:
merging twice changes nothing; manual grades in the main gradebook are kept, as nbgrader keeps
them), the status follows the failure rules, and the marker says what was graded against what."""

from __future__ import annotations

from pathlib import Path

from instructor.failure_rules import FAILED, GRADED, failure_status
from instructor.grading_paths import read_log, read_marker, unsafe_id, write_marker
from instructor.resubmissions import graded_marker, stale_manual_notes


def merge(assignment: str, student: str, private_db: Path, main_url: str) -> bool:
    """Copy one student's autograde results from the private gradebook into the main one.

    Idempotent: it sets values (never adds), so merging twice gives the same gradebook.
    Returns False if the private gradebook holds no submission of this student.
    """
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(f"sqlite:///{private_db}") as private:
        try:
            theirs = private.find_submission(assignment, student)
        except MissingEntry:
            return False
        rows = {
            "timestamp": theirs.timestamp,
            "extension": theirs.extension,   # term.toml's, written by CourseLatePenalty into the private copy
            "notebooks": {nb.name: {
                "late_submission_penalty": nb.late_submission_penalty,
                "grades": {g.name: (g.auto_score, g.needs_manual_grade) for g in nb.grades},
                "comments": {c.name: c.auto_comment for c in nb.comments},
            } for nb in theirs.notebooks},
        }
    with Gradebook(main_url) as gb:
        gb.update_or_create_student(student)   # the private copy may know a student the main one does not
        gb.update_or_create_submission(assignment, student, extension=rows["extension"],
                                       **({"timestamp": rows["timestamp"]} if rows["timestamp"] is not None else {}))
        for nb_name, data in rows["notebooks"].items():
            notebook = gb.find_submission_notebook(nb_name, assignment, student)
            notebook.late_submission_penalty = data["late_submission_penalty"]
            for name, (auto_score, needs_manual) in data["grades"].items():
                grade = gb.find_grade(name, nb_name, assignment, student)
                grade.auto_score, grade.needs_manual_grade = auto_score, needs_manual
            for name, auto_comment in data["comments"].items():
                gb.find_comment(name, nb_name, assignment, student).auto_comment = auto_comment
        gb.db.commit()
    return True


def write_graded_marker(root: Path, assignment: str, student: str, fields: dict, version: dict | None,
                        db_url: str) -> dict:
    """After the student's grades were merged into the gradebook at `db_url`: write the marker
    (resubmissions.graded_marker: `fields` plus when, version, deadline, history, stale manual grades)."""
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        marker = graded_marker(gb, root, assignment, student, fields, version)
    write_marker(root, assignment, student, marker)
    return marker


def stale_manual_warning(db_url: str, root: Path, statuses: dict) -> list[str]:
    """The end-of-run WARNING: every manual grade given to an earlier submission that still counts for the
    students of `statuses` ({assignment: {student: status}}); [] when there is none."""
    from nbgrader.api import Gradebook

    lines = []
    with Gradebook(db_url) as gb:
        for assignment, per in statuses.items():
            for student in per:
                if not unsafe_id(student):
                    lines += [f"  {assignment} {student}: {note}"
                              for note in stale_manual_notes(gb, root, assignment, student)]
    if not lines:
        return []
    return ["WARNING: manual grades given to an earlier submission still count for the newest one "
            "(nbgrader keeps a manual grade over a regrade):"] + lines


def record(task, result, root: Path, main_url: str, files_changed=(), tampered=(),
           sandboxed: bool = True) -> str:
    """Merge the student's grades into the main gradebook and write the marker; the status."""
    status = failure_status(read_log(root, task.assignment, task.student), result.returncode,
                            result.timed_out, result.seconds)
    previous = read_marker(root, task.assignment, task.student)
    merged = merge(task.assignment, task.student, result.private_db, main_url)
    if not merged and not status:
        status = f"{FAILED}: nbgrader recorded no submission"
    if merged:      # the manual grades given to this very submission count again (manual_grade.py)
        from nbgrader.api import Gradebook

        from instructor.manual_grade import reapply_current_manual
        with Gradebook(main_url) as gb:
            reapply_current_manual(gb, root, task.assignment, task.student, previous, task.submission)
    status = status or GRADED
    write_graded_marker(root, task.assignment, task.student, {
        "submission": task.submission, "status": status, "seconds": round(result.seconds, 2),
        "returncode": result.returncode, "timed_out": result.timed_out, "files_changed": list(files_changed),
        "tampered": list(tampered), "sandboxed": sandboxed, "worker": result.worker}, task.version, main_url)
    try:
        result.private_db.unlink()
    except FileNotFoundError:
        pass
    return status
