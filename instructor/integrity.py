"""Whatever gets through the sandbox is seen: what grading must not change, checked after every student.

Before a grading run, `Guard` keeps a copy of

- the course's files: solutions/, notebooks/, instructor/, nbgrader_config.py,
  .course_secret, and nbgrader's grading/source_with_tests/ and grading/release/;
- every student's submitted folder (grading/submitted/<student>/), and the autograded and
  feedback folders of the students already graded;
- the gradebook: every row of every table (manual_score and extra_credit included), as a
  copy made with sqlite's backup API.

After each student (before that student's grades are merged) `Guard.check` compares all of
it with the copy: every difference is reported for that student (the report's flags, the
marker's `tampered`) and undone from the copy: files written back, added files removed,
the gradebook restored to the copy. After the merge the copy of the gradebook is renewed,
and the autograded folder of the student is added to what is watched.

With the sandbox a kernel cannot reach any of this; the check is the second line (and the
only one under --no-sandbox). Students graded at the same moment by other workers are named
with the difference, since any of them may have caused it.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

from instructor.gradebook_safety import copy_db
from instructor.grading_paths import autograded_dir, grading_dir, nbgrader_folder

COURSE_FILES = ("solutions", "notebooks", "instructor", "nbgrader_config.py", "term.toml", ".course_secret",
                "grading/source_with_tests", "grading/release")
_SKIP = {"__pycache__", ".ipynb_checkpoints"}


def _signature(path: Path):
    st = path.lstat()   # a changed file always changes ctime (utime cannot set it back)
    return st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_mode


def _walk(path: Path):
    if path.is_symlink() or path.is_file():
        yield path
    elif path.is_dir():
        for dirpath, dirnames, filenames in os.walk(path):
            dirnames[:] = [d for d in dirnames if d not in _SKIP]
            for name in dirnames:
                if os.path.islink(os.path.join(dirpath, name)):
                    yield Path(dirpath, name)
            for name in filenames:
                yield Path(dirpath, name)


class FileSet:
    """The files under some paths: their signatures, and their contents for undoing."""

    def __init__(self, paths):
        self.paths = [Path(p) for p in paths]
        self.files: dict[Path, tuple] = {}
        self.contents: dict[Path, bytes] = {}
        for top in self.paths:
            self.add(top)

    def add(self, top: Path) -> None:
        top = Path(top)
        if top not in self.paths:
            self.paths.append(top)
        for path in _walk(top):
            self.files[path] = _signature(path)
            self.contents[path] = os.readlink(path).encode() if path.is_symlink() else path.read_bytes()

    def changes(self) -> list[tuple[str, Path]]:
        """[(what, path)]: 'changed', 'removed', 'added' since the copy was taken."""
        found = []
        for path, sig in self.files.items():
            try:
                now = _signature(path)
            except FileNotFoundError:
                found.append(("removed", path))
                continue
            if now != sig:
                try:
                    same = not path.is_symlink() and path.read_bytes() == self.contents[path]
                except OSError:
                    same = False
                if same:
                    self.files[path] = now      # touched but unchanged
                else:
                    found.append(("changed", path))
        for top in self.paths:
            for path in _walk(top):
                if path not in self.files:
                    found.append(("added", path))
        return found

    def undo(self, changes, keep: Path | None = None, root: Path | None = None) -> None:
        """Put back the copy; what was there instead is moved to `keep` (nothing is lost)."""
        for what, path in changes:
            if keep is not None and what != "removed" and (path.is_file() or path.is_symlink()):
                rel = path.relative_to(root) if root and path.is_relative_to(root) else Path(*path.parts[1:])
                dest = keep / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                try:
                    shutil.copy2(path, dest, follow_symlinks=False)
                except OSError:
                    pass
            if what == "added":
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    path.unlink(missing_ok=True)
                continue
            path.parent.mkdir(parents=True, exist_ok=True)
            if path.is_symlink() or path.is_dir():
                shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
            elif path.exists():
                os.chmod(path, 0o600)
            path.write_bytes(self.contents[path])
            self.files[path] = _signature(path)


def gradebook_rows(db: Path) -> dict[str, list]:
    """Every row of every table of a sqlite gradebook, sorted."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        tables = [r[0] for r in con.execute("select name from sqlite_master where type='table'")]
        return {t: sorted(map(repr, con.execute(f'select * from "{t}"'))) for t in sorted(tables)}
    finally:
        con.close()


