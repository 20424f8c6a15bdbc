"""The instructor report: per student and assignment, the score and what needs a look.

    python instructor/report.py                     # every assignment in the gradebook
    python instructor/report.py 01_interaction_control

Writes grading/reports/report.csv and grading/reports/report.json (next to
nbgrader's own export, `instructor/export_grades.py`), one row per student and
assignment, with the columns

    assignment, student, score, max_score, status   "graded", "graded, needs manual grading",
                                                    "FAILED: ..." (kernel died, grader killed, ...)
    kernel_died                                     the notebook's kernel died (os._exit, os.kill, a crash)
    timed_out_cells                                 cells interrupted after the cell timeout
    crashed_cells                                   cells that raised something other than a failed
                                                    check (AssertionError, CheckFailed) or a stub
    flags                                           "Flagged for review" refusals of the checks at run
                                                    time, and the review notes of instructor/review.py
                                                    (lines touching the grading machinery, calls of
                                                    course_lib's reference implementations, edited,
                                                    deleted, retyped or duplicated test cells), what the
                                                    student's grading changed of the course, other
                                                    students' folders or the gradebook (undone), and
                                                    "graded WITHOUT the sandbox" under --no-sandbox

Cells are named by grade_id (or "cell N"). In the CSV, list columns are joined by
" | "; the JSON keeps them as lists. `instructor/grade_class.py` writes this report
at the end of every run.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT, load_config
from instructor.grading_state import (GRADED, autograde_table_path, autograded_notebooks, cell_failures,
                                      check_gradebook, instructor_lock, kernel_died, read_log, recorded_status, reports_dir, submission_score,
                                      submitted_students)
from instructor.review import runtime_flags, submission_review
from instructor.sandbox import NO_SANDBOX_WARNING
from instructor.seeds import read_secret

COLUMNS = ["assignment", "student", "score", "max_score", "status", "kernel_died",
           "timed_out_cells", "crashed_cells", "flags"]
TABLE_COLUMNS = ["student", "score", "max_score", "status", "review"]


def notebook_findings(path: Path, secret: str | None = None) -> dict:
    """Timed-out and crashed cells, and the checks' run-time flags, of an autograded notebook
    (and whether it shows the course secret, which it never should)."""
    try:
        nb = nbformat.read(str(path), as_version=4)
    except Exception:
        return {"timed_out_cells": [], "crashed_cells": [], "runtime_flags": [], "shows_secret": False}
    return {**cell_failures(nb), "runtime_flags": runtime_flags(nb),
            "shows_secret": bool(secret) and secret in path.read_text(errors="replace")}


def student_row(gb, root: Path, assignment: str, student: str, secret: str | None = None) -> dict:
    """The report's row of one student and assignment."""
    info = recorded_status(root, assignment, student)
    row = {"assignment": assignment, "student": student, "score": None, "max_score": None,
           "status": info.get("status", GRADED), "kernel_died": False,
           "timed_out_cells": [], "crashed_cells": [], "flags": []}
    row["score"], row["max_score"], row["status"] = submission_score(gb, assignment, student, row["status"])
    row["kernel_died"] = kernel_died(row["status"], read_log(root, assignment, student))
    for path in autograded_notebooks(root, assignment, student):
        found = notebook_findings(path, secret)
        row["timed_out_cells"] += found["timed_out_cells"]
        row["crashed_cells"] += found["crashed_cells"]
        row["flags"] += [f"run time: {f}" for f in found["runtime_flags"]]
        if found["shows_secret"]:
            row["flags"].append(f"{path.name}: the autograded notebook shows the course secret: "
                                "hand out no feedback, make a new .course_secret and regrade everyone")
    if info.get("files_changed"):
        row["flags"].append("course_lib files changed on disk while this student was graded "
                            "(by its code, or by someone editing course_lib): " + ", ".join(info["files_changed"]))
    for note in info.get("tampered") or []:
        row["flags"].append(f"changed what grading must not change (undone): {note}")
    if info.get("sandboxed") is False:
        row["flags"].append(NO_SANDBOX_WARNING)
    if info.get("timed_out"):
        row["timed_out_cells"].append("(the whole notebook: stopped at the per-student limit)")
    row["flags"] += submission_review(root, assignment, student)
    for key in ("timed_out_cells", "crashed_cells", "flags"):
        row[key] = list(dict.fromkeys(row[key]))
    return row


def build_report(assignments=(), students=(), root: Path = ROOT) -> list[dict]:
    """One row per (assignment, student) with a submission."""
    from nbgrader.api import Gradebook
    from nbgrader.coursedir import CourseDirectory

    root = Path(root).resolve()
    secret = read_secret(root)
    url = CourseDirectory(config=load_config(root)).db_url
    check_gradebook(root, Path(url[len("sqlite:///"):]))
    with Gradebook(url) as gb:
        names = list(assignments) or [a.name for a in gb.assignments]
        return [student_row(gb, root, assignment, student, secret)
                for assignment in names for student in (list(students) or submitted_students(assignment, root))]


def table_row(row: dict) -> dict:
    """A report row as a row of the short table (<assignment>_autograde.csv)."""
    return {"student": row["student"], "score": "" if row["score"] is None else row["score"],
            "max_score": "" if row["max_score"] is None else row["max_score"],
            "status": row["status"], "review": " | ".join(row["flags"])}


def write_autograde_table(assignment: str, rows, root: Path = ROOT) -> Path:
    """grading/reports/<assignment>_autograde.csv: student, score, max_score, status, review."""
    path = autograde_table_path(root, assignment)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=TABLE_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return path


def write_reports(rows, root: Path = ROOT, stem: str = "report") -> list[Path]:
    """grading/reports/<stem>.csv and .json; plus <assignment>_autograde.csv per assignment."""
    folder = reports_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    json_path, csv_path = folder / f"{stem}.json", folder / f"{stem}.csv"
    json_path.write_text(json.dumps(rows, indent=1))
    with open(csv_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (" | ".join(v) if isinstance(v, list) else v) for k, v in row.items()})
    by_assignment: dict[str, list] = {}
    for row in rows:
        by_assignment.setdefault(row["assignment"], []).append(table_row(row))
    for assignment, table in by_assignment.items():
        write_autograde_table(assignment, table, root)
    return [csv_path, json_path]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignments (default: every one in the gradebook)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    args = parser.parse_args(argv)
    with instructor_lock(ROOT, "report.py"):
        rows = build_report(args.assignments, args.student)
        paths = write_reports(rows)
    for row in rows:
        score = f"{row['score']}/{row['max_score']}" if row["score"] is not None else "-"
        print(f"{row['assignment']}  {row['student']:<16} {score:>10}  {row['status']}")
        for what in ("timed_out_cells", "crashed_cells", "flags"):
            for item in row[what]:
                print(f"{'':<40}{what.split('_')[0]}: {item}")
    print("written: " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
