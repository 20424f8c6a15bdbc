"""The term's deadlines in one place: `term.toml` at the course root.

    timezone = "Europe/Zurich"            # every time in this file, and every time the scripts print

    [late_penalty]
    method = "per_day"                    # "none" (the default), "zero", "per_day", "per_hour"
    percent = 10                          # per_day / per_hour: percent of the max score per started day / hour
    grace_minutes = 5                     # late by at most this much counts as on time

    [due]
    "02_jacobian_transpose" = "2027-03-01 23:59"

    [extensions."02_jacobian_transpose"]
    alice = "2027-03-03 23:59"            # alice's own due date for this assignment

Without the file there are no due dates and no penalties. Times without a zone are in
`timezone`; a time with an offset ("2027-03-01T23:59+01:00") is taken as written.
`docs/term.example.toml` is a commented example to copy.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from instructor.common import ROOT

TERM_FILE = "term.toml"
PENALTY_METHODS = ("none", "zero", "per_day", "per_hour")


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


def term_path(root: Path = ROOT) -> Path:
    return Path(root) / TERM_FILE


def parse_time(text, zone: ZoneInfo, where: str) -> datetime:
    """An aware datetime from "YYYY-MM-DD HH:MM[:SS]" (in `zone`) or ISO 8601 with an offset."""
    if isinstance(text, datetime):
        value = text
    else:
        try:
            value = datetime.fromisoformat(str(text).strip())
        except ValueError:
            raise TermError(f"term.toml: {where} = {text!r} is not a time; write it as "
                            '"2027-03-01 23:59" (in the course time zone) or "2027-03-01T23:59+01:00"') from None
    return value if value.tzinfo else value.replace(tzinfo=zone)


def load_term(root: Path = ROOT) -> Term:
    """The term of the course at `root` (an empty Term when there is no term.toml)."""
    path = term_path(root)
    if not path.is_file():
        return Term()
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise TermError(f"term.toml cannot be read: {exc}") from None
    try:
        zone = ZoneInfo(str(data.get("timezone", "UTC")))
    except (ZoneInfoNotFoundError, ValueError):
        raise TermError(f"term.toml: timezone = {data.get('timezone')!r} is not a time zone; use an IANA name "
                        'such as "Europe/Zurich" or "America/New_York"') from None
    penalty = data.get("late_penalty", {})
    method = str(penalty.get("method", "none"))
    if method not in PENALTY_METHODS:
        raise TermError(f"term.toml: late_penalty.method = {method!r}; use one of {', '.join(PENALTY_METHODS)}")
    numbers = {}
    for key in ("percent", "grace_minutes"):
        value = penalty.get(key, 0)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or value < 0:
            raise TermError(f"term.toml: late_penalty.{key} = {value!r}; use a number >= 0")
        numbers[key] = float(value)
    if method in ("per_day", "per_hour") and not numbers["percent"]:
        raise TermError(f"term.toml: late_penalty.method = {method!r} needs late_penalty.percent "
                        "(percent of the max score taken per started day or hour), e.g. percent = 10")
    due = {str(a): parse_time(t, zone, f"due.{a}") for a, t in data.get("due", {}).items()}
    extensions = {}
    for assignment, students in data.get("extensions", {}).items():
        if not isinstance(students, dict):
            raise TermError(f"term.toml: extensions.{assignment} must be a table of student = due date")
        extensions[str(assignment)] = {str(s): parse_time(t, zone, f"extensions.{assignment}.{s}")
                                       for s, t in students.items()}
    return Term(zone, method, numbers["percent"], numbers["grace_minutes"], due, extensions)


def utc_naive(value: datetime) -> datetime:
    """How nbgrader's gradebook stores a time: naive, in UTC."""
    from datetime import timezone
    return value.astimezone(timezone.utc).replace(tzinfo=None)


def sync_due_dates(db_url: str, assignment: str, students=(), root: Path = ROOT) -> None:
    """Write term.toml's due date of `assignment` into the gradebook (nbgrader's Assignment.duedate),
    and, for each of `students` with an extension, nbgrader's per-submission extension (their due date
    minus the assignment's), so that nbgrader's own lateness (`total_seconds_late`) is the term's.
    Called before grading (the gradebook must know the assignment and the students)."""
    from nbgrader.api import Gradebook

    term = load_term(root)
    due = term.due.get(assignment)
    own = term.extensions.get(assignment, {})
    if own and due is None:
        raise TermError(f"term.toml: extensions.{assignment} is set but due.{assignment} is not; "
                        f'add the due date, e.g. "{assignment}" = "2027-03-01 23:59" under [due]')
    with Gradebook(db_url) as gb:
        gb.update_or_create_assignment(assignment, duedate=utc_naive(due) if due else None)
        for student in students:
            if student in own:
                gb.update_or_create_submission(assignment, student, extension=own[student] - due)
