"""Export the gradebook as a CSV file (one row per student and assignment).

    python instructor/export_grades.py                        # grading/grades.csv
    python instructor/export_grades.py --to grades.csv --assignment 01_interaction_control

This is `nbgrader export` (nbgrader's CsvExportPlugin): columns assignment,
duedate, timestamp, student_id, last_name, first_name, email, raw_score,
late_submission_penalty, score, max_score.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, load_config
from instructor.grading_state import check_gradebook, grades_csv_path, instructor_lock


def export_grades(to: Path | None = None, assignments=(), students=(), root: Path = ROOT) -> Path:
    from nbgrader.api import Gradebook
    from nbgrader.coursedir import CourseDirectory
    from nbgrader.plugins import CsvExportPlugin

    config = load_config(root)
    to = Path(to) if to else grades_csv_path(root)
    to.parent.mkdir(parents=True, exist_ok=True)
    plugin = CsvExportPlugin(config=config, to=str(to), assignment=list(assignments), student=list(students))
    url = CourseDirectory(config=config).db_url
    with instructor_lock(root, "export_grades.py"):
        check_gradebook(root, Path(url[len("sqlite:///"):]))
        with Gradebook(url) as gb:
            plugin.export(gb)
    return to


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--to", type=Path, help="CSV file to write (default: grading/grades.csv)")
    parser.add_argument("--assignment", action="append", default=[], help="only this assignment (repeatable)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    args = parser.parse_args(argv)
    path = export_grades(args.to, args.assignment, args.student)
    print(f"grades written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
