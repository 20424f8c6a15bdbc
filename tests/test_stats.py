"""`make stats` (instructor/stats.py): what the class got wrong, per graded cell, for the instructor.

One small class of 01 and 05 (the two quickest assignments to grade), graded by instructor/grade_class.py (what
`make autograde` runs): the instructor's answers, a blank notebook and typical mistakes of each (two students share
a mistake, so that a diagnosis counts 2): 01's labellings with some labels wrong (partial credit) and a wrong
letter, and mistakes from the MISTAKES table of tests/test_05_direct_force_control.py; one submission 30 h late
under a 10 %-per-started-day penalty.
Then the numbers of the page and of the CSV are checked against the class as built: full, partial and
zero credit and the stubs per cell, the diagnoses and their counts (the checks' codes), the lateness and
its penalty; the page is anonymous unless NAMES=1, and opens in headless Chromium with every plot drawn.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import place, read, release_path, solution_answers, solution_path, solved, with_answers, with_mistakes
from graded_class import grade_command, prepared_course
from test_browser import browser, laptop_page  # noqa: F401  (the browser tests' Chromium)

import test_01_interaction_control as t01
import test_05_direct_force_control as t05

A1, A5 = t01.ASSIGNMENT, t05.ASSIGNMENT
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts" / "stats"
DUE = "2027-03-01 23:59"
TASKS, PROPERTIES, CHOICE = t01.CELLS["tasks"], t01.CELLS["properties"], t01.CELLS["choice"]


def one_wrong_task(release, solution):
    """01 answered right but for one task's label: partial credit on one labelling cell."""
    tasks = dict(t01.TASK_KEY, **{"surface polishing": "motion"})
    answers = dict(solution_answers(solution), classify_tasks=t01.returning("classify_tasks", tasks))
    return with_answers(release, answers)


def wrong_letter(release, solution):
    """01 answered right but for Exercise 3's letter."""
    return with_answers(release, dict(solution_answers(solution),
                                      answer_exercise_3=t01.returning("answer_exercise_3", "a")))


#: 01's submissions of this class that tests/test_01_interaction_control.py does not build, and what each loses
BUILT_01 = {"one_wrong_task": one_wrong_task, "wrong_letter": wrong_letter}
LOST_01 = {"one_wrong_task": {TASKS: 2 - round(2 * 6 / 7, 3)}, "wrong_letter": {CHOICE: 1}}
#: student -> (01's submission, 05's submission): "instructor", "untouched", 01's "partly_wrong" (tests/
#: test_01_interaction_control.py: 5 of 7 tasks, 10 of 12 statements, letter b), a key of BUILT_01, or a key
#: of 05's MISTAKES
CLASS = {
    "ana_q7": ("instructor", "instructor"),
    "ben_q7": ("untouched", "untouched"),
    "cleo_q7": ("partly_wrong", "error_sign"),
    "dan_q7": ("one_wrong_task", "wrong_dt"),
    "eve_q7": ("partly_wrong", "error_sign"),
    "finn_q7": ("wrong_letter", "absolute_command"),
}
LATE = {("finn_q7", A5): "2027-03-03T05:59:00+01:00"}       # 30 h late: 2 started days, 20 % of 05's points
ON_TIME = "2027-03-01T20:00:00+01:00"
TERM = f'''timezone = "Europe/Zurich"
[late_penalty]
method = "per_day"
percent = 10
grace_minutes = 5
[due]
"{A1}" = "{DUE}"
"{A5}" = "{DUE}"
'''


def submissions_of(assignment: str, release, solution) -> dict:
    """{kind: notebook} of every submission kind CLASS gives `assignment`."""
    column = 0 if assignment == A1 else 1
    kinds = {kinds[column] for kinds in CLASS.values()}
    built = {"instructor": solved(release, solution), "untouched": release}
    if assignment == A1:
        built["partly_wrong"] = with_answers(release, t01.partly_wrong_answers())
        built.update({kind: make(release, solution) for kind, make in BUILT_01.items()})
    else:
        built.update(with_mistakes(release, solution, {k: v for k, v in t05.MISTAKES.items() if k in kinds}))
    return {kind: built[kind] for kind in kinds}


