"""The term's deadlines in one place: `term.toml` at the course root.

    python instructor/term.py             # check term.toml, print every deadline in the course time zone

term.toml holds the course time zone, the late-penalty method, the due date of each
assignment and the students' extensions (`docs/term.example.toml` is a commented example):

    timezone = "Europe/Zurich"            # every time in this file, and every time the scripts print

    [late_penalty]
    method = "per_day"                    # "none" (the default), "zero", "per_day", "per_hour"
    percent = 10                          # per_day / per_hour: percent of the notebook's max score per
                                          # STARTED day / hour late (30 h late = 2 started days = 20 %)
    grace_minutes = 5                     # late by at most this much counts as on time

    [due]
    "02_jacobian_transpose" = "2027-03-01 23:59"

    [extensions."02_jacobian_transpose"]
    alice = "2027-03-03 23:59"            # alice's own due date for this assignment
    bob = "+2d"                           # two days later, same time of day ("+36h": 36 hours later)

Without the file there are no due dates and no penalties. Times without a zone are in
`timezone` (a time the clocks skip or repeat at a DST change is refused: write its
offset); a time with an offset ("2027-03-01T23:59+01:00") is taken as written.

How nbgrader uses it:

- `sync_due_dates(db_url, assignment, students, root)` writes the term's due date into the
  gradebook (nbgrader's `Assignment.duedate`) and each student's extension (nbgrader's
  per-submission `extension`: their due date minus the assignment's), and removes an
  extension no longer in term.toml. It never creates a submission. The graders call it
  after `ensure_assignment`;
- `CourseLatePenalty`, nbgrader's late-submission plugin (`c.AssignLatePenalties.plugin_class`
  in nbgrader_config.py), syncs the graded student the same way right before nbgrader
  measures the lateness (`SubmittedAssignment.total_seconds_late`, the extension included),
  so plain `nbgrader autograde` follows term.toml too, and takes the term's penalty
  (`penalty_points`); nbgrader caps it at the notebook's score;
- `late_columns`, `format_time`, `format_duration`: the deadline columns of the instructor
  report, every time shown in the course zone with the zone named.

Changing term.toml changes no grade by itself: regrade (`grade_class.py NN --force`).
"""

from __future__ import annotations

import math
import os
import re
import sys
import tomllib
from dataclasses import dataclass, field
from datetime import date, datetime, timedelta, timezone
from pathlib import Path
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nbgrader.plugins import LateSubmissionPlugin

from instructor.common import ROOT, assignments

TERM_FILE = "term.toml"
PENALTY_METHODS = ("none", "zero", "per_day", "per_hour")
ENTRIES = ("timezone", "late_penalty", "due", "extensions", "course")   # [course]: instructor/hand_in.py
PENALTY_ENTRIES = ("method", "percent", "grace_minutes")
#: seconds in the unit of a per_day / per_hour penalty
UNIT_SECONDS = {"per_day": 86400, "per_hour": 3600}
EXAMPLE_TIME = "2027-03-01 23:59"
DAY_ONLY = re.compile(r"\d{4}-\d\d-\d\d")
RELATIVE = re.compile(r"^\+\s*(?:(?P<days>\d+)\s*d)?\s*(?:(?P<hours>\d+)\s*h)?\s*$")


class TermError(SystemExit):
    """term.toml cannot be used: the message names the entry and what would work."""


@dataclass
class Term:
    timezone: ZoneInfo = field(default_factory=lambda: ZoneInfo("UTC"))
    penalty_method: str = "none"
    percent: float = 0.0
    grace_minutes: float = 0.0
    due: dict[str, datetime] = field(default_factory=dict)                       # assignment -> due date
    extensions: dict[str, dict[str, datetime]] = field(default_factory=dict)     # assignment -> student -> due

    def due_date(self, assignment: str, student: str | None = None) -> tuple[datetime | None, bool]:
        """(the due date of `student` in `assignment`, whether it is an extension)."""
        own = self.extensions.get(assignment, {}).get(student) if student is not None else None
        return (own, True) if own is not None else (self.due.get(assignment), False)

    def penalty_text(self) -> str:
        """The penalty rule in words, for the instructor."""
        grace = f"; late by up to {self.grace_minutes:g} min counts as on time" if self.grace_minutes else ""
        if self.penalty_method == "none":
            return "none"
        if self.penalty_method == "zero":
            return "a late notebook scores 0" + grace
        unit = "day" if self.penalty_method == "per_day" else "hour"
        return (f"{self.percent:g} % of a notebook's max score per started {unit} late "
                f"(never more than its score){grace}")


