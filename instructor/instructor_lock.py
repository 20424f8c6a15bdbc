"""One instructor command that writes grading state at a time: the course's lock,
grading/.grade_class/lock."""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import time
from pathlib import Path

from instructor.grading_paths import lock_path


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


