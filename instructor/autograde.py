"""Autograde every submission of an assignment, one student at a time, and report.

    python instructor/autograde.py 01_interaction_control
    python instructor/autograde.py 01_interaction_control --student alice --student bob
    python instructor/autograde.py 02_jacobian_transpose --student alice --clear-manual

Runs nbgrader's autograde for each student in grading/submitted/ separately, so a
submission that crashes its kernel, loops forever (cells time out after 60 s) or
is otherwise broken is reported and the rest of the class is still graded. It then
prints a table (student, score, status, review notes) and writes it to
grading/reports/<assignment>_autograde.csv.

"Review" lists code in a student's cells that touches the grading machinery
(IPython's exception or display hooks, patched NumPy or builtins, the checks module,
sys.modules, killing the process, ...; instructor/review.py): the checks in
course_lib.checks refuse points for the usual tricks, and this list lets a person
look at the rest.

Each student's hidden tests draw their inputs from that student's grading seed
(instructor/seeds.py), so grading again gives the same scores. nbgrader's log of
each student goes to grading/reports/logs/<assignment>/<student>.log and the outcome
to the marker of instructor/grading_state.py, as with instructor/grade_class.py.

Before grading it prepares the gradebook as grade_class.py does (term.toml's due dates
and extensions written in; a refusal when solutions/NN changed since it was generated:
run instructor/regenerate.py NN first). At the end a WARNING lists the manual grades
given to an earlier submission that still count; `--clear-manual` removes them first
(scores, extra credit, comments), so the newest submission's automatic scores count.

Exit status: 0 when every submission was graded (use --strict to also fail on
review notes), 1 when some could not be graded.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor import sandbox
from instructor.common import ROOT, check_assignments, nbgrader_api
from instructor.grading_state import (GRADED, autograde_table_path, backup_gradebook, check_gradebook, db_file, failure_status,
                                      instructor_lock, is_failed, read_marker, submission_hash, submission_score,
                                      submitted_students, unsafe_id, work_dir, write_log, write_marker)
from instructor.integrity import Guard
from instructor.report import write_autograde_table
from instructor.review import submission_review
from instructor.seeds import course_secret, grading_seed, seeded_environment


def autograde_student(api, assignment: str, student: str, secret: str, root: Path = ROOT, guard=None,
                      sandboxed: bool = True, version: dict | None = None) -> str:
    """nbgrader's autograde of one student, with that student's grading seed; record the
    outcome (log and marker, with the assignment's `version` it was graded against) and
    return the status."""
    from instructor.grade_class import refusal

    refused = refusal(root, assignment, student)
    if refused:
        if not unsafe_id(student):
            write_marker(root, assignment, student, {"submission": "", "status": refused})
        return refused
    from instructor.grade_class import add_students, merge, snapshot, write_graded_marker

    digest = submission_hash(root, assignment, student)
    # nbgrader writes into a private copy of the gradebook, as the parallel workers do: the guard
    # then sees only what the student's code changed, and the results are merged afterwards
    main_url = api.coursedir.db_url
    add_students(api, [student])              # the main gradebook knows the student (merge needs it)
    if guard is not None:
        guard.refresh()
    private = snapshot(main_url, work_dir(root, assignment) / f"{student}.serial.db")
    start = time.monotonic()
    api.coursedir.db_url = f"sqlite:///{private}"
    try:
        with seeded_environment(grading_seed(secret, student, assignment)):
            result = api.autograde(assignment, student, force=True, create=True)
    finally:
        api.coursedir.db_url = main_url
    seconds = time.monotonic() - start
    log = result.get("log", "") + (result.get("error", "") or "")
    write_log(root, assignment, student, log)
    status = failure_status(log, returncode=0 if result["success"] else 1) or GRADED
    tampered = guard.check(student) if guard is not None else []
    if tampered:
        print(f"WARNING: grading {student} changed what grading must not change (undone): {tampered[0]}",
              flush=True)
    if not merge(assignment, student, private, main_url) and status == GRADED:
        status = "FAILED: nbgrader recorded no submission"
    private.unlink(missing_ok=True)
    write_graded_marker(root, assignment, student, {
        "submission": digest, "status": status, "seconds": round(seconds, 2),
        "returncode": 0 if result["success"] else 1, "tampered": tampered, "sandboxed": sandboxed}, version, main_url)
    if guard is not None:
        guard.accept(assignment, student)
    return status


def autograde_all(assignment: str, students=(), root: Path = ROOT, api=None, sandboxed: bool = True,
                  clear_manual: bool = False) -> list[dict]:
    """Autograde each student separately; return one row per student (also written to
    grading/reports/<assignment>_autograde.csv). `sandboxed=False`: trusted submissions only.
    `clear_manual`: first remove the manual grades given to an earlier submission."""
    with instructor_lock(root, "autograde.py"), sandbox.mode(sandboxed):
        return _autograde_all(assignment, students, Path(root), api, sandboxed, clear_manual)


def _prepare(api, assignment: str, students, root: Path, clear_manual: bool) -> dict:
    """The gradebook ready for grading (grade_class.prepare_assignment) and, with `clear_manual`, the
    manual grades given to an earlier submission removed; the assignment's version."""
    from nbgrader.api import Gradebook

    from instructor.grade_class import clear_manual_grades, prepare_assignment

    version = prepare_assignment(api, assignment, [s for s in students if not unsafe_id(s)], root)
    if clear_manual:
        with Gradebook(api.coursedir.db_url) as gb:
            for student in students:
                if not unsafe_id(student):
                    clear_manual_grades(gb, root, assignment, student, submission_hash(root, assignment, student),
                                        lambda line: print(line, flush=True))
    return version


def _autograde_all(assignment, students, root, api, sandboxed, clear_manual=False) -> list[dict]:
    from nbgrader.api import Gradebook

    from instructor.grade_class import stale_manual_warning
    from instructor.report import NO_SANDBOX_WARNING

    api = api or nbgrader_api(root)
    db = db_file(api.coursedir.db_url)
    check_gradebook(root, db)
    backup_gradebook(root)
    if not sandboxed:
        print(f"WARNING: {NO_SANDBOX_WARNING}", flush=True)
    students = list(students) or submitted_students(assignment, root)
    version = _prepare(api, assignment, students, root, clear_manual)
    secret = course_secret(root)
    guard = Guard(root, db, work_dir(root, assignment))
    rows = []
    for student in students:
        status = autograde_student(api, assignment, student, secret, root, guard, sandboxed, version)
        with Gradebook(api.coursedir.db_url) as gb:
            score, max_score, status = submission_score(gb, assignment, student, status)
        marker = read_marker(root, assignment, student) or {}
        notes = [f"changed what grading must not change (undone): {t}" for t in marker.get("tampered") or []]
        notes += [NO_SANDBOX_WARNING] if marker.get("sandboxed") is False else []
        rows.append({"student": student, "score": "" if score is None else score,
                     "max_score": "" if score is None else max_score, "status": status,
                     "review": " | ".join(notes + (submission_review(root, assignment, student)
                                                   if not unsafe_id(student) else []))})
    if rows:
        write_autograde_table(assignment, rows, root)
    graded = {assignment: {r["student"]: r["status"] for r in rows}}
    for line in stale_manual_warning(api.coursedir.db_url, root, graded):
        print(line, flush=True)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    parser.add_argument("--strict", action="store_true", help="exit 1 when any submission has review notes")
    parser.add_argument("--no-sandbox", action="store_true",
                        help="run the kernels without the bubblewrap sandbox: TRUSTED submissions only")
    parser.add_argument("--clear-manual", action="store_true",
                        help="remove the manual grades (scores, extra credit, comments) given to an earlier submission "
                             "than the one graded, so its automatic scores count")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    rows = autograde_all(args.assignment, args.student, sandboxed=not args.no_sandbox,
                         clear_manual=args.clear_manual)
    if not rows:
        print(f"no submissions in grading/submitted/*/{args.assignment}/ (see instructor/collect.py)")
        return 1
    width = max(len(r["student"]) for r in rows)
    for r in rows:
        score = f"{r['score']}/{r['max_score']}" if r["score"] != "" else "-"
        print(f"{r['student']:<{width}}  {score:>9}  {r['status']}")
        for note in filter(None, r["review"].split(" | ")):
            print(f"{'':<{width}}  {'review':>9}  {note}")
    report = autograde_table_path(ROOT, args.assignment)
    failed = [r for r in rows if is_failed(r["status"])]
    flagged = [r for r in rows if r["review"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} graded, {len(flagged)} to review; "
          f"table in {report.relative_to(ROOT) if report.is_relative_to(ROOT) else report}")
    return 1 if failed or (args.strict and flagged) else 0


if __name__ == "__main__":
    sys.exit(main())
