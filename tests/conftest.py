"""Shared fixtures: the course's assignments, temporary course copies, and one real
nbgrader round trip per assignment (run once per test session, in the background).

A round trip copies the course to a temporary folder, runs generate_assignment,
places submissions, autogrades each student and generates feedback, all with the
course's own nbgrader_config.py and instructor/ scripts. The submissions are the
instructor's notebook ("instructor", full marks), the untouched student notebook
("untouched", 0 points), plus the wrong submissions of `tests/test_<assignment>.py`:
its `MISTAKES` table or its `submissions(release, solution)` function, as far as they are
in its round-trip set (`round_trip_students`; the rest are graded in-process only, by
tests/in_process.py). Its `LOST` table gives the expected scores (tests/test_round_trips.py checks them; `EXTRA_CONFIG`
holds lines appended to the copy's nbgrader_config.py).

Set COURSE_TESTS_NO_PREFETCH=1 to run the round trips in the test process instead of
in background subprocesses (e.g. to debug one).
"""

from __future__ import annotations

import copy
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
import pytest

REPO = Path(__file__).resolve().parents[1]
for path in (REPO, Path(__file__).resolve().parent):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from instructor.common import assignments, use_venv_tools  # noqa: E402

use_venv_tools()
ASSIGNMENTS = assignments(REPO)
COPIED = ["nbgrader_config.py", "solutions", "notebooks", "instructor"]


# --- notebooks ----------------------------------------------------------------------
def solution_path(assignment: str, root: Path = REPO) -> Path:
    return root / "solutions" / assignment / f"{assignment}.ipynb"


def release_path(assignment: str, root: Path = REPO) -> Path:
    return root / "notebooks" / assignment / f"{assignment}.ipynb"


def place(root: Path, student: str, assignment: str, nb) -> None:
    """File `nb` (a notebook, or raw file content such as a broken notebook) as `student`'s submission."""
    dest = root / "grading" / "submitted" / student / assignment
    dest.mkdir(parents=True, exist_ok=True)
    if isinstance(nb, str):       # raw file content, e.g. a broken notebook
        (dest / f"{assignment}.ipynb").write_text(nb)
    else:
        nbformat.write(nb, str(dest / f"{assignment}.ipynb"))


def read(path: Path):
    return nbformat.read(str(path), as_version=4)


def nbgrader_meta(cell) -> dict:
    return cell.get("metadata", {}).get("nbgrader", {})


def cell_by_id(nb, grade_id: str):
    for cell in nb.cells:
        if nbgrader_meta(cell).get("grade_id") == grade_id:
            return cell
    raise KeyError(f"no cell with grade_id {grade_id!r}")


def output_text(nb, grade_id: str) -> str:
    """What a cell of an executed notebook shows: its errors and printed text."""
    return "\n".join(f"{o.get('ename', '')}: {o.get('evalue', '')}" + o.get("text", "")
                     for o in merged_streams(cell_by_id(nb, grade_id).get("outputs", [])))


def merged_streams(outputs) -> list[dict]:
    """A cell's outputs with each run of stream outputs of one name (stdout, stderr) as one: a kernel may send
    one print's text in two messages ("BLOCKED" and " solutions ..."), which a join with newlines would split."""
    merged = []
    for output in outputs:
        last = merged[-1] if merged else None
        if (output.get("output_type") == "stream" and last is not None and last.get("output_type") == "stream"
                and last.get("name") == output.get("name")):
            merged[-1] = dict(last, text=last.get("text", "") + output.get("text", ""))
        else:
            merged.append(output)
    return merged


def with_answers(release, answers: dict[str, str]):
    """A copy of the student notebook whose answer cells hold `answers` {grade_id: source}."""
    nb = copy.deepcopy(release)
    for grade_id, source in answers.items():
        cell = cell_by_id(nb, grade_id)
        assert nbgrader_meta(cell).get("solution"), f"{grade_id} is not an answer cell"
        cell.source = source
    return nb


