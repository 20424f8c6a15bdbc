"""Reproducible hidden inputs: the course secret and the per-student grading seed
(instructor/seeds.py), and a real nbgrader class graded twice.

- unit tests: the seed is HMAC-SHA256(secret, "student\\nassignment"), stable, different
  for every student and assignment, never the secret nor containing it; the secret
  file is created once, mode 0600, never printed; the course's executor
  (sandbox.SandboxedExecute) gives each student's kernel, sandboxed or not, that student's
  seed and never the secret, and the grader's own environment never holds a seed;
- real nbgrader: assignment 02 for three students (the instructor's pi_force_step,
  wrong only for large time steps, while the hidden test draws dt in [1e-4, 1e-2])
  graded twice with `grade_class.py --force` and once serially by
  `instructor/autograde.py`: identical scores and identical failure messages each
  time; two students' messages show different inputs; the secret is in no file of
  grading/ (autograded notebooks, feedback pages, logs, reports, gradebook);
- every grading path: a borderline class of two (right only for some draws) graded twice with plain
  `nbgrader autograde` and twice with `grade_class.py`: four identical score vectors that are
  not constant across the students, and the kernel's seed each time the student's.
"""

from __future__ import annotations

import os
import re
import stat
import subprocess

import nbformat
import pytest

from conftest import REPO, output_text, read, release_path, solution_path, with_mistakes
from graded_class import prepared_course

A2 = "02_jacobian_transpose"
SECRET = "0123456789abcdef" * 4


# --- the derivation ------------------------------------------------------------------------
def test_seed_is_the_hmac_of_student_and_assignment():
    import hashlib
    import hmac

    from instructor.seeds import grading_seed

    seed = grading_seed(SECRET, "alice", A2)
    assert seed == hmac.new(SECRET.encode(), f"alice\n{A2}".encode(), hashlib.sha256).hexdigest()
    assert re.fullmatch(r"[0-9a-f]{64}", seed)
    assert grading_seed(SECRET, "alice", A2) == seed                       # stable


def test_seeds_differ_by_student_assignment_and_secret():
    from instructor.seeds import grading_seed

    students = ["alice", "bob", "alice2", "Alice", "al", "ice"]
    assignments = ["01_interaction_control", A2, "07_monopod"]
    seeds = {(s, a): grading_seed(SECRET, s, a) for s in students for a in assignments}
    assert len(set(seeds.values())) == len(seeds)
    assert grading_seed("f" * 64, "alice", A2) != seeds[("alice", A2)]
    # the separator keeps (student, assignment) pairs apart that would otherwise concatenate alike
    assert grading_seed(SECRET, "a", "b_c") != grading_seed(SECRET, "a_b", "c")


def test_seed_never_shows_the_secret():
    from instructor.seeds import grading_seed

    for student in ("alice", "bob", SECRET, ""):
        seed = grading_seed(SECRET, student, A2)
        assert seed != SECRET and SECRET not in seed and seed not in SECRET
        assert SECRET[:16] not in seed


def test_grader_and_checks_agree_on_the_variable():
    import course_lib.checks as checks

    from instructor.seeds import SEED_ENV

    assert SEED_ENV == "COURSE_GRADING_SEED"
    assert getattr(checks, "SEED_ENV", SEED_ENV) == SEED_ENV


# --- the secret file -----------------------------------------------------------------------
def test_secret_is_created_once_private_and_never_printed(tmp_path, capsys):
    from instructor.seeds import SECRET_FILE, course_secret, read_secret

    assert read_secret(tmp_path) is None
    secret = course_secret(tmp_path)
    path = tmp_path / SECRET_FILE
    assert re.fullmatch(r"[0-9a-f]{64}", secret)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert course_secret(tmp_path) == secret == read_secret(tmp_path)   # created once
    other = tmp_path / "other"
    other.mkdir()
    assert course_secret(other) != secret                                # one per course
    out = capsys.readouterr()
    assert secret not in out.out + out.err
    assert SECRET_FILE in out.out                                        # it says it made one


def test_graders_that_start_together_share_one_secret(tmp_path):
    """Plain nbgrader runs (or workers) that start at once each find either no secret or the whole
    one: all get the same, and nothing but the secret is left in the course root."""
    from concurrent.futures import ProcessPoolExecutor

    from instructor.seeds import SECRET_FILE, course_secret

    with ProcessPoolExecutor(8) as pool:
        found = list(pool.map(course_secret, [tmp_path] * 32))
    assert len(set(found)) == 1 and re.fullmatch(r"[0-9a-f]{64}", found[0])
    assert [p.name for p in tmp_path.iterdir()] == [SECRET_FILE]


