"""The gradebook kept safe: a damaged sqlite file found before grading (with how to restore
it), consistent copies (sqlite's backup API: the grading snapshot, the backups, the integrity
guard's copy) and a backup before every grading run, in grading/backups/."""

from __future__ import annotations

import os
import sqlite3
import time
from pathlib import Path

from instructor.common import ROOT
from instructor.grading_paths import backups_dir, db_file, gradebook_path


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


def snapshot(db_url: str, dest: Path) -> Path:
    """A consistent copy of the gradebook (sqlite's backup API, safe while it is open)."""
    if dest.exists():
        dest.unlink()     # a leftover of a killed run may be anything
    return copy_db(db_file(db_url), dest)
