"""Reproducible hidden inputs: the course secret and the per-student grading seed.

The hidden tests draw random inputs through `course_lib.checks.random_generator()`.
While grading, that generator seeds itself from the environment variable
COURSE_GRADING_SEED (read once, when the notebook's first cell imports the checks),
so a regrade of the same submission draws the same inputs and gives the same grade.

    seed = HMAC-SHA256(course secret, f"{student}\\n{assignment}")   (hex)

The course secret is 32 random bytes, hex, in `.course_secret` at the course root:
created (mode 0600) by the first grading run, git-ignored, never printed or logged.
Students cannot compute another student's seed, or their own before grading. The
autograde executor (instructor/sandbox.py `SandboxedExecute`, installed by
nbgrader_config.py) computes the seed from nbgrader's own student and assignment ids
and puts it in the environment of that student's kernel only: every way of
autograding (plain `nbgrader autograde`, the formgrader, grade_class.py, autograde.py;
sandboxed or not) gives a student the same inputs, the kernel never receives the
secret, and the grader's own environment never holds a seed. Losing the secret
changes every student's hidden inputs at the next regrade: back it up.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
import tempfile
from pathlib import Path

from instructor.common import ROOT

#: The variable course_lib.checks reads in the grading kernel.
SEED_ENV = "COURSE_GRADING_SEED"
SECRET_FILE = ".course_secret"
_SECRET_FORMAT = re.compile(r"^[0-9a-f]{64}$")


def secret_path(root: Path = ROOT) -> Path:
    return Path(root) / SECRET_FILE


def read_secret(root: Path = ROOT) -> str | None:
    """The course secret, or None when the course has none yet (SystemExit when the file is not one)."""
    path = secret_path(root)
    try:
        text = path.read_text().strip()
    except FileNotFoundError:
        return None
    if not _SECRET_FORMAT.match(text):   # never say what is in it
        raise SystemExit(f"{path} is not a course secret (64 hex digits); restore it from your backup")
    return text


def course_secret(root: Path = ROOT) -> str:
    """The course secret; created (32 random bytes, hex, mode 0600) if the course has none."""
    existing = read_secret(root)
    if existing is not None:
        return existing
    path = secret_path(root)
    # written in full under another name, then linked into place: a second grader that
    # starts meanwhile finds either no secret or the whole one, never a half-written file
    fd, temporary = tempfile.mkstemp(prefix=SECRET_FILE + ".", dir=path.parent)   # mode 0600
    try:
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32) + "\n")
        os.chmod(temporary, 0o600)   # whatever the umask
        try:
            os.link(temporary, path)
        except FileExistsError:      # another run created it meanwhile
            return read_secret(root)
    finally:
        os.unlink(temporary)
    print(f"created the course secret {path} (back it up; see docs/INSTRUCTOR.md)", flush=True)
    return read_secret(root)


def grading_seed(secret: str, student: str, assignment: str) -> str:
    """The seed of one student's hidden inputs in one assignment: HMAC-SHA256 hex."""
    return hmac.new(secret.encode(), f"{student}\n{assignment}".encode(), hashlib.sha256).hexdigest()
