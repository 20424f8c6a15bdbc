"""The one description of grading state on disk, and of what counts as a failed student.

Every instructor script (grade_class.py, autograde.py, report.py) reads and writes
grading state through these functions only:

    grading/downloaded/<NN>/                        an LMS zip, for nbgrader zip_collect
    grading/submitted/<student>/<NN>/               what the student handed in
    grading/autograded/<student>/<NN>/              nbgrader's executed copy
    grading/feedback/<student>/<NN>/*.html          the feedback pages
    grading/grades.csv                              nbgrader's export of the gradebook
    grading/.grade_class/lock                       one instructor command that writes at a time
    grading/backups/gradebook-<time>.db             the gradebook as it was before each grading run
    grading/.grade_class/<NN>/<student>.json        the marker: hash of the graded submission,
                                                    status, seconds, worker, when (graded_at), the
                                                    assignment's version and the student's deadline
                                                    it was graded against, the earlier submissions
                                                    (history), the manual grades given to an earlier
                                                    submission (stale_manual, cleared_manual)
    grading/.grade_class/<NN>/work/                 gradebook snapshot and private copies
    grading/.grade_class/generated/<NN>.json        solutions/<NN> as last found consistent with the
                                                    gradebook (instructor/regenerate.py)
    grading/reports/logs/<NN>/<student>.log         nbgrader's log of that student
    grading/reports/<NN>_autograde.csv              the short table (student, score, status, review)
    grading/reports/report.csv, report.json         the instructor report

What a grade depends on, besides the submission, is recorded with it, so that a plain
re-run regrades what became stale: the assignment's *version* (`assignment_version`: the
cells and points nbgrader grades from, as the gradebook holds them, and solutions/NN's
other files) and the student's *deadline* (`deadline_of`: due date with extension, and
term.toml's late penalty). A resubmission is graded over the earlier one; the marker keeps
the earlier ones (`submission_notes`) and the manual grades that were given to them and
still count (`stale_manual_notes`).

and the failure rules: a student whose grading took longer than the limit, whose
kernel or grader died, or whom nbgrader could not grade is `FAILED: <why>`; a cell
that raised a timeout error timed out; a cell that raised anything but a failed
check or a stub crashed.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import sqlite3
import sys
import time
from pathlib import Path

from instructor.common import ROOT

GRADED = "graded"
FAILED = "FAILED"
NEEDS_MANUAL = "graded, needs manual grading"
#: What the checks print (or raise) when they refuse points because something was tampered with.
FLAGGED = "Flagged for review"
#: Exceptions of a cell interrupted at the cell timeout.
TIMEOUT_ERRORS = frozenset({"CellTimeoutError", "KeyboardInterrupt", "TimeoutError"})
#: Exceptions of a cell that simply lost its points: a failed check (course_lib.checks raises
#: CheckFailed, an AssertionError), a stub left in place.
EXPECTED_ERRORS = frozenset({"AssertionError", "CheckFailed", "NotImplementedError"})
_KERNEL_DIED_IN_LOG = ("DeadKernelError", "Kernel died", "kernel died")


# --- paths ---------------------------------------------------------------------------------
def grading_dir(root: Path = ROOT) -> Path:
    """grading/ (git-ignored): everything grading writes, the gradebook included."""
    return Path(root) / "grading"


def submitted_dir(root: Path, assignment: str, student: str) -> Path:
    return grading_dir(root) / "submitted" / student / assignment


def autograded_dir(root: Path, assignment: str, student: str) -> Path:
    return grading_dir(root) / "autograded" / student / assignment


def submitted_students(assignment: str, root: Path = ROOT) -> list[str]:
    """The students with a folder grading/submitted/<student>/<assignment>/."""
    submitted = grading_dir(root) / "submitted"
    if not submitted.is_dir():
        return []
    return sorted(p.name for p in submitted.iterdir() if (p / assignment).is_dir())


def submitted_notebooks(root: Path, assignment: str, student: str) -> list[Path]:
    return sorted(submitted_dir(root, assignment, student).glob("*.ipynb"))


def autograded_notebooks(root: Path, assignment: str, student: str) -> list[Path]:
    return sorted(autograded_dir(root, assignment, student).glob("*.ipynb"))


def downloaded_dir(root: Path, assignment: str) -> Path:
    """Where an LMS download is unpacked for `nbgrader zip_collect`."""
    return grading_dir(root) / "downloaded" / assignment


def feedback_pages(root: Path, assignment: str) -> list[Path]:
    """grading/feedback/<student>/<assignment>/*.html"""
    return sorted((grading_dir(root) / "feedback").glob(f"*/{assignment}/*.html"))


def grades_csv_path(root: Path = ROOT) -> Path:
    return grading_dir(root) / "grades.csv"


def lock_path(root: Path) -> Path:
    return grading_dir(root) / ".grade_class" / "lock"


def gradebook_path(root: Path = ROOT) -> Path:
    return grading_dir(root) / "gradebook.db"


def backups_dir(root: Path = ROOT) -> Path:
    return grading_dir(root) / "backups"


# --- one instructor command that writes at a time ------------------------------------------
_HELD: dict[str, list] = {}   # lock file -> [open file, depth]: re-entrant within one process


@contextlib.contextmanager
def instructor_lock(root: Path, command: str = ""):
    """Hold the course's one lock for instructor commands that write grading state
    (collect, grade_class, autograde, feedback, report, export); SystemExit naming the
    command that holds it. Re-entrant: a command may call another inside."""
    path = lock_path(Path(root).resolve())
    key = str(path)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    held = open(path, "a+")
    try:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        held.seek(0)
        who = held.read().strip() or "another instructor command"
        held.close()
        raise SystemExit(f"another instructor command is writing this course's grading state ({who}); "
                         "wait for it to finish") from None
    held.seek(0)
    held.truncate()
    held.write(f"{command or Path(sys.argv[0]).name} (pid {os.getpid()}, since {time.strftime('%H:%M:%S')})\n")
    held.flush()
    _HELD[key] = [held, 1]
    try:
        yield
    finally:
        del _HELD[key]
        held.close()


# --- the gradebook: corrupt, backed up ------------------------------------------------------
def gradebook_problem(db: Path) -> str:
    """'' when the sqlite file can be read (or does not exist yet), else what is wrong with it."""
    db = Path(db)
    if not db.exists():
        return ""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            result = con.execute("pragma quick_check").fetchone()
            con.execute("select count(*) from sqlite_master").fetchone()
        finally:
            con.close()
    except sqlite3.Error as exc:
        return str(exc)
    return "" if result and result[0] == "ok" else f"integrity check: {result[0] if result else 'no answer'}"


def latest_backup(root: Path = ROOT) -> Path | None:
    backups = sorted(backups_dir(root).glob("gradebook-*.db"))
    return backups[-1] if backups else None


def check_gradebook(root: Path = ROOT, db: Path | None = None) -> None:
    """SystemExit with ONE line when the gradebook is damaged: how to restore the backup."""
    db = Path(db) if db else gradebook_path(root)
    why = gradebook_problem(db)
    if not why:
        return
    backup = latest_backup(root)
    how = (f"restore the automatic backup taken before the last grading run: cp {backup} {db}" if backup else
           f"no backup exists: move it away (mv {db} {db}.damaged) and regrade everyone with --force")
    raise SystemExit(f"the gradebook {db} is damaged ({why.splitlines()[0][:120]}); {how}")


def db_file(db_url: str) -> Path:
    """The sqlite file of a gradebook URL ("sqlite:///<path>", the only kind the course uses)."""
    if not db_url.startswith("sqlite:///"):
        raise SystemExit(f"only sqlite gradebooks are supported (CourseDirectory.db_url), got {db_url}")
    return Path(db_url[len("sqlite:///"):])


def copy_db(src: Path, dest: Path) -> Path:
    """Copy the sqlite database `src` into `dest` with sqlite's backup API: a consistent copy even
    while `src` is open elsewhere (src is only read). `dest` (and its folder) is created if needed,
    else overwritten in place, so the same call restores a gradebook from a copy (with nbgrader's
    connections to it closed); a `dest` that is not a database at all (overwritten with junk) is
    replaced. The gradebook snapshot, the backups and the integrity copy use it."""
    src, dest = Path(src), Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    source = sqlite3.connect(f"{src.resolve().as_uri()}?mode=ro", uri=True)
    try:
        try:
            _backup(source, dest)
        except sqlite3.DatabaseError:
            if not dest.exists() or not gradebook_problem(dest) or gradebook_problem(src):
                raise
            dest.unlink()
            _backup(source, dest)
    finally:
        source.close()
    return dest


def _backup(source, dest: Path) -> None:
    target = sqlite3.connect(str(dest))
    try:
        with target:
            source.backup(target)
    finally:
        target.close()


def backup_gradebook(root: Path = ROOT, keep: int = 20) -> Path | None:
    """A copy of the gradebook in grading/backups/ (sqlite's backup API), before a grading run;
    the `keep` newest copies are kept."""
    db = gradebook_path(root)
    if not db.exists():
        return None
    folder = backups_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    dest = copy_db(db, folder / f"gradebook-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.db")
    for old in sorted(folder.glob("gradebook-*.db"))[:-keep]:
        old.unlink(missing_ok=True)
    return dest


# --- student ids and submitted files ----------------------------------------------------------
#: A student id the scripts accept: letters, digits and . _ @ - (nbgrader matches ids as glob
#: patterns and paths: `*`, `?`, `[`, `/`, spaces would grade or hit other students).
SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,99}$")


def unsafe_id(student: str) -> str:
    """'' for a usable student id, else why it is refused."""
    if SAFE_ID.match(student) and ".." not in student:
        return ""
    return (f"unsafe student id {student!r}: only letters, digits and . _ @ - are accepted "
            "(rename the folder)")


def symlinks_in(folder: Path) -> list[str]:
    """The symbolic links in a student's folder (names relative to it)."""
    folder = Path(folder)
    if folder.is_symlink():
        return ["."]
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_symlink())


def state_dir(root: Path, assignment: str) -> Path:
    return grading_dir(root) / ".grade_class" / assignment


def work_dir(root: Path, assignment: str) -> Path:
    """Where the gradebook snapshot and the students' private gradebooks are kept while grading."""
    return state_dir(root, assignment) / "work"


def marker_path(root: Path, assignment: str, student: str) -> Path:
    return state_dir(root, assignment) / f"{student}.json"


def reports_dir(root: Path = ROOT) -> Path:
    return grading_dir(root) / "reports"


def log_path(root: Path, assignment: str, student: str) -> Path:
    return reports_dir(root) / "logs" / assignment / f"{student}.log"


def autograde_table_path(root: Path, assignment: str) -> Path:
    return reports_dir(root) / f"{assignment}_autograde.csv"


def read_log(root: Path, assignment: str, student: str) -> str:
    path = log_path(root, assignment, student)
    return path.read_text(errors="replace") if path.is_file() else ""


def write_log(root: Path, assignment: str, student: str, text: str = "") -> Path:
    path = log_path(root, assignment, student)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- markers: what has been graded ---------------------------------------------------------
def read_marker(root: Path, assignment: str, student: str) -> dict | None:
    """The recorded grading of this student (None when there is none or it is unreadable)."""
    path = marker_path(root, assignment, student)
    try:
        marker = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) else None


def write_marker(root: Path, assignment: str, student: str, marker: dict) -> Path:
    path = marker_path(root, assignment, student)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(marker))
    return path


def recorded_status(root: Path, assignment: str, student: str) -> dict:
    """The marker of the student, or (graded serially before markers existed, or never)
    a status derived from whether nbgrader left an autograded notebook."""
    marker = read_marker(root, assignment, student)
    if marker is not None:
        return marker
    if autograded_notebooks(root, assignment, student):
        return {"status": GRADED}
    return {"status": f"{FAILED}: no autograded notebook (see nbgrader's log)"}


# --- what a grade depends on: the assignment's version, the student's deadline -------------------
def _digest(data, length: int = 16) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:length]


def tree_hash(folder: Path) -> str:
    """A hash of every file under `folder` (names and contents; nothing for a missing folder)."""
    digest = hashlib.sha256()
    folder = Path(folder)
    if folder.is_dir():
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            digest.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def submission_hash(root: Path, assignment: str, student: str) -> str:
    """A hash of every file the student submitted for the assignment (names and contents)."""
    return tree_hash(submitted_dir(root, assignment, student))


def solutions_dir(root: Path, assignment: str) -> Path:
    return Path(root) / "solutions" / assignment


def extra_files(root: Path, assignment: str, ignore=None) -> list[Path]:
    """The files of solutions/NN that nbgrader's autograde copies into every autograded folder (all
    but the notebooks and the course's ignored names: nbgrader's own `find_all_files`)."""
    from nbgrader.utils import find_all_files

    if ignore is None:
        from instructor.common import load_config
        ignore = list(load_config(root).CourseDirectory.ignore)
    folder = solutions_dir(root, assignment)
    return sorted(Path(p) for p in find_all_files(str(folder), list(ignore) + ["*.ipynb"])) if folder.is_dir() else []


def assignment_version(gb, assignment: str, root: Path = ROOT, ignore=None) -> dict:
    """What the grades of `assignment` are computed from, as they stand: per notebook in the gradebook
    its graded cells (points, type), answer and task cells, and every source cell nbgrader puts back
    before running (type, lock, source: the tests, hidden ones included); and solutions/NN's other files,
    which autograde copies in. {"hash", "max_score", "cells": {cell: hash}} (cells of a second notebook
    are named "notebook/cell", files "file <path>")."""
    found = gb.find_assignment(assignment)
    notebooks = sorted(found.notebooks, key=lambda nb: nb.name)
    cells: dict[str, dict] = {}
    for nb in notebooks:
        prefix = "" if len(notebooks) == 1 else f"{nb.name}/"
        for cell in nb.source_cells:
            cells.setdefault(prefix + cell.name, {})["source"] = [cell.cell_type, cell.locked, cell.source]
        for cell in nb.grade_cells:
            cells.setdefault(prefix + cell.name, {})["grade"] = [cell.max_score, cell.cell_type]
        for cell in nb.solution_cells:
            cells.setdefault(prefix + cell.name, {})["solution"] = True
        for cell in nb.task_cells:
            cells.setdefault(prefix + cell.name, {})["task"] = [cell.max_score]
    folder = solutions_dir(root, assignment)
    for path in extra_files(root, assignment, ignore):
        cells[f"file {path.relative_to(folder)}"] = {"bytes": hashlib.sha256(path.read_bytes()).hexdigest()}
    hashes = {name: _digest(data, 12) for name, data in sorted(cells.items())}
    return {"hash": _digest(hashes), "max_score": float(found.max_score), "cells": hashes}


def _points(value) -> str:
    return "?" if value is None else f"{float(value):g}"


def describe_change(before: dict, after: dict) -> str:
    """What differs between two versions of an assignment, e.g. "max score 9 -> 10; test_pi_reset changed"."""
    old, new = before.get("max_score"), after.get("max_score")
    parts = [f"max score {_points(old)} -> {_points(new)}" if old != new else f"max score {_points(new)}"]
    cells_before, cells_after = before.get("cells", {}), after.get("cells", {})
    changed = [c for c in cells_after if c in cells_before and cells_before[c] != cells_after[c]]
    for what, names in (("changed", changed), ("added", [c for c in cells_after if c not in cells_before]),
                        ("removed", [c for c in cells_before if c not in cells_after])):
        if names:
            parts.append(f"{', '.join(sorted(names))} {what}")
    return "; ".join(parts)


def deadline_of(gb, assignment: str, student: str, root: Path = ROOT) -> dict:
    """What the student's late penalty depends on besides the submission (whose timestamp is part of it):
    the due date in the gradebook (extension included, naive UTC as nbgrader keeps it) and term.toml's
    late penalty settings."""
    from nbgrader.api import MissingEntry

    from instructor.term import load_term

    try:
        due = gb.find_submission(assignment, student).duedate
    except MissingEntry:
        due = gb.find_assignment(assignment).duedate
    except TypeError:      # an extension without a due date
        due = None
    term = load_term(root)
    penalty = {k: str(v) for k, v in sorted(vars(term).items()) if k not in ("timezone", "due", "extensions")}
    return {"due": due.isoformat() if due is not None else None, "late_penalty": penalty}


def regrade_reason(marker: dict | None, digest: str, version: dict | None = None, deadline: dict | None = None) -> str:
    """Why the student's submission must be graded (again): "" when the marker says this very submission
    was graded, without failing, against this version of the assignment and this deadline (None: not
    asked); else "new", "resubmitted", "failed", "unversioned" (a marker from before versions were
    recorded), "version" or "deadline"."""
    if not marker or not marker.get("submission"):
        return "new"
    if marker["submission"] != digest:
        return "resubmitted"
    if is_failed(marker.get("status", "")):
        return "failed"
    if version is not None and not isinstance(marker.get("version"), dict):
        return "unversioned"
    if version is not None and marker["version"].get("hash") != version["hash"]:
        return "version"
    if deadline is not None and marker.get("deadline") != deadline:
        return "deadline"
    return ""


def is_up_to_date(marker: dict | None, digest: str, version: dict | None = None, deadline: dict | None = None) -> bool:
    """The recorded grading is of this very submission, did not fail, and (when given) was against this
    version of the assignment and this deadline: no need to grade again."""
    return not regrade_reason(marker, digest, version, deadline)


# --- resubmissions and manual grades -----------------------------------------------------------
#: The kinds of grade a person gives in nbgrader (formgrader or instructor/manual_grade.py).
MANUAL_KINDS = ("score", "extra_credit", "comment")


def manual_grades(gb, assignment: str, student: str) -> list[dict]:
    """Every grade a person gave the student's submission of `assignment` in gradebook `gb`: manual scores
    and extra credit of graded cells, manual comments of answer cells. Each one {"notebook", "cell",
    "kind" (score, extra_credit, comment), "value", "auto" (the automatic score), "max"}."""
    from nbgrader.api import MissingEntry

    try:
        submission = gb.find_submission(assignment, student)
    except MissingEntry:
        return []
    found = []
    for nb in sorted(submission.notebooks, key=lambda n: n.name):
        for grade in sorted(nb.grades, key=lambda g: g.name):
            base = {"notebook": nb.name, "cell": grade.name, "auto": grade.auto_score, "max": grade.max_score}
            if grade.manual_score is not None:
                found.append({**base, "kind": "score", "value": grade.manual_score})
            if grade.extra_credit:
                found.append({**base, "kind": "extra_credit", "value": grade.extra_credit})
        for comment in sorted(nb.comments, key=lambda c: c.name):
            if comment.manual_comment:
                found.append({"notebook": nb.name, "cell": comment.name, "kind": "comment",
                              "value": comment.manual_comment, "auto": None, "max": None})
    return found


def _key(entry: dict) -> tuple:
    return entry["notebook"], entry["cell"], entry["kind"]


def _recorded(entry: dict, given_to: str) -> dict:
    """A manual grade as the marker keeps it."""
    return {"notebook": entry["notebook"], "cell": entry["cell"], "kind": entry["kind"], "value": entry["value"],
            "given_to": given_to}


def standing_stale(gb, marker: dict | None, assignment: str, student: str) -> list[dict]:
    """The manual grades the marker records as given to an earlier submission that still stand in the
    gradebook exactly as given (one changed or removed since, in formgrader or manual_grade.py, is the
    instructor's grade of the current submission); with their current automatic score."""
    now = {_key(m): m for m in manual_grades(gb, assignment, student)}
    return [{**now[_key(e)], "given_to": e.get("given_to", "")} for e in (marker or {}).get("stale_manual", [])
            if _key(e) in now and now[_key(e)]["value"] == e["value"]]


def _graded_at(root: Path, assignment: str, student: str, marker: dict) -> float | None:
    when = marker.get("graded_at") or (marker.get("worker") or {}).get("finished")
    if when is None:     # a marker of an older version of the scripts: when it was written
        try:
            when = marker_path(root, assignment, student).stat().st_mtime
        except OSError:
            return None
    return float(when)


def graded_marker(gb, root: Path, assignment: str, student: str, fields: dict, version: dict | None) -> dict:
    """The marker of a grading that just finished and was merged into `gb` (`fields`: submission, status,
    seconds, ...), with: when, the assignment's version and the student's deadline it was graded against,
    the score, the earlier submissions (`history`: hash, when graded, score), and `stale_manual`: when the
    submission changed since the last grading, every manual grade in the gradebook was given to an earlier
    one (it still overrides the new automatic score, as nbgrader keeps manual grades)."""
    previous = read_marker(root, assignment, student) or {}
    score, max_score, _ = submission_score(gb, assignment, student)
    marker = {**fields, "graded_at": time.time(), "version": version,
              "deadline": deadline_of(gb, assignment, student, root), "score": score, "max_score": max_score}
    history = list(previous.get("history") or [])
    before = previous.get("submission") or ""
    if before and before != fields.get("submission"):
        history.append({"submission": before, "graded_at": _graded_at(root, assignment, student, previous),
                        "score": previous.get("score"), "max_score": previous.get("max_score"),
                        "status": previous.get("status")})
        earlier = {_key(e): e for e in standing_stale(gb, previous, assignment, student)}
        stale = [_recorded(m, earlier[_key(m)]["given_to"] if _key(m) in earlier else before)
                 for m in manual_grades(gb, assignment, student)]
    else:
        stale = [_recorded(e, e["given_to"]) for e in standing_stale(gb, previous, assignment, student)]
    marker.update(history=history, stale_manual=stale)
    for key in ("cleared_manual", "kept_manual"):
        if previous.get(key):
            marker[key] = previous[key]
    return marker


def _value(entry: dict) -> str:
    if entry["kind"] == "comment":
        text = " ".join(str(entry["value"]).split())
        return repr(text if len(text) <= 60 else text[:57] + "...")
    return str(float(entry["value"]))


def stale_manual_notes(gb, root: Path, assignment: str, student: str) -> list[str]:
    """One line per manual grade given to an earlier submission that still counts for the current one,
    e.g. "test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): keep it
    with manual_grade.py 02_jacobian_transpose alice --keep test_pi_closed_loop, or regrade with
    --clear-manual"."""
    notes = []
    for entry in standing_stale(gb, read_marker(root, assignment, student), assignment, student):
        what = {"score": f"manual {_value(entry)} overrides auto "
                         f"{'(none)' if entry['auto'] is None else float(entry['auto'])}",
                "extra_credit": f"extra credit {_value(entry)} is added",
                "comment": f"manual comment {_value(entry)} is shown in the feedback"}[entry["kind"]]
        notes.append(f"{entry['cell']}: {what} (given to an earlier submission): keep it with manual_grade.py "
                     f"{assignment} {student} --keep {entry['cell']}, or regrade with --clear-manual")
    return notes


def clear_stale_manual(gb, root: Path, assignment: str, student: str, digest: str) -> list[dict]:
    """--clear-manual: remove from `gb` the manual grades given to an earlier submission of the student
    than `digest` (the submission about to be graded): all of them when the submission changed since the
    last grading, else those recorded as stale that still stand. Scores, extra credit and manual comments
    alike (a comment on the earlier code would mislead in the feedback). They are kept in the marker
    (`cleared_manual`), and in the gradebook backup of the run. Returns them."""
    marker = read_marker(root, assignment, student)
    if not marker or not marker.get("submission"):
        return []       # no record of what was graded: nothing is known to be stale
    if marker["submission"] != digest:
        entries = [_recorded(m, marker["submission"]) for m in manual_grades(gb, assignment, student)]
    else:
        entries = [_recorded(e, e["given_to"]) for e in standing_stale(gb, marker, assignment, student)]
    for entry in entries:
        if entry["kind"] == "comment":
            gb.find_comment(entry["cell"], entry["notebook"], assignment, student).manual_comment = None
        else:
            grade = gb.find_grade(entry["cell"], entry["notebook"], assignment, student)
            setattr(grade, "manual_score" if entry["kind"] == "score" else "extra_credit", None)
    if entries:
        gb.db.commit()
        now = time.time()
        cleared = {_key(e) for e in entries}
        marker["stale_manual"] = [e for e in marker.get("stale_manual", []) if _key(e) not in cleared]
        marker["cleared_manual"] = list(marker.get("cleared_manual") or []) + [{**e, "cleared_at": now}
                                                                              for e in entries]
        write_marker(root, assignment, student, marker)
    return entries


def describe_manual(entries) -> str:
    """"test_pi_closed_loop manual 1.0, PIForceController comment 'Look at ...'" """
    names = {"score": "manual", "extra_credit": "extra credit", "comment": "comment"}
    return ", ".join(f"{e['cell']} {names[e['kind']]} {_value(e)}" for e in entries)


def format_when(epoch: float, root: Path = ROOT) -> str:
    """A time of the grading state (epoch seconds), to the minute, in the course's time zone with the
    zone named: "2026-12-16 09:00 CET (Europe/Zurich)" (instructor/term.py's format_time)."""
    from datetime import datetime, timezone

    from instructor import term

    value = datetime.fromtimestamp(int(float(epoch)) // 60 * 60, timezone.utc)
    if hasattr(term, "format_time"):
        return term.format_time(value, root)
    zone = term.load_term(root).timezone
    local = value.astimezone(zone)
    name = local.tzname()
    return f"{local:%Y-%m-%d %H:%M} {name}" + ("" if name == zone.key else f" ({zone.key})")


def submission_notes(root: Path, assignment: str, student: str) -> list[str]:
    """The report's lines about the student's submissions: a resubmission (the newest one is graded;
    which ones it replaced, when those were graded), manual grades cleared with --clear-manual, and a
    submission in grading/submitted/ newer than the graded one."""
    marker = read_marker(root, assignment, student)
    if not marker:
        return []
    notes = []
    history = marker.get("history") or []
    if history:
        times = [format_when(h["graded_at"], root) if h.get("graded_at") else "at a time not recorded"
                 for h in history]
        notes.append("resubmitted: graded the newest submission; replaced the one graded " + times[0]
                     if len(history) == 1 else
                     f"resubmitted {len(history)} times: graded the newest submission; replaced the ones graded "
                     + ", ".join(times))
    cleared = marker.get("cleared_manual") or []
    if cleared:
        notes.append(f"manual grades given to an earlier submission were cleared (--clear-manual) on "
                     f"{format_when(cleared[-1]['cleared_at'], root)}: {describe_manual(cleared)}")
    if marker.get("submission") and submitted_dir(root, assignment, student).is_dir() \
            and submission_hash(root, assignment, student) != marker["submission"]:
        notes.append(f"the submission in grading/submitted/ is newer than the graded one: run "
                     f".venv/bin/python instructor/grade_class.py {assignment} to grade it")
    return notes


# --- failure rules ---------------------------------------------------------------------------
def is_failed(status: str) -> bool:
    return status.startswith(FAILED)


def submission_score(gb, assignment: str, student: str, status: str = GRADED):
    """`(score, max_score, status)` of a student's submission in gradebook `gb`; the scores
    are None when it is not there, and the status says when manual grading is still due."""
    from nbgrader.api import MissingEntry
    try:
        submission = gb.find_submission(assignment, student)
    except MissingEntry:
        return None, None, status
    if submission.needs_manual_grade and status == GRADED:
        status = NEEDS_MANUAL
    return round(submission.score, 3), submission.max_score, status


def log_says_kernel_died(log_text: str) -> bool:
    return any(text in log_text for text in _KERNEL_DIED_IN_LOG)


def failure_status(log_text: str, returncode: int = 0, timed_out: bool = False, seconds: float = 0.0) -> str:
    """Why a student could not be graded ('' if it was), from nbgrader's log and how the
    grading ended: `returncode` 0 graded, 1 nbgrader reported a failure, negative: the
    grading process was killed by that signal; `timed_out`: stopped at the per-student limit."""
    if timed_out:
        return f"{FAILED}: grading took longer than the limit ({seconds:.0f} s); the worker was stopped"
    if log_says_kernel_died(log_text):
        return f"{FAILED}: the kernel died (the notebook stops or kills its own process)"
    if returncode and returncode < 0:
        return f"{FAILED}: the grader process was killed (signal {-returncode}), e.g. by the student's code"
    if returncode:
        cause = real_cause(log_text)
        if cause:
            return f"{FAILED}: {cause}"[:240]
        errors = [line for line in log_text.splitlines() if ("ERROR" in line or "Error" in line)
                  and not _GENERIC.search(line)]
        return f"{FAILED}: " + (errors[-1] if errors else f"nbgrader exited with status {returncode}")[:200]
    return ""


_EXCEPTION_LINE = re.compile(r"^\s*(?:[A-Za-z_][\w]*\.)*([A-Za-z_]\w*(?:Error|Exception|Exit|Interrupt)):\s*(.*)$")
_GENERIC = re.compile(r"see the( the)? above traceback|NbGraderException|There was an error processing", re.I)


def real_cause(log_text: str) -> str:
    """The exception that made nbgrader fail (e.g. "NotJSONError: Notebook does not appear to be
    JSON: ..."), not nbgrader's generic "see the above traceback" ('' if the log names none)."""
    found = ""
    for line in log_text.splitlines():     # the last one: the exception the others led to
        match = _EXCEPTION_LINE.match(line)
        if match and not _GENERIC.search(line):
            found = f"{match.group(1)}: {match.group(2).strip()}".rstrip(": ")
    return found


def kernel_died(status: str, log_text: str) -> bool:
    """The notebook's kernel, or the process grading it, died (os._exit, a signal, a crash)."""
    return "kernel died" in status or "killed" in status or log_says_kernel_died(log_text)


def nbgrader_meta(cell) -> dict:
    """A cell's nbgrader metadata ({} when it has none, or a student broke it)."""
    meta = cell.get("metadata", {}).get("nbgrader", {})
    return meta if isinstance(meta, dict) else {}


def cell_name(index: int, cell) -> str:
    """A cell by its grade_id, or `cell N` (1-based)."""
    return nbgrader_meta(cell).get("grade_id") or f"cell {index + 1}"


def code_outputs(nb):
    """(cell name, output) of every output of the code cells of an executed notebook, in order."""
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            for output in cell.get("outputs", []):
                yield cell_name(index, cell), output


def cell_failures(nb) -> dict[str, list[str]]:
    """The cells of an executed notebook that timed out, and those that crashed (raised
    something other than a failed check, a stub or a refusal of the checks)."""
    found = {"timed_out_cells": [], "crashed_cells": []}
    for name, output in code_outputs(nb):
        if output.get("output_type") != "error":
            continue
        ename, evalue = output.get("ename", ""), str(output.get("evalue", ""))
        if ename in TIMEOUT_ERRORS:
            found["timed_out_cells"].append(name)
        elif FLAGGED not in evalue and ename not in EXPECTED_ERRORS:
            found["crashed_cells"].append(f"{name}: {ename}")
    return found