def term_path(root: Path = ROOT) -> Path:
    return Path(root) / TERM_FILE


# --- reading term.toml ------------------------------------------------------------------------------
def _offset_example(value: datetime) -> str:
    return value.isoformat(timespec="minutes")


def localize(naive: datetime, zone: ZoneInfo, where: str, text) -> datetime:
    """`naive` as a time in `zone`; a time that the clocks skip or repeat there is refused."""
    value = naive.replace(tzinfo=zone)
    if value.astimezone(timezone.utc).astimezone(zone).replace(tzinfo=None) != naive:
        raise TermError(f"term.toml: {where} = {text!r} does not exist in {zone.key} (the clocks are put "
                        "forward then); choose another time, or write it with its offset, e.g. "
                        f'"{_offset_example(value.astimezone(timezone.utc).astimezone(zone))}"')
    if value.utcoffset() != value.replace(fold=1).utcoffset():
        raise TermError(f"term.toml: {where} = {text!r} happens twice in {zone.key} (the clocks are put back "
                        f'then); write it with its offset: "{_offset_example(value)}" (the first) or '
                        f'"{_offset_example(value.replace(fold=1))}" (the second)')
    return value


def parse_time(text, zone: ZoneInfo, where: str) -> datetime:
    """An aware datetime from "YYYY-MM-DD HH:MM[:SS]" (in `zone`) or ISO 8601 with an offset
    (a string, or a TOML date-time written without quotes)."""
    fix = (f'write it as "{EXAMPLE_TIME}" (in the course time zone, {zone.key}) '
           'or "2027-03-01T23:59+01:00" (with its offset)')
    value = None
    if isinstance(text, datetime):
        value = text
    elif isinstance(text, date) or (isinstance(text, str) and DAY_ONLY.fullmatch(text.strip())):
        raise TermError(f"term.toml: {where} = {str(text)!r} is a day without a time of day; {fix}")
    elif isinstance(text, str):
        try:
            value = datetime.fromisoformat(text.strip())
        except ValueError:
            pass
    if value is None:
        raise TermError(f"term.toml: {where} = {text!r} is not a time; {fix}")
    return value if value.tzinfo else localize(value, zone, where, text)


def shifted(due: datetime, days: int, hours: int, zone: ZoneInfo) -> datetime:
    """`days` later at the same time of day in `zone` (a DST change between does not move it),
    then `hours` hours of real time later."""
    local = due.astimezone(zone).replace(tzinfo=None) + timedelta(days=days)
    day_later = local.replace(tzinfo=zone).astimezone(timezone.utc)
    return (day_later + timedelta(hours=hours)).astimezone(zone)


def parse_extension(text, due: datetime | None, zone: ZoneInfo, where: str, assignment: str) -> datetime:
    """A student's own due date: a time, or "+2d" / "+36h" / "+1d 12h" after the assignment's."""
    if due is None:
        raise TermError(f"term.toml: {where} is an extension but due.{assignment} is not set; add the due "
                        f'date under [due], e.g. "{assignment}" = "{EXAMPLE_TIME}"')
    if isinstance(text, str) and text.strip().startswith("+"):
        relative = RELATIVE.match(text.strip())
        if relative is None or not (relative["days"] or relative["hours"]):
            raise TermError(f"term.toml: {where} = {text!r} is not a relative extension; write a number of "
                            'days and/or hours after the due date: "+2d", "+36h" or "+1d 12h"')
        value = shifted(due, int(relative["days"] or 0), int(relative["hours"] or 0), zone)
    else:
        value = parse_time(text, zone, where)
    if utc_naive(value) < utc_naive(due):
        raise TermError(f"term.toml: {where} = {text!r} is before due.{assignment} "
                        f"({_format_in(due, zone)}); an extension is a later due date")
    return value


