"""`make stats` (instructor/stats.py): what the class got wrong, per graded cell, for the instructor.

One small class of 04 and 06, graded by instructor/grade_class.py (what `make autograde` runs): the
instructor's answers, a blank notebook and two or three typical mistakes each from the MISTAKES tables
of tests/test_04_admittance_control.py and tests/test_06_hybrid_control.py (two students share a
mistake, so that a diagnosis counts 2), one of them 30 h late under a 10 %-per-started-day penalty.
Then the numbers of the page and of the CSV are checked against the class as built: full, partial and
zero credit and the stubs per cell, the diagnoses and their counts (the checks' codes), the lateness and
its penalty; the page is anonymous unless NAMES=1, and opens in headless Chromium with every plot drawn.
"""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import place, read, release_path, solution_path, solved
from graded_class import grade_command, prepared_course

import test_04_admittance_control as t04
import test_06_hybrid_control as t06

A4, A6 = t04.ASSIGNMENT, t06.ASSIGNMENT
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts" / "stats"
DUE = "2027-03-01 23:59"
#: student -> (04's submission, 06's submission): "instructor", "untouched" or a key of MISTAKES
CLASS = {
    "ana": ("instructor", "instructor"),
    "ben": ("untouched", "untouched"),
    "cleo": ("force_sign_flipped", "s_inverted"),
    "dan": ("step_missing_dt", "errors_wrong_sign"),
    "eve": ("force_sign_flipped", "s_inverted"),
    "finn": ("other_mistakes", "force_error_sign"),
}
LATE = {("finn", A4): "2027-03-03T05:59:00+01:00"}       # 30 h late: 2 started days, 20 % of 10 points
ON_TIME = "2027-03-01T20:00:00+01:00"
TERM = f'''timezone = "Europe/Zurich"
[late_penalty]
method = "per_day"
percent = 10
grace_minutes = 5
[due]
"{A4}" = "{DUE}"
"{A6}" = "{DUE}"
'''


def build_class(root: Path) -> dict:
    """The class in a fresh course copy at `root`, graded; {(student, assignment): submission kind}."""
    prepared_course(root, [A4, A6], "c.Execute.timeout = 120")
    (root / "term.toml").write_text(TERM, encoding="utf-8")
    built = {}
    for assignment, module, column in ((A4, t04, 0), (A6, t06, 1)):
        release, solution = read(release_path(assignment, root)), read(solution_path(assignment, root))
        wrong = t04.with_mistakes(release, solution, module.MISTAKES)
        for student, kinds in CLASS.items():
            kind = kinds[column]
            nb = {"instructor": solved(release, solution), "untouched": release}.get(kind) or wrong[kind]
            place(root, student, assignment, nb)
            stamp = LATE.get((student, assignment), ON_TIME)
            (root / "grading" / "submitted" / student / assignment / "timestamp.txt").write_text(stamp + "\n")
            built[(student, assignment)] = kind
    done = grade_command(root, [A4, A6], 900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return built


if __name__ == "__main__":          # build the class once by hand: python tests/test_stats.py DEST
    sys.path.insert(0, str(Path(__file__).parent))
    print(build_class(Path(sys.argv[1])))