def test_a_damaged_secret_stops_grading_without_showing_it(tmp_path):
    from instructor.seeds import SECRET_FILE, course_secret

    (tmp_path / SECRET_FILE).write_text("not a secret but private text\n")
    with pytest.raises(SystemExit) as error:
        course_secret(tmp_path)
    assert "private text" not in str(error.value) and "backup" in str(error.value)


def test_the_secret_is_git_ignored():
    from instructor.seeds import SECRET_FILE

    ignored = subprocess.run(["git", "check-ignore", "-q", SECRET_FILE], cwd=str(REPO))
    assert ignored.returncode == 0, f"{SECRET_FILE} is not in .gitignore"


# --- the environment of one student's grading ---------------------------------------------------
PROBE_ENVIRONMENT = ("import os\n"
                     "print('SEED', os.environ.get('COURSE_GRADING_SEED'))\n"
                     "print('ENVIRONMENT', sorted(os.environ.items()))")


def run_executor(executor, root, student, assignment):
    """What a notebook printing its kernel's environment prints when the course's executor runs it
    as nbgrader's autograde does: resources["nbgrader"] holds the student's and assignment's ids."""
    folder = root / "grading" / "autograded" / student / assignment
    folder.mkdir(parents=True, exist_ok=True)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(PROBE_ENVIRONMENT)])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    resources = {"nbgrader": {"student": student, "assignment": assignment, "notebook": assignment},
                 "metadata": {"path": str(folder)}}
    nb, _ = executor.preprocess(nb, resources)
    return "".join(o.get("text", "") for o in nb.cells[0].outputs)


@pytest.mark.parametrize("sandboxed", [True, False], ids=["sandbox", "no-sandbox"])
def test_the_executor_seeds_the_kernel_only(tmp_path, monkeypatch, sandboxed):
    """The course's executor (sandbox.SandboxedExecute, nbgrader_config.py's) gives each student's
    kernel grading_seed(secret, student, assignment) and never the secret, sandboxed or not
    (COURSE_NO_SANDBOX=1); this process's environment holds no seed before, during or after, and the
    next student's kernel gets its own seed, not the previous one's."""
    from traitlets.config import Config

    from instructor import sandbox
    from instructor.seeds import SECRET_FILE, SEED_ENV, grading_seed

    if sandboxed and sandbox.problem():
        pytest.fail(f"the grading sandbox cannot run here: {sandbox.problem()}")
    monkeypatch.delenv(SEED_ENV, raising=False)
    if sandboxed:
        monkeypatch.delenv(sandbox.NO_SANDBOX_ENV, raising=False)
    else:
        monkeypatch.setenv(sandbox.NO_SANDBOX_ENV, "1")
    root = tmp_path / "course"
    root.mkdir()
    (root / SECRET_FILE).write_text(SECRET + "\n")
    executor = sandbox.SandboxedExecute(config=Config({"CourseDirectory": {"root": str(root)}}), timeout=60)
    seen = {}
    for student in ("alice", "bob"):
        printed = run_executor(executor, root, student, A2)
        assert SEED_ENV not in os.environ, f"the seed of {student} leaked into the grader's environment"
        assert "ENVIRONMENT" in printed and SECRET not in printed, printed
        seen[student] = re.search(r"^SEED (\S+)$", printed, re.M).group(1)
    assert seen == {"alice": grading_seed(SECRET, "alice", A2), "bob": grading_seed(SECRET, "bob", A2)}


def test_a_seed_in_the_graders_environment_does_not_count(tmp_path, monkeypatch):
    """A COURSE_GRADING_SEED the grader happens to inherit neither reaches the kernel nor is removed
    from the grader's own environment: the kernel's seed comes from nbgrader's ids alone."""
    from traitlets.config import Config

    from instructor import sandbox
    from instructor.seeds import SECRET_FILE, SEED_ENV, grading_seed

    monkeypatch.setenv(sandbox.NO_SANDBOX_ENV, "1")
    monkeypatch.setenv(SEED_ENV, "ef" * 32)
    root = tmp_path / "course"
    root.mkdir()
    (root / SECRET_FILE).write_text(SECRET + "\n")
    executor = sandbox.SandboxedExecute(config=Config({"CourseDirectory": {"root": str(root)}}), timeout=60)
    printed = run_executor(executor, root, "alice", A2)
    assert re.search(r"^SEED (\S+)$", printed, re.M).group(1) == grading_seed(SECRET, "alice", A2)
    assert os.environ[SEED_ENV] == "ef" * 32


# --- a real class, graded twice ------------------------------------------------------------------
# The instructor's pi_force_step, wrong (integral grows twice as fast) above a time-step threshold.
# The hidden test draws four cases with dt uniform in [1e-4, 1e-2]; the visible check uses dt = 0.001.
INTEGRAL = "integral = np.asarray(integral, dtype=float) + F_e * dt"
def wrong_above(threshold: float):
    return [("pi_force_step", INTEGRAL,
             f"integral = np.asarray(integral, dtype=float) + F_e * (dt if dt <= {threshold} else 2 * dt)")]


