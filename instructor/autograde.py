"""Autograde every submission of an assignment, one student at a time, and report.

    python instructor/autograde.py 01_interaction_control
    python instructor/autograde.py 01_interaction_control --student alice --student bob

Runs nbgrader's autograde for each student in grading/submitted/ separately, so a
submission that crashes its kernel, loops forever (cells time out after 60 s) or
is otherwise broken is reported and the rest of the class is still graded. It then
prints a table (student, score, status, review notes) and writes it to
grading/reports/<assignment>_autograde.csv.

"Review" lists code in a student's cells that touches the grading machinery
(IPython's exception or display hooks, patched NumPy or builtins, the checks module,
sys.modules, killing the process, ...): the checks in course_lib.checks refuse
points for the usual tricks, and this list lets a person look at the rest.

Exit status: 0 when every submission was graded (use --strict to also fail on
review notes), 1 when some could not be graded.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT, check_assignments, grading_dir, nbgrader_api, submitted_students

# Code a student never needs for this course, but would need to fool the grading.
SUSPICIOUS = [
    (r"set_custom_exc|custom_exceptions|CustomTB", "installs an IPython exception handler"),
    (r"displayhook|display_formatter|display_pub|display_trap|excepthook", "changes IPython's display or error hooks"),
    (r"get_ipython\s*\(", "uses the IPython shell object"),
    (r"\bsys\.modules\b|importlib|__import__", "manipulates imported modules"),
    (r"\bbuiltins\b|__builtins__", "changes builtins"),
    (r"\b(np|numpy|math|cl|course_lib)(\.\w+)+\s*=(?!=)", "replaces a library function"),
    (r"\bsetattr\s*\(|\bdelattr\s*\(", "sets attributes dynamically"),
    (r"course_lib\.checks|\bchecks\.\w+\s*=", "touches the grading checks"),
    (r"def\s+__(eq|ne|hash|float|str|array|bool)__", "defines a comparison or conversion dunder"),
    (r"os\._exit|os\.kill|signal\.|sys\.exit|\bexit\s*\(|quit\s*\(", "stops or signals the process"),
    (r"(?<![.\w])(exec|eval|compile)\s*\(", "runs generated code"),
    (r"\bctypes\b|\bgc\.|sys\.settrace|sys\.setprofile|inspect\.", "uses interpreter internals"),
]


def restored_cells(assignment: str, notebook_name: str, root: Path = ROOT) -> set[str]:
    """grade_ids of the read-only and test cells, which nbgrader restores before grading."""
    released = Path(root) / "notebooks" / assignment / notebook_name
    if not released.is_file():
        return set()
    nb = nbformat.read(str(released), as_version=4)
    return {m["grade_id"] for m in (c.get("metadata", {}).get("nbgrader", {}) for c in nb.cells)
            if m.get("grade_id") and (m.get("locked") or m.get("grade"))}


def review_notes(notebook: Path, restored: set[str] = frozenset()) -> list[str]:
    """Suspicious lines in the cells the student controls (answers and added cells)."""
    try:
        nb = nbformat.read(str(notebook), as_version=4)
    except Exception as exc:  # a broken file is worth a look too
        return [f"cannot be read as a notebook ({type(exc).__name__})"]
    notes, seen = [], set()
    for index, cell in enumerate(nb.cells):
        grade_id = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
        if cell.cell_type != "code" or (grade_id in restored and grade_id not in seen):
            seen.add(grade_id)
            continue  # overwritten with the instructor's version before it runs (a copy is not)
        for number, line in enumerate(cell.source.splitlines(), start=1):
            code = line.split("#", 1)[0]
            for pattern, why in SUSPICIOUS:
                if re.search(pattern, code):
                    notes.append(f"cell {index + 1}, line {number}: {why}: {line.strip()[:80]}")
    return notes


def autograde_all(assignment: str, students=(), root: Path = ROOT, api=None) -> list[dict]:
    """Autograde each student separately; return one row per student (also written to
    grading/reports/<assignment>_autograde.csv)."""
    from nbgrader.api import Gradebook, MissingEntry

    api = api or nbgrader_api(root)
    db_url = api.coursedir.db_url
    with Gradebook(db_url) as gb:
        try:
            gb.find_assignment(assignment)
            known = True
        except MissingEntry:
            known = False
    if not known:  # a fresh clone: the gradebook lives in git-ignored grading/
        print(f"{assignment} is not in the gradebook yet: running generate_assignment first")
        result = api.generate_assignment(assignment, force=True, create=True)
        if not result["success"]:
            raise SystemExit(result.get("log", "") + result.get("error", ""))
    rows = []
    for student in (list(students) or submitted_students(assignment, root)):
        result = api.autograde(assignment, student, force=True, create=True)
        row = {"student": student, "score": "", "max_score": "", "status": "graded", "review": ""}
        if not result["success"]:
            log = (result.get("log", "") + result.get("error", "")).strip().splitlines()
            errors = [line for line in log if "ERROR" in line or "Error" in line]
            row["status"] = "FAILED: " + (errors[-1] if errors else "see nbgrader's log")[:200]
        with Gradebook(db_url) as gb:
            try:
                submission = gb.find_submission(assignment, student)
                row["score"], row["max_score"] = round(submission.score, 3), submission.max_score
                if submission.needs_manual_grade and row["status"] == "graded":
                    row["status"] = "graded, needs manual grading"
            except MissingEntry:
                pass
        notes = []
        for nb in sorted((grading_dir(root) / "submitted" / student / assignment).glob("*.ipynb")):
            notes += review_notes(nb, restored_cells(assignment, nb.name, root))
        row["review"] = " | ".join(notes)
        rows.append(row)
    if rows:
        write_report(assignment, rows, root)
    return rows


def write_report(assignment: str, rows, root: Path = ROOT) -> Path:
    path = grading_dir(root) / "reports" / f"{assignment}_autograde.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["student", "score", "max_score", "status", "review"])
        writer.writeheader()
        writer.writerows(rows)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    parser.add_argument("--strict", action="store_true", help="exit 1 when any submission has review notes")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    rows = autograde_all(args.assignment, args.student)
    if not rows:
        print(f"no submissions in grading/submitted/*/{args.assignment}/ (see instructor/collect.py)")
        return 1
    width = max(len(r["student"]) for r in rows)
    for r in rows:
        score = f"{r['score']}/{r['max_score']}" if r["score"] != "" else "-"
        print(f"{r['student']:<{width}}  {score:>9}  {r['status']}")
        for note in filter(None, r["review"].split(" | ")):
            print(f"{'':<{width}}  {'review':>9}  {note}")
    report = grading_dir(ROOT) / "reports" / f"{args.assignment}_autograde.csv"
    failed = [r for r in rows if r["status"].startswith("FAILED")]
    flagged = [r for r in rows if r["review"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} graded, {len(flagged)} to review; "
          f"table in {report.relative_to(ROOT) if report.is_relative_to(ROOT) else report}")
    return 1 if failed or (args.strict and flagged) else 0


if __name__ == "__main__":
    sys.exit(main())
