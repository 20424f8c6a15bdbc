"""Generate the feedback HTML of an assignment and make sure it shows no hidden test.

    python instructor/feedback.py 01_interaction_control
    python instructor/feedback.py 01_interaction_control --student alice

This is `nbgrader generate_feedback`: one HTML page per student in
grading/feedback/<student>/<assignment>/, made from the autograded notebook.
nbgrader_config.py removes hidden tests and their tracebacks from these pages
(instructor/nbgrader_hooks.py); as a second line of defence this script reads
every page it made and deletes any that still contains a line of a hidden test of ANY
assignment (also base64-encoded), or the course secret of instructor/seeds.py, and
exits 1 if it had to. Last, it names every student with a submission who has no page, and why
(e.g. "broken: FAILED: NotJSONError: ...": a notebook nbgrader could not grade has no page).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, all_hidden_test_lines, check_assignments, leaked_lines, nbgrader_api
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import db_file, feedback_pages, read_marker, submitted_students
from instructor.instructor_lock import instructor_lock
from instructor.seeds import read_secret


def generate_feedback(assignment: str, students=(), root: Path = ROOT, api=None) -> list[str]:
    """Run nbgrader generate_feedback; return problems (failed runs, leaking pages removed)."""
    with instructor_lock(root, "feedback.py"):
        api = api or nbgrader_api(root)
        check_gradebook(root, db_file(api.coursedir.db_url))
        return _generate_feedback(assignment, students, root, api)


def _generate_feedback(assignment, students, root, api) -> list[str]:
    problems = []
    for student in (list(students) or [None]):
        result = api.generate_feedback(assignment, student, force=True)
        if not result["success"]:
            problems.append(f"generate_feedback failed for {student or 'the class'}:\n"
                            + result.get("log", "") + result.get("error", ""))
    # every assignment's hidden tests: a page must show none, not only its own assignment's
    hidden = all_hidden_test_lines(root)
    secret = read_secret(root)
    for page in feedback_pages(root, assignment):
        if students and page.parts[-3] not in students:
            continue
        text = page.read_text(encoding="utf-8")
        leaks = leaked_lines(text, hidden)
        if leaks:
            page.unlink()
            problems.append(f"removed {page.relative_to(root)}: it showed hidden test code, e.g. {leaks[0]!r}")
        elif secret and secret in text:
            page.unlink()
            problems.append(f"removed {page.relative_to(root)}: it showed the course secret "
                            "(make a new .course_secret and regrade everyone)")
    return problems


def without_page(assignment: str, students=(), root: Path = ROOT) -> list[str]:
    """The students with a submission in grading/submitted/ (or those of `students`) who have no feedback
    page, each with why: the status grade_class.py recorded (FAILED: ...), or not graded yet."""
    have = {page.parts[-3] for page in feedback_pages(root, assignment)}
    lines = []
    for student in list(students) or submitted_students(assignment, root):
        if student in have:
            continue
        status = (read_marker(root, assignment, student) or {}).get("status") or \
            f"not graded yet (instructor/grade_class.py {assignment})"
        lines.append(f"{student}: {status}")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    problems = generate_feedback(args.assignment, args.student)
    for p in problems:
        print(p)
    pages = feedback_pages(ROOT, args.assignment)
    missing = without_page(args.assignment, args.student)
    print(f"{len(pages)} feedback page(s) in grading/feedback/"
          + (f"; {len(missing)} student(s) with a submission have none:" if missing else ""))
    for line in missing:
        print(f"  {line}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