# One borderline student (wrong unless all four hidden dt are below 0.005: about 15 seeds in 16 fail) and two
# that fail unless all four are below 0.0011 (about 1 in 10,000): their messages show their inputs. (More
# students with the same mistake, under other names, would show nothing these three do not.)
CLASS = {"borderline_1": wrong_above(0.005),
         "mostly_wrong_1": wrong_above(0.0011), "mostly_wrong_2": wrong_above(0.0011)}
PROBE = "borderline_1"      # also prints its kernel's environment
HIDDEN_INPUTS = re.compile(r"pi_force_step\(F_d=.*?dt=[0-9.e-]+.*?\)")


def cell_scores(root):
    from test_tamper import gradebook_scores

    return {student: scores["cells"] for (assignment, student), scores in gradebook_scores(root).items()
            if assignment == A2}


def failure_messages(root):
    """{student: the hidden inputs quoted in test_pi_force_step's failure, or None}."""
    out = {}
    for student in CLASS:
        nb = read(root / "grading" / "autograded" / student / A2 / f"{A2}.ipynb")
        found = HIDDEN_INPUTS.findall(output_text(nb, "test_pi_force_step"))
        out[student] = found[0] if found else None
    return out


@pytest.fixture(scope="module")
def seeded_class(tmp_path_factory):
    from instructor.autograde import autograde_all
    from instructor.feedback import generate_feedback
    from instructor.grade_class import grade_class
    from instructor.seeds import SEED_ENV

    root = prepared_course(tmp_path_factory.mktemp("seeds") / "course", [A2])
    release, solution = read(release_path(A2, root)), read(solution_path(A2, root))
    for student, nb in with_mistakes(release, solution, CLASS).items():
        if student == PROBE:
            nb.cells.append(nbformat.v4.new_code_cell(
                "import os\nprint('ENVIRONMENT', sorted(os.environ.items()))\n"
                "print('SEED', os.environ.get('COURSE_GRADING_SEED'))"))
        dest = root / "grading" / "submitted" / student / A2
        dest.mkdir(parents=True)
        nbformat.write(nb, str(dest / f"{A2}.ipynb"))
    assert not (root / ".course_secret").exists()
    runs = []
    for _ in range(2):
        statuses = grade_class([A2], root=root, force=True, quiet=True)
        assert all(status == "graded" for status in statuses[A2].values()), statuses
        assert SEED_ENV not in os.environ
        runs.append((cell_scores(root), failure_messages(root)))
    serial_rows = autograde_all(A2, root=root)            # the serial path, same seeds
    assert SEED_ENV not in os.environ
    runs.append((cell_scores(root), failure_messages(root)))
    problems = generate_feedback(A2, root=root)
    return root, runs, serial_rows, problems


def test_regrades_give_identical_scores_and_inputs(seeded_class):
    root, runs, serial_rows, _ = seeded_class
    (first_scores, first_messages), *again = runs
    assert set(first_scores) == set(CLASS)
    for scores, messages in again:            # 2nd grade_class --force run, then instructor/autograde.py
        assert scores == first_scores
        assert messages == first_messages
    assert all(row["status"] == "graded" for row in serial_rows), serial_rows
    for student in ("mostly_wrong_1", "mostly_wrong_2"):
        assert first_messages[student] is not None, first_messages
        assert first_scores[student]["test_pi_force_step"] == 0
    for student, message in first_messages.items():   # a failure quotes the inputs, a pass has none
        assert (message is None) == (first_scores[student]["test_pi_force_step"] == 1), (student, message)


def test_students_get_different_hidden_inputs(seeded_class):
    _, runs, _, _ = seeded_class
    messages = [m for m in runs[0][1].values() if m is not None]
    assert len(messages) >= 2
    assert len(set(messages)) == len(messages), messages     # no two students saw the same inputs


def test_the_kernel_gets_the_seed_and_never_the_secret(seeded_class):
    from instructor.seeds import grading_seed, read_secret

    root = seeded_class[0]
    secret = read_secret(root)
    assert secret is not None and stat.S_IMODE((root / ".course_secret").stat().st_mode) == 0o600
    nb = read(root / "grading" / "autograded" / PROBE / A2 / f"{A2}.ipynb")
    printed = "".join(o.get("text", "") for o in nb.cells[-1].get("outputs", []))
    assert "ENVIRONMENT" in printed
    assert secret not in printed
    seed = re.search(r"^SEED (\S+)$", printed, re.M).group(1)
    assert seed in ("None", grading_seed(secret, PROBE, A2)), seed   # the course side may drop it after reading


