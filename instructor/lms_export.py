"""nbgrader export plugins: a Canvas or Moodle grade import file of one assignment, and
nbgrader's grades.csv without the zeros of assignments a student never handed in.

From the repo root, with plain nbgrader (or through instructor/export_grades.py):

    nbgrader export --exporter=instructor.lms_export.CanvasExportPlugin --assignment=02_jacobian_transpose
    nbgrader export --exporter=instructor.lms_export.MoodleExportPlugin --assignment=02_jacobian_transpose \\
        --LmsExportPlugin.out_of=100 --to=moodle.csv
    nbgrader export --exporter=instructor.lms_export.GradesCsvExportPlugin --to=grading/grades.csv

CanvasExportPlugin   Canvas's gradebook import CSV (Grades > Import): Student, ID, SIS User ID,
                     SIS Login ID, Section and one score column (--CanvasExportPlugin.column, default
                     the assignment id; Canvas matches its own title, e.g. "Jacobian (12345)").
MoodleExportPlugin   Moodle's offline grading worksheet (assignment > "Upload grading worksheet"):
                     Identifier "Participant <id>", Full name, ..., Grade, Last modified (grade), ...
GradesCsvExportPlugin  nbgrader's CsvExportPlugin columns, a row per submission (no phantom 0.0 for
                     an assignment not collected); include_unsubmitted=True gives nbgrader's full table.

The score uploaded is the final one, as CsvExportPlugin's `score`: nbgrader's score minus the
late submission penalty, never below 0; `out_of` rescales it (score / max_score * out_of) and
the LMS files round it to 2 decimals. A student's row is there only if nbgrader has a
submission of theirs, and not when instructor/grade_class.py recorded them as FAILED (their
score would be whatever nbgrader got to); `missing_as_zero` (export_grades.py --missing-as-zero)
gives those students, and every student of the gradebook without a submission, a 0. Student ids and names are those the LMS collectors
store: the Canvas user id (digits) with the sortable name ("Doe, Jane") in last_name; the
Moodle participant id (digits) with the name in first_name / last_name.
"""

from __future__ import annotations

import csv
import string
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from nbgrader.plugins import CsvExportPlugin, ExportPlugin
from traitlets import Bool, Float, Unicode

from instructor.failure_rules import is_failed
from instructor.grading_paths import grading_dir, read_marker

#: nbgrader's CsvExportPlugin columns, in its order.
NBGRADER_COLUMNS = ["assignment", "duedate", "timestamp", "student_id", "last_name", "first_name", "email",
                    "raw_score", "late_submission_penalty", "score", "max_score"]
CANVAS_COLUMNS = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
MOODLE_COLUMNS = ["Identifier", "Full name", "Email address", "Status", "Grade", "Maximum Grade",
                  "Grade can be changed", "Last modified (submission)", "Last modified (grade)", "Feedback comments"]
#: Moodle's Identifier of a participant: this prefix and the participant id.
MOODLE_PARTICIPANT = "Participant "


def exports_dir(root: Path) -> Path:
    """grading/exports/: where the LMS import files go by default."""
    return grading_dir(root) / "exports"


def points(value: float) -> str:
    """A score as the LMS files write it: rounded to 2 decimals, no trailing zeros (4.5, 5, 1.43)."""
    return f"{round(value, 2):.2f}".rstrip("0").rstrip(".")


def final_score(submission) -> float:
    """What CsvExportPlugin calls score: nbgrader's score minus the late penalty, never below 0."""
    return max(0.0, submission.score - submission.late_submission_penalty)


@dataclass
class Grade:
    """One student's submission of one assignment, as the LMS files need it."""
    student_id: str
    first_name: str
    last_name: str
    email: str
    timestamp: datetime | None      # when it was submitted (naive UTC, as nbgrader stores it)
    raw_score: float                # nbgrader's score
    penalty: float                  # its late submission penalty
    score: float                    # the final score
    max_score: float
    needs_manual_grade: bool
    zero_because: str = ""          # a 0 recorded with missing_as_zero: "no submission", "could not be graded"

    @classmethod
    def of(cls, submission) -> "Grade":
        student = submission.student
        return cls(student.id, student.first_name or "", student.last_name or "", student.email or "",
                   submission.timestamp, submission.score, submission.late_submission_penalty,
                   final_score(submission), submission.max_score, bool(submission.needs_manual_grade))

    @classmethod
    def zero(cls, student, max_score: float, because: str, timestamp=None) -> "Grade":
        """A 0 for a student without a graded submission (missing_as_zero)."""
        return cls(student.id, student.first_name or "", student.last_name or "", student.email or "", timestamp,
                   0.0, 0.0, 0.0, max_score, False, because)

    def sortable_name(self) -> str:
        """"Last, First" (Canvas's Student column): the Canvas collector stores it whole in last_name."""
        parts = [p for p in (self.last_name.strip(), self.first_name.strip()) if p]
        return ", ".join(parts) or self.student_id

    def full_name(self) -> str:
        """"First Last" (Moodle's Full name)."""
        return " ".join(p for p in (self.first_name.strip(), self.last_name.strip()) if p) or self.student_id


