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
                                                    check (AssertionError) or a stub (NotImplementedError)
    flags                                           "Flagged for review" refusals of the checks at run
                                                    time, and the review notes of instructor/autograde.py
                                                    (lines touching the grading machinery, calls of
                                                    course_lib's reference implementations, edited,
                                                    deleted, retyped or duplicated test cells)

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

from instructor.common import ROOT, grading_dir, load_config, submission_score, submitted_students

COLUMNS = ["assignment", "student", "score", "max_score", "status", "kernel_died",
           "timed_out_cells", "crashed_cells", "flags"]
TIMEOUT_ERRORS = {"CellTimeoutError", "KeyboardInterrupt", "TimeoutError"}
EXPECTED_ERRORS = {"AssertionError", "NotImplementedError"}


def _cell_name(index, cell) -> str:
    grade_id = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
    return grade_id or f"cell {index + 1}"


def notebook_findings(path: Path) -> dict:
    """Timed-out and crashed cells, and the checks' run-time flags, of an autograded notebook."""
    found = {"timed_out_cells": [], "crashed_cells": [], "runtime_flags": []}
    try:
        nb = nbformat.read(str(path), as_version=4)
    except Exception:
        return found
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        for output in cell.get("outputs", []):
            if output.get("output_type") == "stream":
                for line in str(output.get("text", "")).splitlines():
                    if line.startswith("Flagged for review"):
                        found["runtime_flags"].append(f"{_cell_name(index, cell)}: {line.strip()[:300]}")
            if output.get("output_type") != "error":
                continue
            ename, evalue = output.get("ename", ""), str(output.get("evalue", ""))
            name = _cell_name(index, cell)
            if ename in TIMEOUT_ERRORS:
                found["timed_out_cells"].append(name)
            elif "Flagged for review" in evalue:
                found["runtime_flags"].append(f"{name}: {evalue.strip()[:300]}")
            elif ename not in EXPECTED_ERRORS:
                found["crashed_cells"].append(f"{name}: {ename}")
    return found


def _status_of(root: Path, assignment: str, student: str, autograded: list[Path]) -> dict:
    marker = grading_dir(root) / ".grade_class" / assignment / f"{student}.json"
    if marker.is_file():
        try:
            return json.loads(marker.read_text())
        except ValueError:
            pass
    return {"status": "graded" if autograded else "FAILED: no autograded notebook (see nbgrader's log)"}


def build_report(assignments=(), students=(), root: Path = ROOT) -> list[dict]:
    """One row per (assignment, student) with a submission."""
    from nbgrader.api import Gradebook
    from nbgrader.coursedir import CourseDirectory

    from instructor.autograde import restored_cells, review_notes

    root = Path(root).resolve()
    config = load_config(root)
    rows = []
    with Gradebook(CourseDirectory(config=config).db_url) as gb:
        names = list(assignments) or [a.name for a in gb.assignments]
        for assignment in names:
            for student in (list(students) or submitted_students(assignment, root)):
                submitted = sorted((grading_dir(root) / "submitted" / student / assignment).glob("*.ipynb"))
                autograded = sorted((grading_dir(root) / "autograded" / student / assignment).glob("*.ipynb"))
                info = _status_of(root, assignment, student, autograded)
                row = {"assignment": assignment, "student": student, "score": None, "max_score": None,
                       "status": info.get("status", "graded"), "kernel_died": False,
                       "timed_out_cells": [], "crashed_cells": [], "flags": []}
                row["score"], row["max_score"], row["status"] = submission_score(gb, assignment, student,
                                                                                 row["status"])
                log = grading_dir(root) / "reports" / "logs" / assignment / f"{student}.log"
                log_text = log.read_text(errors="replace") if log.is_file() else ""
                row["kernel_died"] = ("kernel died" in row["status"] or "killed" in row["status"]
                                      or "DeadKernelError" in log_text or "Kernel died" in log_text)
                for path in autograded:
                    found = notebook_findings(path)
                    row["timed_out_cells"] += found["timed_out_cells"]
                    row["crashed_cells"] += found["crashed_cells"]
                    row["flags"] += [f"run time: {f}" for f in found["runtime_flags"]]
                if info.get("files_changed"):
                    row["flags"].append("course_lib files changed on disk while this student was graded "
                                        "(by its code, or by someone editing course_lib): "
                                        + ", ".join(info["files_changed"]))
                if info.get("timed_out"):
                    row["timed_out_cells"].append("(the whole notebook: stopped at the per-student limit)")
                for path in submitted:
                    row["flags"] += review_notes(path, restored_cells(assignment, path.name, root),
                                                 assignment, root)
                for key in ("timed_out_cells", "crashed_cells", "flags"):
                    row[key] = list(dict.fromkeys(row[key]))
                rows.append(row)
    return rows


def write_reports(rows, root: Path = ROOT, stem: str = "report") -> list[Path]:
    """grading/reports/<stem>.csv and .json; plus <assignment>_autograde.csv per assignment
    (the table instructor/autograde.py writes)."""
    from instructor.autograde import write_report

    folder = grading_dir(root) / "reports"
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
        by_assignment.setdefault(row["assignment"], []).append(
            {"student": row["student"], "score": "" if row["score"] is None else row["score"],
             "max_score": "" if row["max_score"] is None else row["max_score"],
             "status": row["status"], "review": " | ".join(row["flags"])})
    for assignment, table in by_assignment.items():
        write_report(assignment, table, root)
    return [csv_path, json_path]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignments (default: every one in the gradebook)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    args = parser.parse_args(argv)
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
