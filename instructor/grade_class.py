"""Autograde a whole class in parallel, on every core, and write the instructor report.

    python instructor/grade_class.py 01_interaction_control            # the recommended autograde
    python instructor/grade_class.py 01_interaction_control 02_jacobian_transpose --jobs 4
    python instructor/grade_class.py 01_interaction_control --student alice --force
    python instructor/grade_class.py 02_jacobian_transpose --clear-manual   # resubmissions: auto scores count

Gives exactly the gradebook that serial `nbgrader autograde NN` gives, in a fraction
of the time, in four steps (the functions `plan` of grading_plan.py, `grade` of
grading_workers.py, `record` of grading_record.py, and `report`); instructor/autograde.py
is this grader with one worker:

1. plan: the parent makes sure the gradebook knows the assignment (generate_assignment
   on a fresh clone) and every submitting student, writes term.toml's due dates and
   extensions into it (instructor/term.py), refuses to grade an assignment whose
   solutions/NN changed since the gradebook's version was generated (run
   instructor/regenerate.py NN first), takes a snapshot of it, and lists who needs
   grading: everyone but the students whose current submission was graded against the
   current version of the assignment and their current deadline (`--force`: everyone;
   a resubmission, a changed test or points, a changed due date are each said; a submission
   that failed is graded again only then, or when the failure may be the machine's (any
   but one nbgrader blames on the file: NotJSONError, ...); the others are said, with
   their status); the
   course secret is created if there is none. `--clear-manual` first
   removes the manual grades given to an earlier submission than the one graded;
2. grade: `--jobs` worker processes (default: every core this process may use), each
   importing nbgrader once (those surely needed are started before step 1, so that they
   import while the gradebook is prepared), grade one student at a time: a copy of the snapshot
   becomes the student's PRIVATE gradebook and the worker runs nbgrader's
   `autograde NN --student S --force` (its API, i.e. what the CLI runs) against it.
   The course's executor (instructor/sandbox.py `SandboxedExecute`, as for plain
   `nbgrader autograde`) gives that student's kernel, and only the kernel, the student's
   grading seed (instructor/seeds.py); the kernel never sees the course secret. It writes only
   that student's folder grading/autograded/S/NN/ and its private gradebook, so no two
   graders ever write one sqlite file. Each worker runs in a session of its own, with a
   wall-clock limit per student (`--student-timeout`), so a kernel that loops, kills
   its parent or its process group stops only that student (a fresh worker takes over).
   Workers die with the command (Linux PR_SET_PDEATHSIG): a killed run leaves no
   orphan grader behind;
3. record: the parent merges the student's rows (submission timestamp, per notebook
   the late penalty, per graded cell auto_score and needs_manual_grade, per answer
   cell the auto_comment) from the private gradebook into the main one, one student
   at a time, with nbgrader's Gradebook API (update_or_create_*, find_*). Merging sets
   values, so doing it twice changes nothing; manual grades already in the main
   gradebook are kept, as nbgrader keeps them, and those given to the very submission
   graded count again without "needs manual grading" (manual_grade.reapply_current_manual).
   Then it writes the student's marker
   (hash of the submission, status, which worker graded it and when, the version and
   deadline it was graded against, the earlier submissions and the manual grades given
   to them; the layout is instructor/grading_paths.py's). A run that crashed or was
   killed is simply started again: nothing is lost or counted twice. At the end, a
   WARNING lists the manual grades given to an earlier submission that still count
   (keep them with instructor/manual_grade.py, or regrade with --clear-manual);
4. report: the instructor report (instructor/report.py): grading/reports/report.csv
   and report.json, and NN_autograde.csv as instructor/autograde.py writes it.

Progress goes to stdout: students done, failures, elapsed time and time left.
Exit status: 0 when every submission was graded (--strict: and nothing flagged),
1 otherwise; the last lines name every submission that could not be graded, with why.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor import sandbox
from instructor.common import ROOT, load_config, nbgrader_api, use_venv_tools
from instructor.failure_rules import is_failed
from instructor.gradebook_safety import backup_gradebook, check_gradebook
from instructor.grading_paths import db_file, work_dir
from instructor.grading_plan import plan, sure_to_grade
from instructor.grading_record import record, stale_manual_warning
from instructor.grading_workers import IN_FLIGHT, IN_FLIGHT_LOCK, cpu_count, grade, start_workers
from instructor.instructor_lock import instructor_lock
from instructor.integrity import CourseLibWatch, Guard


# --- 4. report ----------------------------------------------------------------------------------
def report(root: Path, say=print) -> list[dict]:
    """The instructor report of every assignment in the gradebook (instructor/report.py)."""
    from instructor.report import build_report, write_reports

    rows = build_report((), root=root)
    paths = write_reports(rows, root=root)
    say(f"report: {', '.join(str(p.relative_to(root)) for p in paths)}; "
        f"{sum(1 for r in rows if r['flags'])} submission(s) flagged for review")
    return rows


# --- the command ----------------------------------------------------------------------------------
def _fmt_time(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60} min {seconds % 60:02d} s" if seconds >= 60 else f"{seconds} s"


def grade_class(assignments, students=(), root: Path = ROOT, jobs: int | None = None, force=False,
                student_timeout: float | None = None, quiet=False, report=True,
                sandboxed: bool = True, clear_manual: bool = False, api=None,
                command: str = "grade_class.py") -> dict[str, dict[str, str]]:
    """Grade every (assignment, student) in parallel; return {assignment: {student: status}}.
    `api`: nbgrader's API of the course at `root` (default: configured from its nbgrader_config.py);
    `command`: who holds the instructor lock meanwhile.
    `sandboxed=False` (--no-sandbox): the kernels run unconfined, for trusted submissions only.
    `clear_manual` (--clear-manual): remove the manual grades given to an earlier submission (so the
    newest submission's automatic scores count) and regrade those students."""
    use_venv_tools()
    root = Path(root).resolve()
    with instructor_lock(root, command), sandbox.mode(sandboxed):
        return _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, report, sandboxed,
                            clear_manual, api)