def utc_iso(value: datetime | None) -> str:
    """ISO 8601 with its offset (Moodle reads it with PHP's strtotime), '-' for none (as Moodle writes)."""
    if value is None:
        return "-"
    if value.tzinfo is None:            # nbgrader's timestamps are naive UTC
        value = value.replace(tzinfo=timezone.utc)
    return value.astimezone(timezone.utc).isoformat(timespec="seconds")


def write_csv(dest: Path, header: list[str], rows: list[list]) -> None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    with open(dest, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def known_or_exit(kind: str, option: str, wanted: list[str], known: list[str]) -> None:
    """SystemExit naming the `wanted` ids the gradebook does not know, and those it does."""
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise SystemExit(f"{option}: no {kind} {', '.join(map(repr, unknown))} in the gradebook; "
                         f"it has {', '.join(known) or f'no {kind} yet'}")


class LmsExportPlugin(ExportPlugin):
    """What the Canvas and Moodle files share: exactly one assignment, a row per student with a
    submission (FAILED students left out), the final score optionally rescaled to `out_of`.

    After `export`: `dest` (the file), `rows_written`, and `notes` (what the instructor should
    know before uploading, also logged)."""

    format_name = "lms"          # the file name's suffix: grading/exports/<assignment>_<format_name>.csv
    title = "LMS"

    out_of = Float(None, allow_none=True, help=(
        "Rescale the final score to this many points (score / max_score * out_of, rounded to 2 decimals); "
        "default: nbgrader's points. Set it to the LMS assignment's points possible / maximum grade."
    )).tag(config=True)

    missing_as_zero = Bool(False, help=(
        "Also a row with 0 for each student of the gradebook whose grading FAILED or who has no submission "
        "of the assignment (default: those rows are left out, so the LMS keeps what it has)."
    )).tag(config=True)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.dest: Path | None = None
        self.rows_written = 0
        self.notes: list[str] = []
        self.missing: list[str] = []     # students of the gradebook without a submission, left out

    # --- what each LMS writes -------------------------------------------------------------
    def header(self, assignment) -> list[str]:
        raise NotImplementedError

    def row(self, grade: Grade, assignment) -> list[str]:
        raise NotImplementedError

    def upload_notes(self, grades: list[Grade], assignment) -> list[str]:
        """What to check before uploading: students the LMS will not recognise, its limits."""
        return []

    # --- shared -----------------------------------------------------------------------------
    def course_root(self) -> Path:
        from nbgrader.coursedir import CourseDirectory

        coursedir = getattr(self.parent, "coursedir", None) or CourseDirectory(config=self.config)
        return Path(coursedir.root)

    def the_assignment(self, gradebook):
        """The one assignment asked for, or SystemExit naming --assignment and the gradebook's."""
        known = [a.name for a in gradebook.assignments]
        wanted = [str(a) for a in self.assignment]
        if len(wanted) != 1:
            raise SystemExit(
                f"a {self.title} file holds one assignment: give exactly one with --assignment "
                f"(got {', '.join(wanted) if wanted else 'none'}); the gradebook has {', '.join(known) or 'none yet'}")
        known_or_exit("assignment", "--assignment", wanted, known)
        return gradebook.find_assignment(wanted[0])

    def check_options(self, assignment) -> None:
        """SystemExit when an option cannot be used for this assignment (here: `out_of`)."""
        if self.out_of is None:
            return
        if not self.out_of > 0:
            raise SystemExit(f"--out-of (nbgrader export: --LmsExportPlugin.out_of) must be a positive number "
                             f"of points, e.g. --out-of 100; got {self.out_of:g}")
        if not assignment.max_score:
            raise SystemExit(f"--out-of: {assignment.name} has no points in the gradebook (max_score 0); "
                             "regenerate it (instructor/regenerate.py) or leave --out-of out")

    def scaled(self, score: float, max_score: float) -> float:
        return score if self.out_of is None else score / max_score * self.out_of

    def grade(self, grade: Grade) -> str:
        """The number the LMS gets."""
        return points(self.scaled(grade.score, grade.max_score))

    def max_grade(self, assignment) -> str:
        return points(self.out_of if self.out_of is not None else assignment.max_score)

    def grades(self, gradebook, assignment) -> list[Grade]:
        """Students with a submission (by name, as nbgrader lists students), FAILED ones
        left out with a note; with `missing_as_zero` a 0 for those and for every student of the
        gradebook without a submission (without it, the latter are named in a note)."""
        students = [str(s) for s in self.student]
        if students:
            known_or_exit("student", "--student", students, [s.id for s in gradebook.students])
        root, failed, found = self.course_root(), [], []
        submitted = set()
        for submission in assignment.submissions:
            grade = Grade.of(submission)
            submitted.add(grade.student_id)
            if students and grade.student_id not in students:
                continue
            marker = read_marker(root, assignment.name, grade.student_id) or {}
            if is_failed(marker.get("status", "")):
                failed.append(grade.student_id)
                if self.missing_as_zero:
                    found.append(Grade.zero(submission.student, assignment.max_score, "could not be graded",
                                            submission.timestamp))
            else:
                found.append(grade)
        for student in gradebook.students:       # FAILED before nbgrader recorded a submission, or none at all
            if student.id in submitted or (students and student.id not in students):
                continue
            marker = read_marker(root, assignment.name, student.id) or {}
            why = "could not be graded" if is_failed(marker.get("status", "")) else "no submission"
            if why != "no submission":
                failed.append(student.id)
            if self.missing_as_zero:
                found.append(Grade.zero(student, assignment.max_score, why))
            elif why == "no submission":
                self.missing.append(student.id)
        missing = sorted(g.student_id for g in found if g.zero_because == "no submission")
        if failed and self.missing_as_zero:
            self.notes.append(f"recorded 0 for {len(failed)} student(s) whose grading FAILED "
                              f"({', '.join(sorted(failed))}) (--missing-as-zero): see instructor/report.py")
        elif failed:
            self.notes.append(f"left out {len(failed)} student(s) whose grading FAILED ({', '.join(sorted(failed))}): "
                              f"see instructor/report.py, regrade them with instructor/grade_class.py "
                              f"{assignment.name}, then export again; or record 0 for them with --missing-as-zero")
        if missing:
            self.notes.append(f"recorded 0 for {len(missing)} student(s) without a submission of {assignment.name} "
                              f"({', '.join(missing)}) (--missing-as-zero)")
        return sorted(found, key=lambda g: (g.last_name.lower(), g.first_name.lower(), g.student_id))

    def export(self, gradebook) -> None:
        assignment = self.the_assignment(gradebook)
        self.check_options(assignment)
        grades = self.grades(gradebook, assignment)
        self.dest = Path(self.to) if self.to else exports_dir(self.course_root()) / \
            f"{assignment.name}_{self.format_name}.csv"
        rows = [self.row(g, assignment) for g in grades]
        write_csv(self.dest, self.header(assignment), rows)
        self.rows_written = len(rows)
        if not rows:
            self.notes.append(f"no graded submission of {assignment.name}"
                              + (f" by {', '.join(map(str, self.student))}" if self.student else "")
                              + ": the file has no row to upload (collect and grade first)")
        if self.missing:
            self.notes.append(f"left out {len(self.missing)} student(s) of the gradebook without a submission of "
                              f"{assignment.name} ({', '.join(sorted(self.missing)[:10])}"
                              f"{', ...' if len(self.missing) > 10 else ''}): the LMS keeps what it has for them; "
                              "record 0 with --missing-as-zero")
        manual = sorted(g.student_id for g in grades if g.needs_manual_grade)
        if manual:
            self.notes.append(f"{len(manual)} student(s) still need manual grading ({', '.join(manual)}): their "
                              "score is the autograded part only; grade them in the formgrader, then export again")
        self.notes.extend(self.upload_notes(grades, assignment))
        self.log.info("%s grades of %s: %d row(s) written to %s", self.title, assignment.name, len(rows), self.dest)
        for note in self.notes:
            self.log.warning(note)


class CanvasExportPlugin(LmsExportPlugin):
    """Canvas's gradebook import CSV (Grades > Import) of one assignment: Student, ID,
    SIS User ID, SIS Login ID, Section, then the score column. Canvas matches a row by ID
    (the Canvas user id, which the Canvas collector uses as student id) and the column by
    its title: an existing assignment's title as Canvas's own export writes it ("Name (12345)"),
    or a new column creates a new assignment. A student without a submission has no row
    (Canvas leaves their grade as it is)."""

    format_name = "canvas"
    title = "Canvas"

    column = Unicode("", help=(
        "Title of the score column, as Canvas's gradebook export names the assignment, e.g. "
        "'Assignment 2 (12345)' (Canvas matches it to that assignment); default: the assignment id."
    )).tag(config=True)

    def header(self, assignment) -> list[str]:
        return CANVAS_COLUMNS + [self.column or assignment.name]

    def row(self, grade: Grade, assignment) -> list[str]:
        return [grade.sortable_name(), grade.student_id, "", "", "", self.grade(grade)]

    def upload_notes(self, grades: list[Grade], assignment) -> list[str]:
        odd = [g.student_id for g in grades if not g.student_id.isdigit()]
        if not odd:
            return []
        return [f"{len(odd)} student id(s) are not Canvas user ids ({', '.join(odd)}): Canvas matches them by the "
                "Student name only, or not at all; collect the submissions from Canvas to get its ids"]


class MoodleExportPlugin(LmsExportPlugin):
    """Moodle's offline grading worksheet of one assignment, for the assignment's
    "Upload grading worksheet" (needs the "Offline grading worksheet" feedback type; the
    Feedback comments column needs "Feedback comments" enabled). Moodle matches a row by its
    Identifier, "Participant <id>" (the Moodle collector uses the participant id as student id).

    Moodle skips, without an error, a Grade above the assignment's Maximum grade: without
    --out-of the grades are nbgrader's points (up to the assignment's max_score); pass
    --out-of <the Moodle assignment's Maximum grade> to rescale. "Last modified (grade)" is
    the time of the export: Moodle skips a row whose grade was changed in Moodle after it,
    unless "Allow updating records that have been modified more recently in Moodle than in
    the spreadsheet" is ticked."""

    format_name = "moodle"
    title = "Moodle"

    feedback = Unicode("Autograded: {raw_score} of {max_score} points{late}", help=(
        "Text of the Feedback comments column (it replaces the assignment's feedback comments in Moodle); "
        "fields {raw_score} {penalty} {score} {max_score} {grade} {max_grade} {late} (', late penalty N' "
        "or nothing). '' leaves the column out, so Moodle keeps its comments."
    )).tag(config=True)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.exported_at = datetime.now(timezone.utc)

    def header(self, assignment) -> list[str]:
        return MOODLE_COLUMNS if self.feedback else MOODLE_COLUMNS[:-1]

    #: The fields of the `feedback` text.
    FEEDBACK_FIELDS = ("raw_score", "penalty", "score", "max_score", "grade", "max_grade", "late")

    def check_options(self, assignment) -> None:
        super().check_options(assignment)
        try:
            names = [name for _, name, _, _ in string.Formatter().parse(self.feedback) if name is not None]
        except ValueError as exc:
            raise SystemExit(f"--feedback {self.feedback!r}: {exc} (write {{{{ and }}}} for braces)") from None
        unknown = [n for n in names if n not in self.FEEDBACK_FIELDS]
        if unknown:
            raise SystemExit(f"--feedback: unknown field(s) {', '.join('{' + n + '}' for n in unknown)}; "
                             f"use {' '.join('{' + n + '}' for n in self.FEEDBACK_FIELDS)}")
        try:
            self.feedback.format(**dict.fromkeys(self.FEEDBACK_FIELDS, "0"))
        except (ValueError, IndexError, AttributeError) as exc:     # e.g. {score:.1f}: the fields are text
            raise SystemExit(f"--feedback {self.feedback!r}: {exc}; write the fields plain, e.g. {{score}}") from None

    def comment(self, grade: Grade, assignment) -> str:
        if grade.zero_because:
            return f"0 of {points(grade.max_score)} points: {grade.zero_because}"
        return self.feedback.format(
            raw_score=points(grade.raw_score), penalty=points(grade.penalty), score=points(grade.score),
            max_score=points(grade.max_score), grade=self.grade(grade), max_grade=self.max_grade(assignment),
            late=f", late penalty {points(grade.penalty)}" if grade.penalty else "")

    def row(self, grade: Grade, assignment) -> list[str]:
        status = "No submission" if grade.zero_because == "no submission" else \
            "Submitted for grading - " + ("Needs grading" if grade.needs_manual_grade else "Graded")
        row = [f"{MOODLE_PARTICIPANT}{grade.student_id}", grade.full_name(), grade.email, status, self.grade(grade),
               self.max_grade(assignment), "Yes", utc_iso(grade.timestamp), utc_iso(self.exported_at)]
        return row + [self.comment(grade, assignment)] if self.feedback else row

    def upload_notes(self, grades: list[Grade], assignment) -> list[str]:
        notes = []
        odd = [g.student_id for g in grades if not g.student_id.isdigit()]
        if odd:
            notes.append(f"{len(odd)} student id(s) are not Moodle participant ids ({', '.join(odd)}): Moodle ignores "
                         "their rows; collect the submissions from Moodle to get its ids")
        if grades:
            notes.append(f"grades out of {self.max_grade(assignment)}: Moodle skips, without an error, any "
                         "grade above the assignment's Maximum grade; check that it is that (or rescale with "
                         "--out-of <Maximum grade>)")
        return notes


class GradesCsvExportPlugin(CsvExportPlugin):
    """nbgrader's CsvExportPlugin table (same columns, same values), properly quoted (a name
    "Doe, Jane" stays one field), with a row only for each (assignment, student) that has a
    submission: uploaded as it is, the file records no phantom 0 for an assignment not collected.
    `include_unsubmitted` gives nbgrader's full table (0.0 for those). After `export`: `dest`,
    `rows_written`, `left_out` [(assignment, student)], `notes`."""

    include_unsubmitted = Bool(False, help=(
        "Also write a row, with score 0.0, for each student and assignment without a submission "
        "(nbgrader's CsvExportPlugin table)."
    )).tag(config=True)

    missing_as_zero = Bool(False, help=(
        "A row with score 0.0 for each student whose grading FAILED (instead of whatever nbgrader got to) "
        "and, as include_unsubmitted, for each student and assignment without a submission."
    )).tag(config=True)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.dest: Path | None = None
        self.rows_written = 0
        self.left_out: list[tuple[str, str]] = []
        self.notes: list[str] = []

    @staticmethod
    def row(assignment, student, submission) -> list[str]:
        """A row of CsvExportPlugin, value for value (str of each, '' for None)."""
        values = {"assignment": assignment.name, "duedate": assignment.duedate, "student_id": student.id,
                  "last_name": student.last_name, "first_name": student.first_name, "email": student.email,
                  "max_score": assignment.max_score, "timestamp": "", "raw_score": 0.0,
                  "late_submission_penalty": 0.0, "score": 0.0}
        if submission is not None:
            values.update(timestamp=submission.timestamp, raw_score=submission.score,
                          late_submission_penalty=submission.late_submission_penalty,
                          score=final_score(submission))
        return ["" if values[k] is None else str(values[k]) for k in NBGRADER_COLUMNS]

    def export(self, gradebook) -> None:
        self.dest = Path(self.to or "grades.csv")
        assignments, students = [str(a) for a in self.assignment], [str(s) for s in self.student]
        known_or_exit("assignment", "--assignment", assignments, [a.name for a in gradebook.assignments])
        all_students = gradebook.students
        known_or_exit("student", "--student", students, [s.id for s in all_students])
        from nbgrader.coursedir import CourseDirectory

        coursedir = getattr(self.parent, "coursedir", None) or CourseDirectory(config=self.config)
        root, rows, failed = Path(coursedir.root), [], []
        for assignment in gradebook.assignments:
            if assignments and assignment.name not in assignments:
                continue
            submitted = {s.student_id: s for s in assignment.submissions}
            for student in all_students:
                if students and student.id not in students:
                    continue
                submission = submitted.get(student.id)
                if submission is None and not (self.include_unsubmitted or self.missing_as_zero):
                    self.left_out.append((assignment.name, student.id))
                    continue
                marker = read_marker(root, assignment.name, student.id) or {}
                if is_failed(marker.get("status", "")):
                    failed.append((assignment.name, student.id))
                    if self.missing_as_zero:
                        submission = None
                rows.append(self.row(assignment, student, submission))
        write_csv(self.dest, NBGRADER_COLUMNS, rows)
        self.rows_written = len(rows)
        if self.left_out:
            self.notes.append(
                f"left out {len(self.left_out)} row(s) without a submission: "
                f"{len({a for a, _ in self.left_out})} assignment(s) not collected for "
                f"{len({s for _, s in self.left_out})} student(s); --all to include them as 0 "
                "(nbgrader export: --GradesCsvExportPlugin.include_unsubmitted=True), or --missing-as-zero")
        if failed:
            names = ", ".join(f"{a} {s}" for a, s in failed)
            self.notes.append(f"recorded 0 for {len(failed)} submission(s) whose grading FAILED ({names}) "
                              "(--missing-as-zero)" if self.missing_as_zero else
                              f"{len(failed)} row(s) of a submission whose grading FAILED ({names}) hold what nbgrader "
                              "got to: regrade (instructor/grade_class.py) or record 0 with --missing-as-zero")
        self.log.info("grades: %d row(s) written to %s", len(rows), self.dest)
        for note in self.notes:
            self.log.warning(note)
