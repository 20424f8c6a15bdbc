"""One instructor command that writes grading state at a time: the course's lock,
grading/.grade_class/lock (the `filelock` package), and who holds it, in lock.holder."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from pathlib import Path

from filelock import FileLock, Timeout

from instructor.grading_paths import lock_path


@contextlib.contextmanager
def instructor_lock(root: Path, command: str = ""):
    """Hold the course's one lock for instructor commands that write grading state
    (collect, grade_class, autograde, feedback, report, export); SystemExit naming the
    command that holds it. Re-entrant: a command may call another inside."""
    path = lock_path(Path(root).resolve())
    path.parent.mkdir(parents=True, exist_ok=True)
    holder = path.with_name("lock.holder")
    lock = FileLock(path, timeout=0, is_singleton=True)     # one object per file: re-entrant
    try:
        lock.acquire()
    except Timeout:
        who = (holder.read_text().strip() if holder.is_file() else "") or "another instructor command"
        raise SystemExit(f"another instructor command is writing this course's grading state ({who}); "
                         "wait for it to finish") from None
    try:
        if lock.lock_counter == 1:
            holder.write_text(f"{command or Path(sys.argv[0]).name} (pid {os.getpid()}, "
                              f"since {time.strftime('%H:%M:%S')})\n")
        yield
    finally:
        lock.release()
