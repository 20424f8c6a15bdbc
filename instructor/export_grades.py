"""Export the gradebook: nbgrader's grades.csv, or a Canvas / Moodle import file of one assignment.

    python instructor/export_grades.py                                    # grading/grades.csv
    python instructor/export_grades.py --all                              # ... with 0 for what was not collected
    python instructor/export_grades.py --assignment 01_interaction_control --student 40123 --to grades.csv
    python instructor/export_grades.py --format canvas --assignment 02_jacobian_transpose \\
        --column "Jacobian transpose (12345)" --out-of 100        # grading/exports/02_jacobian_transpose_canvas.csv
    python instructor/export_grades.py --format moodle --assignment 02_jacobian_transpose --out-of 100

--format nbgrader (the default) has nbgrader's CsvExportPlugin columns: assignment, duedate,
timestamp, student_id, last_name, first_name, email, raw_score, late_submission_penalty,
score (raw_score minus the penalty, never below 0), max_score; one row per submission:
an assignment a student never handed in (or that was not collected yet) has no row instead
of nbgrader's 0.0, unless --all. --missing-as-zero (every format) records 0 for every student
of the gradebook whose grading FAILED (a notebook nbgrader cannot read, ...) or who has no
submission; without it the LMS files leave those students out and say who they are. --format canvas / moodle write what those LMSs import
(instructor/lms_export.py): one assignment, one row per student with a submission, the
final score (rescaled with --out-of). Each prints what it wrote and what to check.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, load_config
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import db_file, gradebook_url, grades_csv_path
from instructor.instructor_lock import instructor_lock

FORMATS = ("nbgrader", "canvas", "moodle")


@dataclass
class Export:
    """What an export wrote: the file, its number of rows, and notes for the instructor."""
    path: Path
    rows: int
    notes: list[str] = field(default_factory=list)


def check_options(fmt: str, column: str = "", out_of=None, include_all: bool = False, feedback=None,
                  missing_as_zero: bool = False) -> None:
    """SystemExit naming an option that does not go with `fmt`."""
    if fmt not in FORMATS:
        raise SystemExit(f"--format {fmt!r}: use one of {', '.join(FORMATS)}")
    lms = fmt != "nbgrader"
    if column and fmt != "canvas":
        raise SystemExit("--column names Canvas's score column: use it with --format canvas")
    if feedback is not None and fmt != "moodle":
        raise SystemExit("--feedback is the text of Moodle's Feedback comments: use it with --format moodle")
    if out_of is not None and not lms:
        raise SystemExit("--out-of rescales an LMS file: use it with --format canvas or --format moodle "
                         "(grades.csv keeps nbgrader's points)")
    if include_all and lms:
        raise SystemExit("--all is for --format nbgrader: an LMS file never has a row for a student "
                         "without a submission (that would upload a 0)")


def make_plugin(fmt: str, config, to, assignments, students, column="", out_of=None, include_all=False,
                feedback=None, missing_as_zero=False):
    """The nbgrader export plugin of `fmt`, configured as `nbgrader export` would be."""
    from instructor.lms_export import CanvasExportPlugin, GradesCsvExportPlugin, MoodleExportPlugin

    quiet = logging.getLogger("instructor.export_grades.plugin")   # main() prints the notes itself
    quiet.addHandler(logging.NullHandler())
    quiet.propagate = False
    common = dict(config=config, log=quiet, to=str(to) if to else "", assignment=list(assignments),
                  student=list(students), missing_as_zero=missing_as_zero)
    if fmt == "canvas":
        return CanvasExportPlugin(column=column, out_of=out_of, **common)
    if fmt == "moodle":
        extra = {} if feedback is None else {"feedback": feedback}
        return MoodleExportPlugin(out_of=out_of, **extra, **common)
    return GradesCsvExportPlugin(include_unsubmitted=include_all, **common)


def run_export(fmt: str = "nbgrader", to: Path | None = None, assignments=(), students=(), column: str = "",
               out_of: float | None = None, include_all: bool = False, feedback: str | None = None,
               root: Path = ROOT, missing_as_zero: bool = False) -> Export:
    """Write the export of `fmt` (default file: grading/grades.csv, or for an LMS
    grading/exports/<assignment>_<fmt>.csv) under the instructor lock. `missing_as_zero`: a 0 for every
    student whose grading FAILED or who has no submission."""
    from nbgrader.api import Gradebook

    check_options(fmt, column, out_of, include_all, feedback, missing_as_zero)
    config = load_config(root)
    if fmt == "nbgrader" and not to:
        to = grades_csv_path(root)
    plugin = make_plugin(fmt, config, to, assignments, students, column, out_of, include_all, feedback,
                         missing_as_zero)
    url = gradebook_url(root)
    with instructor_lock(root, "export_grades.py"):
        check_gradebook(root, db_file(url))
        with Gradebook(url) as gb:
            plugin.export(gb)
    return Export(Path(plugin.dest), plugin.rows_written, list(plugin.notes))


def export_grades(to: Path | None = None, assignments=(), students=(), root: Path = ROOT, **options) -> Path:
    """`run_export`, returning the file written (grading/grades.csv by default)."""
    return run_export(to=to, assignments=assignments, students=students, root=root, **options).path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    parser.add_argument("--format", default="nbgrader", choices=FORMATS,
                        help="nbgrader: grades.csv, every assignment (default); canvas: Canvas's gradebook "
                             "import CSV; moodle: Moodle's grading worksheet (both: one assignment)")
    parser.add_argument("--assignment", action="append", default=[],
                        help="only this assignment (repeatable); canvas and moodle need exactly one")
    parser.add_argument("--student", action="append", default=[], help="only this student id (repeatable)")
    parser.add_argument("--to", type=Path, help="CSV file to write (default: grading/grades.csv; canvas, "
                                                "moodle: grading/exports/<assignment>_<format>.csv)")
    parser.add_argument("--all", action="store_true", dest="include_all",
                        help="nbgrader format: also a row with 0 for each assignment a student has no "
                             "submission of (nbgrader's full table); without it those rows are left out")
    parser.add_argument("--missing-as-zero", action="store_true",
                        help="record 0 for every student of the gradebook whose grading FAILED (the report says "
                             "why) or who has no submission (nbgrader format: implies --all); without it those "
                             "students are left out (the LMS keeps what it has) and the export names them")
    parser.add_argument("--column", default="",
                        help="canvas: title of the score column, as Canvas's export names the assignment, "
                             "e.g. \"Assignment 2 (12345)\" (default: the assignment id, a new column)")
    parser.add_argument("--out-of", type=float, metavar="POINTS",
                        help="canvas, moodle: rescale the final score to POINTS (score / max_score * POINTS, "
                             "2 decimals), e.g. the LMS assignment's points; Moodle skips, without an error, "
                             "any grade above the assignment's Maximum grade")
    parser.add_argument("--feedback", metavar="TEXT",
                        help="moodle: the Feedback comments text (replaces the comments in Moodle), fields "
                             "{raw_score} {penalty} {score} {max_score} {grade} {max_grade} {late}; "
                             "'' leaves the column out (default: \"Autograded: {raw_score} of {max_score} "
                             "points{late}\")")
    args = parser.parse_args(argv)
    done = run_export(args.format, args.to, args.assignment, args.student, args.column, args.out_of,
                      args.include_all, args.feedback, missing_as_zero=args.missing_as_zero)
    what = "grades" if args.format == "nbgrader" else f"{args.format.capitalize()} grades of {args.assignment[0]}"
    print(f"{what} written to {done.path} ({done.rows} row(s))")
    for note in done.notes:
        print(note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
