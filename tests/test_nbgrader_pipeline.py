"""The nbgrader pipeline, for every assignment in solutions/ (tests/conftest.py finds them).

- nbgrader_config.py puts nbgrader's folders where the course says;
- every solution notebook runs under nbval; the template too; no legend of its figures covers data;
- notebooks/ is exactly what regenerating from solutions/ gives, and regenerating is
  deterministic;
- student notebooks hold no outputs, solutions or hidden tests, and run as-is with
  failures only in the students' stubs (checked with nbgrader's own Validator);
- a real round trip: the instructor's notebook gets full marks, the untouched one 0,
  and the feedback pages show no hidden test.
Per-assignment submissions and scores live in tests/test_<assignment>.py.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from conftest import (ASSIGNMENTS, REPO, copy_course, nbgrader_meta, read, release_path,
                      solution_path)
from instructor.common import HIDDEN_BEGIN, hidden_test_lines, leaked_lines, load_config, page_text
from instructor.regenerate import differences, regenerate

pytestmark = pytest.mark.skipif(not ASSIGNMENTS, reason="no assignment in solutions/")
SOLUTION_MARKERS = ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")


# --- configuration -------------------------------------------------------------------
def test_config_puts_nbgrader_folders_where_the_course_says():
    config = load_config(REPO)
    cd = config.CourseDirectory
    assert (cd.source_directory, cd.release_directory) == ("solutions", "notebooks")
    for step in ("submitted", "autograded", "feedback", "solution", "source_with_tests"):
        assert getattr(cd, f"{step}_directory") == f"grading/{step}"
    assert cd.db_url == f"sqlite:///{REPO / 'grading' / 'gradebook.db'}"
    assert config.ZipCollectApp.downloaded_directory == "grading/downloaded"
    assert 0 < config.Execute.timeout <= 120
    assert config.IgnorePattern.enabled and re.search(config.IgnorePattern.pattern, "RuntimeWarning: x")
    names = [p if isinstance(p, str) else p.__name__ for p in config.GenerateFeedback.preprocessors]
    assert "HideHiddenTests" in names


def test_grading_folder_is_git_ignored():
    ignored = subprocess.run(["git", "check-ignore", "-q", "grading/gradebook.db"], cwd=REPO)
    assert ignored.returncode == 0, "grading/ must be in .gitignore"


# --- instructor notebooks ---------------------------------------------------------------
#: An IPython start-up file for nbval's kernel: after every cell, before the inline back-end shows and closes
#: the cell's figures, the legends of each open figure are measured (course_lib.plotting.legend_overlaps) and
#: written, with the cell's source, as one JSON line to $COURSE_LEGEND_LOG. Anything it cannot do is written
#: there too, so that a broken measurement fails the test instead of passing it.
LEGEND_STARTUP = r'''
import json as _json, os as _os, sys as _sys
from IPython import get_ipython as _get_ipython

_course_cell = {"source": None}


def _course_before(info):
    _course_cell["source"] = info.raw_cell


def _course_legends():
    record = {"source": _course_cell["source"], "figures": 0, "found": []}
    try:
        if "matplotlib.pyplot" in _sys.modules:
            import matplotlib.pyplot as plt
            from course_lib.plotting import legend_overlaps
            for number in plt.get_fignums():
                record["figures"] += 1
                record["found"] += [str(o) for o in legend_overlaps(plt.figure(number)) if o]
    except Exception as error:       # noqa: BLE001 -- reported to the test, which fails on it
        record["error"] = f"{type(error).__name__}: {error}"
    with open(_os.environ["COURSE_LEGEND_LOG"], "a", encoding="utf-8") as log:
        log.write(_json.dumps(record) + "\n")


_get_ipython().events.register("pre_run_cell", _course_before)
_get_ipython().events.register("post_execute", _course_legends)
'''
_NBVAL_RUNS: dict = {}


def nbval_run(notebook: Path):
    """nbval's run of a solution notebook (once per process): the finished process and the legend records
    of its cells ({"source", "figures", "found"[, "error"]}, one per cell run; see LEGEND_STARTUP)."""
    if notebook not in _NBVAL_RUNS:
        with tempfile.TemporaryDirectory(prefix="course-nbval-") as tmp:
            startup = Path(tmp) / "ipython" / "profile_default" / "startup"
            startup.mkdir(parents=True)
            (startup / "00-course-legends.py").write_text(LEGEND_STARTUP, encoding="utf-8")
            log = Path(tmp) / "legends.jsonl"
            log.touch()
            env = dict(os.environ, IPYTHONDIR=str(Path(tmp) / "ipython"), COURSE_LEGEND_LOG=str(log))
            run = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "-q", "-p", "no:cacheprovider",
                                  "--rootdir", str(notebook.parent), str(notebook)],
                                 cwd=notebook.parent, env=env, capture_output=True, text=True, timeout=600)
            records = [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]
        _NBVAL_RUNS[notebook] = run, records
    return _NBVAL_RUNS[notebook]


@pytest.mark.integration
@pytest.mark.parametrize("notebook", [solution_path(a) for a in ASSIGNMENTS]
                         + sorted((REPO / "solutions" / "_template").glob("*.ipynb")),
                         ids=lambda p: p.parent.name)
def test_solution_notebook_runs_under_nbval(notebook):
    run, _ = nbval_run(notebook)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]


def _cell_named(notebook, source: str) -> str:
    """'cell 12 (demo-plot)': the code cell of `notebook` whose source nbval ran as `source`."""
    for index, cell in enumerate(notebook.cells):
        if cell.cell_type == "code" and cell.source.strip() == (source or "").strip():
            return f"cell {index} ({cell.get('id', '?')})"
    return f"a cell that starts {(source or '').strip()[:60]!r}"


@pytest.mark.integration
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_no_legend_covers_data_in_the_notebooks_own_figures(assignment):
    """Every figure a solution notebook draws under nbval (the kernel's inline back-end, each cell's figures
    measured after it runs and before they are shown): no legend on top of data (tests/test_figures.py
    checks the course's figure functions the same way)."""
    run, records = nbval_run(solution_path(assignment))
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    notebook = read(solution_path(assignment))
    code_cells = sum(c.cell_type == "code" for c in notebook.cells)
    assert len(records) == code_cells, f"{len(records)} cells measured, {code_cells} run: the measurement broke"
    errors = [f"{_cell_named(notebook, r['source'])}: {r['error']}" for r in records if "error" in r]
    assert errors == [], "the legends could not be measured:\n" + "\n".join(errors)
    assert sum(r["figures"] for r in records), f"{assignment}: no figure was drawn"
    found = [f"{_cell_named(notebook, r['source'])}: {o}" for r in records for o in r["found"]]
    assert found == [], f"{assignment}: legends on top of data:\n" + "\n".join(found)


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_grade_cells_are_well_formed(assignment):
    solution = read(solution_path(assignment))
    ids = [nbgrader_meta(c)["grade_id"] for c in solution.cells if nbgrader_meta(c)]
    assert len(ids) == len(set(ids)), "grade_ids must be unique"
    first_code = next(c for c in solution.cells if c.cell_type == "code")
    assert "setup()" in first_code.source and nbgrader_meta(first_code).get("locked"), \
        "the first code cell is the read-only set-up cell calling setup()"
    answers = [c for c in solution.cells if nbgrader_meta(c).get("solution")]
    grade_cells = [c for c in solution.cells if nbgrader_meta(c).get("grade")]
    assert answers and grade_cells, "an assignment has answer cells and graded test cells"
    for cell in solution.cells:
        meta = nbgrader_meta(cell)
        if HIDDEN_BEGIN in cell.source:
            assert meta.get("grade") and not meta.get("solution"), "hidden tests only in test cells"
        if meta.get("grade"):
            assert meta.get("locked") and meta.get("points", 0) > 0, meta["grade_id"]
        if meta.get("solution"):
            assert "### BEGIN SOLUTION" in cell.source, meta["grade_id"]
    assert not any(c.outputs for c in solution.cells if c.cell_type == "code"), \
        "clear outputs before committing solutions/ (instructor/regenerate.py does it)"


# --- the one grading pattern (docs/TEMPLATE.md) ------------------------------------------------
#: assignment -> (its course_lib module, the alias the set-up cell imports it as)
MODULES = {
    "01_interaction_control": ("interaction", "ic"), "02_jacobian_transpose": ("force_feedback", "ff"),
    "03_impedance_control": ("impedance", "imp"), "04_admittance_control": ("admittance", "adm"),
    "05_direct_force_control": ("direct_force", "df"), "06_hybrid_control": ("hybrid", "hyb"),
    "07_monopod": ("monopod", "monopod"),
}


def _code_lines(text: str) -> list[str]:
    return [l for l in text.splitlines() if l.strip() and not l.strip().startswith("#")]


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_every_hidden_region_is_a_call_into_the_assignment_module(assignment):
    module, alias = MODULES[assignment]
    solution = read(solution_path(assignment))
    setup_cell = next(c for c in solution.cells if c.cell_type == "code")
    wanted = f"import {module} as {alias}" if module != alias else f"import {module}"
    assert f"from course_lib {wanted}" in setup_cell.source, f"the set-up cell should say: from course_lib {wanted}"
    for cell in solution.cells:
        if HIDDEN_BEGIN in cell.source:
            region = cell.source.split(HIDDEN_BEGIN)[1].split("### END HIDDEN TESTS")[0]
            grade_id = nbgrader_meta(cell).get("grade_id")
            assert len(_code_lines(region)) <= 5, f"{grade_id}: at most 5 code lines, got:\n{region}"
            hidden = f"from course_lib.keys import {module} as hidden"
            if hidden in region:   # the hidden checks of the grading package: one import, one call
                lines = _code_lines(region)
                assert lines[0] == hidden and len(lines) == 2 and lines[1].startswith("hidden.check_"), \
                    (grade_id, region)
                continue
            assert "reload" not in region and f"{alias}.check_" in region, (grade_id, region)


def test_assignment_modules_stand_side_by_side():
    """No assignment module or package imports another; what they share lives on the floor."""
    from test_import_graph import import_graph

    names = {module for module, _ in MODULES.values()}
    graph = import_graph(REPO / "course_lib", "course_lib")
    for module in sorted(names):
        mine = [m for m in graph if m == f"course_lib.{module}" or m.startswith(f"course_lib.{module}.")]
        assert mine, f"course_lib has no module or package {module}"
        for name in mine:
            others = {t.split(".")[1] for t in graph[name] if t.count(".") >= 1} & names
            assert not others - {module}, f"{name} imports {others - {module}}"


def test_only_checks_asks_whether_nbgrader_runs():
    for path in sorted((REPO / "course_lib").rglob("*.py")):
        if path.name != "checks.py":
            assert "NBGRADER_EXECUTION" not in path.read_text(), f"{path.name}: use course_lib.checks.is_grading()"


# --- student notebooks -----------------------------------------------------------------
@pytest.mark.integration
def test_notebooks_are_what_regenerating_from_solutions_gives():
    assert differences((), REPO) == []


@pytest.mark.integration
def test_regenerating_twice_gives_identical_bytes():
    with tempfile.TemporaryDirectory() as one, tempfile.TemporaryDirectory() as two:
        regenerate(ASSIGNMENTS, REPO, release_dir=Path(one), clean=False)
        regenerate(ASSIGNMENTS, REPO, release_dir=Path(two), clean=False)
        files = sorted(p.relative_to(one) for p in Path(one).rglob("*") if p.is_file())
        assert files
        for rel in files:
            assert (Path(one) / rel).read_bytes() == (Path(two) / rel).read_bytes(), rel


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_student_notebook_holds_no_outputs_solutions_or_hidden_tests(assignment):
    release, solution = read(release_path(assignment)), read(solution_path(assignment))
    text = "\n".join(c.source for c in release.cells)
    for marker in SOLUTION_MARKERS:
        assert marker not in text
    visible = set(l.strip() for c in release.cells for l in c.source.splitlines())
    for line in hidden_test_lines(solution_path(assignment)):
        assert line not in visible, f"hidden test line in the student notebook: {line!r}"
    for cell in solution.cells:
        if nbgrader_meta(cell).get("solution"):
            region = cell.source.split("### BEGIN SOLUTION")[1].split("### END SOLUTION")[0]
            for line in region.splitlines():
                if len(line.strip()) >= 12:
                    assert line.strip() not in visible, f"solution line in the student notebook: {line!r}"
    for cell in release.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
        if nbgrader_meta(cell).get("solution"):
            assert "raise NotImplementedError()" in cell.source


@pytest.mark.integration
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_student_notebook_run_as_is_fails_only_in_the_stubs(assignment, tmp_path):
    """nbgrader's Validator (what the Validate button runs), on every code cell."""
    from nbgrader.validator import Validator

    root = copy_course(tmp_path)
    validator = Validator(config=load_config(root), validate_all=True)
    results = validator.validate(str(release_path(assignment, root)))
    assert set(results) <= {"failed"}, results
    failed = results.get("failed", [])
    assert failed, "an untouched notebook should fail its self-checks"
    for cell in failed:
        assert "NotImplementedError" in cell["raw_error"], (
            "a cell failed for another reason than an unanswered stub "
            f"(or wrote to stderr):\n{cell['source'][:500]}\n---\n{cell['raw_error'][-1500:]}")


# --- the round trip ----------------------------------------------------------------------
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_round_trip_scores(assignment, grading_run):
    run = grading_run(assignment)
    max_score = sum(run.max_scores.values())
    assert max_score > 0
    for student, row in run.rows.items():
        assert not row["status"].startswith("FAILED") or student in run.expected, (student, row)
    assert run.total("instructor") == pytest.approx(max_score), run.cell_scores["instructor"]
    assert run.total("untouched") == 0, run.cell_scores["untouched"]
    for student, score in run.expected.items():
        assert run.total(student) == pytest.approx(score, abs=1e-3), (student, run.cell_scores[student])


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_feedback_shows_no_hidden_tests(assignment, grading_run):
    run = grading_run(assignment)
    assert run.feedback_problems == []
    release = read(release_path(assignment, run.root))
    release_lines = set(l.strip() for c in release.cells for l in c.source.splitlines())
    solution = read(solution_path(assignment, run.root))
    every_hidden_line = [l.strip() for c in solution.cells if HIDDEN_BEGIN in c.source
                         for l in c.source.split(HIDDEN_BEGIN, 1)[1].splitlines()
                         if len(l.strip()) >= 8 and l.strip() not in release_lines]
    for student in run.rows:
        if run.rows[student]["status"].startswith("FAILED"):
            continue
        page = run.feedback_html(student)
        assert "Score" in page_text(page)
        assert leaked_lines(page, hidden_test_lines(solution_path(assignment, run.root))) == []
    # The untouched student wrote nothing, so *no* hidden line (answer keys included) may show.
    text = page_text(run.feedback_html("untouched"))
    shown = set(l.strip() for l in text.splitlines())
    shown |= {re.sub(r"^(?:-*>\s*)?\d+\s+", "", l) for l in shown}
    assert [l for l in every_hidden_line if l in shown] == []


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_untouched_feedback_says_what_is_missing(assignment, grading_run):
    """Every failed test cell of the untouched notebook names the unanswered function."""
    run = grading_run(assignment)
    nb = run.autograded("untouched")
    for cell in nb.cells:
        if nbgrader_meta(cell).get("grade") and cell.cell_type == "code":
            errors = [o for o in cell.outputs if o.output_type == "error"]
            assert errors, f"{nbgrader_meta(cell)['grade_id']} passed on an untouched notebook"
            assert "NotImplementedError" in errors[0].evalue or errors[0].ename == "NotImplementedError"


# --- placing submissions ---------------------------------------------------------------------
@pytest.mark.integration
def test_collect_a_folder_per_student(tmp_path):
    from instructor.collect import collect_folder

    assignment = ASSIGNMENTS[0]
    root = copy_course(tmp_path / "course")
    incoming = tmp_path / "incoming"
    release = release_path(assignment, root)
    (incoming / "alice").mkdir(parents=True)
    (incoming / "alice" / f"{assignment} (2).ipynb").write_bytes(release.read_bytes())
    (incoming / "bob" / assignment).mkdir(parents=True)
    (incoming / "bob" / assignment / release.name).write_bytes(release.read_bytes())
    (incoming / "carol").mkdir()
    report = collect_folder(assignment, incoming, root)
    assert report["alice"].startswith("collected") and "filed as" in report["alice"]
    assert report["bob"] == "collected" and report["carol"].startswith("skipped")
    for student in ("alice", "bob"):
        assert (root / "grading" / "submitted" / student / assignment / release.name).is_file()
    assert collect_folder(assignment, incoming, root)["bob"].startswith("unchanged")


@pytest.mark.integration
def test_collect_an_lms_zip_with_nbgrader_zip_collect(tmp_path):
    import zipfile

    from instructor.collect import collect_zip

    assignment = ASSIGNMENTS[0]
    root = copy_course(tmp_path / "course")
    release = release_path(assignment, root)
    archive = tmp_path / "download.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr(f"class/dave/{release.name}", release.read_text())
        z.writestr("class/erin/my work.ipynb", release.read_text())
        z.writestr(f"class/frank/{assignment}/{release.name}", release.read_text())
        z.writestr("__MACOSX/class/dave/._x.ipynb", "junk")
    assert collect_zip(assignment, archive, root) == 0
    for student in ("dave", "erin", "frank"):
        assert (root / "grading" / "submitted" / student / assignment / release.name).is_file(), student


# --- nbgrader's own command line ------------------------------------------------------------------
@pytest.mark.integration
def test_standard_nbgrader_commands_work_from_the_course_root(tmp_path):
    """generate_assignment, autograde, generate_feedback and export, as an instructor types them."""
    assignment = ASSIGNMENTS[0]
    root = copy_course(tmp_path)

    def nbgrader(*args):
        run = subprocess.run([sys.executable, "-m", "nbgrader", *args], cwd=root,
                             capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, f"nbgrader {' '.join(args)}:\n{run.stdout[-2000:]}\n{run.stderr[-4000:]}"
        return run

    nbgrader("generate_assignment", assignment, "--force")
    assert (root / "grading" / "gradebook.db").is_file()
    assert release_path(assignment, root).read_bytes() == release_path(assignment).read_bytes(), \
        "plain `nbgrader generate_assignment` must give the committed student notebook"
    submitted = root / "grading" / "submitted" / "student1" / assignment
    submitted.mkdir(parents=True)
    (submitted / f"{assignment}.ipynb").write_bytes(solution_path(assignment, root).read_bytes())
    nbgrader("autograde", assignment)
    nbgrader("generate_feedback", assignment)
    nbgrader("export", "--to", "grading/grades.csv")
    grades = (root / "grading" / "grades.csv").read_text().splitlines()
    assert grades[0].startswith("assignment,") and f"{assignment}," in grades[1] and ",student1," in grades[1]
    page = (root / "grading" / "feedback" / "student1" / assignment / f"{assignment}.html").read_text()
    assert leaked_lines(page, hidden_test_lines(solution_path(assignment, root))) == []


def test_the_leak_check_sees_hidden_code_in_sources_and_tracebacks():
    hidden = ['check_labels(classify_tasks, {', '"3D printing": "motion",']
    source = ('<pre><span class="n">check_labels</span><span class="p">(</span>classify_tasks, '
              '<span class="p">{</span></pre>')
    traceback = '<pre><span class="ansi-green-fg">----&gt; 5</span>     &quot;3D printing&quot;: &quot;motion&quot;,</pre>'
    assert leaked_lines(source, hidden) == [hidden[0]]
    assert leaked_lines(traceback, hidden) == [hidden[1]]
    assert leaked_lines("<p>### BEGIN HIDDEN TESTS</p>", hidden) == [HIDDEN_BEGIN]
    assert leaked_lines("<pre>check_labels(classify_tasks, TASKS)</pre>", hidden) == []
