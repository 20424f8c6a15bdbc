"""The instructor report: per student and assignment, the score and what needs a look.

    python instructor/report.py                     # every assignment in the gradebook
    python instructor/report.py 01_interaction_control

Writes grading/reports/report.csv and grading/reports/report.json (nbgrader's own
export, `instructor/export_grades.py`, writes grading/grades.csv), one row per student
and assignment, with the columns

    assignment, student, score, max_score, status   "graded", "graded, needs manual grading",
                                                    "FAILED: <why>" (kernel died, grader killed, a file
                                                    that is not a notebook: "FAILED: NotJSONError: ...")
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
    notes                                           resubmissions ("resubmitted: graded the newest
                                                    submission; replaced the one graded ...") and manual
                                                    grades given to an earlier submission that still
                                                    override the automatic score ("manual 1.0 overrides
                                                    auto 2.0"), and for a FAILED student what to do
                                                    (the exports record 0 with --missing-as-zero)
    due, submitted, late_by, penalty, final_score   the deadline (term.toml; " (extension)"), the
                                                    submission time, both in the course time zone, how
                                                    late, the late penalty and the score after it
    cells                                           one entry per graded cell, in notebook order:
                                                    "<grade_id>: <score>/<max>" from the gradebook
                                                    ("(manual)": a person's score), and for a cell that
                                                    lost points why: the first line of its error with
                                                    its line in the cell ("SyntaxError: invalid syntax
                                                    (line 3)"), "lost because <cell> failed earlier
                                                    (<that error>)" when it only failed for a name that
                                                    failed cell defines, or the checks' printed verdict

Cells are named by grade_id (or "cell N"). In the CSV, list columns are joined by
" | "; the JSON keeps them as lists. The console lists, under each student, the
timed-out and crashed cells, the flags and the cells that lost points.
`instructor/grade_class.py` writes this report at the end of every run.

A new column: add it to COLUMNS and set it in `student_row`, the one function that
builds a row.
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import re
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT, find_submission
from instructor.failure_rules import (GRADED, cell_failures, cell_name, is_failed, kernel_died, recorded_status,
                                      submission_score)
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import (autograde_table_path, autograded_dir, autograded_notebooks, db_file, gradebook_url,
                                      read_log, reports_dir, submitted_students)
from instructor.instructor_lock import instructor_lock
from instructor.resubmissions import stale_manual_notes, submission_notes
from instructor.review import runtime_flags, submission_review
from instructor.sandbox import NO_SANDBOX_WARNING
from instructor.seeds import read_secret
from instructor.term import late_columns

#: The report's columns, in order (a new one: add it here and set it in student_row).
COLUMNS = ["assignment", "student", "score", "max_score", "status", "kernel_died",
           "timed_out_cells", "crashed_cells", "flags", "notes", "due", "submitted", "late_by", "penalty",
           "final_score", "cells"]
TABLE_COLUMNS = ["student", "score", "max_score", "status", "review"]
#: The note of a student whose grading FAILED.
FAILED_NOTE = ("not graded, so no score and no feedback page: the exports leave the student out, or record 0 with "
               "export_grades.py --missing-as-zero (make grades MISSING_AS_ZERO=1); a file that is not a notebook: "
               "ask the student for it again and collect with --force; grading again without a change gives the "
               "same failure (grade_class.py --force)")
#: The longest entry of the `cells` column.
ENTRY_LENGTH = 160


# --- why a cell lost its points ------------------------------------------------------------
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
_CELL_LINE = re.compile(r"Cell In\s*\[[^\]]*\],\s*line (\d+)")          # IPython: "Cell In[12], line 3"
_FILE_LINE = re.compile(r"\s*\((?:[^()]*,\s*)?line (\d+)\)\s*$")          # SyntaxError: "(123.py, line 3)"
_NAMED = re.compile(r"\b(?:name|variable)\s+'([A-Za-z_]\w*)'")           # NameError, ImportError, ...
_VERDICT = re.compile(r"\bpoints?\b")
_ENTRY = re.compile(r"^(?P<name>[^:]+): (?P<score>-?[\d.]+)/(?P<max>[\d.]+)")


def plain(text) -> str:
    """Text without the ANSI colour codes of IPython's tracebacks."""
    return _ANSI.sub("", str(text))


def error_line(output) -> str:
    """An error output as one line: "<ename>: <first line of its message> (line N)", N the
    line in the cell (IPython's "Cell In[..], line N", else the SyntaxError's own)."""
    ename = output.get("ename") or "error"
    message = (plain(output.get("evalue", "")).strip().splitlines() or [""])[0].strip()
    line = None
    found = _FILE_LINE.search(message)
    if found:
        message, line = message[:found.start()].rstrip(), found.group(1)
    for frame in output.get("traceback") or []:
        at = _CELL_LINE.search(plain(frame))
        if at:
            line = at.group(1)
            break
    text = f"{ename}: {message}" if message else ename
    return f"{text} (line {line})" if line else text