def _table(data: dict, key: str, what: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise TermError(f"term.toml: {key} must be a table ([{key}]) of {what}")
    return value


def _known(key: str, root: Path, where: str) -> str:
    """`key` if it is an assignment of solutions/ (or there is no solutions/ to check against)."""
    known = assignments(root) if (Path(root) / "solutions").is_dir() else []
    if known and key not in known:
        hint = (f" ({key} = ... below a [table] header belongs to that table: move it above the first one)"
                if key in ENTRIES else "")
        raise TermError(f"term.toml: {where} names {key!r}, which is not an assignment; the assignments "
                        f"are {', '.join(known)}{hint}")
    return key


def _penalty(data: dict) -> tuple[str, float, float]:
    penalty = _table(data, "late_penalty", "method, percent, grace_minutes")
    unknown = sorted(set(penalty) - set(PENALTY_ENTRIES))
    if unknown:
        raise TermError(f"term.toml: late_penalty.{unknown[0]} is not an entry; [late_penalty] holds "
                        f"{', '.join(PENALTY_ENTRIES)}")
    method = penalty.get("method", "none")
    if method not in PENALTY_METHODS:
        raise TermError(f"term.toml: late_penalty.method = {method!r}; use one of "
                        f"{', '.join(repr(m) for m in PENALTY_METHODS)}")
    numbers = {}
    for key, limit in (("percent", 100), ("grace_minutes", None)):
        value = penalty.get(key, 0)
        if (not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value)
                or value < 0 or (limit is not None and value > limit)):
            raise TermError(f"term.toml: late_penalty.{key} = {value!r}; use a number "
                            + (f"from 0 to {limit}" if limit is not None else ">= 0"))
        numbers[key] = float(value)
    if method in UNIT_SECONDS and not numbers["percent"]:
        raise TermError(f"term.toml: late_penalty.method = {method!r} needs late_penalty.percent "
                        f"(percent of the notebook's max score taken per started "
                        f"{'day' if method == 'per_day' else 'hour'}), e.g. percent = 10")
    return method, numbers["percent"], numbers["grace_minutes"]


def term_data(root: Path = ROOT) -> dict:
    """term.toml of the course at `root`, read and its top-level entries checked ({} when there is none)."""
    path = term_path(root)
    if not path.is_file():
        return {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise TermError(f"term.toml cannot be read: {exc} (docs/term.example.toml shows the format)") from None
    unknown = sorted(set(data) - set(ENTRIES))
    if unknown:
        raise TermError(f"term.toml: {unknown[0]} is not an entry; the file holds timezone, [late_penalty], "
                        "[due], [extensions.NN] and [course] (see docs/term.example.toml)")
    return data


def load_term(root: Path = ROOT) -> Term:
    """The term of the course at `root` (an empty Term when there is no term.toml)."""
    data = term_data(root)
    if not data:
        return Term()
    name = data.get("timezone", "UTC")
    try:
        zone = ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError, TypeError):
        raise TermError(f"term.toml: timezone = {name!r} is not a time zone; use an IANA name "
                        'such as "Europe/Zurich" or "America/New_York"') from None
    method, percent, grace = _penalty(data)
    due = {_known(a, root, "[due]"): parse_time(t, zone, f"due.{a}")
           for a, t in _table(data, "due", 'assignment = due date ("NN_name" = "2027-03-01 23:59")').items()}
    extensions = {}
    for assignment, students in _table(data, "extensions", "[extensions.NN] tables").items():
        _known(assignment, root, f"[extensions.{assignment}]")
        if not isinstance(students, dict):
            raise TermError(f"term.toml: extensions.{assignment} must be a table of student = due date, "
                            f'e.g. [extensions.{assignment}] then alice = "{EXAMPLE_TIME}"')
        extensions[assignment] = {
            str(s): parse_extension(t, due.get(assignment), zone, f"extensions.{assignment}.{s}", assignment)
            for s, t in students.items()}
    return Term(zone, method, percent, grace, due, extensions)


