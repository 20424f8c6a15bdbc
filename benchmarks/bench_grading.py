"""Grading speed against its floor: what one notebook costs nbgrader beyond a bare kernel.

    .venv/bin/python benchmarks/bench_grading.py                  # every assignment, a class of 20 on 01
    .venv/bin/python benchmarks/bench_grading.py --assignment 03_impedance_control --rounds 2
    .venv/bin/python benchmarks/bench_grading.py --class-size 0    # no class run
    .venv/bin/python benchmarks/bench_grading.py --compare-serial --students 6   # the older comparison

Every figure is graded the way the course grades (the sandboxed executor of nbgrader_config.py,
as plain `nbgrader autograde NN --student S --force` runs it: one CLI process per notebook), in a
temporary copy of the course, and timed on the wall clock:

- floor: a bare notebook (one graded cell, `assert 1 + 1 == 2`, importing nothing): nbgrader's
  start, the sandbox and a kernel. Measured just before every assignment's pair (and right after
  the class run), and each ratio is taken against that sample, so that it sees the same load;
- set-up: the assignment's instructor notebook with only its set-up cell (grade_id "setup") left;
- instructor: the student notebook with the instructor's answers in it (every test cell runs);
- class: `instructor/grade_class.py NN --force --jobs J` on a class of `--class-size` students
  who all hand in the instructor's answers of `--class-assignment` (default 01), `--rounds` times,
  each followed by a floor sample; the round of the least ratio is reported.

The machine may be shared, so the times are noisy: everything is printed as a ratio against the
floor sampled next to it in the same run (set-up and instructor: / floor; class: / (size x floor)),
each the least of its `--rounds` samples (the cost, not another process's load).
With `--ref REF` (e.g. `--ref main`), the course (config, notebooks, instructor/) and course_lib
are those of git revision REF: its course_lib goes into every submission's folder, where the
kernel imports it before the installed one. That is how "before" figures are measured with the
code of another branch, in the same way as "after" ones.
Targets: set-up <= 1.3, instructor <= 2.0, class <= 0.6 (two cores). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import copy
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

import nbformat  # noqa: E402

from conftest import copy_course, nbgrader_meta as meta, read, release_path, solution_path, solved  # noqa: E402
from instructor.common import assignments as all_assignments, load_config, use_venv_tools  # noqa: E402

BARE = "zz_bare"
TARGETS = {"setup": 1.3, "instructor": 2.0, "class": 0.6}


def _env() -> dict:
    return dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))


def _nbgrader(root: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nbgrader", *args], cwd=str(root), env=_env(),
                          capture_output=True, text=True, check=False)


def _bare_notebook():
    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("assert 1 + 1 == 2")
    cell.metadata["nbgrader"] = {"grade": True, "grade_id": "bare", "locked": True, "points": 1,
                                 "schema_version": 3, "solution": False, "task": False}
    nb.cells = [cell]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return nb


def _setup_only(assignment: str, root: Path):
    nb = read(solution_path(assignment, root))
    nb.cells = [c for c in nb.cells if meta(c).get("grade_id") == "setup"]
    assert len(nb.cells) == 1, f"{assignment} has no set-up cell"
    return nb


def _add_source(root: Path, name: str, nb) -> None:
    """A benchmark-only assignment `name` (its source is `nb`), generated and handed in by `bench`."""
    (root / "solutions" / name).mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(root / "solutions" / name / f"{name}.ipynb"))
    done = _nbgrader(root, "generate_assignment", name, "--force")
    if done.returncode:
        raise SystemExit(f"generate_assignment {name} failed:\n{done.stdout}\n{done.stderr}")
    _hand_in(root, "bench", name, read(root / "notebooks" / name / f"{name}.ipynb"))


COURSE_LIB: Path | None = None     # --ref: the course_lib each submission's kernel imports


def _hand_in(root: Path, student: str, assignment: str, nb) -> None:
    dest = root / "grading" / "submitted" / student / assignment
    dest.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(dest / f"{assignment}.ipynb"))
    if COURSE_LIB is not None and not (dest / "course_lib").exists():
        shutil.copytree(COURSE_LIB, dest / "course_lib")     # with its compiled modules, as installed


def course_copy(dest: Path, ref: str | None) -> Path:
    """A copy of the course (tests/conftest.py's copy_course), of git revision `ref` if given."""
    global COURSE_LIB
    if ref is None:
        return copy_course(dest)
    dest.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref, "nbgrader_config.py", "solutions", "notebooks",
                              "instructor", "course_lib"], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    COURSE_LIB = dest.parent / f"course_lib-{ref}"
    if not COURSE_LIB.exists():
        shutil.move(str(dest / "course_lib"), str(COURSE_LIB))
        # compiled once here: the kernel's copy is read-only, and compiling every module on every
        # import would be a cost the installed course_lib (with its __pycache__) does not have
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(COURSE_LIB)], check=True)
    else:
        shutil.rmtree(dest / "course_lib")
    return dest


