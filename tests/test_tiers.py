"""The suite's tiers: `make test` runs every test; `make test-fast` the ones with none of the marks
`integration`, `browser` and `release` (conftest.py gives them by module and by grading fixture)."""

from __future__ import annotations

import subprocess
import sys

from conftest import GRADING_FIXTURES, MODULE_TIERS, REPO

FAST = "not integration and not browser and not release"


def _collected(*args):
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           "--strict-markers", *args], cwd=str(REPO), capture_output=True, text=True, timeout=300,
                          env={**__import__("os").environ, "COURSE_TESTS_NO_PREFETCH": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return [line for line in done.stdout.splitlines() if "::" in line]


def test_make_test_fast_runs_the_fast_tier():
    shown = subprocess.run(["make", "-n", "test-fast"], cwd=str(REPO), capture_output=True, text=True, timeout=120)
    assert f'.venv/bin/python -m pytest -m "{FAST}" -q' in shown.stdout.splitlines(), shown.stdout + shown.stderr
    every, fast = _collected(), _collected("-m", FAST)
    assert 0 < len(fast) < len(every)
    modules = {line.split("::")[0].rpartition("/")[2] for line in fast}
    assert not modules & set(MODULE_TIERS), modules & set(MODULE_TIERS)
    assert "tests/test_round_trips.py" not in {line.split("::")[0] for line in fast}
    assert not [line for line in fast if "test_solution_notebook_runs_under_nbval" in line]


def test_a_test_that_grades_a_class_is_never_in_the_fast_tier():
    assert {"grading_run", "tamper_class"} <= GRADING_FIXTURES
    fast = _collected("-m", FAST, "tests/test_01_interaction_control.py", "tests/test_nbgrader_pipeline.py")
    assert not [line for line in fast if "test_round_trip_scores" in line or "test_warnings_do_not_zero" in line]
    assert [line for line in fast if "test_every_hidden_region_is_a_call_into_the_assignment_module" in line]
