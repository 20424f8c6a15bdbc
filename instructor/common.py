"""What the instructor scripts share: the course root, nbgrader's API configured
from nbgrader_config.py, the list of assignments and the hidden-test leak check. It imports no other instructor
module. Where the grading state lives is instructor/grading_paths.py, the statuses and the
failure rules instructor/failure_rules.py, the review notes instructor/review.py, the course
secret and grading seeds instructor/seeds.py."""

from __future__ import annotations

import functools
import html
import os
import re
import sys
import warnings
from pathlib import Path

import nbformat

# nbgrader's gradebook code trips SQLAlchemy warnings that mean nothing to an instructor.
warnings.filterwarnings("ignore", message=r"Object of type .* not in session")

ROOT = Path(__file__).resolve().parents[1]
#: An assignment is a folder solutions/NN_name/ (so solutions/_template/ is not one).
ASSIGNMENT_NAME = re.compile(r"^\d\d_[A-Za-z0-9_]+$")
HIDDEN_BEGIN, HIDDEN_END = "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"


def use_venv_tools() -> None:
    """nbgrader calls `alembic` by name; find it next to this Python."""
    bindir = os.path.dirname(sys.executable)
    if bindir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bindir + os.pathsep + os.environ.get("PATH", "")


@functools.lru_cache(maxsize=None)
def alembic_head() -> str:
    """The alembic revision nbgrader stamps a new gradebook with, found in this process.

    nbgrader (`nbgrader.api.get_alembic_version`) runs `alembic heads` as a subprocess whenever it
    creates a gradebook: a Python start and alembic's imports, seconds on a busy machine, for a value
    that is fixed for the installed nbgrader. This reads the same migration scripts (nbgrader's
    alembic folder) with alembic's ScriptDirectory, once per process, and gives what nbgrader takes
    from that command's output: the first head's revision."""
    from alembic.config import Config
    from alembic.script import ScriptDirectory
    from nbgrader.dbutil import ALEMBIC_DIR

    config = Config()
    config.set_main_option("script_location", ALEMBIC_DIR)
    heads = ScriptDirectory.from_config(config).get_revisions("heads")
    if not heads:
        raise RuntimeError(f"nbgrader's alembic scripts ({ALEMBIC_DIR}) have no head revision")
    return heads[0].revision


def use_in_process_alembic() -> None:
    """nbgrader's gradebooks of this process are stamped with `alembic_head()` instead of
    the output of an `alembic heads` subprocess (the same revision: tests/test_grade_class.py)."""
    import nbgrader.api

    if nbgrader.api.get_alembic_version is not alembic_head:
        nbgrader.api.get_alembic_version = alembic_head


def load_config(root: Path = ROOT):
    """The course's nbgrader_config.py as a traitlets Config (nbgrader's API does not read it)."""
    from traitlets.config.loader import PyFileConfigLoader

    use_venv_tools()
    use_in_process_alembic()
    config = PyFileConfigLoader("nbgrader_config.py", path=str(root)).load_config()
    config.CourseDirectory.root = str(Path(root).resolve())
    return config


def nbgrader_api(root: Path = ROOT, config=None):
    """nbgrader's Python API (what `nbgrader <command>` runs), configured for this course."""
    from nbgrader.apps import NbGraderAPI
    from nbgrader.coursedir import CourseDirectory

    use_in_process_alembic()
    config = load_config(root) if config is None else config
    return NbGraderAPI(coursedir=CourseDirectory(config=config), config=config)


def assignments(root: Path = ROOT) -> list[str]:
    """The assignment folders of solutions/, in order (01_..., 02_..., ...)."""
    source = Path(root) / "solutions"
    return sorted(p.name for p in source.iterdir()
                  if p.is_dir() and ASSIGNMENT_NAME.match(p.name) and any(p.glob("*.ipynb")))


def solution_notebooks(assignment: str, root: Path = ROOT) -> list[Path]:
    return sorted((Path(root) / "solutions" / assignment).glob("*.ipynb"))