def _describe(rows_before: dict, rows_now: dict, limit: int = 6) -> list[str]:
    notes = []
    for table in sorted(set(rows_before) | set(rows_now)):
        before, now = set(rows_before.get(table, [])), set(rows_now.get(table, []))
        for row in sorted(now - before)[:limit]:
            notes.append(f"gradebook table {table}: row written {row[:160]}")
        for row in sorted(before - now)[:limit]:
            notes.append(f"gradebook table {table}: row was {row[:160]}")
    return notes


class Guard:
    """The copies of a grading run (see the module's docstring)."""

    def __init__(self, root: Path, db: Path, work: Path, graded=()):
        self.root, self.db = Path(root), Path(db)
        self.work = Path(work)
        self._take_copy()
        submitted = nbgrader_folder(root, "submitted")
        self.files = FileSet([self.root / p for p in COURSE_FILES if (self.root / p).exists()]
                             + ([submitted] if submitted.is_dir() else []))
        for assignment, student in graded:
            self.watch_graded(assignment, student)
        for feedback in nbgrader_folder(root, "feedback").glob("*/*"):
            self.files.add(feedback)

    def _take_copy(self) -> None:
        # kept in memory: the file in work/ is only where it is unpacked to read or restore it
        path = copy_db(self.db, self.work / "integrity.db")
        self.copy_bytes = path.read_bytes()
        self.rows = gradebook_rows(path)

    def _restore(self) -> None:
        path = self.work / "integrity.db"
        path.write_bytes(self.copy_bytes)
        copy_db(path, self.db)      # in place: the gradebook file stays the one nbgrader opens

    def watch_graded(self, assignment: str, student: str) -> None:
        """Watch the autograded folder of a student already graded in this assignment."""
        folder = autograded_dir(self.root, assignment, student)
        if folder.is_dir():
            self.files.add(folder)

    def check(self, student: str = "") -> list[str]:
        """Every difference from the copy (one line each), undone; what was there instead of
        a course file is kept in grading/reports/tampered/<student>/."""
        notes = []
        changes = self.files.changes()
        keep = grading_dir(self.root) / "reports" / "tampered" / (student or "unknown")
        for what, path in changes:
            notes.append(f"{what} {path.relative_to(self.root) if path.is_relative_to(self.root) else path} "
                         f"(undone from the copy{'' if what == 'removed' else '; kept in ' + str(keep.relative_to(self.root))})")
        self.files.undo(changes, keep, self.root)
        try:
            rows = gradebook_rows(self.db)
        except sqlite3.DatabaseError as exc:
            rows = {"(unreadable)": [str(exc)]}
        if rows != self.rows:
            notes += _describe(self.rows, rows)
            self._restore()
            notes.append("the gradebook was restored from the copy taken before")
        return notes

    def refresh(self) -> None:
        """The gradebook as it is now is the copy (after the grader itself added a student)."""
        self._take_copy()

    def accept(self, assignment: str, student: str) -> None:
        """After `student`'s grades were merged: the gradebook as it is now is the copy."""
        self._take_copy()
        self.watch_graded(assignment, student)


# --- course_lib on disk ----------------------------------------------------------------------------
def course_lib_files() -> dict[Path, bytes]:
    """The source files of the course_lib the kernels import (a student's code could
    rewrite them on disk, e.g. the checks, for itself and every later student)."""
    import importlib.util

    spec = importlib.util.find_spec("course_lib")
    if spec is None or not spec.submodule_search_locations:
        return {}
    folder = Path(list(spec.submodule_search_locations)[0])
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and p.suffix in (".py", ".xml")}


def changed_files(originals: dict[Path, bytes]) -> list[str]:
    """The course_lib files whose content differs from `originals` (names). Only reported,
    never written back: the instructor decides (someone may be editing course_lib)."""
    changed = []
    for path, content in originals.items():
        try:
            same = path.read_bytes() == content
        except OSError:
            same = False
        if not same:
            changed.append(path.name)
    return changed


class CourseLibWatch:
    """course_lib's files as they were when last looked at: `changes()` names what changed since."""

    def __init__(self):
        self.files = course_lib_files()

    def changes(self) -> list[str]:
        changed = changed_files(self.files)
        if changed:   # each change is reported once, with the student(s) graded at that moment
            self.files = course_lib_files()
        return changed