def defined_names(source: str) -> set[str]:
    """The names a cell binds at its top level: def, class, assignment, for/with targets,
    imports (IPython's magics removed first). A cell that does not parse, like the one with
    the syntax error, by the look of its unindented lines."""
    from IPython.core.inputtransformer2 import TransformerManager

    try:
        tree = ast.parse(TransformerManager().transform_cell(source))
    except (SyntaxError, ValueError):
        return _defined_by_look(source)
    names, todo = set(), list(ast.iter_child_nodes(tree))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
            continue                         # their bodies bind local names only
        if isinstance(node, ast.Lambda):
            continue
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(alias.asname or alias.name).split(".")[0] for alias in node.names}
        todo += ast.iter_child_nodes(node)
    return names


def _defined_by_look(source: str) -> set[str]:
    names = set()
    for line in source.splitlines():
        if match := re.match(r"(?:async\s+)?(?:def|class)\s+(\w+)", line):
            names.add(match.group(1))
        elif match := re.match(r"(?:from\s+\S+\s+)?import\s+(.+)", line):
            for part in match.group(1).strip("() ").split(","):
                name = part.split(" as ")[-1].strip()
                if re.fullmatch(r"[\w.]+", name):
                    names.add(name.split(".")[0])
        elif match := re.match(r"([A-Za-z_][\w\s,]*?)\s*(?::[^=]*)?(?<![=!<>])=(?!=)", line):
            names |= {n.strip() for n in match.group(1).split(",") if n.strip().isidentifier()}
    return names


def failure_notes(nb) -> dict[str, str]:
    """{cell name: why it failed} for the code cells of an executed notebook that raised: the
    error's line (error_line), or "lost because <cell> failed earlier (<its error>)" when the
    error names a name whose defining earlier cell (the last one before it) raised itself."""
    notes: dict[str, str] = {}
    origin: dict[str, tuple[str, str]] = {}      # failed cell -> (the cell it really failed in, its error)
    defined_in: dict[str, str] = {}              # name -> the last cell so far that defines it
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        name = cell_name(index, cell)
        error = next((o for o in cell.get("outputs", []) if o.get("output_type") == "error"), None)
        if error is not None:
            names = _NAMED.findall(plain(error.get("evalue", "")))
            earlier = next((defined_in[n] for n in names if defined_in.get(n) in origin), None)
            if earlier is not None:
                origin[name] = origin[earlier]
                notes[name] = "lost because {} failed earlier ({})".format(*origin[earlier])
            else:
                notes[name] = error_line(error)
                origin[name] = (name, notes[name])
        for defined in defined_names(cell.source):
            defined_in[defined] = name
    return notes


def printed_verdicts(nb) -> dict[str, str]:
    """{cell name: the last line it printed that speaks of points} (the checks' verdict,
    e.g. "5 of 7 tasks labelled right: 1.429 of 2 points.")."""
    verdicts = {}
    for index, cell in enumerate(nb.cells):
        for output in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if output.get("output_type") == "stream" and output.get("name") == "stdout":
                for line in plain(output.get("text", "")).splitlines():
                    if _VERDICT.search(line):
                        verdicts[cell_name(index, cell)] = line.strip()
    return verdicts


def _number(value) -> str:
    return f"{round(float(value or 0), 3):g}"


def cell_entry(name: str, score, max_score, manual: bool = False, why: str = "", pending: bool = False) -> str:
    """One entry of the `cells` column: "<name>: <score>/<max>", "(manual)" for a person's
    score, "(needs manual grading)" when that is still due, then why it lost points."""
    text = f"{name}: {_number(score)}/{_number(max_score)}"
    text += " (manual)" if manual else " (needs manual grading)" if pending else ""
    if why and float(score or 0) < float(max_score or 0):
        text += f" {why}"
    return text if len(text) <= ENTRY_LENGTH else text[:ENTRY_LENGTH - 3] + "..."


def entry_lost_points(entry: str) -> bool:
    """Whether a `cells` entry scores below its maximum."""
    match = _ENTRY.match(entry)
    return bool(match) and float(match["score"]) < float(match["max"])


