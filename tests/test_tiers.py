"""The suite's tiers: `make test` runs every test; `make test-fast` the ones with none of the marks
`integration`, `browser` and `release` (conftest.py gives them by module and by grading fixture)."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys

from conftest import GRADING_FIXTURES, MODULE_TIERS, REPO

TIERS = {"integration", "browser", "release"}
FAST = "not integration and not browser and not release"


def make_env() -> dict:
    """The environment without what a calling make passes down (`make test TEST_JOBS=0`): the Makefile's defaults."""
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "TEST_JOBS")}


def _collect(*args) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           "--strict-markers", *args], cwd=str(REPO), capture_output=True, text=True, timeout=300,
                          env={**os.environ, "COURSE_TESTS_NO_PREFETCH": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


def _collected(*args) -> list[str]:
    """The test ids pytest collects with `args`."""
    return [line for line in _collect(*args).stdout.splitlines() if "::" in line]


def _fast_and_every() -> tuple[list[str], int]:
    """(the fast tier's test ids, the number of tests of the whole suite), from one collection: pytest's
    summary line "F/N tests collected (D deselected)" gives N."""
    done = _collect("-m", FAST)
    fast = [line for line in done.stdout.splitlines() if "::" in line]
    summary = re.search(r"^(\d+)/(\d+) tests? collected \((\d+) deselected\)", done.stdout, re.M)
    assert summary, done.stdout[-2000:]
    selected, every, deselected = map(int, summary.groups())
    assert selected == len(fast) and every == selected + deselected, summary.group(0)
    return fast, every


def test_make_test_fast_runs_the_fast_tier():
    shown = subprocess.run(["make", "-n", "test-fast"], cwd=str(REPO), capture_output=True, text=True, timeout=120,
                           env=make_env())
    assert f'.venv/bin/python -m pytest -n 2 --dist loadgroup --no-loadscope-reorder -m "{FAST}" -q' in shown.stdout.splitlines(), (
        shown.stdout + shown.stderr)
    fast, every = _fast_and_every()
    assert 0 < len(fast) < every
    modules = {line.split("::")[0].rpartition("/")[2] for line in fast}
    assert not modules & set(MODULE_TIERS), modules & set(MODULE_TIERS)
    assert "tests/test_round_trips.py" not in {line.split("::")[0] for line in fast}
    assert not [line for line in fast if "test_solution_notebook_runs_under_nbval" in line]


def test_a_test_that_grades_a_class_is_never_in_the_fast_tier():
    assert {"grading_run", "tamper_class"} <= GRADING_FIXTURES
    fast = _collected("-m", FAST, "tests/test_01_interaction_control.py", "tests/test_nbgrader_pipeline.py")
    assert not [line for line in fast if "test_round_trip_scores" in line or "test_warnings_do_not_zero" in line]
    assert [line for line in fast if "test_every_hidden_region_is_a_call_into_the_assignment_module" in line]


def test_make_test_runs_on_two_workers_and_keeps_shared_fixtures_together():
    from pathlib import Path
    from types import SimpleNamespace

    from conftest import SHARED_FIXTURES, xdist_group

    shown = subprocess.run(["make", "-n", "test"], cwd=str(REPO), capture_output=True, text=True, timeout=120,
                           env=make_env())
    assert ".venv/bin/python -m pytest -n 2 --dist loadgroup --no-loadscope-reorder" in shown.stdout.splitlines(), shown.stdout
    assert '"pytest-xdist>=3.6,<4",' in (REPO / "pyproject.toml").read_text()

    def item(module, *fixtures):
        return SimpleNamespace(path=Path("tests") / module, fixturenames=list(fixtures))

    # every test of a shared session fixture in one group, whatever its module; the rest by module
    assert {xdist_group(item(m, "tamper_class")) for m in ("test_tamper.py", "test_sandbox.py",
                                                          "test_grade_class.py")} == {"hostile-class"}
    assert {xdist_group(item(m, "class_of_01", "tmp_path")) for m in ("test_report.py", "test_collect.py")} \
        == {"class-of-01"}
    assert xdist_group(item("test_01_interaction_control.py", "grading_run")) == "round-trips"
    assert xdist_group(item("test_sandbox.py", "tmp_path")) == "test_sandbox.py"
    assert set(SHARED_FIXTURES) <= GRADING_FIXTURES


def test_the_long_groups_are_given_out_first_and_each_names_a_real_group():
    from conftest import HEAVY_GROUPS, SHARED_FIXTURES, group_rank

    tests = REPO / "tests"
    for group in HEAVY_GROUPS:
        assert group in SHARED_FIXTURES.values() or (tests / group).is_file(), f"{group}: no such group"
    assert len(set(HEAVY_GROUPS)) == len(HEAVY_GROUPS)
    ranks = [group_rank(group, True) for group in HEAVY_GROUPS]
    assert ranks == sorted(ranks) and max(ranks) < group_rank("test_sandbox.py", True) < group_rank("test_plotting.py", False)
    make = (REPO / "Makefile").read_text()
    assert make.count("--dist loadgroup --no-loadscope-reorder") == 2, "xdist's own reordering would undo the order"


#: what grades a class: a call of one of these functions, `nbgrader autograde` run as a command (both words among
#: a call's string arguments, or in a list given to it), or one of the course's grading scripts
GRADING_CALLS = {"grade_class", "grade_command", "autograde_all", "grade", "grade_hostile_class", "grade_class_of_01"}
GRADING_SCRIPTS = ("grade_class.py", "autograde.py")


def _grades(node) -> str | None:
    """What in the function `node` grades through nbgrader, if anything."""
    for sub in ast.walk(node):
        if not isinstance(sub, ast.Call):
            continue
        name = getattr(sub.func, "id", None) or getattr(sub.func, "attr", None)
        if name in GRADING_CALLS:
            return f"calls {name}()"
        words = [c.value for arg in sub.args for c in ast.walk(arg)
                 if isinstance(c, ast.Constant) and isinstance(c.value, str)]
        if "nbgrader" in words and "autograde" in words:
            return "runs nbgrader autograde"
        script = next((w for w in words if w.endswith(GRADING_SCRIPTS)), None)
        if script:
            return f"runs {script}"
    return None


def _marks(node) -> set[str]:
    return {d.attr for dec in node.decorator_list for d in ast.walk(dec) if isinstance(d, ast.Attribute)}


def test_no_test_of_the_fast_tier_grades_through_nbgrader_itself():
    """A test that runs nbgrader's autograde or the course's grading scripts itself (or through a fixture of its
    module that does) is an integration test, even where it uses none of the grading fixtures: read from the
    test modules' code, so that a new such test cannot slip into the edit loop."""
    misplaced = []
    for path in sorted((REPO / "tests").glob("test_*.py")):
        if path.name in MODULE_TIERS:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        functions = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
        module_marked = any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "pytestmark" for t in n.targets)
                            and TIERS & {a.attr for a in ast.walk(n.value) if isinstance(a, ast.Attribute)}
                            for n in tree.body)
        if module_marked:
            continue
        fixtures = {f.name: f for f in functions if "fixture" in _marks(f)}

        def closure(f, seen=()):
            """The fixtures `f` asks for, and theirs (this module's), by name."""
            names = {a.arg for a in f.args.args}
            for name in names & set(fixtures) - set(seen):
                names |= closure(fixtures[name], (*seen, name))
            return names

        for f in functions:
            if not f.name.startswith("test_") or TIERS & _marks(f):
                continue
            asked = closure(f)
            if asked & GRADING_FIXTURES:
                continue            # conftest marks it integration
            why = _grades(f) or next((f"its fixture {n} {_grades(fixtures[n])}" for n in sorted(asked & set(fixtures))
                                      if _grades(fixtures[n])), None)
            if why:
                misplaced.append(f"{path.name}::{f.name} {why}: mark it @pytest.mark.integration")
    assert not misplaced, "\n".join(misplaced)
