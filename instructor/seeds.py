"""Reproducible hidden inputs: the course secret and the per-student grading seed.

The hidden tests draw random inputs through `course_lib.checks.random_generator()`.
While grading, that generator seeds itself from the environment variable
COURSE_GRADING_SEED (read once, when the notebook's first cell imports the checks),
so a regrade of the same submission draws the same inputs and gives the same grade.

    seed = HMAC-SHA256(course secret, f"{student}\\n{assignment}")   (hex)

The course secret is 32 random bytes, hex, in `.course_secret` at the course root:
created (mode 0600) by the first grading run, git-ignored, never printed or logged.
Students cannot compute another student's seed, or their own before grading. The
grader sets the seed in its own environment only for the nbgrader run of that one
student (the kernel inherits it), and removes it afterwards: the kernel never
receives the secret, the next student never sees the seed. Losing the secret
changes every student's hidden inputs at the next regrade: back it up.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import os
import re
import secrets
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
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:          # another run created it meanwhile
        return read_secret(root)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(32) + "\n")
    os.chmod(path, 0o600)            # whatever the umask
    print(f"created the course secret {path} (back it up; see docs/INSTRUCTOR.md)", flush=True)
    return read_secret(root)


def grading_seed(secret: str, student: str, assignment: str) -> str:
    """The seed of one student's hidden inputs in one assignment: HMAC-SHA256 hex."""
    return hmac.new(secret.encode(), f"{student}\n{assignment}".encode(), hashlib.sha256).hexdigest()


@contextlib.contextmanager
def seeded_environment(seed: str | None):
    """COURSE_GRADING_SEED=seed in this process's environment (which a kernel started inside
    inherits), and afterwards exactly what was there before. `None` removes it meanwhile."""
    before = os.environ.get(SEED_ENV)
    _set_seed(seed)
    try:
        yield
    finally:
        _set_seed(before)


def _set_seed(seed: str | None) -> None:
    if seed is None:
        os.environ.pop(SEED_ENV, None)
    else:
        os.environ[SEED_ENV] = seed


def environment_without_seed(env=None) -> dict:
    """A copy of an environment (default: this process's) without a grading seed, for
    processes that grade several students one after the other."""
    env = dict(os.environ if env is None else env)
    env.pop(SEED_ENV, None)
    return env