def solution_answers(solution) -> dict[str, str]:
    """{grade_id: source} of the instructor's answer cells."""
    return {nbgrader_meta(c)["grade_id"]: c.source for c in solution.cells
            if nbgrader_meta(c).get("solution")}


def solved(release, solution):
    """The student notebook with every answer cell filled in from the instructor's notebook."""
    return with_answers(release, solution_answers(solution))


def with_mistakes(release, solution, mistakes: dict) -> dict:
    """Wrong submissions {student: notebook}: the instructor's answers, each edited as
    `mistakes[student]`, a list of (grade_id, old text, new text)."""
    out = {}
    for student, edits in mistakes.items():
        answers = solution_answers(solution)
        for grade_id, old, new in edits:
            source = answers[grade_id]
            assert source.count(old) == 1, f"the solution cell changed: {old!r} is not in {grade_id} exactly once"
            answers[grade_id] = source.replace(old, new)
        out[student] = with_answers(release, answers)
    return out


# --- temporary course copies ---------------------------------------------------------------
def copy_course(dest: Path, extra_config: str = "") -> Path:
    """The course's nbgrader set-up (config, solutions, notebooks, instructor) in `dest`."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        src = REPO / name
        if src.is_dir():
            # compiled modules come along (their source's mtime is kept, so they stay valid): a script run in
            # the copy does not compile instructor/ again
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        else:
            shutil.copy2(src, dest / name)
    if extra_config:
        with open(dest / "nbgrader_config.py", "a") as f:
            f.write("\n# added by the tests\n" + extra_config + "\n")
    return dest


@dataclass
class GradingRun:
    """What a round trip left behind, for the tests to inspect."""
    assignment: str
    root: Path
    rows: dict[str, dict]                       # student -> row of instructor/autograde.py
    cell_scores: dict[str, dict[str, float]]    # student -> grade_id -> points
    max_scores: dict[str, float]                # grade_id -> points
    feedback_problems: list[str]
    expected: dict[str, float] = field(default_factory=dict)

    def total(self, student: str) -> float:
        return float(self.rows[student]["score"])

    def autograded(self, student: str):
        return read(self.root / "grading" / "autograded" / student / self.assignment
                    / f"{self.assignment}.ipynb")

    def feedback_html(self, student: str) -> str:
        page = (self.root / "grading" / "feedback" / student / self.assignment
                / f"{self.assignment}.html")
        return page.read_text(encoding="utf-8")


def assignment_module(assignment: str):
    """tests/test_<assignment>.py, if there is one (its submissions and expected scores)."""
    try:
        return importlib.import_module(f"test_{assignment}")
    except ModuleNotFoundError as exc:
        if exc.name != f"test_{assignment}":
            raise
        return None


def all_submissions(module, release, solution) -> dict:
    """{student: notebook (or raw text)} of an assignment's table: "instructor", "untouched",
    then its `submissions(release, solution)` or its `MISTAKES`."""
    submissions = {"instructor": solution, "untouched": release}
    if module is not None and hasattr(module, "submissions"):
        submissions.update(module.submissions(release, solution))
    elif module is not None and hasattr(module, "MISTAKES"):
        submissions.update(with_mistakes(release, solution, module.MISTAKES))
    return submissions


def combined_parts(combined_alternatives: dict) -> set[str]:
    """The alternative-correct submissions that go through nbgrader inside a combined one: the parts
    named by a table's `COMBINED_ALTERNATIVES` {combined submission: [its parts]}."""
    return {part for parts in combined_alternatives.values() for part in parts}


def combined_edits(edits: dict, combined_alternatives: dict) -> dict:
    """{combined submission: the edits of its parts, in order}, from a table's edits per submission."""
    return {name: [change for part in parts for change in edits[part]]
            for name, parts in combined_alternatives.items()}


