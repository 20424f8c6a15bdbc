"""Grade once, reuse: the course copies and graded classes the scenario tests share.

Generating an assignment (nbgrader generate_assignment: the gradebook, its alembic stamp, the
release and source_with_tests) and grading a class through the sandbox cost seconds per
notebook; copying a course folder costs a tenth of a second. So:

- `prepared_course(dest, assignments, extra_config)`: a course copy whose `assignments` are
  generated, copied (shutil.copytree, gradebook and grade_class.py's records included) from a
  template made once per test session and set of assignments. The same as `copy_course` then
  `regenerate(assignments)`, which is what the fixtures did before.
- `graded_copy(graded_root, dest)`: a copy of a graded class (submissions, autograded notebooks,
  gradebook, markers, reports) that a test may change (resubmit, change a test, extend a
  deadline, plant a notebook) without touching the class other tests read.
- `grade_hostile_class(root)`: the tamper fixtures (tests/fixtures/tamper/), the sandbox's hostile
  submissions (tests/test_sandbox.py) and the honest class around them, graded in ONE run of
  `instructor/grade_class.py` (the command `make autograde` runs), for tests/test_tamper.py,
  tests/test_grade_class.py and tests/test_sandbox.py (conftest's `tamper_class`).
- `grade_class_of_01(root)`: the small class of 01 that tests/test_report.py and
  tests/test_collect.py read (conftest's `class_of_01`), graded once by grade_class.py.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace


from conftest import copy_course, place, read, release_path, solution_path

A1 = "01_interaction_control"
_TEMPLATES: dict[tuple, Path] = {}
_TEMPLATE_DIR: Path | None = None


def _template(assignments: tuple) -> Path:
    """The course copy with `assignments` generated, made once per session and set of assignments."""
    global _TEMPLATE_DIR
    from instructor.regenerate import regenerate

    key = tuple(sorted(assignments))
    if key not in _TEMPLATES:
        if _TEMPLATE_DIR is None:
            _TEMPLATE_DIR = Path(tempfile.mkdtemp(prefix="course-templates-"))
        root = copy_course(_TEMPLATE_DIR / f"course-{len(_TEMPLATES)}")
        if key:
            regenerate(list(key), root)
        _TEMPLATES[key] = root
    return _TEMPLATES[key]


def remove_templates() -> None:
    """Called at the end of the session (conftest.pytest_sessionfinish)."""
    if _TEMPLATE_DIR is not None:
        shutil.rmtree(_TEMPLATE_DIR, ignore_errors=True)


def prepared_course(dest: Path, assignments=(), extra_config: str = "") -> Path:
    """`copy_course(dest, extra_config)` then `regenerate(assignments, dest)`, from a copy."""
    template = _template(tuple(assignments))
    shutil.copytree(template, dest, symlinks=True)
    if extra_config:
        with open(dest / "nbgrader_config.py", "a") as f:
            f.write("\n# added by the tests\n" + extra_config + "\n")
    return dest


def graded_copy(graded_root: Path, dest: Path) -> Path:
    """A copy of a graded class (everything under the course folder) for a test to change."""
    shutil.copytree(graded_root, dest, symlinks=True)
    return dest


def report_rows(root: Path) -> list[dict]:
    return json.loads((root / "grading" / "reports" / "report.json").read_text())


def grade_command(root: Path, assignments, student_timeout: float) -> subprocess.CompletedProcess:
    """What `make autograde A=...` runs (instructor/grade_class.py), in the course copy."""
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    return subprocess.run([sys.executable, "instructor/grade_class.py", *assignments,
                           "--student-timeout", str(student_timeout)],
                          cwd=str(root), env=env, capture_output=True, text=True, timeout=3600)


# --- the hostile class: tamper fixtures and the sandbox's attacks, one run ---------------------------------
def grade_hostile_class(root: Path) -> SimpleNamespace:
    """Every tamper fixture, the sandbox's hostile submissions of 01 and the honest class around
    them (test_tamper.honest_class: honest_NN, untouched_01, partial_01), graded in one run of
    `instructor/grade_class.py` over every attacked assignment."""
    import test_sandbox
    import test_tamper

    assignments = sorted({case.ASSIGNMENT for case in test_tamper.CASES.values()} | {A1, "02_jacobian_transpose"})
    prepared_course(root, assignments, f"c.Execute.timeout = {test_tamper.CELL_TIMEOUT}")
    submissions = {}
    for assignment in assignments:
        release, solution = read(release_path(assignment, root)), read(solution_path(assignment, root))
        for student, nb in test_tamper.honest_class(assignment, release, solution).items():
            submissions[(assignment, student)] = nb
    for name, case in test_tamper.CASES.items():
        release = read(release_path(case.ASSIGNMENT, root))
        solution = read(solution_path(case.ASSIGNMENT, root))
        submissions[(case.ASSIGNMENT, name)] = case.build(release, solution, test_tamper.HELPERS)
    listener = test_sandbox.Listener()
    hostile = test_sandbox.hostile_submissions(read(release_path(A1, root)), listener.port)
    submissions.update({(A1, student): nb for student, nb in hostile.items()})
    for (assignment, student), nb in submissions.items():
        place(root, student, assignment, nb)
    watched = test_sandbox.before_grading(root)
    start = time.monotonic()
    done = grade_command(root, assignments, test_tamper.STUDENT_TIMEOUT)
    seconds = time.monotonic() - start
    listener.close()
    report = {(r["assignment"], r["student"]): r for r in report_rows(root)}
    statuses = {}
    for (assignment, student), row in report.items():
        statuses.setdefault(assignment, {})[student] = row["status"]
    return SimpleNamespace(root=root, done=done, statuses=statuses, scores=test_tamper.gradebook_scores(root),
                           report=report, submissions=submissions, seconds=seconds, listener=listener,
                           watched=watched, sandbox_students={"honest_01", "partial_01", "untouched_01", *hostile})


# --- the class of 01 that the report and the bookkeeping tests read ---------------------------------------
def grade_class_of_01(root: Path) -> SimpleNamespace:
    """test_report.class_of_01 and test_collect.bookkeeping_class, graded in one grade_class.py run."""
    import test_collect
    import test_report
    from instructor.grade_class import grade_class

    prepared_course(root, [A1], "c.Execute.timeout = 20")
    release, solution = read(release_path(A1, root)), read(solution_path(A1, root))
    report_class = test_report.class_of_01(release, solution)
    bookkeeping, other = test_collect.bookkeeping_class(root, release, solution)
    assert not set(report_class) & set(bookkeeping)
    for student, nb in {**report_class, **bookkeeping}.items():
        place(root, student, A1, nb)
    statuses = grade_class([A1], root=root, quiet=True)
    return SimpleNamespace(root=root, statuses=statuses, report_students=set(report_class),
                           bookkeeping_students=set(bookkeeping), other=other)