# --- the gradebook -----------------------------------------------------------------------------------
def utc_naive(value: datetime) -> datetime:
    """How nbgrader's gradebook stores a time: naive, in UTC."""
    return value.astimezone(timezone.utc).replace(tzinfo=None)


def sync_due_dates(db_url: str, assignment: str, students=(), root: Path = ROOT) -> None:
    """Make the gradebook's deadlines of `assignment` those of term.toml: the assignment's
    due date (nbgrader's Assignment.duedate; none when term.toml has none) and, for each of
    `students` (default: every student with a submission of it), nbgrader's per-submission
    extension (their own due date minus the assignment's, in real time; removed when
    term.toml gives them none). A student without a submission in the gradebook is left
    alone: no submission is created. nbgrader's lateness (`total_seconds_late`) is then the
    term's. The gradebook must know the assignment (ensure_assignment first)."""
    from nbgrader.api import Gradebook, MissingEntry

    term = load_term(root)
    due = term.due.get(assignment)
    own = term.extensions.get(assignment, {})
    with Gradebook(db_url) as gb:
        try:
            row = gb.find_assignment(assignment)
        except MissingEntry:
            raise MissingEntry(f"sync_due_dates: the gradebook does not know {assignment!r} yet; run "
                               f"ensure_assignment (or nbgrader generate_assignment {assignment}) first") from None
        row.duedate = utc_naive(due) if due is not None else None
        submissions = {s.student_id: s for s in row.submissions}
        for student in (list(students) or list(submissions)):
            submission = submissions.get(student)
            if submission is not None:
                extended = own.get(student)
                submission.extension = utc_naive(extended) - utc_naive(due) if extended is not None else None
        gb.db.commit()


# --- the late penalty ----------------------------------------------------------------------------------
def penalty_points(term: Term, score: float, max_score: float, seconds_late: float) -> float | None:
    """The points a notebook `seconds_late` seconds late loses under `term` (None: no penalty
    method). Within the grace period: 0. "zero": the score. per_day / per_hour: `percent` of
    `max_score` per started day / hour, counted from the due date, at most the score."""
    if term.penalty_method == "none" or seconds_late <= 0:
        return None
    if seconds_late <= term.grace_minutes * 60:
        return 0.0
    if term.penalty_method == "zero":
        return float(score)
    started = math.ceil(seconds_late / UNIT_SECONDS[term.penalty_method])
    return float(min(score, started * term.percent * max_score / 100))


def course_root(config) -> Path:
    """The course root of an nbgrader configuration (CourseDirectory.root; nbgrader's default: here)."""
    root = config.CourseDirectory.get("root") if "CourseDirectory" in config else None
    return Path(root or os.getcwd())