def round_trip_students(module) -> set[str]:
    """The submissions of a table that go through nbgrader: its `ROUND_TRIP`, by default what
    grading in-process (tests/in_process.py) cannot show: the instructor's notebook, the
    untouched one, the one that combines several mistakes (`COMBINED`, default
    "several_mistakes"), the alternative-correct ones (those that lose nothing; those that
    `COMBINED_ALTERNATIVES` puts together in one submission go through inside it), the
    `BROKEN`, `FLAGGED` and `NOT_IN_PROCESS` ones. Every submission is graded in-process too,
    but those of NOT_IN_PROCESS (tests/test_round_trips.py)."""
    if hasattr(module, "ROUND_TRIP"):
        return set(module.ROUND_TRIP)
    lost = getattr(module, "LOST", {})
    inside_combined = combined_parts(getattr(module, "COMBINED_ALTERNATIVES", {}))
    return ({"instructor", "untouched", getattr(module, "COMBINED", "several_mistakes")}
            | ({student for student, cells in lost.items() if not cells} - inside_combined)
            | set(getattr(module, "BROKEN", {})) | set(getattr(module, "FLAGGED", set()))
            | set(getattr(module, "NOT_IN_PROCESS", {})))


def grade(assignment: str, root: Path) -> GradingRun:
    """Run the whole nbgrader round trip for `assignment` in a fresh course copy at `root`."""
    from nbgrader.api import Gradebook, MissingEntry

    from instructor.autograde import autograde_all
    from instructor.common import nbgrader_api
    from instructor.feedback import generate_feedback
    from instructor.regenerate import regenerate

    module = assignment_module(assignment)
    copy_course(root, getattr(module, "EXTRA_CONFIG", ""))
    regenerate([assignment], root)
    release, solution = read(release_path(assignment, root)), read(solution_path(assignment, root))
    submissions = all_submissions(module, release, solution)
    if module is not None and hasattr(module, "LOST"):
        chosen = round_trip_students(module)
        submissions = {student: nb for student, nb in submissions.items() if student in chosen}
    expected = {}
    if module is not None and hasattr(module, "LOST"):
        from test_round_trips import expected_scores
        expected = expected_scores(module)
    elif module is not None:
        expected = dict(getattr(module, "EXPECTED_SCORES", {}))
    expected = {student: score for student, score in expected.items() if student in submissions}
    for student, nb in submissions.items():
        place(root, student, assignment, nb)
    api = nbgrader_api(root)
    rows = {row["student"]: row for row in autograde_all(assignment, root=root, api=api)}
    problems = generate_feedback(assignment, root=root, api=api)
    cell_scores, max_scores = {}, {}
    with Gradebook(api.coursedir.db_url) as gb:
        cells = [(nb.name, cell.name, cell.max_score)
                 for nb in gb.find_assignment(assignment).notebooks for cell in nb.grade_cells]
        max_scores = {name: points for _, name, points in cells}
        for student in submissions:
            cell_scores[student] = {}
            for notebook, name, _ in cells:
                try:
                    cell_scores[student][name] = gb.find_grade(name, notebook, assignment, student).score
                except MissingEntry:
                    cell_scores[student][name] = None
    return GradingRun(assignment, root, rows, cell_scores, max_scores, problems, expected)


def save_run(run: GradingRun) -> None:
    data = {k: (str(v) if isinstance(v, Path) else v) for k, v in run.__dict__.items()}
    (run.root / "grading_run.json").write_text(json.dumps(data))


def load_run(root: Path) -> GradingRun:
    data = json.loads((root / "grading_run.json").read_text())
    data["root"] = Path(data["root"])
    return GradingRun(**data)


# --- running the round trips in the background ------------------------------------------------
# A round trip autogrades several notebooks, each in a fresh kernel: seconds each. So as
# soon as pytest knows which assignments its selected tests need, it starts their round
# trips in subprocesses (as many at a time as there are CPUs), and the other tests run
# meanwhile. The `grading_run` fixture waits for the one it is asked for.
_RUNS: dict[str, GradingRun] = {}
_PREFETCH: dict[str, Future] = {}
_POOL: ThreadPoolExecutor | None = None
_PROCESSES: list[subprocess.Popen] = []
_TMP: Path | None = None


def pytest_configure(config):
    config.pluginmanager.register(HeavyGroupsFirst(), "course-heavy-groups-first")
    # nbgrader's own code trips these; they say nothing about the course.
    config.addinivalue_line("filterwarnings", "ignore:Object of type .* not in session")
    config.addinivalue_line("filterwarnings", "ignore:Cell is missing an id field")


