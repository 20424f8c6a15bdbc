"""What a grade depends on, so that a plain re-run regrades what became stale: the submission
(`submission_hash`), the assignment's *version* (`assignment_version`: the cells and points
nbgrader grades from, as the gradebook holds them, and solutions/NN's other files) and the
student's *deadline* (`deadline_of`: due date with extension, and term.toml's late penalty);
`regrade_reason` says which of them changed since the marker was written."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from instructor.common import ROOT
from instructor.failure_rules import is_failed
from instructor.grading_paths import course_directory, solutions_dir, submitted_dir
from instructor.term import load_term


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


def extra_files(root: Path, assignment: str, ignore=None) -> list[Path]:
    """The files of solutions/NN that nbgrader's autograde copies into every autograded folder (all
    but the notebooks and the course's ignored names: nbgrader's own `find_all_files`)."""
    from nbgrader.utils import find_all_files

    if ignore is None:
        ignore = list(course_directory(root).ignore)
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

    try:
        due = gb.find_submission(assignment, student).duedate
    except MissingEntry:
        due = gb.find_assignment(assignment).duedate
    except TypeError:      # an extension without a due date
        due = None
    term = load_term(root)
    penalty = {k: str(v) for k, v in sorted(vars(term).items()) if k not in ("timezone", "due", "extensions")}
    return {"due": due.isoformat() if due is not None else None, "late_penalty": penalty}


#: Failures of the submitted file itself, as nbgrader names them (failure_rules.real_cause): the same file
#: fails the same way, so it is graded again only when the submission, the assignment's version or the
#: deadline changed (or with --force). Every other failure (a time limit, a killed grader or kernel, a
#: failure nbgrader did not explain) may be the machine's: a plain run grades it again.
FILE_FAILURES = ("NotJSONError:", "ValidationError:", "UnicodeDecodeError:", "JSONDecodeError:")


def retried_failure(status: str) -> bool:
    """A FAILED status that a plain run grades again (any but FILE_FAILURES)."""
    return is_failed(status) and not status.removeprefix("FAILED: ").startswith(FILE_FAILURES)


def regrade_reason(marker: dict | None, digest: str, version: dict | None = None, deadline: dict | None = None) -> str:
    """Why the student's submission must be graded (again): "" when the marker says this very submission
    was graded against this version of the assignment and this deadline (None: not asked), without
    failing or with a failure of the submitted file itself (FILE_FAILURES: the same file fails the
    same way); else "new", "resubmitted", "failed" (any other failure: it may be the machine's),
    "unversioned" (a marker from before versions were recorded), "version" or "deadline"."""
    if not marker or not marker.get("submission"):
        return "new"
    if marker["submission"] != digest:
        return "resubmitted"
    if retried_failure(marker.get("status", "")):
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