def _check_scored(root: Path, student: str, assignment: str) -> None:
    out = root / "grading" / "autograded" / student / assignment / f"{assignment}.ipynb"
    if not out.exists():
        raise SystemExit(f"grading {assignment} of {student} wrote nothing: see `nbgrader autograde {assignment}`")


def autograde_seconds(root: Path, assignment: str, student: str = "bench") -> float:
    start = time.perf_counter()
    done = _nbgrader(root, "autograde", assignment, "--student", student, "--force")
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"nbgrader autograde {assignment} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    _check_scored(root, student, assignment)
    return seconds


def class_seconds(root: Path, assignment: str, size: int, jobs: int) -> float:
    from instructor.regenerate import regenerate

    regenerate([assignment], root)
    nb = solved(read(release_path(assignment, root)), read(solution_path(assignment, root)))
    for k in range(size):
        _hand_in(root, f"student{k:02d}", assignment, nb)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "instructor/grade_class.py", assignment, "--force", "--jobs", str(jobs)],
                          cwd=str(root), env=_env(), capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"grade_class.py failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    return seconds


def floor_report(args) -> int:
    names = args.assignment or all_assignments(REPO)
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as tmp:
        root = course_copy(Path(tmp) / "course", args.ref)
        croot = course_copy(Path(tmp) / "class", args.ref) if args.class_size else None
        from instructor.regenerate import regenerate

        regenerate(names, root)
        _add_source(root, BARE, _bare_notebook())
        for name in names:
            _add_source(root, f"zz_setup_{name}", _setup_only(name, root))
            _hand_in(root, "bench", name, solved(read(release_path(name, root)), read(solution_path(name, root))))
        print(f"code of {args.ref or 'this work tree'}; {os.cpu_count()} CPUs, {len(os.sched_getaffinity(0))} usable; load average "
              f"{os.getloadavg()[0]:.2f}; least of {args.rounds} round(s)", flush=True)
        autograde_seconds(root, BARE)                   # warm-up: the gradebook, the caches
        floors, times, ratios = [], {}, {}
        for _ in range(args.rounds):
            for name in names:
                floors.append(autograde_seconds(root, BARE))
                for kind, assignment in (("setup", f"zz_setup_{name}"), ("instructor", name)):
                    seconds = autograde_seconds(root, assignment)
                    times[(name, kind)] = min(seconds, times.get((name, kind), seconds))
                    # against the floor sampled just before it: a load that drifts over the run cancels
                    ratio = seconds / floors[-1]
                    ratios[(name, kind)] = min(ratio, ratios.get((name, kind), ratio))
                print(f"  {name}: floor {floors[-1]:.1f} s, set-up {times[(name, 'setup')]:.1f} s, "
                      f"instructor {times[(name, 'instructor')]:.1f} s", flush=True)
        floor = min(floors)
        print(f"\nfloor (bare one-cell notebook): {floor:.2f} s (least of {len(floors)}; "
              f"largest {max(floors):.2f} s)\n")
        print("x floor: against the floor sampled just before the assignment (least over the rounds)\n")
        print("| assignment | set-up only (s) | x floor | instructor version (s) | x floor |")
        print("|---|---|---|---|---|")
        worst = {"setup": 0.0, "instructor": 0.0}
        for name in names:
            s, i = times[(name, "setup")], times[(name, "instructor")]
            rs, ri = ratios[(name, "setup")], ratios[(name, "instructor")]
            worst["setup"], worst["instructor"] = max(worst["setup"], rs), max(worst["instructor"], ri)
            print(f"| {name} | {s:.1f} | {rs:.2f} | {i:.1f} | {ri:.2f} |")
        print(f"\nworst set-up ratio {worst['setup']:.2f} (target <= {TARGETS['setup']}), "
              f"worst instructor ratio {worst['instructor']:.2f} (target <= {TARGETS['instructor']})")
        if args.class_size:
            samples = []
            for k in range(args.rounds):
                seconds = class_seconds(croot, args.class_assignment, args.class_size, args.jobs)
                floor = autograde_seconds(root, BARE)     # the floor right after it, under the same load
                samples.append((seconds / (args.class_size * floor), seconds, floor))
                print(f"  class round {k + 1}: {seconds:.1f} s, floor {floor:.2f} s", flush=True)
            ratio, seconds, floor = min(samples)
            print(f"class of {args.class_size} on {args.class_assignment} (instructor versions), grade_class.py "
                  f"--jobs {args.jobs}: {seconds:.1f} s = {ratio:.2f} x "
                  f"({args.class_size} x floor {floor:.2f} s) (target <= {TARGETS['class']}; "
                  f"least of {len(samples)} round(s))")
    return 0


