"""Deadlines in one place (instructor/term.py): term.toml's time zone, due dates, extensions and
late penalty, applied by real nbgrader.

- term.toml: every TermError names the entry and what would work (bad zone, bad method,
  per_day without percent, bad time, a date without a time, a time the clocks skip or
  repeat, an extension without a due date or before it, unknown entries and assignments);
  `python instructor/term.py` prints the deadlines in the course zone or the error;
  relative extensions ("+2d": same time of day across a DST change, "+36h": real hours);
- sync_due_dates on a real nbgrader gradebook: the due date and each extension (real time,
  across DST), an extension taken out of term.toml removed, no phantom submission;
- penalty_points: none / zero / per_day / per_hour, started units, the grace period, the cap;
- format_time / format_duration: exact strings, the zone named, summer time right;
- a class of assignment 01 (a correct solution, all its points) graded by the real command,
  `instructor/grade_class.py NN`: on time -> no penalty; 30 h late, per_day 10 % -> 20 % of the
  max taken; within grace -> none; an extension honoured (27 days late against the due date,
  on time against the extension, across the DST change); an extension for a student who never
  submitted creates nothing. Then the extension is taken out of term.toml and the same command
  run again: it is removed, that student is regraded (the penalty capped at the score), the
  others keep their grades. The penalty is in the gradebook and in nbgrader's CSV export
  (`instructor/export_grades.py`); `late_columns` gives exact strings;
- plain `nbgrader autograde` (the CLI alone, after `instructor/collect.py` with timestamp.txt)
  follows term.toml too ("zero": the late notebook scores 0; the integration tier, like the class above);
- term.toml is not git-ignored (course configuration) and never reaches the student release.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import textwrap
from datetime import datetime, timedelta, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

import nbformat
import pytest

from conftest import REPO, copy_course, read, release_path, solution_path, solved
from notebook_points import total_of

from instructor.term import (CourseLatePenalty, Term, TermError, format_duration, format_time, late_columns,
                             load_term, penalty_points, sync_due_dates)

A = "01_interaction_control"
MAX = total_of(A)                          # points of assignment 01, its nbgrader metadata (a correct solution gets them all)
ZURICH = ZoneInfo("Europe/Zurich")
BIN = Path(sys.executable).parent


def write_term(root: Path, text: str) -> None:
    (root / "term.toml").write_text(textwrap.dedent(text), encoding="utf-8")


@pytest.fixture(scope="module")
def term_root(tmp_path_factory) -> Path:
    """A course root to read term.toml files in (only solutions/ matters: the assignment names)."""
    root = tmp_path_factory.mktemp("term")
    (root / "solutions").symlink_to(REPO / "solutions")
    return root


# --- term.toml: what is refused, and how ------------------------------------------------------
BAD_TERMS = {
    "bad zone": ('timezone = "Mars/Olympus_Mons"',
                 ["timezone = 'Mars/Olympus_Mons' is not a time zone", '"Europe/Zurich"']),
    "zone not a string": ("timezone = 1", ["timezone = 1 is not a time zone"]),
    "bad method": ('[late_penalty]\nmethod = "linear"',
                   ["late_penalty.method = 'linear'", "'none', 'zero', 'per_day', 'per_hour'"]),
    "per_day without percent": ('[late_penalty]\nmethod = "per_day"',
                                ["late_penalty.method = 'per_day' needs late_penalty.percent", "percent = 10"]),
    "per_hour without percent": ('[late_penalty]\nmethod = "per_hour"\npercent = 0',
                                 ["needs late_penalty.percent", "per started hour"]),
    "percent over 100": ('[late_penalty]\nmethod = "per_hour"\npercent = 150',
                         ["late_penalty.percent = 150", "from 0 to 100"]),
    "negative grace": ('[late_penalty]\ngrace_minutes = -5', ["late_penalty.grace_minutes = -5", ">= 0"]),
    "unknown penalty entry": ('[late_penalty]\nmetod = "zero"',
                              ["late_penalty.metod is not an entry", "method, percent, grace_minutes"]),
    "unknown entry": ('timezon = "Europe/Zurich"', ["timezon is not an entry", "timezone, [late_penalty]"]),
    "bad time": (f'[due]\n"{A}" = "March 1st, midnight"',
                 [f"due.{A} = 'March 1st, midnight' is not a time", '"2027-03-01 23:59"', "+01:00"]),
    "date without time": (f'[due]\n"{A}" = "2027-03-01"',
                          [f"due.{A} = '2027-03-01' is a day without a time of day", '"2027-03-01 23:59"']),
    "TOML date without time": (f'[due]\n"{A}" = 2027-03-01',
                               [f"due.{A} = '2027-03-01' is a day without a time of day"]),
    "time the clocks skip": (f'timezone = "Europe/Zurich"\n[due]\n"{A}" = "2027-03-28 02:30"',
                             [f"due.{A} = '2027-03-28 02:30' does not exist in Europe/Zurich", "with its offset"]),
    "time the clocks repeat": (f'timezone = "Europe/Zurich"\n[due]\n"{A}" = "2027-10-31 02:30"',
                               [f"due.{A} = '2027-10-31 02:30' happens twice in Europe/Zurich",
                                '"2027-10-31T02:30+02:00" (the first)', '"2027-10-31T02:30+01:00" (the second)']),
    "unknown assignment": ('[due]\n"01_interaction" = "2027-03-01 23:59"',
                           ["[due] names '01_interaction', which is not an assignment", A]),
    "extension without due date": (f'[extensions."{A}"]\nalice = "2027-03-03 23:59"',
                                   [f"extensions.{A}.alice is an extension but due.{A} is not set",
                                    f'"{A}" = "2027-03-01 23:59"']),
    "extension before the due date": (f'timezone = "Europe/Zurich"\n[due]\n"{A}" = "2027-03-01 23:59"\n'
                                      f'[extensions."{A}"]\nalice = "2027-02-28 23:59"',
                                      [f"extensions.{A}.alice = '2027-02-28 23:59' is before due.{A}",
                                       "2027-03-01 23:59 CET (Europe/Zurich)", "a later due date"]),
    "bad relative extension": (f'[due]\n"{A}" = "2027-03-01 23:59"\n[extensions."{A}"]\nalice = "+2 weeks"',
                               [f"extensions.{A}.alice = '+2 weeks' is not a relative extension",
                                '"+2d", "+36h" or "+1d 12h"']),
    "extensions not a table": (f'extensions = "{A}"\n[due]\n"{A}" = "2027-03-01 23:59"',
                               ["extensions must be a table"]),
    "an entry below a table": ('[late_penalty]\nmethod = "zero"\n[due]\ntimezone = "Europe/Zurich"',
                               ["[due] names 'timezone', which is not an assignment",
                                "below a [table] header belongs to that table: move it above the first one"]),
    "extension of an assignment not a table": (f'[due]\n"{A}" = "2027-03-01 23:59"\n[extensions]\n"{A}" = "alice"',
                                               [f"extensions.{A} must be a table of student = due date"]),
    "not TOML": ('timezone = Europe/Zurich', ["term.toml cannot be read", "docs/term.example.toml"]),
}


@pytest.mark.parametrize("case", list(BAD_TERMS))
def test_term_errors_name_the_entry_and_what_works(term_root, case):
    text, expected = BAD_TERMS[case]
    write_term(term_root, text)
    with pytest.raises(TermError) as error:
        load_term(term_root)
    message = str(error.value)
    for part in expected:
        assert part in message, f"{case}: {part!r} not in {message!r}"


def test_no_term_file_means_no_deadlines(tmp_path):
    term = load_term(tmp_path)
    assert term == Term() and term.penalty_method == "none" and term.due == {} and term.timezone.key == "UTC"


def test_the_example_term_loads(term_root):
    shutil.copy(REPO / "docs" / "term.example.toml", term_root / "term.toml")
    term = load_term(term_root)
    assert (term.timezone.key, term.penalty_method, term.percent, term.grace_minutes) == ("Europe/Zurich", "per_day",
                                                                                          10, 5)
    assert term.due[A] == datetime(2027, 3, 1, 23, 59, tzinfo=ZURICH)
    assert set(term.extensions["02_jacobian_transpose"]) == {"alice", "bob"}


def test_times_with_an_offset_are_taken_as_written(term_root):
    write_term(term_root, f'''
        timezone = "Europe/Zurich"
        [due]
        "{A}" = "2027-03-01T23:59+00:00"
        "02_jacobian_transpose" = 2027-03-15T12:00:00
    ''')
    term = load_term(term_root)
    assert term.due[A] == datetime(2027, 3, 1, 23, 59, tzinfo=timezone.utc)
    assert term.due["02_jacobian_transpose"] == datetime(2027, 3, 15, 12, 0, tzinfo=ZURICH)   # a TOML local time


def test_relative_extensions_across_the_dst_change(term_root):
    """Summer time starts in Zurich on 2027-03-28: "+2d" keeps the time of day (47 real hours),
    "+36h" is 36 real hours, "+1d 12h" a day then 12 hours."""
    write_term(term_root, f'''
        timezone = "Europe/Zurich"
        [due]
        "{A}" = "2027-03-27 12:00"
        [extensions."{A}"]
        days = "+2d"
        hours = "+36h"
        both = "+1d 12h"
    ''')
    term = load_term(term_root)
    own, due = term.extensions[A], term.due[A]
    assert own["days"].astimezone(ZURICH).strftime("%Y-%m-%d %H:%M %Z") == "2027-03-29 12:00 CEST"
    assert own["days"].astimezone(timezone.utc) - due.astimezone(timezone.utc) == timedelta(hours=47)
    assert own["hours"].astimezone(timezone.utc) - due.astimezone(timezone.utc) == timedelta(hours=36)
    assert own["both"].astimezone(ZURICH).strftime("%Y-%m-%d %H:%M %Z") == "2027-03-29 00:00 CEST"
    assert term.due_date(A, "days") == (own["days"], True) and term.due_date(A, "nobody") == (due, False)


# --- the gradebook: sync_due_dates ---------------------------------------------------------------
def test_sync_due_dates_writes_removes_and_creates_nothing(term_root, tmp_path):
    from nbgrader.api import Gradebook, MissingEntry

    url = f"sqlite:///{tmp_path / 'gradebook.db'}"
    with Gradebook(url) as gb:
        gb.add_assignment(A)
        for student in ("alice", "bob", "carol"):
            gb.add_student(student)
        gb.add_submission(A, "alice", timestamp="2027-03-29T12:30:00+02:00")   # 30 min after her extension
        gb.add_submission(A, "bob", timestamp="2027-03-28T22:00:00+02:00")     # within his 36 h
    write_term(term_root, f'''
        timezone = "Europe/Zurich"
        [due]
        "{A}" = "2027-03-27 12:00"
        [extensions."{A}"]
        alice = "2027-03-29 12:00"
        bob = "+36h"
        carol = "+2d"
        dave = "+2d"
    ''')
    sync_due_dates(url, A, root=term_root)
    with Gradebook(url) as gb:
        assert gb.find_assignment(A).duedate == datetime(2027, 3, 27, 11, 0)          # naive UTC
        alice, bob = gb.find_submission(A, "alice"), gb.find_submission(A, "bob")
        assert alice.extension == timedelta(hours=47)       # real time across the DST change, not 48 h
        assert alice.duedate == datetime(2027, 3, 29, 10, 0) and alice.total_seconds_late == 1800
        assert bob.extension == timedelta(hours=36) and bob.total_seconds_late == 0
        for student in ("carol", "dave"):                   # no submission in the gradebook: none made
            with pytest.raises(MissingEntry):
                gb.find_submission(A, student)
        assert sorted(s.id for s in gb.students) == ["alice", "bob", "carol"]

    write_term(term_root, f'''
        timezone = "Europe/Zurich"
        [due]
        "{A}" = "2027-03-27 12:00"
        [extensions."{A}"]
        alice = "2027-03-29 12:00"
    ''')
    sync_due_dates(url, A, ["alice"], root=term_root)       # only alice's: bob keeps his for now
    with Gradebook(url) as gb:
        assert gb.find_submission(A, "bob").extension == timedelta(hours=36)
    sync_due_dates(url, A, root=term_root)                  # everyone's: bob's extension is taken away
    with Gradebook(url) as gb:
        bob = gb.find_submission(A, "bob")
        assert bob.extension is None and bob.total_seconds_late == 33 * 3600
        assert gb.find_submission(A, "alice").extension == timedelta(hours=47)

    (term_root / "term.toml").unlink()                      # no term.toml: no due dates at all
    sync_due_dates(url, A, root=term_root)
    with Gradebook(url) as gb:
        assert gb.find_assignment(A).duedate is None
        assert [gb.find_submission(A, s).extension for s in ("alice", "bob")] == [None, None]
        with pytest.raises(MissingEntry, match="does not know '02_jacobian_transpose' yet"):
            sync_due_dates(url, "02_jacobian_transpose", root=term_root)
        assert [a.name for a in gb.assignments] == [A]     # and it did not create it


# --- the penalty ----------------------------------------------------------------------------------
def test_penalty_points():
    per_day = Term(penalty_method="per_day", percent=10, grace_minutes=5)
    per_hour = Term(penalty_method="per_hour", percent=5)
    hour, day = 3600, 86400
    assert penalty_points(Term(), 5, 5, 10 * day) is None                       # "none"
    assert penalty_points(per_day, 5, 5, 0) is None                             # on time
    assert penalty_points(per_day, 5, 5, 5 * 60) == 0.0                         # within grace (inclusive)
    assert penalty_points(per_day, 5, 5, 5 * 60 + 1) == 0.5                     # a started day
    assert penalty_points(per_day, 5, 5, day) == 0.5
    assert penalty_points(per_day, 5, 5, 30 * hour) == 1.0                      # 2 started days = 20 %
    assert penalty_points(per_day, 3, 5, 30 * hour) == 1.0                      # of the max, not of the score
    assert penalty_points(per_day, 0.4, 5, 30 * hour) == 0.4                    # never more than the score
    assert penalty_points(per_hour, 4, 5, 90 * 60) == 0.5                       # 2 started hours x 5 % of 5
    assert penalty_points(Term(penalty_method="zero"), 4.5, 5, 1) == 4.5        # "zero": the whole score
    assert penalty_points(Term(penalty_method="zero", grace_minutes=1), 4.5, 5, 59) == 0.0


def test_the_plugin_reads_the_method_from_term_toml(term_root):
    from traitlets.config import Config

    write_term(term_root, '[late_penalty]\nmethod = "zero"\n')
    config = Config()
    config.CourseDirectory.root = str(term_root)
    plugin = CourseLatePenalty(config=config)      # no parent: nothing to sync
    assert plugin.root == term_root and plugin.term.penalty_method == "zero"
    assert plugin.late_submission_penalty("alice", 4.0, 120) == 4.0


# --- showing times ------------------------------------------------------------------------------------
def test_format_time_names_the_zone_and_knows_summer_time(term_root):
    write_term(term_root, 'timezone = "Europe/Zurich"\n')
    assert format_time(datetime(2027, 3, 1, 22, 59), term_root) == "2027-03-01 23:59 CET (Europe/Zurich)"
    assert format_time(datetime(2027, 3, 29, 10, 0), term_root) == "2027-03-29 12:00 CEST (Europe/Zurich)"
    assert format_time(datetime(2027, 10, 31, 0, 30), term_root) == "2027-10-31 02:30 CEST (Europe/Zurich)"
    assert format_time(datetime(2027, 10, 31, 1, 30), term_root) == "2027-10-31 02:30 CET (Europe/Zurich)"
    aware = datetime(2027, 3, 1, 17, 59, 30, tzinfo=ZoneInfo("America/New_York"))
    assert format_time(aware, term_root) == "2027-03-01 23:59:30 CET (Europe/Zurich)"
    assert format_time(None, term_root) == ""
    write_term(term_root, 'timezone = "America/New_York"\n')
    assert format_time(datetime(2027, 3, 1, 22, 59), term_root) == "2027-03-01 17:59 EST (America/New_York)"
    assert format_time(datetime(2027, 7, 1, 22, 59), term_root) == "2027-07-01 18:59 EDT (America/New_York)"
    (term_root / "term.toml").unlink()
    assert format_time(datetime(2027, 3, 1, 22, 59), term_root) == "2027-03-01 22:59 UTC"


def test_format_duration():
    assert format_duration(30 * 3600) == "1 d 6 h"
    assert format_duration(26 * 3600 + 5 * 60 + 59) == "1 d 2 h 5 min"
    assert format_duration(3 * 60) == "3 min"
    assert format_duration(2 * 86400 + 60) == "2 d 1 min"
    assert format_duration(40) == "40 s" and format_duration(0.3) == "1 s"


# --- term.toml in git, not in the release -------------------------------------------------------------------
def test_term_toml_is_course_configuration_not_a_release_file(tmp_path):
    from instructor.release import build

    ignored = subprocess.run(["git", "check-ignore", "-q", "term.toml"], cwd=REPO)
    assert ignored.returncode == 1, "term.toml is git-ignored: it is course configuration and belongs in git"
    root = tmp_path / "course"
    root.mkdir()
    for name in ("solutions", "notebooks", "course_lib", "jupyter", "tests"):
        (root / name).symlink_to(REPO / name)
    write_term(root, f'timezone = "Europe/Zurich"\n[due]\n"{A}" = "2027-03-01 23:59"\n'
                     f'[extensions."{A}"]\nstudent_with_an_extension = "+2d"\n')
    out = build(tmp_path / "release", [A], root=root)
    files = [p for p in out.rglob("*") if p.is_file()]
    assert files and not [p for p in files if p.name == "term.toml"]
    assert not [p for p in files if b"student_with_an_extension" in p.read_bytes()]


# --- the term's CLI ------------------------------------------------------------------------------------------------
def test_term_command_prints_the_deadlines_or_the_error(tmp_path, monkeypatch, capsys):
    """The deadlines through the command as typed (`python instructor/term.py`, a subprocess: it imports
    nbgrader, seconds); no term.toml and a bad one through its `main` in this process, on the same course."""
    import instructor.term as term_module

    root = copy_course(tmp_path / "course")
    monkeypatch.setattr(term_module, "ROOT", root)
    assert term_module.main([]) == 0
    assert "no term.toml at the course root: no due dates, no late penalty" in capsys.readouterr().out
    shutil.copy(REPO / "docs" / "term.example.toml", root / "term.toml")
    result = subprocess.run([sys.executable, "instructor/term.py"], cwd=root, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[:2] == ["time zone: Europe/Zurich",
                         "late penalty: 10 % of a notebook's max score per started day late (never more than its "
                         "score); late by up to 5 min counts as on time"]
    assert f"{A}: due 2027-03-01 23:59 CET (Europe/Zurich)" in lines
    assert "  bob: due 2027-03-17 23:59 CET (Europe/Zurich) (extension)" in lines
    assert "03_impedance_control: no due date" in lines
    write_term(root, '[late_penalty]\nmethod = "per_week"\n')
    with pytest.raises(SystemExit) as error:     # a TermError: the command exits 1 with it on stderr
        term_module.main([])
    assert isinstance(error.value, TermError) and isinstance(error.value.code, str)   # exit status 1
    assert "term.toml: late_penalty.method = 'per_week'; use one of" in str(error.value.code)


# --- a class graded by the real command ------------------------------------------------------------------------------
DUE = "2027-03-01 23:59"                        # CET (UTC+1)
TERM = f'''
    timezone = "Europe/Zurich"
    [late_penalty]
    method = "per_day"
    percent = 10
    grace_minutes = 5
    [due]
    "{A}" = "{DUE}"
    [extensions."{A}"]
    ext = "2027-03-29 12:00"                   # CEST: after summer time starts (2027-03-28)
    ghost = "+2d"                              # never submits
'''
#: student -> timestamp.txt (ISO, with an offset)
SUBMITTED = {
    "ontime": "2027-03-01T23:00:00+01:00",
    "late30h": "2027-03-03T05:59:00+01:00",     # 30 h late: 2 started days
    "grace": "2027-03-02T00:02:00+01:00",       # 3 min late, grace 5 min
    "ext": "2027-03-29T11:30:00+02:00",         # 27 days late, but 30 min before the extension
}


def place_class(root: Path, submitted: dict) -> None:
    notebook = solved(read(release_path(A, root)), read(solution_path(A, root)))
    for student, stamp in submitted.items():
        folder = root / "grading" / "submitted" / student / A
        folder.mkdir(parents=True, exist_ok=True)
        nbformat.write(notebook, str(folder / f"{A}.ipynb"))
        (folder / "timestamp.txt").write_text(stamp + "\n")


def observe(root: Path, students) -> dict:
    """What grading left: per student the gradebook's submission (or None), late_columns, and
    the row of `instructor/export_grades.py` (nbgrader's CSV export)."""
    from nbgrader.api import Gradebook, MissingEntry

    from instructor.common import load_config

    result = subprocess.run([sys.executable, "instructor/export_grades.py"], cwd=root, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    with open(root / "grading" / "grades.csv", newline="") as f:
        exported = {row["student_id"]: row for row in csv.DictReader(f) if row["assignment"] == A}
    report = root / "grading" / "reports" / "report.json"     # plain nbgrader writes none
    reported = {row["student"]: row for row in json.loads(report.read_text())
                if row["assignment"] == A} if report.is_file() else {}
    out = {}
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        for student in students:
            try:
                sub = gb.find_submission(A, student)
            except MissingEntry:
                row = None
            else:
                row = {"score": sub.score, "penalty": sub.late_submission_penalty, "extension": sub.extension,
                       "notebook_penalties": [nb.late_submission_penalty for nb in sub.notebooks]}
            out[student] = {"gradebook": row, "columns": late_columns(gb, root, A, student),
                            "export": exported.get(student), "report": reported.get(student)}
        out["known students"] = sorted(s.id for s in gb.students)
    return out


def run(root: Path, *command: str) -> str:
    """`command` run from the course root as the instructor types it (.venv/bin/python, .venv/bin/nbgrader)."""
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    program = [str(BIN / "nbgrader")] if command[0] == "nbgrader" else [sys.executable, command[0]]
    result = subprocess.run([*program, *command[1:]], cwd=root, env=env, capture_output=True, text=True,
                            timeout=1200)
    assert result.returncode == 0, f"{' '.join(command)}:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    """The class graded by `instructor/grade_class.py NN` under TERM, then (after `observe`) ext's
    extension taken out of term.toml and the same command run again."""
    root = copy_course(tmp_path_factory.mktemp("deadlines") / "course")
    write_term(root, TERM)
    place_class(root, SUBMITTED)
    run(root, "instructor/grade_class.py", A)
    first = observe(root, [*SUBMITTED, "ghost"])
    write_term(root, TERM.replace('    ext = "2027-03-29 12:00"', '    # ext: extension taken out'))
    printed = run(root, "instructor/grade_class.py", A)
    return first, observe(root, [*SUBMITTED, "ghost"]), printed


def test_on_time_no_penalty(graded_class):
    seen = graded_class[0]["ontime"]
    assert seen["gradebook"]["score"] == MAX and seen["gradebook"]["penalty"] == 0
    assert seen["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)",
                               "submitted": "2027-03-01 23:00 CET (Europe/Zurich)",
                               "late_by": "", "penalty": 0.0, "final_score": MAX}


def test_30_hours_late_per_day_10_percent_takes_20_percent(graded_class):
    seen = graded_class[0]["late30h"]
    assert seen["gradebook"]["score"] == MAX and seen["gradebook"]["penalty"] == pytest.approx(0.2 * MAX)
    assert seen["gradebook"]["notebook_penalties"] == [pytest.approx(0.2 * MAX)]
    assert seen["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)",
                               "submitted": "2027-03-03 05:59 CET (Europe/Zurich)",
                               "late_by": "1 d 6 h", "penalty": pytest.approx(0.2 * MAX), "final_score": pytest.approx(0.8 * MAX)}
    export = seen["export"]     # nbgrader's CsvExportPlugin: the same penalty, the same final score
    assert float(export["raw_score"]) == MAX and float(export["late_submission_penalty"]) == pytest.approx(0.2 * MAX)
    assert float(export["score"]) == pytest.approx(4.0) == seen["columns"]["final_score"]
    assert export["duedate"] == "2027-03-01 22:59:00" and export["timestamp"] == "2027-03-03 04:59:00"   # UTC


def test_the_report_shows_the_deadline_columns(graded_class):
    """grade_class.py's report (grading/reports/report.json) has late_columns' values, for the late
    student, the student with an extension and the one on time."""
    for student in ("late30h", "ext", "ontime", "grace"):
        seen = graded_class[0][student]
        row = {k: seen["report"][k] for k in ("due", "submitted", "late_by", "penalty", "final_score")}
        assert row == seen["columns"], student
    assert graded_class[0]["late30h"]["report"]["late_by"] == "1 d 6 h"
    assert graded_class[0]["late30h"]["report"]["final_score"] == pytest.approx(4.0)


def test_within_grace_no_penalty(graded_class):
    seen = graded_class[0]["grace"]
    assert seen["gradebook"]["penalty"] == 0 and seen["columns"]["penalty"] == 0.0
    assert seen["columns"]["late_by"] == "3 min (within grace)" and seen["columns"]["final_score"] == MAX
    assert float(seen["export"]["score"]) == MAX


def test_an_extension_is_honoured(graded_class):
    seen = graded_class[0]["ext"]
    assert seen["gradebook"]["extension"] == timedelta(days=27, hours=11, minutes=1)   # real time, across DST
    assert seen["gradebook"]["penalty"] == 0 and float(seen["export"]["score"]) == MAX
    assert seen["columns"] == {"due": "2027-03-29 12:00 CEST (Europe/Zurich) (extension)",
                               "submitted": "2027-03-29 11:30 CEST (Europe/Zurich)",
                               "late_by": "", "penalty": 0.0, "final_score": MAX}


def test_an_extension_of_a_student_without_submission_creates_nothing(graded_class):
    for seen in graded_class[:2]:
        assert seen["ghost"]["gradebook"] is None and seen["ghost"]["export"] is None
        assert "ghost" not in seen["known students"]
        assert seen["ghost"]["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)", "submitted": "",
                                            "late_by": "", "penalty": 0.0, "final_score": None}


def test_a_removed_extension_is_removed_and_regraded(graded_class):
    """Taken out of term.toml: the next run of the command regrades ext against the due date:
    28 started days late, 280 % of the max, capped at the score."""
    seen = graded_class[1]["ext"]
    assert seen["gradebook"]["extension"] is None and seen["gradebook"]["penalty"] == MAX
    assert seen["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)",
                               "submitted": "2027-03-29 11:30 CEST (Europe/Zurich)",
                               "late_by": "27 d 10 h 31 min", "penalty": MAX, "final_score": 0.0}
    assert float(seen["export"]["late_submission_penalty"]) == MAX and float(seen["export"]["score"]) == 0.0


def test_only_the_student_whose_deadline_changed_is_regraded(graded_class):
    first, second, printed = graded_class
    assert f"{A}: the due date or late penalty (term.toml) of 1 student(s) changed since they were graded: " \
           "regrading them" in printed
    assert f"[1/1] {A} ext: graded" in printed, printed
    for student in ("ontime", "late30h", "grace"):
        assert second[student] == first[student]


# --- plain `nbgrader autograde` ------------------------------------------------------------------------------------
@pytest.mark.integration        # it grades through nbgrader (a subprocess), with no grading fixture to say so
def test_plain_nbgrader_autograde_follows_term_toml(tmp_path):
    """Collected with instructor/collect.py (timestamp.txt beside each notebook), graded by the
    nbgrader CLI alone (no sync beforehand) under "zero"."""
    from graded_class import prepared_course

    root = prepared_course(tmp_path / "course", [A])
    write_term(root, f'''
        timezone = "Europe/Zurich"
        [late_penalty]
        method = "zero"
        [due]
        "{A}" = "{DUE}"
    ''')
    notebook = solved(read(release_path(A, root)), read(solution_path(A, root)))
    stamps = {"ontime": "2027-03-01T23:59:00+01:00",           # at the due minute: on time
              "late": "2027-03-02T00:00:01+01:00"}              # a minute and a second late
    for student, stamp in stamps.items():
        folder = tmp_path / "incoming" / student
        folder.mkdir(parents=True)
        nbformat.write(notebook, str(folder / f"{A}.ipynb"))
        (folder / "timestamp.txt").write_text(stamp + "\n")
    run(root, "instructor/collect.py", A, str(tmp_path / "incoming"))
    run(root, "nbgrader", "autograde", A)
    seen = observe(root, list(stamps))
    assert seen["ontime"]["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)",
                                         "submitted": "2027-03-01 23:59 CET (Europe/Zurich)",
                                         "late_by": "", "penalty": 0.0, "final_score": MAX}
    assert seen["late"]["columns"] == {"due": "2027-03-01 23:59 CET (Europe/Zurich)",
                                       "submitted": "2027-03-02 00:00:01 CET (Europe/Zurich)",
                                       "late_by": "1 min", "penalty": MAX, "final_score": 0.0}
    assert seen["late"]["gradebook"]["score"] == MAX     # the raw score stays; the penalty takes it all
    assert [float(seen[s]["export"]["score"]) for s in ("ontime", "late")] == [MAX, 0.0]