def test_the_secret_is_in_no_grading_file(seeded_class):
    from instructor.seeds import read_secret

    root, _, _, problems = seeded_class
    assert problems == []
    secret = read_secret(root).encode()
    files = [p for p in (root / "grading").rglob("*") if p.is_file()]
    assert any(p.suffix == ".html" for p in files) and any(p.suffix == ".log" for p in files)
    assert any(p.suffix == ".ipynb" and "autograded" in p.parts for p in files)
    assert [p for p in files if secret in p.read_bytes()] == []


def test_failed_checks_are_not_crashes(seeded_class):
    """A check that fails (course_lib.checks' CheckFailed) loses the cell's points; the report
    does not list it as a crashed cell."""
    import json

    root = seeded_class[0]
    rows = {r["student"]: r for r in json.loads((root / "grading" / "reports" / "report.json").read_text())}
    assert rows["mostly_wrong_1"]["crashed_cells"] == [], rows["mostly_wrong_1"]


# --- every grading path: plain nbgrader twice, grade_class.py twice -------------------------------
# Right only when all four hidden time steps are below 8.5 ms: about half the seeds pass, so whether a
# student keeps test_pi_force_step depends on the student's draw. The course secret is fixed, so the
# draws (and so the vector below) are the same on every machine; with it the vector is not constant:
# draw_1 loses the cell, draw_2 keeps it (two students with the same notebook are enough to show that the
# draw decides; draw_3 and draw_4 of the earlier class of four scored as draw_1 and draw_2).
BORDERLINE = {f"draw_{i}": wrong_above(0.0085) for i in range(1, 3)}
BORDERLINE_SECRET = "1234" * 16
SEED_PROBE = "draw_1"       # its first cell prints the kernel's seed before the course's checks take it


def total_scores(root) -> tuple:
    from test_tamper import gradebook_scores

    scores = gradebook_scores(root)
    return tuple(scores[(A2, student)]["total"] for student in BORDERLINE)


@pytest.fixture(scope="module")
def every_path(tmp_path_factory):
    """A borderline class graded by plain `nbgrader autograde` twice (a subprocess in the course, as
    an instructor types it) and by grade_class.py twice: the score vector and the probe's seed of each."""
    import sys

    from instructor.grade_class import grade_class
    from instructor.seeds import SECRET_FILE, SEED_ENV

    root = prepared_course(tmp_path_factory.mktemp("every_path") / "course", [A2])
    assert not (root / SECRET_FILE).exists()
    (root / SECRET_FILE).write_text(BORDERLINE_SECRET + "\n")
    os.chmod(root / SECRET_FILE, 0o600)
    release, solution = read(release_path(A2, root)), read(solution_path(A2, root))
    for student, nb in with_mistakes(release, solution, BORDERLINE).items():
        if student == SEED_PROBE:
            nb.cells.insert(0, nbformat.v4.new_code_cell("import os\nprint('SEED', os.environ.get('COURSE_GRADING_SEED'))"))
        dest = root / "grading" / "submitted" / student / A2
        dest.mkdir(parents=True)
        nbformat.write(nb, str(dest / f"{A2}.ipynb"))
    env = {k: v for k, v in os.environ.items() if k not in (SEED_ENV, "COURSE_NO_SANDBOX")}
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")

    def probe_seed():
        nb = read(root / "grading" / "autograded" / SEED_PROBE / A2 / f"{A2}.ipynb")
        printed = "".join(o.get("text", "") for o in nb.cells[0].get("outputs", []))
        return re.search(r"^SEED (\S+)$", printed, re.M).group(1)

    runs = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-m", "nbgrader", "autograde", A2, "--force"], cwd=str(root),
                              env=env, capture_output=True, text=True, timeout=1800)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        runs.append(("nbgrader autograde", total_scores(root), probe_seed()))
    for _ in range(2):
        statuses = grade_class([A2], root=root, force=True, quiet=True)
        assert all(status == "graded" for status in statuses[A2].values()), statuses
        assert SEED_ENV not in os.environ
        runs.append(("grade_class.py", total_scores(root), probe_seed()))
    return root, runs


def test_every_grading_path_gives_the_same_scores(every_path):
    _, runs = every_path
    (_, first, _), *others = runs
    for path, scores, _ in others:
        assert scores == first, f"{path} gave {scores}, the first plain nbgrader run {first}"
    # the vector can tell seeded from unseeded grading only if the draw decides some students' scores
    assert len(set(first)) > 1, f"every student scored alike {first}: choose another BORDERLINE_SECRET"


def test_every_grading_path_gives_the_kernel_the_students_seed(every_path):
    from instructor.seeds import grading_seed

    _, runs = every_path
    assert [seed for _, _, seed in runs] == [grading_seed(BORDERLINE_SECRET, SEED_PROBE, A2)] * len(runs)