# --- the older comparison: stock serial nbgrader against grade_class.py, same scores ------------------
def synthetic_class(assignment: str, students: int, root: Path) -> None:
    """Student k gets the instructor's answers (k % 3 == 0), the same with one answer cell put
    back to its stub (k % 3 == 1, partial credit) or the untouched notebook (k % 3 == 2)."""
    release = nbformat.read(str(root / "notebooks" / assignment / f"{assignment}.ipynb"), as_version=4)
    solution = nbformat.read(str(root / "solutions" / assignment / f"{assignment}.ipynb"), as_version=4)
    answers = {meta(c)["grade_id"]: c.source for c in solution.cells if meta(c).get("solution")}
    for k in range(students):
        nb = copy.deepcopy(release)
        if k % 3 != 2:
            answer_cells = [c for c in nb.cells if meta(c).get("solution")]
            for index, cell in enumerate(answer_cells):
                if k % 3 == 1 and index == (k // 3) % len(answer_cells):
                    continue                      # this one stays a stub: partial credit
                cell.source = answers[meta(cell)["grade_id"]]
        _hand_in(root, f"student{k:03d}", assignment, nb)


def scores(root: Path) -> dict:
    from nbgrader.api import Gradebook

    out = {}
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        for assignment in gb.assignments:
            for sub in assignment.submissions:
                for nb in sub.notebooks:
                    for grade in nb.grades:
                        out[(assignment.name, sub.student.id, grade.name)] = grade.score
    return out


def compare_serial(args) -> int:
    """Stock serial `nbgrader autograde NN --force` against grade_class.py on the same synthetic class:
    both wall times, the speed-up, and whether every score (per cell) is identical."""
    from instructor.regenerate import regenerate

    names = args.assignment or all_assignments(REPO)
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as tmp:
        serial_root, parallel_root = copy_course(Path(tmp) / "serial"), copy_course(Path(tmp) / "parallel")
        for root in (serial_root, parallel_root):
            regenerate(names, root)
            for name in names:
                synthetic_class(name, args.students, root)
        n = args.students * len(names)
        print(f"{args.students} students x {len(names)} assignment(s) = {n} notebooks", flush=True)
        start = time.perf_counter()
        for name in names:
            _nbgrader(serial_root, "autograde", name, "--force")
        serial = time.perf_counter() - start
        print(f"serial   nbgrader autograde : {serial:7.1f} s  ({serial / n:.2f} s per notebook)", flush=True)
        start = time.perf_counter()
        subprocess.run([sys.executable, "instructor/grade_class.py", *names, "--jobs", str(args.jobs)],
                       cwd=str(parallel_root), env=_env(), capture_output=True, text=True, check=False)
        parallel = time.perf_counter() - start
        print(f"parallel grade_class.py     : {parallel:7.1f} s  ({parallel / n:.2f} s per notebook)", flush=True)
        a, b = scores(serial_root), scores(parallel_root)
        differing = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        print(f"speed-up: {serial / parallel:.2f}x")
        print(f"scores identical: {not differing and len(a) > 0} ({len(a)} graded cells"
              + (f"; {len(differing)} differ, e.g. {differing[:3]}" if differing else "") + ")")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--assignment", action="append", default=[], help="only these (default: all)")
    parser.add_argument("--rounds", type=int, default=1, help="samples of every figure; the least counts")
    parser.add_argument("--class-size", type=int, default=20, help="students of the class run (0: none)")
    parser.add_argument("--class-assignment", default="01_interaction_control")
    parser.add_argument("--jobs", type=int, default=2, help="grade_class.py's workers (default 2)")
    parser.add_argument("--ref", default=None, help="grade with the course and course_lib of this git revision")
    parser.add_argument("--compare-serial", action="store_true",
                        help="instead: stock serial nbgrader against grade_class.py on a synthetic class")
    parser.add_argument("--students", type=int, default=20, help="with --compare-serial: the class size")
    args = parser.parse_args(argv)
    use_venv_tools()
    return compare_serial(args) if args.compare_serial else floor_report(args)


if __name__ == "__main__":
    sys.exit(main())
