"""Grading speed: stock serial `nbgrader autograde` against instructor/grade_class.py.

    .venv/bin/python benchmarks/bench_grading.py                    # 20 students x every assignment
    .venv/bin/python benchmarks/bench_grading.py --students 6 --assignment 01_interaction_control
    .venv/bin/python benchmarks/bench_grading.py --jobs 2

Builds a synthetic class in two temporary copies of the course: student k gets, for
every assignment, the instructor's answers (k % 3 == 0), the same with one answer
cell put back to its stub (k % 3 == 1, partial credit) or the untouched notebook
(k % 3 == 2). One copy is graded with `nbgrader autograde NN --force` (the CLI,
one call per assignment: serial), the other with `instructor/grade_class.py`
(parallel). Prints both wall times, the speed-up and whether every score (per cell)
is identical. Not a test: nothing is asserted. (Stock nbgrader knows no grading
seeds, so its hidden inputs are fresh on every run; the synthetic answers are right
or stubs, so the inputs do not change their scores.)
"""

from __future__ import annotations

import argparse
import copy
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

import nbformat  # noqa: E402

from conftest import copy_course, nbgrader_meta as meta  # noqa: E402  (the tests' course copy)
from instructor.common import assignments as all_assignments, load_config, use_venv_tools  # noqa: E402


def synthetic_class(assignment: str, students: int, root: Path) -> None:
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
        dest = root / "grading" / "submitted" / f"student{k:03d}" / assignment
        dest.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, str(dest / f"{assignment}.ipynb"))


def prepare(root: Path, names, students: int) -> None:
    from instructor.regenerate import regenerate

    regenerate(names, root)
    for name in names:
        synthetic_class(name, students, root)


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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=20, help="class size (default 20)")
    parser.add_argument("--assignment", action="append", default=[], help="only these (default: all)")
    parser.add_argument("--jobs", type=int, default=None, help="parallel workers (default: every core)")
    args = parser.parse_args(argv)
    use_venv_tools()
    names = args.assignment or all_assignments(REPO)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as tmp:
        serial_root, parallel_root = copy_course(Path(tmp) / "serial"), copy_course(Path(tmp) / "parallel")
        for root in (serial_root, parallel_root):
            prepare(root, names, args.students)
        n = args.students * len(names)
        print(f"{args.students} students x {len(names)} assignment(s) = {n} notebooks "
              f"({os.cpu_count()} CPUs, {len(os.sched_getaffinity(0))} usable)", flush=True)

        start = time.perf_counter()
        for name in names:
            subprocess.run([sys.executable, "-m", "nbgrader", "autograde", name, "--force"], cwd=str(serial_root),
                           env=env, capture_output=True, text=True, check=False)
        serial = time.perf_counter() - start
        print(f"serial   nbgrader autograde : {serial:7.1f} s  ({serial / n:.2f} s per notebook)", flush=True)

        command = [sys.executable, "instructor/grade_class.py", *names]
        if args.jobs:
            command += ["--jobs", str(args.jobs)]
        start = time.perf_counter()
        subprocess.run(command, cwd=str(parallel_root), env=env, capture_output=True, text=True, check=False)
        parallel = time.perf_counter() - start
        print(f"parallel grade_class.py     : {parallel:7.1f} s  ({parallel / n:.2f} s per notebook)", flush=True)

        a, b = scores(serial_root), scores(parallel_root)
        differing = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        print(f"speed-up: {serial / parallel:.2f}x")
        print(f"scores identical: {not differing and len(a) > 0} ({len(a)} graded cells"
              + (f"; {len(differing)} differ, e.g. {differing[:3]}" if differing else "") + ")")
        totals = {}
        for (assignment, student, _), score in a.items():
            totals[(assignment, student)] = totals.get((assignment, student), 0.0) + (score or 0.0)
        for name in names:
            values = sorted({round(v, 3) for (a_, _), v in totals.items() if a_ == name})
            print(f"  {name}: distinct totals {values}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