def build_class(root: Path) -> dict:
    """The class in a fresh course copy at `root`, graded; {(student, assignment): submission kind}."""
    prepared_course(root, [A1, A5], "c.Execute.timeout = 120")
    (root / "term.toml").write_text(TERM, encoding="utf-8")
    built = {}
    for assignment, column in ((A1, 0), (A5, 1)):
        release, solution = read(release_path(assignment, root)), read(solution_path(assignment, root))
        notebooks = submissions_of(assignment, release, solution)
        for student, kinds in CLASS.items():
            place(root, student, assignment, notebooks[kinds[column]])
            stamp = LATE.get((student, assignment), ON_TIME)
            (root / "grading" / "submitted" / student / assignment / "timestamp.txt").write_text(stamp + "\n")
            built[(student, assignment)] = kinds[column]
    done = grade_command(root, [A1, A5], 900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return built


def points_of(assignment: str) -> dict:
    return (t01 if assignment == A1 else t05).POINTS


def expected_scores() -> dict:
    """{(assignment, cell): {student: points}} of the class as built, from the assignments' own tables:
    05's LOST names the cells a submission loses (all their points), 01's (and LOST_01) the points it loses
    per cell."""
    out = {}
    for assignment, lost_table, column in ((A1, {**t01.LOST, **LOST_01}, 0), (A5, t05.LOST, 1)):
        for cell, points in points_of(assignment).items():
            for student, kinds in CLASS.items():
                lost = lost_table[kinds[column]]
                taken = (points if cell in lost else 0.0) if isinstance(lost, list) else lost.get(cell, 0.0)
                out.setdefault((assignment, cell), {})[student] = round(points - taken, 3)
    return out


def run_stats(root: Path, *args: str) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "instructor/stats.py", *args], cwd=root, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def stats_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("stats") / "course"
    built = build_class(root)
    run_stats(root, A1, A5)
    reports = root / "grading" / "reports"
    return {"root": root, "built": built, "page": (reports / "stats.html").read_text(encoding="utf-8"),
            "cells": {(r["assignment"], r["cell"]): r for r in read_csv(reports / "stats.csv")},
            "diagnoses": read_csv(reports / "stats_diagnoses.csv"),
            "assignments": {r["assignment"]: r for r in read_csv(reports / "stats_assignments.csv")}}


@pytest.mark.integration
def test_counts_per_cell_are_the_class_built(stats_class):
    """Full, partial and zero credit, the stubs, the mean: per graded cell as the class was built (the
    untouched notebook is the one stub of every cell)."""
    expected = expected_scores()
    assert set(stats_class["cells"]) == set(expected)
    for (assignment, cell), scores in expected.items():
        row = stats_class["cells"][(assignment, cell)]
        top = points_of(assignment)[cell]
        full = sum(v == top for v in scores.values())
        zero = sum(v == 0 for v in scores.values())
        assert (int(row["students"]), int(row["full"]), int(row["partial"]), int(row["zero"])) == \
            (len(CLASS), full, len(CLASS) - full - zero, zero), (assignment, cell, row)
        assert int(row["not_attempted"]) == 1 and float(row["not_attempted_share"]) == round(1 / len(CLASS), 3)
        assert float(row["mean_points"]) == pytest.approx(sum(scores.values()) / len(CLASS), abs=1e-3)
        assert float(row["max_points"]) == top and int(row["manual"]) == 0
    assert int(stats_class["cells"][(A1, TASKS)]["partial"]) == 3          # cleo and eve 5 of 7, dan 6 of 7


#: (assignment, cell) -> {diagnosis code: count} of the failing submissions, as the class was built
DIAGNOSES = {
    (A1, TASKS): {"not-attempted": 1, "partial-credit": 3},                   # cleo, eve: 5 of 7; dan: 6 of 7
    (A1, PROPERTIES): {"not-attempted": 1, "partial-credit": 2},              # cleo, eve: 10 of 12
    (A1, CHOICE): {"not-attempted": 1, "chose-b": 2, "chose-a": 1},           # cleo, eve: "(b)"; finn: "a"
    (A5, "test_force_to_position"): {"not-attempted": 1, "force-error-sign": 2,   # cleo and eve: f - f_d
                                     "derivative-over-1-ms": 1},                  # dan: / 0.001 instead of / dt
    # cleo and eve: judged with their own (wrong) offset, no named cause; finn: x_com = x_e
    (A5, "test_DirectForceLaw"): {"not-attempted": 1, "wrong": 2, "x-com-x-e-alone": 1},
    (A5, "test_command_beyond_wall"): {"not-attempted": 1},
    (A5, "test_exercise_4"): {"not-attempted": 1, "chose-e": 1},              # finn: 'return "e"'
}