def _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, write_report, sandboxed=True,
                 clear_manual=False, api=None):
    jobs = jobs or cpu_count()
    config = api.config if api is not None else load_config(root)
    check_gradebook(root, db_file(config.CourseDirectory.db_url))
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    if not sandboxed:
        say(f"WARNING: {sandbox.NO_SANDBOX_WARNING}")
    backup_gradebook(root)
    api = api or nbgrader_api(root, config)
    if student_timeout is None:   # generous: several cells may each run up to the cell timeout
        student_timeout = max(600.0, 10.0 * float(config.Execute.get("timeout", 60) or 60))

    # the workers that will surely be needed start now and import nbgrader while the gradebook is prepared
    started = start_workers(root, min(jobs, sure_to_grade(assignments, students, root, force)))
    try:
        statuses = _plan_and_grade(assignments, students, root, api, force, say, clear_manual, jobs,
                                   student_timeout, sandboxed, started)
    finally:
        for worker in started:     # `grade` stopped them, unless planning failed
            worker._kill()
    for line in stale_manual_warning(api.coursedir.db_url, root, statuses):
        say(line)
    failures = [(a, s, status) for a, per in statuses.items() for s, status in per.items() if is_failed(status)]
    if failures:
        say(f"{len(failures)} submission(s) could not be graded (exit status 1; the report's status says why, "
            "the exports leave them out or record 0 with --missing-as-zero):")
        for assignment, student, status in failures:
            say(f"  {assignment} {student}: {status}")
    if write_report:
        report(root, say)
    return statuses


def _plan_and_grade(assignments, students, root, api, force, say, clear_manual, jobs, student_timeout, sandboxed,
                    started):
    """Steps 1-3 (plan, grade, record), on the workers `started` ahead and more if needed; the statuses."""
    tasks, statuses = plan(assignments, students, root, api, force, say, clear_manual)
    total, done, failed = len(tasks), 0, 0
    watch = CourseLibWatch()
    todo = {(t.assignment, t.student) for t in tasks}
    guard = Guard(root, db_file(api.coursedir.db_url), work_dir(root, tasks[0].assignment) if tasks else
                  work_dir(root, "_"), [(a, s) for a, per in statuses.items() for s in per if (a, s) not in todo])
    start = time.monotonic()
    if total:
        say(f"grading {total} submission(s) with {min(jobs, total)} worker(s) ({cpu_count()} core(s) available)")
    for task, result in grade(tasks, root, jobs, student_timeout, started):
        files_changed = watch.changes()
        if files_changed:
            say(f"WARNING: course_lib files changed on disk while grading {task.student}: {files_changed}; "
                "check them (git diff course_lib/) and regrade the students graded meanwhile with --force")
        with IN_FLIGHT_LOCK:
            IN_FLIGHT.discard((task.assignment, task.student))
            others = sorted(s for a, s in IN_FLIGHT)
        tampered = guard.check(task.student)
        if tampered:
            if others:
                tampered = [f"{t} (or by a student graded at the same time: {', '.join(others[:5])})"
                            for t in tampered]
            say(f"WARNING: while grading {task.student}, something that grading must not change was changed "
                f"and undone: {tampered[0]}" + (f" (+{len(tampered) - 1} more)" if len(tampered) > 1 else ""))
        status = statuses[task.assignment][task.student] = record(task, result, root, api.coursedir.db_url,
                                                                  files_changed, tampered, sandboxed)
        guard.accept(task.assignment, task.student)
        done += 1
        failed += is_failed(status)
        elapsed = time.monotonic() - start
        say(f"[{done}/{total}] {task.assignment} {task.student}: {status} ({result.seconds:.1f} s) - "
            f"elapsed {_fmt_time(elapsed)}, about {_fmt_time(elapsed / done * (total - done))} left"
            + (f", {failed} failed" if failed else ""))
    if total:
        say(f"graded {total} submission(s) in {_fmt_time(time.monotonic() - start)}")
    return statuses


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignment folders (default: all)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    parser.add_argument("--jobs", "-j", type=int, default=None, help=f"parallel workers (default: {cpu_count()})")
    parser.add_argument("--force", action="store_true", help="regrade students already graded")
    parser.add_argument("--clear-manual", action="store_true",
                        help="remove the manual grades (scores, extra credit, comments) given to an earlier submission "
                             "than the one graded, so its automatic scores count, and regrade those students")
    parser.add_argument("--student-timeout", type=float, default=None,
                        help="stop grading one student after this many seconds (default: 10 x the cell timeout)")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a submission is flagged for review")
    parser.add_argument("--no-sandbox", action="store_true",
                        help="run the kernels without the bubblewrap sandbox: TRUSTED submissions only "
                             "(the report warns for every student)")
    args = parser.parse_args(argv)
    statuses = grade_class(args.assignments, args.student, jobs=args.jobs, force=args.force,
                           student_timeout=args.student_timeout, sandboxed=not args.no_sandbox,
                           clear_manual=args.clear_manual)
    failed = [s for per in statuses.values() for s in per.values() if is_failed(s)]
    flagged = False
    if args.strict:
        from instructor.report import build_report
        flagged = any(r["flags"] for r in build_report(list(statuses)))
    return 1 if failed or flagged else 0


if __name__ == "__main__":
    sys.exit(main())