def cell_entries(gb, root: Path, assignment: str, student: str) -> list[str]:
    """The `cells` column: every graded cell of the student's submission, in notebook order
    (the autograded notebook's; cells it lacks last), scored from the gradebook."""
    submission = find_submission(gb, assignment, student)
    if submission is None:
        return []
    entries = []
    for notebook in sorted(submission.notebooks, key=lambda n: n.name):
        path = autograded_dir(root, assignment, student) / f"{notebook.name}.ipynb"
        try:
            nb = nbformat.read(str(path), as_version=4)
        except Exception:
            nb = nbformat.v4.new_notebook()
        order = {cell_name(i, c): i for i, c in enumerate(nb.cells)}
        why = {**printed_verdicts(nb), **failure_notes(nb)}
        for grade in sorted(notebook.grades, key=lambda g: order.get(g.name, len(order))):
            entries.append(cell_entry(grade.name, grade.score, grade.max_score, grade.manual_score is not None,
                                      why.get(grade.name, ""),
                                      pending=bool(grade.needs_manual_grade) and grade.manual_score is None))
    return entries


# --- the report ------------------------------------------------------------------------------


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
    """The report's row of one student and assignment (one value per column of COLUMNS)."""
    info = recorded_status(root, assignment, student)
    row = {"assignment": assignment, "student": student, "score": None, "max_score": None,
           "status": info.get("status", GRADED), "kernel_died": False,
           "timed_out_cells": [], "crashed_cells": [], "flags": [], "notes": [], "cells": []}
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
    row["notes"] = submission_notes(root, assignment, student) + stale_manual_notes(gb, root, assignment, student)
    if is_failed(row["status"]):
        row["notes"].append(FAILED_NOTE)
    row.update(late_columns(gb, root, assignment, student))
    row["cells"] = cell_entries(gb, root, assignment, student)
    return {column: row[column] for column in COLUMNS}


def build_report(assignments=(), students=(), root: Path = ROOT) -> list[dict]:
    """One row per (assignment, student) with a submission."""
    from nbgrader.api import Gradebook

    root = Path(root).resolve()
    secret = read_secret(root)
    url = gradebook_url(root)
    check_gradebook(root, db_file(url))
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


def csv_row(row: dict) -> dict:
    """A report row for the CSV: list columns joined by " | "."""
    return {k: (" | ".join(map(str, v)) if isinstance(v, list) else v) for k, v in row.items()}


def with_earlier_rows(rows, root: Path = ROOT, stem: str = "report") -> list[dict]:
    """The report written before, with `rows` in place of its rows of the same assignment and
    student (and rows it did not have added): a report of some students or assignments keeps
    the rest of the class."""
    try:
        earlier = json.loads((reports_dir(root) / f"{stem}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        earlier = []
    fresh = {(row["assignment"], row["student"]): row for row in rows}
    merged = [fresh.pop((old["assignment"], old["student"]), old) for old in earlier
              if isinstance(old, dict) and set(COLUMNS) <= set(old)]
    return merged + list(fresh.values())


def write_reports(rows, root: Path = ROOT, stem: str = "report") -> list[Path]:
    """grading/reports/<stem>.csv and .json; plus <assignment>_autograde.csv per assignment."""
    folder = reports_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    json_path, csv_path = folder / f"{stem}.json", folder / f"{stem}.csv"
    json_path.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    with open(csv_path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(map(csv_row, rows))
    by_assignment: dict[str, list] = {}
    for row in rows:
        by_assignment.setdefault(row["assignment"], []).append(table_row(row))
    for assignment, table in by_assignment.items():
        write_autograde_table(assignment, table, root)
    return [csv_path, json_path]


def console_lines(row: dict) -> list[str]:
    """What the console shows under a student: how late and the score after the penalty, timed-out
    and crashed cells, flags, notes, and the cells that lost points."""
    lines = [f"late by {row['late_by']} (due {row['due']}, submitted {row['submitted']}): penalty "
             f"{row['penalty']:g}, final score {row['final_score']:g}/{row['max_score']:g}"] if row.get("late_by") else []
    lines += [f"{what.split('_')[0]}: {item}" for what in ("timed_out_cells", "crashed_cells", "flags", "notes")
              for item in row[what]]
    return lines + [f"cell: {entry}" for entry in row.get("cells", []) if entry_lost_points(entry)]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignments (default: every one in the gradebook)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    args = parser.parse_args(argv)
    with instructor_lock(ROOT, "report.py"):
        rows = build_report(args.assignments, args.student)
        paths = write_reports(with_earlier_rows(rows) if args.assignments or args.student else rows)
    for row in rows:
        score = f"{row['score']}/{row['max_score']}" if row["score"] is not None else "-"
        print(f"{row['assignment']}  {row['student']:<16} {score:>10}  {row['status']}")
        for line in console_lines(row):
            print(f"{'':<40}{line}")
    print("written: " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