@pytest.mark.integration
def test_diagnoses_are_the_checks_codes_counted(stats_class):
    """Per cell, each diagnosis of the failing submissions with its count (of the failing ones) and one
    example message without the code line or a student id; the page draws the same as bars."""
    found = {}
    for row in stats_class["diagnoses"]:
        found.setdefault((row["assignment"], row["cell"]), {})[row["diagnosis"]] = int(row["count"])
        failing = len(CLASS) - int(stats_class["cells"][(row["assignment"], row["cell"])]["full"])
        assert int(row["failing"]) == failing
        assert "[diagnosis" not in row["example"] and not any(s in row["example"] for s in CLASS)
    assert found == DIAGNOSES
    example = next(r["example"] for r in stats_class["diagnoses"]
                   if (r["cell"], r["diagnosis"]) == ("test_force_to_position", "force-error-sign"))
    assert "the force error has the wrong sign" in example
    assert "force-error-sign=2" in stats_class["cells"][(A5, "test_force_to_position")]["diagnoses"]
    page = stats_class["page"]
    assert page.count('alt="test_force_to_position: diagnoses"') == 1
    assert "force-error-sign</td><td class=n>2 of 4</td>" in page


@pytest.mark.integration
def test_lateness_and_penalty_per_assignment(stats_class):
    """One late submission of 05, 30 h late: 2 started days at 10 % of 05's points taken."""
    penalty = round(0.2 * sum(points_of(A5).values()), 3)
    page = stats_class["page"]
    sections = dict(re.findall(r"<section id='([^']+)'>(.*?)</section>", page, re.S))
    assert f"6 submissions; 1 late, 1 with a late penalty ({penalty:g} points in all); 0 resubmitted; " \
           "0 manual grades; 0 flagged." in sections[A5]
    assert f"<td class=n>30.0</td><td class=n>{penalty:g}</td>" in sections[A5]
    assert "6 submissions; 0 late, 0 with a late penalty (0 points in all)" in sections[A1]
    rows = stats_class["assignments"]
    assert {k: rows[A5][k] for k in ("submissions", "late", "penalised", "hours_late")} == \
        {"submissions": "6", "late": "1", "penalised": "1", "hours_late": "30.0"}
    assert float(rows[A5]["penalty_points"]) == pytest.approx(penalty)
    assert (rows[A1]["late"], rows[A1]["hours_late"], rows[A1]["penalty_points"]) == ("0", "", "0")
    assert all(rows[a][k] == "0" for a in (A1, A5) for k in ("resubmitted", "manual_grades", "flagged"))


@pytest.mark.integration
def test_names_only_when_asked(stats_class):
    """Anonymous by default (salted hashes, the same on every run); `--names` shows the ids."""
    root, page = stats_class["root"], stats_class["page"]
    assert not any(student in page for student in CLASS)
    hashed = sorted(set(re.findall(r"s-[0-9a-f]{8}", page)))
    assert hashed and "s-" in page
    run_stats(root, A5, "--names")
    named = (root / "grading" / "reports" / "stats.html").read_text(encoding="utf-8")
    assert "finn_q7" in named and not re.search(r"s-[0-9a-f]{8}", named)
    run_stats(root, A1, A5)
    again = (root / "grading" / "reports" / "stats.html").read_text(encoding="utf-8")
    assert sorted(set(re.findall(r"s-[0-9a-f]{8}", again))) == hashed
    assert not (root / "grading" / "feedback").exists() or not any(
        "What the class got wrong" in p.read_text(errors="replace") for p in (root / "grading" / "feedback").rglob("*"))


@pytest.mark.integration
def test_the_hardest_cells_come_first(stats_class):
    """The lowest mean share of its points first, then the most zeros (at most 10 cells; this class has 7)."""
    table = re.search(r"<table id='hardest'>(.*?)</table>", stats_class["page"], re.S).group(1)
    order = re.findall(r"<tr><td>([^<]+)</td><td>([^<]+)</td>", table)
    expected = expected_scores()

    def hardness(key):
        scores = list(expected[key].values())
        return round(sum(scores) / len(scores) / points_of(key[0])[key[1]], 3), -scores.count(0.0), *key

    assert order == sorted(expected, key=hardness)[:10]