class CourseLatePenalty(LateSubmissionPlugin):
    """nbgrader's late-submission plugin, following term.toml (its `penalty_method` trait is not
    used: term.toml's [late_penalty] decides).

    nbgrader's AssignLatePenalties creates it for every autograded notebook (its parent, with
    `db_url`, `assignment_id`, `student_id`, `notebook_id` and, once open, `gradebook`). Creating
    it syncs that student's deadline into the gradebook nbgrader grades against (a worker's
    private copy, or the course's), so nbgrader's own `total_seconds_late` is measured against
    term.toml; nbgrader asks `late_submission_penalty` only when it is above 0."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.root = course_root(self.config)
        self.term = load_term(self.root)
        parent = self.parent
        if getattr(parent, "db_url", None) and getattr(parent, "assignment_id", None):
            sync_due_dates(parent.db_url, parent.assignment_id, [parent.student_id], self.root)

    def _max_score(self) -> float:
        parent = self.parent
        return parent.gradebook.find_submission_notebook(
            parent.notebook_id, parent.assignment_id, parent.student_id).max_score

    def late_submission_penalty(self, student_id: str, score: float, total_seconds_late: float):
        max_score = self._max_score() if self.term.penalty_method in UNIT_SECONDS else 0.0
        penalty = penalty_points(self.term, score, max_score, total_seconds_late)
        self.log.info("Late penalty of term.toml (%s): %s late, %s point(s)", self.term.penalty_text(),
                      format_duration(total_seconds_late), penalty)
        return penalty


# --- showing deadlines -------------------------------------------------------------------------------
def _format_in(value: datetime | None, zone: ZoneInfo) -> str:
    if value is None:
        return ""
    if value.tzinfo is None:   # the gradebook's: naive UTC
        value = value.replace(tzinfo=timezone.utc)
    local = value.astimezone(zone)
    text = local.strftime("%Y-%m-%d %H:%M:%S" if local.second else "%Y-%m-%d %H:%M")
    name = local.tzname()
    return f"{text} {name}" if name == zone.key else f"{text} {name} ({zone.key})"


def format_time(value: datetime | None, root: Path = ROOT) -> str:
    """A gradebook time (naive UTC) or an aware one in the course time zone, with the zone
    named: "2027-03-01 23:59 CET (Europe/Zurich)" (seconds only when not 0; "" for None)."""
    return _format_in(value, load_term(root).timezone)


def format_duration(seconds: float) -> str:
    """"1 d 2 h 5 min" (whole minutes; under a minute "40 s")."""
    seconds = math.ceil(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes = seconds // 60
    parts = [(minutes // 1440, "d"), (minutes // 60 % 24, "h"), (minutes % 60, "min")]
    return " ".join(f"{n} {unit}" for n, unit in parts if n)


def late_columns(gb, root: Path, assignment: str, student: str) -> dict:
    """The deadline columns of the instructor report for one submission, from the gradebook `gb`
    (what grading used): {"due": the student's due date (" (extension)" when it is one),
    "submitted": the submission time, "late_by": "" when on time, else "1 d 2 h 5 min"
    (" (within grace)" when the grace period covers it), "penalty": the points taken,
    "final_score": score - penalty as nbgrader exports it (None: no submission)}."""
    from nbgrader.api import MissingEntry

    term = load_term(root)
    zone = term.timezone
    try:
        submission = gb.find_submission(assignment, student)
    except MissingEntry:
        try:
            due = gb.find_assignment(assignment).duedate
        except MissingEntry:
            due = None
        return {"due": _format_in(due, zone), "submitted": "", "late_by": "", "penalty": 0.0, "final_score": None}
    due = submission.duedate
    extended = due is not None and submission.extension is not None
    seconds = submission.total_seconds_late
    late_by = ""
    if seconds > 0:
        late_by = format_duration(seconds) + (" (within grace)" if seconds <= term.grace_minutes * 60 else "")
    penalty = float(submission.late_submission_penalty or 0.0)
    return {"due": _format_in(due, zone) + (" (extension)" if extended else ""),
            "submitted": _format_in(submission.timestamp, zone), "late_by": late_by,
            "penalty": penalty, "final_score": max(0.0, float(submission.score) - penalty)}


# --- the command ---------------------------------------------------------------------------------------
def describe(term: Term, root: Path = ROOT) -> list[str]:
    """term.toml in words: the zone, the penalty, every assignment's due date and extensions."""
    lines = [f"time zone: {term.timezone.key}", f"late penalty: {term.penalty_text()}"]
    for assignment in sorted(set(assignments(root) if (Path(root) / "solutions").is_dir() else []) | set(term.due)):
        due = term.due.get(assignment)
        lines.append(f"{assignment}: " + (f"due {_format_in(due, term.timezone)}" if due else "no due date"))
        for student, own in sorted(term.extensions.get(assignment, {}).items()):
            lines.append(f"  {student}: due {_format_in(own, term.timezone)} (extension)")
    return lines


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description="Check term.toml and print the term's deadlines.")
    parser.parse_args(argv)
    if not term_path(ROOT).is_file():
        print(f"no {TERM_FILE} at the course root: no due dates, no late penalty "
              f"(cp docs/term.example.toml {TERM_FILE} to start one)")
        return 0
    for line in describe(load_term(ROOT), ROOT):   # a TermError exits 1 with its message
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