def find_submission(gb, assignment: str, student: str):
    """The student's submission of `assignment` in nbgrader's gradebook `gb`, None when it has none."""
    from nbgrader.api import MissingEntry

    try:
        return gb.find_submission(assignment, student)
    except MissingEntry:
        return None


def check_assignments(names, root: Path = ROOT) -> list[str]:
    """`names` (all assignments if empty), or SystemExit naming the unknown ones."""
    known = assignments(root)
    if not names:
        return known
    unknown = [n for n in names if n not in known]
    if unknown:
        raise SystemExit(f"unknown assignment(s) {unknown}; solutions/ has {known}")
    return list(names)


# --- hidden tests -------------------------------------------------------------------
def all_hidden_test_lines(root: Path = ROOT) -> list[str]:
    """The hidden-test lines of every assignment, without those visible in any notebook of
    the course (an import shown in 01 and hidden in 02 gives nothing away)."""
    notebooks = [nb for a in assignments(root) for nb in solution_notebooks(a, root)]
    visible = set()
    for path in notebooks:
        visible |= _visible_lines(path)
    return [line for line in dict.fromkeys(l for p in notebooks for l in hidden_test_lines(p))
            if line not in visible]


def _visible_lines(notebook_path: Path) -> set[str]:
    nb = nbformat.read(str(notebook_path), as_version=4)
    visible, inside = set(), False
    for cell in nb.cells:
        inside = False
        for line in cell.source.splitlines():
            if HIDDEN_BEGIN in line:
                inside = True
            elif HIDDEN_END in line:
                inside = False
            elif not inside:
                visible.add(line.strip())
    return visible


def hidden_test_lines(notebook_path: Path) -> list[str]:
    """The lines inside hidden-test regions that would give something away.

    Lines that also appear outside hidden regions (an import, a blank line) and
    very short lines are left out, so the leak check has no false alarms.
    """
    nb = nbformat.read(str(notebook_path), as_version=4)
    hidden, visible = [], set()
    for cell in nb.cells:
        inside = False
        for line in cell.source.splitlines():
            stripped = line.strip()
            if HIDDEN_BEGIN in line:
                inside = True
            elif HIDDEN_END in line:
                inside = False
            elif inside:
                hidden.append(stripped)
            else:
                visible.add(stripped)
    return [line for line in dict.fromkeys(hidden) if len(line) >= 8 and line not in visible]


def page_text(html_text: str) -> str:
    """The text of an HTML page (tags dropped, entities decoded), for leak checks.

    Syntax highlighting splits a source line into many <span>s; dropping the
    tags puts it back together.
    """
    return html.unescape(re.sub(r"<[^>]+>", "", html_text))


_TRACEBACK_PREFIX = re.compile(r"^(?:-*>\s*)?\d+\s+")  # "----> 4 code" or "      3 code"


_BASE64_RUN = re.compile(r"[A-Za-z0-9+/]{24,}={0,2}")


def decoded_runs(text: str) -> list[str]:
    """The text hidden in base64 runs of `text` (what a student may print to smuggle code out)."""
    import base64
    import binascii

    found = []
    for run in _BASE64_RUN.findall(text):
        for candidate in (run, run + "=" * (-len(run) % 4)):
            try:
                found.append(base64.b64decode(candidate, validate=True).decode("utf-8"))
                break
            except (binascii.Error, ValueError, UnicodeDecodeError):
                continue
    return found


def leaked_lines(html_text: str, hidden_lines) -> list[str]:
    """The hidden-test lines that can be read in a feedback page (as a line of its
    own, quoted in a traceback, or base64-encoded)."""
    text = page_text(html_text)
    shown = set()
    for line in [*text.splitlines(), *(l for d in decoded_runs(text) for l in d.splitlines())]:
        line = line.strip()
        shown.add(line)
        shown.add(_TRACEBACK_PREFIX.sub("", line).strip())
    leaks = [line for line in hidden_lines if line in shown]
    return ([HIDDEN_BEGIN] if HIDDEN_BEGIN in text else []) + leaks
