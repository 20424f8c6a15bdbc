"""When each student handed in: from a source that can be trusted, not from a zip's build time.

An LMS download's zip entries hold a date and time, but not always the submission's: Canvas's
"Download submissions" adds every file with no time of its own, so its zip library stamps each entry
with the moment the zip was built, and Moodle's entry times are the file's date on its server, only
roughly the upload time. Lateness is therefore taken, in this order, from

1. a submission-times file the instructor exports from the LMS (`collect.py ... --times FILE`):
   - Canvas: the submissions of the assignment from Canvas's API, as JSON
     (`GET /api/v1/courses/<course>/assignments/<assignment>/submissions?per_page=100`: a list of
     objects with `user_id` and `submitted_at`);
   - Moodle: the assignment's grading worksheet (View all submissions → Grading action → Download
     grading worksheet), a CSV with `Identifier` ("Participant 501") and
     `Last modified (submission)`;
   - any CSV with the columns `student_id` and `submitted_at` (ISO 8601; without an offset, a time
     of the course time zone);
2. else Canvas's own LATE mark in the file name, when the zip's times look like a download (all
   equal, or all after the due date): a LATE submission counts as late by the least it can be
   (one second past the due date and the grace period), the others as on time; the report says so;
3. else the zip's entry times, with a warning when they look like a download.
"""

from __future__ import annotations

import csv
import json
from datetime import datetime, timedelta
from pathlib import Path
from zoneinfo import ZoneInfo

#: zip entries this close together count as written at one moment (a zip is built in seconds)
SAME_MOMENT = timedelta(minutes=2)
MOODLE_TIME = "%A, %d %B %Y, %I:%M %p"        # Moodle's English "Monday, 1 March 2027, 11:58 PM"
CANVAS_API = "GET /api/v1/courses/<course>/assignments/<assignment>/submissions?per_page=100"


class TimesError(SystemExit):
    """The submission-times file cannot be used: the message names the file, the line and what would work."""


def _parse(text: str, zone: ZoneInfo, where: str) -> datetime | None:
    text = (text or "").strip()
    if text in ("", "-"):
        return None
    for parse in (lambda t: datetime.fromisoformat(t.replace("Z", "+00:00")),
                  lambda t: datetime.strptime(t, MOODLE_TIME)):
        try:
            when = parse(text)
        except ValueError:
            continue
        return when if when.tzinfo is not None else when.replace(tzinfo=zone)
    raise TimesError(f"{where}: {text!r} is not a time; write ISO 8601 (2027-03-01T23:58:00+01:00, or without "
                     f"the offset in the course time zone) or Moodle's 'Monday, 1 March 2027, 11:58 PM'")


def read_times(path: Path, zone: ZoneInfo) -> dict[str, datetime]:
    """{student id: submission time} of a times file (Canvas API JSON, Moodle worksheet or plain CSV).
    Students without a submission time (Moodle's "-", Canvas's null) are left out."""
    path = Path(path)
    if not path.is_file():
        raise TimesError(f"--times {path}: no such file; export it from the LMS (see docs/INSTRUCTOR.md, "
                         f"'Submission times')")
    text = path.read_text(encoding="utf-8-sig")
    if path.suffix.lower() == ".json":
        try:
            rows = json.loads(text)
        except ValueError as exc:
            raise TimesError(f"--times {path}: not JSON ({exc}); give Canvas's {CANVAS_API} answer") from None
        if not isinstance(rows, list) or not all(isinstance(r, dict) and "user_id" in r for r in rows):
            raise TimesError(f"--times {path}: expected a list of Canvas submissions with user_id and "
                             f"submitted_at ({CANVAS_API})")
        found = {str(r["user_id"]): _parse(r.get("submitted_at") or "", zone, f"{path.name}, user {r['user_id']}")
                 for r in rows}
        return {s: t for s, t in found.items() if t is not None}
    rows = list(csv.DictReader(text.splitlines()))
    header = set(rows[0]) if rows else set()
    if {"Identifier", "Last modified (submission)"} <= header:            # Moodle's grading worksheet
        ids, column = ("Identifier", "Last modified (submission)")
    elif {"student_id", "submitted_at"} <= header:
        ids, column = ("student_id", "submitted_at")
    else:
        raise TimesError(f"--times {path}: the columns are {sorted(header) or 'none'}; expected Moodle's grading "
                         f"worksheet (Identifier, Last modified (submission)) or student_id, submitted_at")
    found = {}
    for line, row in enumerate(rows, start=2):
        student = (row[ids] or "").strip().removeprefix("Participant ").strip()
        when = _parse(row[column], zone, f"{path.name} line {line}")
        if student and when is not None:
            found[student] = when
    return found


def download_warning(times: list[datetime], due: datetime | None) -> str:
    """Why these zip entry times are probably not submission times ("" when they look like uploads)."""
    if len(times) >= 2 and max(times) - min(times) <= SAME_MOMENT:
        return (f"all {len(times)} zip entries carry about the same time ({min(times):%Y-%m-%d %H:%M}), "
                f"the time the LMS built the zip, not the submission times")
    if due is not None and times and min(times) > due:
        return (f"every zip entry is after the due date ({due:%Y-%m-%d %H:%M}): they are probably the "
                f"download's time, not the submission times")
    return ""


def late_mark_time(late: bool, due: datetime | None, grace_minutes: float) -> datetime | None:
    """The time Canvas's LATE mark stands for: just past the due date and grace when late, else none (on time)."""
    if not late or due is None:
        return None
    return due + timedelta(minutes=grace_minutes, seconds=1)


def settle(students: dict[str, dict], layout: str, term, assignment: str,
           trusted: dict[str, datetime] | None, source: str = "") -> str:
    """Decide each student's submission time, in place: `students` is {student id: {"notebooks": [paths],
    "times": {path: zip time}, "late": Canvas's mark, "extras": [report notes]}}. `trusted`: the times
    file's times (or None). Returns the note for the collect report ("" when the zip's times stand)."""
    if trusted is not None:
        for student, one in students.items():
            when = trusted.get(student)
            if when is None:
                one["extras"].append("not in the times file: the zip's time kept")
                continue
            one["times"] = {str(p): when for p in one["notebooks"]}
        return f"note: submission times from {source} (the times file), not from the zip"
    zip_times = [t for one in students.values() for t in one["times"].values()]
    warning = download_warning(zip_times, term.due.get(assignment))
    if not warning:
        return ""
    if layout != "canvas":
        return (f"note: {warning}; lateness will be wrong: collect again with --times and the LMS's submission "
                f"times (Moodle: the grading worksheet; see docs/INSTRUCTOR.md)")
    for student, one in students.items():
        due, _ = term.due_date(assignment, student)
        when = late_mark_time(one["late"], due, term.grace_minutes)
        one["times"] = {str(p): when for p in one["notebooks"]} if when is not None else {}
    return (f"note: {warning}; lateness from Canvas's LATE mark instead: a LATE submission counts as just past "
            f"its due date, the others as on time (for the real lateness collect again with --times and "
            f"Canvas's submissions, {CANVAS_API})")