@pytest.mark.browser
def test_the_page_opens_from_disk_with_every_plot_drawn(stats_class, browser):
    """Headless Chromium at a laptop's size: no console error, no request beyond the file, every image
    loaded (naturalWidth > 0); a screenshot in test-artifacts/stats/."""
    path = stats_class["root"] / "grading" / "reports" / "stats.html"
    with laptop_page(browser) as page:
        errors, requests = [], []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(path.as_uri())
        page.wait_for_load_state("load")
        images = page.eval_on_selector_all("img", "imgs => imgs.map(i => [i.alt, i.complete, i.naturalWidth])")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "stats.png"))
        page.screenshot(path=str(ARTIFACTS / "stats_full.png"), full_page=True)
        width = page.evaluate("document.documentElement.scrollWidth")
    assert not errors, errors
    assert all(url.startswith("file:") or url.startswith("data:") for url in requests), requests
    assert len(images) == 2 + len(expected_scores()) + len(DIAGNOSES), images      # hours late, scores, diagnoses
    assert all(done and w > 0 for _, done, w in images), images
    assert width <= 1366


def test_the_script_reads_the_codes_the_checks_write():
    """instructor/stats.py keeps its own copy of the diagnosis line's pattern and the fixed codes (it does not
    import course_lib, which would load MuJoCo and take the grading seed): the copies are the checks' own."""
    from course_lib import exercise

    from instructor import stats

    assert stats.DIAGNOSIS.pattern == exercise.DIAGNOSIS_PATTERN.pattern
    assert stats.DIAGNOSIS.flags == exercise.DIAGNOSIS_PATTERN.flags
    assert (stats.NOT_ATTEMPTED, stats.WRONG, stats.ERROR) == (exercise.NOT_ATTEMPTED, exercise.WRONG, exercise.ERROR)
    assert stats.DIAGNOSIS.findall(exercise.DIAGNOSIS_LINE.format("spring-sign")) == ["spring-sign"]


def test_make_stats_runs_the_script():
    """`make stats A="..." NAMES=1` runs instructor/stats.py with those assignments and --names (make -n, the
    environment of an outer make, as under `make test-fast`, left out)."""
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}

    def script_line(*args):
        done = subprocess.run(["make", "-n", "--no-print-directory", "stats", *args], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return [line.rstrip() for line in done.stdout.splitlines() if "instructor/stats.py" in line][-1]

    assert script_line(f"A={A1} {A5}", "NAMES=1").endswith(f"instructor/stats.py {A1} {A5} --names")
    assert script_line().endswith("instructor/stats.py")
    assert script_line("NAMES=0").endswith("instructor/stats.py")


def test_a_cell_without_a_code_is_counted_by_what_it_raised():
    """The statistics read codes only: a failed check without one is `wrong`, another exception `error`,
    a stub `not-attempted`; a cell that kept its points has none."""
    from nbformat.v4 import new_code_cell, new_output

    from instructor.stats import cell_diagnosis

    def cell(*outputs):
        return new_code_cell("x", outputs=list(outputs))

    coded = new_output("error", ename="CheckFailed", evalue="the force has the wrong sign\n[diagnosis: force-sign]",
                       traceback=[])
    assert cell_diagnosis(cell(coded), 0, 3)[0] == "force-sign"
    assert cell_diagnosis(cell(coded), 3, 3)[0] is None
    failed = new_output("error", ename="AssertionError", evalue="no", traceback=[])
    assert cell_diagnosis(cell(failed), 0, 1)[0] == "wrong"
    assert cell_diagnosis(cell(new_output("error", ename="NameError", evalue="x", traceback=[])), 0, 1)[0] == "error"
    assert cell_diagnosis(cell(new_output("error", ename="NotImplementedError", evalue="", traceback=[])), 0, 1)[0] \
        == "not-attempted"
    printed = new_output("stream", name="stdout", text="'c' is not the right statement.\n[diagnosis: chose-c]\n")
    assert cell_diagnosis(cell(printed), 0, 1)[0] == "chose-c"
    assert cell_diagnosis(cell(), 0, 1)[0] == "wrong"
    verdict = new_output("stream", name="stdout", text="15 of 16 cells labelled right: 1.875 of 2 points.\n")
    assert cell_diagnosis(cell(verdict), 1.875, 2)[0] == "partial-credit"


if __name__ == "__main__":          # build the class once by hand: python tests/test_stats.py DEST
    sys.path.insert(0, str(Path(__file__).parent))
    print(build_class(Path(sys.argv[1])))