# --- tiers (pyproject.toml registers the marks; `make test-fast` runs the tests with none) -----------------
#: test modules that are one tier as a whole: they drive a browser, build the release, or grade through
#: nbgrader and the instructor scripts in every test
MODULE_TIERS = {
    "test_browser.py": "browser", "test_release.py": "release",
    **{name: "integration" for name in (
        "test_round_trips.py", "test_tamper.py", "test_sandbox.py", "test_seeds.py", "test_grade_class.py",
        "test_resubmission.py", "test_midterm_change.py", "test_report.py", "test_lms_round_trip.py",
        "test_released_versions.py", "test_instructor_guide.py", "test_exports.py", "test_collect.py",
        "test_lms_collect.py")},
}
#: fixtures that grade a class through nbgrader: a test that uses one is an integration test wherever it is
GRADING_FIXTURES = {"grading_run", "tamper_class", "class_of_01", "graded_class"}


#: session fixtures that several modules share: under pytest-xdist (`make test`: -n 2 --dist loadgroup) the
#: tests that use one run on one worker, so that it is made once (a session fixture is made per worker)
SHARED_FIXTURES = {"grading_run": "round-trips", "tamper_class": "hostile-class", "class_of_01": "class-of-01"}


#: the groups that take minutes, longest first (the last full run's times). `make test` gives them out in this order
#: (`--no-loadscope-reorder`: xdist would otherwise start the groups with the most tests first), so that the long
#: ones start at once and the short ones fill in around them, and no worker is left alone with a long one at the
#: end. The round trips start when their group does. Other groups follow: those of a tier first, in file order.
HEAVY_GROUPS = ["round-trips", "test_browser.py", "test_release.py", "hostile-class", "test_stats.py",
                "test_seeds.py", "test_site.py", "test_instructor_guide.py", "test_lms_round_trip.py",
                "test_resubmission.py", "test_midterm_change.py", "test_deadlines.py", "class-of-01"]


def group_rank(group: str, tiered: bool) -> int:
    """Where a group's tests come in the run: HEAVY_GROUPS in their order, then the other groups of a tier."""
    return HEAVY_GROUPS.index(group) if group in HEAVY_GROUPS else len(HEAVY_GROUPS) + (0 if tiered else 1)


def xdist_group(item) -> str:
    """The xdist group of a test: the shared session fixture it uses, else its module (whose module-scoped
    fixtures are then made once, and whose temporary files, gradebooks and servers no other worker sees)."""
    names = set(getattr(item, "fixturenames", ()))
    return next((group for fixture, group in SHARED_FIXTURES.items() if fixture in names), item.path.name)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    grouped = config.pluginmanager.hasplugin("xdist")
    for item in items:
        tier = tier_of(item)
        if tier is not None:
            item.add_marker(getattr(pytest.mark, tier))
        if grouped:
            item.add_marker(pytest.mark.xdist_group(xdist_group(item)))


class HeavyGroupsFirst:
    """Under pytest-xdist (on each worker, which all collect alike): the tests in group_rank order, each group's
    tests in their order, so that a module's fixtures are still made once. Runs after pytest's own reordering."""

    @pytest.hookimpl(trylast=True)
    def pytest_collection_modifyitems(self, config, items):
        if os.environ.get("PYTEST_XDIST_WORKER"):
            ranks = {id(item): group_rank(xdist_group(item), tier_of(item) is not None) for item in items}
            items.sort(key=lambda item: ranks[id(item)])


def tier_of(item) -> str | None:
    """integration, browser or release: by module (MODULE_TIERS) or by a grading fixture; None for the fast tier."""
    tier = MODULE_TIERS.get(item.path.name)
    if tier is None and GRADING_FIXTURES & set(getattr(item, "fixturenames", ())):
        tier = "integration"
    return tier


