"""Autograde every submission of an assignment, one student at a time, and report.

    python instructor/autograde.py 01_interaction_control
    python instructor/autograde.py 01_interaction_control --student alice --student bob
    python instructor/autograde.py 02_jacobian_transpose --student alice --clear-manual

instructor/grade_class.py with one worker, every student graded again (the one grader:
same plan, seeds, markers and gradebook). It runs nbgrader's autograde for each student
in grading/submitted/ separately, so a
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
(instructor/seeds.py; the course's executor puts it in the kernel, as for plain
`nbgrader autograde`), so grading again gives the same scores. nbgrader's log of
each student goes to grading/reports/logs/<assignment>/<student>.log and the outcome
to the marker (instructor/grading_paths.py).

Before grading it prepares the gradebook (term.toml's due dates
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
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, check_assignments, nbgrader_api
from instructor.failure_rules import is_failed, submission_score
from instructor.grade_class import grade_class
from instructor.grading_paths import autograde_table_path, read_marker, submitted_students, unsafe_id
from instructor.report import write_autograde_table
from instructor.review import submission_review
from instructor.sandbox import NO_SANDBOX_WARNING


def table_row(gb, root: Path, assignment: str, student: str, status: str) -> dict:
    """The student's row of the table: score, status (and whether manual grading is due), review notes."""
    score, max_score, status = submission_score(gb, assignment, student, status)
    marker = read_marker(root, assignment, student) or {}
    notes = [f"changed what grading must not change (undone): {t}" for t in marker.get("tampered") or []]
    notes += [NO_SANDBOX_WARNING] if marker.get("sandboxed") is False else []
    notes += submission_review(root, assignment, student) if not unsafe_id(student) else []
    return {"student": student, "score": "" if score is None else score,
            "max_score": "" if score is None else max_score, "status": status, "review": " | ".join(notes)}


def autograde_all(assignment: str, students=(), root: Path = ROOT, api=None, sandboxed: bool = True,
                  clear_manual: bool = False) -> list[dict]:
    """Autograde each student separately (instructor/grade_class.py with one worker, every student
    graded again); return one row per student (also written to grading/reports/<assignment>_autograde.csv).
    `sandboxed=False`: trusted submissions only. `clear_manual`: first remove the manual grades given
    to an earlier submission."""
    from nbgrader.api import Gradebook

    root = Path(root).resolve()
    api = api or nbgrader_api(root)
    students = list(students) or submitted_students(assignment, root)
    statuses = grade_class([assignment], students, root, jobs=1, force=True, report=False, sandboxed=sandboxed,
                           clear_manual=clear_manual, api=api, command="autograde.py")[assignment]
    with Gradebook(api.coursedir.db_url) as gb:
        rows = [table_row(gb, root, assignment, student, statuses[student]) for student in students]
    if rows:
        write_autograde_table(assignment, rows, root)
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
