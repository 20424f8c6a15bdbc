"""Step 1 of grading (instructor/grade_class.py): who needs grading. The gradebook is made ready
(the assignment generated on a fresh clone, every student known, term.toml's due dates and
extensions written in, a refusal when solutions/NN changed since it was generated), a snapshot
of it is taken, and every student whose current submission was not yet graded against the
current version of the assignment and the current deadline becomes a `Task`; who is graded
again, and why, is said. The course secret is created here, before any worker reads it."""

from __future__ import annotations

from pathlib import Path

from instructor.common import check_assignments, find_submission
from instructor.failure_rules import FAILED, GRADED, is_failed
from instructor.gradebook_safety import snapshot
from instructor.grading_paths import (read_marker, submitted_dir, submitted_students, symlinks_in, unsafe_id,
                                      work_dir, write_marker)
from instructor.grading_workers import Task
from instructor.regenerate import ensure_assignment, generation_problem
from instructor.resubmissions import clear_stale_manual, describe_manual
from instructor.seeds import course_secret
from instructor.staleness import assignment_version, deadline_of, describe_change, regrade_reason, submission_hash
from instructor.term import sync_due_dates


def add_students(api, students) -> None:
    """The main gradebook knows every student (before the snapshot is taken)."""
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(api.coursedir.db_url) as gb:
        for student in students:
            try:
                gb.find_student(student)
            except MissingEntry:
                gb.add_student(student)


def refusal(root: Path, assignment: str, student: str) -> str:
    """Why a student's submission is not graded at all ('' if it is): an unsafe id (nbgrader
    would match it as a pattern: `*` grades everyone), symbolic links (nbgrader would copy
    what they point to, e.g. the solutions)."""
    why = unsafe_id(student)
    if why:
        return f"{FAILED}: {why}"
    links = symlinks_in(submitted_dir(root, assignment, student))
    if links:
        return f"{FAILED}: the submission holds symbolic links, which are not graded: {', '.join(links[:5])}"
    return ""


def graded_in_gradebook(api, assignment: str, students) -> set[str]:
    """The students whose submission of `assignment` has grades in the gradebook."""
    from nbgrader.api import Gradebook

    with Gradebook(api.coursedir.db_url) as gb:
        submissions = {student: find_submission(gb, assignment, student) for student in students}
        return {student for student, found in submissions.items()
                if found is not None and any(nb.grades for nb in found.notebooks)}


def prepare_assignment(api, assignment: str, students, root: Path) -> dict:
    """Before grading `assignment` (the main gradebook is what every student is graded against): it knows
    the assignment (generate_assignment on a fresh clone) and every student, holds term.toml's due dates
    and extensions (instructor/term.py), and holds the assignment as solutions/NN generates it now: if not
    (a test edited, regenerate.py not run) SystemExit saying what to run. The assignment's version."""
    from nbgrader.api import Gradebook

    ensure_assignment(api, assignment)
    add_students(api, students)
    sync_due_dates(api.coursedir.db_url, assignment, list(students), root)
    problem = generation_problem(assignment, root, api.coursedir.db_url)
    if problem:
        raise SystemExit(problem)
    with Gradebook(api.coursedir.db_url) as gb:
        return assignment_version(gb, assignment, root)


def clear_manual_grades(gb, root: Path, assignment: str, student: str, digest: str, say=print) -> list[dict]:
    """--clear-manual for one student (resubmissions.clear_stale_manual), said."""
    cleared = clear_stale_manual(gb, root, assignment, student, digest)
    if cleared:
        say(f"{assignment} {student}: cleared the manual grades given to an earlier submission (--clear-manual): "
            f"{describe_manual(cleared)}")
    return cleared


def regrade_messages(assignment: str, why: dict[str, list], version: dict) -> list[str]:
    """What plan says about the students it grades again: {reason: [(student, marker)]} (reasons of
    staleness.regrade_reason)."""
    lines = []
    if why.get("resubmitted"):
        names = [s for s, _ in why["resubmitted"]]
        lines.append(f"{assignment}: {len(names)} student(s) resubmitted since they were graded: grading the newest "
                     f"submission ({', '.join(names[:10])}{', ...' if len(names) > 10 else ''})")
    earlier: dict[str, list] = {}
    for student, marker in why.get("version", []):
        earlier.setdefault(marker["version"].get("hash"), []).append(marker["version"])
    for versions in earlier.values():
        lines.append(f"{assignment} changed since {len(versions)} student(s) were graded "
                     f"({describe_change(versions[0], version)}): regrading them")
    if why.get("unversioned"):
        lines.append(f"{assignment}: {len(why['unversioned'])} student(s) were graded before the markers recorded "
                     "which version of the assignment (tests, points) they were graded against: regrading them")
    if why.get("failed"):
        names = [s for s, _ in why["failed"]]
        lines.append(f"{assignment}: {len(names)} student(s) failed last time in a way the machine may cause (time "
                     f"limit, killed grader or kernel, ...): grading them again ({', '.join(names[:10])})")
    if why.get("deadline"):
        lines.append(f"{assignment}: the due date or late penalty (term.toml) of {len(why['deadline'])} student(s) "
                     "changed since they were graded: regrading them")
    return lines


