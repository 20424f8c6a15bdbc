"""Where grading state lives on disk, and the student ids that may become paths.

Every instructor script reads and writes grading state through these functions. The
folders nbgrader itself knows (submitted, autograded, feedback, the gradebook, as
nbgrader_config.py sets them) come from nbgrader's CourseDirectory; the rest is ours:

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

The rest of the grading state: instructor_lock.py (the lock), gradebook_safety.py (damage
check, copies, backups), staleness.py (what a grade depends on), resubmissions.py (earlier
submissions, manual grades), failure_rules.py (statuses, what makes a student FAILED).
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

from instructor.common import ROOT, load_config


@functools.lru_cache(maxsize=None)
def _course_directory(root: str):
    from nbgrader.coursedir import CourseDirectory

    return CourseDirectory(config=load_config(Path(root)))


def course_directory(root: Path = ROOT):
    """nbgrader's CourseDirectory of the course at `root`, as nbgrader_config.py configures it."""
    return _course_directory(str(Path(root).resolve()))


def nbgrader_folder(root: Path, step: str) -> Path:
    """The folder of an nbgrader step ("source", "release", "submitted", "autograded", "feedback")."""
    coursedir = course_directory(root)
    return Path(coursedir.root) / getattr(coursedir, f"{step}_directory")


def _nbgrader_path(root: Path, step: str, assignment: str, student: str) -> Path:
    coursedir = course_directory(root)
    return Path(coursedir.format_path(getattr(coursedir, f"{step}_directory"), student, assignment))


def grading_dir(root: Path = ROOT) -> Path:
    """grading/ (git-ignored): everything grading writes, the gradebook included."""
    return Path(root) / "grading"


def submitted_dir(root: Path, assignment: str, student: str) -> Path:
    return _nbgrader_path(root, "submitted", assignment, student)


def autograded_dir(root: Path, assignment: str, student: str) -> Path:
    return _nbgrader_path(root, "autograded", assignment, student)


def submitted_students(assignment: str, root: Path = ROOT) -> list[str]:
    """The students with a folder grading/submitted/<student>/<assignment>/."""
    submitted = nbgrader_folder(root, "submitted")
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
    return sorted(nbgrader_folder(root, "feedback").glob(f"*/{assignment}/*.html"))


def grades_csv_path(root: Path = ROOT) -> Path:
    return grading_dir(root) / "grades.csv"


def db_file(db_url: str) -> Path:
    """The sqlite file of a gradebook URL ("sqlite:///<path>", the only kind the course uses)."""
    if not db_url.startswith("sqlite:///"):
        raise SystemExit(f"only sqlite gradebooks are supported (CourseDirectory.db_url), got {db_url}")
    return Path(db_url[len("sqlite:///"):])


def gradebook_url(root: Path = ROOT) -> str:
    """The gradebook's URL, nbgrader's CourseDirectory.db_url."""
    return course_directory(root).db_url


def gradebook_path(root: Path = ROOT) -> Path:
    return db_file(gradebook_url(root))


def backups_dir(root: Path = ROOT) -> Path:
    return grading_dir(root) / "backups"


def solutions_dir(root: Path, assignment: str) -> Path:
    return nbgrader_folder(root, "source") / assignment


def released_dir(root: Path, assignment: str) -> Path:
    """notebooks/<assignment>/: the student notebooks as released."""
    return nbgrader_folder(root, "release") / assignment


def state_dir(root: Path, assignment: str) -> Path:
    return grading_dir(root) / ".grade_class" / assignment


def lock_path(root: Path) -> Path:
    return grading_dir(root) / ".grade_class" / "lock"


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


# --- what is written there: logs and markers ---------------------------------------------------
def read_log(root: Path, assignment: str, student: str) -> str:
    path = log_path(root, assignment, student)
    return path.read_text(errors="replace") if path.is_file() else ""


def write_log(root: Path, assignment: str, student: str, text: str = "") -> Path:
    path = log_path(root, assignment, student)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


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
