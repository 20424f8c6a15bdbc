"""Grade exports (instructor/export_grades.py, instructor/lms_export.py): Canvas's gradebook
import CSV, Moodle's grading worksheet, and grades.csv without phantom zeros.

The gradebook is made through nbgrader itself: `generate_assignment` of three assignments in
a copied course, then students named as the LMS collectors store them (Canvas: user id and
sortable name in last_name; Moodle: participant id, first and last name) and submissions
whose grade cells get auto scores and late penalties through nbgrader's Gradebook API. One
test exports a class really graded through nbgrader: a copy of the session's class of 01 (conftest
`class_of_01`, graded once by grade_class.py).
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest

from conftest import ASSIGNMENTS, REPO, copy_course

A1, A2, A3 = ASSIGNMENTS[:3]          # A3 is generated but never collected
CANVAS_HEADER = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
MOODLE_HEADER = ["Identifier", "Full name", "Email address", "Status", "Grade", "Maximum Grade",
                 "Grade can be changed", "Last modified (submission)", "Last modified (grade)", "Feedback comments"]

#: student id -> what the collectors store (Canvas: digits + sortable name; Moodle: digits + names)
STUDENTS = {
    "40123": {"last_name": "Doe, Jane", "email": "jane.doe@example.edu"},          # Canvas
    "40777": {"last_name": "O'Brien, Seán", "email": "sean@example.edu"},          # Canvas, late
    "40999": {"last_name": "Smith, Al"},                                            # Canvas, hands nothing in
    "40555": {"last_name": "Kent, Clark"},                                          # Canvas, grading FAILED
    "5": {"first_name": "Anna", "last_name": "Müller", "email": "anna@example.edu"},  # Moodle
    "12": {"first_name": "Li", "last_name": "Wei"},                                   # Moodle, penalty > score
}
#: assignment -> student -> (fraction of every grade cell's points, late penalty, submitted at)
SUBMISSIONS = {
    A1: {"40123": (1.0, 0.0, "2027-03-01 09:30:00"), "40777": (0.5, 1.0, "2027-03-03 18:00:00"),
         "5": (0.75, 0.0, "2027-03-01 20:15:00"), "12": (0.2, 3.0, "2027-03-05 08:00:00"),
         "40555": (0.0, 0.0, "2027-03-01 10:00:00")},
    A2: {"40123": (0.6, 0.0, "2027-03-10 12:00:00")},
}
FAILED_STUDENT = "40555"


def nbgrader_env():
    return dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))


def cli(root: Path, *args: str) -> str:
    """`.venv/bin/python instructor/export_grades.py ARGS` from the course root; its output."""
    done = subprocess.run([sys.executable, "instructor/export_grades.py", *args], cwd=str(root), env=nbgrader_env(),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def nbgrader(root: Path, *args: str) -> subprocess.CompletedProcess:
    """`.venv/bin/nbgrader ARGS` from the course root."""
    return subprocess.run([str(Path(sys.executable).parent / "nbgrader"), *args], cwd=str(root), env=nbgrader_env(),
                          capture_output=True, text=True, timeout=300)


def rows_of(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def as_two_decimals(text: str) -> str:
    """A number written in a file, to compare with the expected one (and at most 2 decimals)."""
    assert "." not in text or len(text.split(".")[1]) <= 2, f"{text!r} has more than 2 decimals"
    return f"{float(text):.2f}"


def cell_points(gb, assignment: str) -> list[tuple[str, str, float]]:
    return [(nb.name, cell.name, cell.max_score) for nb in gb.find_assignment(assignment).notebooks
            for cell in nb.grade_cells]


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """A copied course whose gradebook has A1, A2, A3, the STUDENTS and the SUBMISSIONS;
    returns (root, max_score per assignment)."""
    from nbgrader.api import Gradebook

    from instructor.common import nbgrader_api
    from instructor.grading_paths import write_marker

    root = copy_course(tmp_path_factory.mktemp("exports") / "course")
    api = nbgrader_api(root)
    for assignment in (A1, A2, A3):
        result = api.generate_assignment(assignment, force=True)
        assert result["success"], result.get("log", "")[-2000:]
    max_scores = {}
    with Gradebook(api.coursedir.db_url) as gb:
        for student, names in STUDENTS.items():
            gb.update_or_create_student(student, **names)
        for assignment, submissions in SUBMISSIONS.items():
            cells = cell_points(gb, assignment)
            max_scores[assignment] = sum(points for _, _, points in cells)
            for student, (fraction, penalty, when) in submissions.items():
                gb.update_or_create_submission(assignment, student, timestamp=when + " UTC")
                for notebook, name, points in cells:
                    grade = gb.find_grade(name, notebook, assignment, student)
                    grade.auto_score, grade.needs_manual_grade = fraction * points, False
                first = gb.find_submission_notebook(cells[0][0], assignment, student)
                first.late_submission_penalty = penalty
        max_scores[A3] = sum(points for _, _, points in cell_points(gb, A3))
        gb.db.commit()
    write_marker(root, A1, FAILED_STUDENT, {"submission": "", "status": "FAILED: the kernel died"})
    return root, max_scores


def final(assignment: str, student: str, max_score: float) -> float:
    fraction, penalty, _ = SUBMISSIONS[assignment][student]
    return max(0.0, fraction * max_score - penalty)


def by_name(students):
    """The order of the LMS files: by last name, then first name."""
    return sorted(students, key=lambda s: (STUDENTS[s]["last_name"].lower(), STUDENTS[s].get("first_name", "").lower()))


def graded(assignment: str) -> list[str]:
    """The students whose grade an LMS file carries: a submission, and grading did not fail."""
    return by_name(s for s in SUBMISSIONS[assignment] if s != FAILED_STUDENT)


# --- Canvas -------------------------------------------------------------------------------------
def test_canvas_file_is_what_canvas_imports(course):
    root, max_scores = course
    dest = root / "grading" / "exports" / f"{A1}_canvas.csv"
    out = cli(root, "--format", "canvas", "--assignment", A1)
    rows = rows_of(dest)
    assert rows[0] == CANVAS_HEADER + [A1]
    got = [row[:5] + [as_two_decimals(row[5])] for row in rows[1:]]
    sortable = {s: STUDENTS[s]["last_name"] if "first_name" not in STUDENTS[s]
                else f"{STUDENTS[s]['last_name']}, {STUDENTS[s]['first_name']}" for s in STUDENTS}
    expected = [[sortable[s], s, "", "", "", f"{final(A1, s, max_scores[A1]):.2f}"] for s in graded(A1)]
    assert got == expected
    assert f"Canvas grades of {A1} written to {dest} ({len(expected)} row(s))" in out, out
    # the late student lost the penalty; the one whose penalty exceeds the score gets 0, not less
    assert float(next(r for r in rows if r[1] == "40777")[5]) == pytest.approx(0.5 * max_scores[A1] - 1.0)
    assert float(next(r for r in rows if r[1] == "12")[5]) == 0.0
    ids = [row[1] for row in rows[1:]]
    assert "40999" not in ids, "a student who handed nothing in must have no row (no phantom 0)"
    assert FAILED_STUDENT not in ids
    assert f"whose grading FAILED ({FAILED_STUDENT})" in out, out


def test_canvas_column_and_rescale(course, tmp_path):
    root, max_scores = course
    dest = tmp_path / "canvas.csv"
    out = cli(root, "--format", "canvas", "--assignment", A1, "--column", "Assignment 2 (12345)", "--out-of", "100",
              "--to", str(dest))
    assert f"Canvas grades of {A1} written to {dest} ({len(graded(A1))} row(s))" in out, out
    rows = rows_of(dest)
    assert rows[0] == CANVAS_HEADER + ["Assignment 2 (12345)"]
    scores = {row[1]: as_two_decimals(row[5]) for row in rows[1:]}
    assert scores == {s: f"{round(final(A1, s, max_scores[A1]) / max_scores[A1] * 100, 2):.2f}" for s in graded(A1)}
    assert scores["40123"] == "100.00"
    # only the students asked for (5 has no submission of A2)
    cli(root, "--format", "canvas", "--assignment", A2, "--student", "40123", "--student", "5", "--to", str(dest))
    assert [row[1] for row in rows_of(dest)[1:]] == ["40123"]


# --- Moodle -------------------------------------------------------------------------------------
def test_moodle_grading_worksheet(course):
    root, max_scores = course
    before = datetime.now(timezone.utc).replace(microsecond=0)
    dest = root / "grading" / "exports" / f"{A1}_moodle.csv"
    out = cli(root, "--format", "moodle", "--assignment", A1)
    assert f"Moodle grades of {A1} written to {dest} ({len(graded(A1))} row(s))" in out, out
    assert "Maximum grade" in out and FAILED_STUDENT in out, out
    rows = rows_of(dest)
    assert rows[0] == MOODLE_HEADER
    by_id = {row[0]: dict(zip(MOODLE_HEADER, row)) for row in rows[1:]}
    assert list(by_id) == [f"Participant {s}" for s in graded(A1)]
    anna = by_id["Participant 5"]
    assert (anna["Full name"], anna["Email address"], anna["Grade can be changed"]) == ("Anna Müller", "anna@example.edu",
                                                                                        "Yes")
    assert anna["Status"].startswith("Submitted for grading")
    for student in graded(A1):
        row = by_id[f"Participant {student}"]
        assert as_two_decimals(row["Grade"]) == f"{final(A1, student, max_scores[A1]):.2f}"
        assert float(row["Maximum Grade"]) == max_scores[A1]
        submitted = datetime.fromisoformat(row["Last modified (submission)"])
        assert submitted == datetime.fromisoformat(SUBMISSIONS[A1][student][2]).replace(tzinfo=timezone.utc)
        stamped = datetime.fromisoformat(row["Last modified (grade)"])
        assert before <= stamped <= datetime.now(timezone.utc) + timedelta(seconds=1)
    late = by_id["Participant 40777"]["Feedback comments"]
    assert "late penalty 1" in late and f"of {max_scores[A1]:g} points" in late, late
    assert "late" not in by_id["Participant 5"]["Feedback comments"]


def test_moodle_rescaled_and_without_feedback(course, tmp_path):
    from instructor.export_grades import run_export

    root, max_scores = course
    cli(root, "--format", "moodle", "--assignment", A1, "--out-of", "20")
    rows = rows_of(root / "grading" / "exports" / f"{A1}_moodle.csv")
    for row in rows[1:]:
        student = row[0].removeprefix("Participant ")
        assert as_two_decimals(row[4]) == f"{round(final(A1, student, max_scores[A1]) / max_scores[A1] * 20, 2):.2f}"
        assert row[5] == "20"
    dest = tmp_path / "moodle.csv"
    run_export("moodle", to=dest, assignments=[A1], feedback="", root=root)
    assert rows_of(dest)[0] == MOODLE_HEADER[:-1], "feedback='' leaves the Feedback comments column out"


# --- grades.csv -------------------------------------------------------------------------------
def test_grades_csv_has_no_phantom_zeros(course):
    root, max_scores = course
    dest = root / "grading" / "grades.csv"
    out = cli(root)
    rows = list(csv.DictReader(open(dest, newline="", encoding="utf-8")))
    assert list(rows[0]) == ["assignment", "duedate", "timestamp", "student_id", "last_name", "first_name", "email",
                             "raw_score", "late_submission_penalty", "score", "max_score"]
    got = {(r["assignment"], r["student_id"]): float(r["score"]) for r in rows}
    expected = {(a, s): final(a, s, max_scores[a]) for a, per in SUBMISSIONS.items() for s in per}
    assert got.keys() == expected.keys()
    assert got == pytest.approx(expected)
    assert next(r for r in rows if r["student_id"] == "40123")["last_name"] == "Doe, Jane"   # one field, quoted
    pairs = [(a, s) for a in (A1, A2, A3) for s in STUDENTS if s not in SUBMISSIONS.get(a, {})]
    assert f"({len(rows)} row(s))" in out and str(dest) in out
    assert (f"left out {len(pairs)} row(s) without a submission: {len({a for a, _ in pairs})} assignment(s) "
            f"not collected for {len({s for _, s in pairs})} student(s); --all to include them as 0") in out, out


def nbgrader_rows(path: Path) -> dict[tuple[str, str], list[str]]:
    """nbgrader's own CsvExportPlugin file (it does not quote: "Doe, Jane" splits), keyed by
    (assignment, student): its first 4 fields and its last 4 (no commas in those)."""
    lines = path.read_text(encoding="utf-8").splitlines()[1:]
    return {(f[0], f[3]): f[:4] + f[-4:] for f in (line.split(",") for line in lines)}


def test_all_gives_nbgraders_full_table(course, tmp_path):
    from nbgrader.api import Gradebook
    from nbgrader.plugins import CsvExportPlugin

    root, _ = course
    ours = root / "grading" / "grades.csv"
    out = cli(root, "--all")
    assert "left out" not in out, out
    theirs = tmp_path / "nbgrader.csv"
    with Gradebook(f"sqlite:///{root / 'grading' / 'gradebook.db'}") as gb:
        CsvExportPlugin(to=str(theirs)).export(gb)
    rows = rows_of(ours)
    assert len(rows) - 1 == len(STUDENTS) * 3
    mine = {(r[0], r[3]): r[:4] + r[-4:] for r in rows[1:]}
    assert mine == nbgrader_rows(theirs)
    assert mine[(A3, "40123")][-2] == "0.0", "with --all, what was not collected is nbgrader's 0.0"
    one = tmp_path / "one.csv"
    cli(root, "--assignment", A2, "--student", "40123", "--student", "40999", "--all", "--to", str(one))
    assert sorted((r[0], r[3]) for r in rows_of(one)[1:]) == [(A2, "40123"), (A2, "40999")]
    cli(root, "--assignment", A2, "--student", "40123", "--student", "40999", "--to", str(one))
    assert [(r[0], r[3]) for r in rows_of(one)[1:]] == [(A2, "40123")]


# --- plain nbgrader, errors -----------------------------------------------------------------------
def test_plain_nbgrader_export_gives_the_same_files(course, tmp_path):
    from instructor.export_grades import run_export

    root, _ = course
    ours = run_export("canvas", to=tmp_path / "ours.csv", assignments=[A1], column="Jacobian (7)", out_of=100,
                      root=root).path
    ours_csv = run_export(to=tmp_path / "ours_grades.csv", root=root).path
    for plugin, args, mine in (("CanvasExportPlugin", [f"--assignment={A1}", "--CanvasExportPlugin.column=Jacobian (7)",
                                                       "--LmsExportPlugin.out_of=100"], ours),
                               ("GradesCsvExportPlugin", [], ours_csv)):
        plain = tmp_path / f"plain_{plugin}.csv"
        done = nbgrader(root, "export", f"--exporter=instructor.lms_export.{plugin}", f"--to={plain}", *args)
        assert done.returncode == 0, done.stderr[-3000:]
        assert plain.read_bytes() == mine.read_bytes(), plugin
    # as the docs type it: without --to, the default file
    done = nbgrader(root, "export", "--exporter=instructor.lms_export.CanvasExportPlugin", f"--assignment={A1}")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "FAILED" in done.stderr, "nbgrader export shows the notes too"
    assert (root / "grading" / "exports" / f"{A1}_canvas.csv").read_text() == \
        run_export("canvas", to=tmp_path / "c.csv", assignments=[A1], root=root).path.read_text()
    moodle = tmp_path / "moodle.csv"
    done = nbgrader(root, "export", "--exporter=instructor.lms_export.MoodleExportPlugin", f"--assignment={A1}",
                    "--MoodleExportPlugin.feedback=Graded by nbgrader", f"--to={moodle}")
    assert done.returncode == 0, done.stderr[-3000:]
    assert {row[-1] for row in rows_of(moodle)[1:]} == {"Graded by nbgrader"}
    # and refuses without an assignment, naming the option and the gradebook's assignments
    done = nbgrader(root, "export", "--exporter=instructor.lms_export.MoodleExportPlugin")
    assert done.returncode != 0 and "--assignment" in done.stderr and A3 in done.stderr, done.stderr[-3000:]


@pytest.mark.parametrize("fmt", ["canvas", "moodle"])
@pytest.mark.parametrize("given", [[], [A1, A2]])
def test_an_lms_file_needs_exactly_one_assignment(course, fmt, given):
    from instructor.export_grades import run_export

    root, _ = course
    with pytest.raises(SystemExit) as exc:
        run_export(fmt, assignments=given, root=root)
    message = str(exc.value)
    assert "exactly one with --assignment" in message and all(a in message for a in (A1, A2, A3)), message


def test_unknown_names_and_mismatched_options_say_what_works(course):
    from instructor.export_grades import run_export

    root, _ = course
    cases = [(dict(fmt="canvas", assignments=["99_nope"]), ["--assignment", "99_nope", A1]),
             (dict(assignments=["99_nope"]), ["--assignment", "99_nope", A2]),
             (dict(fmt="canvas", assignments=[A1], students=["nobody"]), ["--student", "nobody", "40123"]),
             (dict(fmt="canvas", assignments=[A1], include_all=True), ["--all", "--format nbgrader"]),
             (dict(fmt="moodle", assignments=[A1], column="X (1)"), ["--column", "--format canvas"]),
             (dict(out_of=100), ["--out-of", "--format canvas"]),
             (dict(fmt="canvas", assignments=[A1], out_of=-5), ["--out-of", "positive"]),
             (dict(fmt="moodle", assignments=[A1], feedback="{nope}"), ["--feedback", "{nope}", "{raw_score}"]),
             (dict(fmt="moodle", assignments=[A1], feedback="{score:.1f}"), ["--feedback", "{score}"])]
    for kwargs, words in cases:
        with pytest.raises(SystemExit) as exc:
            run_export(root=root, **kwargs)
        assert all(w in str(exc.value) for w in words), (kwargs, str(exc.value))


def test_help_documents_the_options():
    done = subprocess.run([sys.executable, "instructor/export_grades.py", "--help"], cwd=str(REPO),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    for option in ("--format", "--assignment", "--student", "--to", "--all", "--column", "--out-of", "--feedback",
                   "Maximum grade"):
        assert option in done.stdout, option


def test_make_grades_passes_format_and_assignment():
    done = subprocess.run(["make", "--no-print-directory", "-n", "grades", "FORMAT=canvas", f"A={A1}"], cwd=str(REPO),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert f"instructor/export_grades.py --format canvas --assignment {A1}" in done.stdout, done.stdout
    done = subprocess.run(["make", "--no-print-directory", "-n", "grades"], cwd=str(REPO), capture_output=True, text=True, timeout=60)
    assert done.stdout.strip().splitlines()[-1].rstrip().endswith("instructor/export_grades.py"), done.stdout


# --- a real graded class ------------------------------------------------------------------------
def test_a_graded_class_exports_to_canvas(class_of_01, tmp_path):
    """A class really graded through nbgrader (a copy of the session's class of 01, conftest `class_of_01`:
    graded by the course's grade_class.py, sandboxed) and a student who handed nothing in: the Canvas
    file has every student graded, with nbgrader's scores, and neither the one without a submission nor
    the one whose grading FAILED."""
    from nbgrader.api import Gradebook

    from graded_class import graded_copy
    from instructor.common import nbgrader_api
    from instructor.export_grades import run_export

    root = graded_copy(class_of_01.root, tmp_path / "course")
    statuses = class_of_01.statuses[A1]
    graded_ones = sorted(s for s, status in statuses.items() if status == "graded")
    failed = sorted(s for s, status in statuses.items() if status.startswith("FAILED"))
    assert {"instructor", "untouched"} <= set(graded_ones) and failed, statuses
    names = {student: f"Doe, {student}" for student in statuses}
    names["40125"] = "Poe, Edgar"                     # in the gradebook, never handed in
    with Gradebook(nbgrader_api(root).coursedir.db_url) as gb:
        for student, name in names.items():
            gb.update_or_create_student(student, last_name=name)
        final = {s: max(0.0, gb.find_submission(A1, s).score - gb.find_submission(A1, s).late_submission_penalty)
                 for s in graded_ones}
        max_score = gb.find_assignment(A1).max_score
    done = run_export("canvas", assignments=[A1], out_of=10, root=root)
    got = {row[1]: (row[0], float(row[5])) for row in rows_of(done.path)[1:]}
    assert got == {s: (names[s], pytest.approx(round(final[s] / max_score * 10, 2), abs=1e-9)) for s in graded_ones}
    assert got["instructor"][1] == 10.0 and got["untouched"][1] < 10.0