def _needs_round_trip(item):
    if "grading_run" not in getattr(item, "fixturenames", ()):
        return None
    callspec = getattr(item, "callspec", None)
    if callspec is not None and "assignment" in callspec.params:
        return callspec.params["assignment"]
    return getattr(item.module, "ASSIGNMENT", None)


def _grade_in_subprocess(assignment: str, root: Path) -> GradingRun:
    code = ("import sys; sys.path[:0] = sys.argv[3:5]; import conftest; "
            "conftest.save_run(conftest.grade(sys.argv[1], conftest.Path(sys.argv[2])))")
    proc = subprocess.Popen([sys.executable, "-c", code, assignment, str(root),
                             str(Path(__file__).parent), str(REPO)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=str(REPO))
    _PROCESSES.append(proc)
    output, _ = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"the round trip of {assignment} failed:\n{output[-5000:]}")
    return load_run(root)


_WANTED: list[str] = []


def pytest_collection_finish(session):
    global _WANTED
    _WANTED = sorted({a for a in map(_needs_round_trip, session.items) if a})
    if session.config.option.collectonly:
        _WANTED = []    # nothing runs
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return          # every worker collects every test: the one that runs the round trips starts them
    _start_round_trips()


def _start_round_trips():
    """Start the round trips the selected tests need, in the background (once)."""
    global _POOL, _TMP, _WANTED
    wanted, _WANTED = _WANTED, []
    if not wanted or os.environ.get("COURSE_TESTS_NO_PREFETCH"):
        return
    _TMP = Path(tempfile.mkdtemp(prefix="course-round-trips-"))
    _POOL = ThreadPoolExecutor(max_workers=max(1, min(len(wanted), os.cpu_count() or 1)))
    for assignment in wanted:
        _PREFETCH[assignment] = _POOL.submit(_grade_in_subprocess, assignment, _TMP / assignment)


def pytest_sessionfinish(session, exitstatus):
    for proc in _PROCESSES:
        if proc.poll() is None:
            proc.kill()
    if _POOL is not None:
        _POOL.shutdown(wait=True, cancel_futures=True)
    if _TMP is not None:
        shutil.rmtree(_TMP, ignore_errors=True)
    from graded_class import remove_templates
    remove_templates()


@pytest.fixture(scope="session")
def grading_run(tmp_path_factory):
    """`grading_run(assignment)`: the round trip of that assignment (run once per session)."""
    _start_round_trips()            # under pytest-xdist: on the worker that runs the "round-trips" group
    def get(assignment: str) -> GradingRun:
        if assignment not in _RUNS:
            if assignment in _PREFETCH:
                _RUNS[assignment] = _PREFETCH[assignment].result()
            else:
                _RUNS[assignment] = grade(assignment, tmp_path_factory.mktemp(f"course-{assignment}"))
        return _RUNS[assignment]
    return get


@pytest.fixture(scope="session")
def tamper_class(tmp_path_factory):
    """The adversarial fixtures of tests/fixtures/tamper/, the sandbox's hostile submissions and an
    honest class around them, graded once per session by instructor/grade_class.py
    (tests/graded_class.py grade_hostile_class; read by tests/test_tamper.py, tests/test_grade_class.py
    and tests/test_sandbox.py)."""
    from graded_class import grade_hostile_class

    return grade_hostile_class(tmp_path_factory.mktemp("tamper") / "course")


@pytest.fixture(scope="session")
def class_of_01(tmp_path_factory):
    """The small class of 01 that tests/test_report.py and tests/test_collect.py read, graded once per
    session by instructor/grade_class.py (tests/graded_class.py grade_class_of_01); a test that changes
    it works on a copy (graded_class.graded_copy)."""
    from graded_class import grade_class_of_01

    return grade_class_of_01(tmp_path_factory.mktemp("class-of-01") / "course")


def lesson_mentions(assignment: str) -> dict[str, str]:
    """{cell id: the words around it} of every cell of the student notebook that mentions "lesson"."""
    import re

    cells = read(release_path(assignment)).cells
    assert len(cells) > 10
    return {c.get("id"): m.group(0) for c in cells
            for m in [re.search(r".{0,40}\blesson.{0,40}", c.source, re.I | re.S)] if m}