def sure_to_grade(assignments, students, root: Path, force=False) -> int:
    """How many submissions `plan` will surely hand to the workers, from the folders alone (cheap: no
    gradebook): with `force`, every submitting student with a safe id; otherwise those never graded
    (no marker). Students with a marker may or may not be graded again; they are not counted. An
    unknown assignment counts nothing (`plan` says why)."""
    try:
        names = check_assignments(list(assignments), root)
    except SystemExit:
        return 0
    count = 0
    for assignment in names:
        for student in list(students) or submitted_students(assignment, root):
            if not unsafe_id(student) and submitted_dir(root, assignment, student).is_dir() and (
                    force or read_marker(root, assignment, student) is None):
                count += 1
    return count


def plan(assignments, students, root: Path, api, force=False, say=print, clear_manual=False):
    """(tasks, statuses): what to grade, and the recorded status of the students skipped
    because their current submission was graded already against the current version of the
    assignment and their current deadline (a marker whose grades are missing from the gradebook
    is not believed: that student is graded again), or refused (unsafe id, symbolic links:
    `refusal`). Who is graded again, and why, is said. `clear_manual`: the manual grades given to
    an earlier submission are removed first, and those students regraded."""
    from nbgrader.api import Gradebook

    course_secret(root)     # made once, here: the workers' executors derive the seeds from it
    tasks, statuses = [], {}
    for assignment in check_assignments(list(assignments), root):
        who = list(students) or submitted_students(assignment, root)
        statuses[assignment] = {}
        if not who:
            say(f"{assignment}: no submissions in grading/submitted/*/{assignment}/")
            continue
        usable = []
        for student in who:
            why = refusal(root, assignment, student)
            if why:
                statuses[assignment][student] = why
                say(f"{assignment} {student!r}: {why}")
                if not unsafe_id(student):
                    write_marker(root, assignment, student, {"submission": "", "status": why})
            else:
                usable.append(student)
        if not usable:
            continue
        version = prepare_assignment(api, assignment, usable, root)
        in_gradebook = graded_in_gradebook(api, assignment, usable)
        todo, distrusted, reasons = [], [], {}
        with Gradebook(api.coursedir.db_url) as gb:
            for student in usable:
                digest, marker = submission_hash(root, assignment, student), read_marker(root, assignment, student)
                reason = regrade_reason(marker, digest, version, deadline_of(gb, assignment, student, root))
                cleared = clear_manual_grades(gb, root, assignment, student, digest, say) if clear_manual else []
                if not force and not reason and not cleared:
                    if is_failed(marker.get("status", "")):     # the same file fails the same way
                        statuses[assignment][student] = marker["status"]
                        say(f"{assignment} {student}: {marker['status']} (not graded again: the submission, the "
                            "tests and the deadline are those it failed with; --force grades it again)")
                        continue
                    if student in in_gradebook:
                        statuses[assignment][student] = marker.get("status", GRADED)
                        continue
                    distrusted.append(student)
                if reason:
                    reasons.setdefault(reason, []).append((student, marker))
                todo.append((student, digest))
        if distrusted:
            say(f"WARNING: {assignment}: {len(distrusted)} student(s) marked as graded have no grades in the "
                f"gradebook (was it replaced or deleted?); grading them again: {', '.join(distrusted[:10])}")
        if not force:
            for line in regrade_messages(assignment, reasons, version):
                say(line)
        if len(todo) < len(usable):
            say(f"{assignment}: {len(usable) - len(todo)} student(s) already graded, skipped (--force regrades them)")
        snap = snapshot(api.coursedir.db_url, work_dir(root, assignment) / "snapshot.db")
        tasks += [Task(assignment, student, digest, snap, version) for student, digest in todo]
    return tasks, statuses
