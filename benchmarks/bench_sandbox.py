"""The sandbox's cost per notebook: grading with the kernel in bubblewrap against without.

    .venv/bin/python benchmarks/bench_sandbox.py                       # 01 and 02, 4 students, 2 rounds
    .venv/bin/python benchmarks/bench_sandbox.py --assignment 01_interaction_control --students 6 --rounds 3

Grades the same class (the instructor's answers for every student) in one course copy,
serially (`instructor/autograde.py`'s `autograde_all`, one student after the other, so
that nothing but the sandbox differs), alternately with the sandbox and with
`--no-sandbox`, `--rounds` times each. Prints the seconds per notebook of both and their
ratio (sandboxed / unsandboxed; the aim is at most 1.2), and whether the scores are the
same. Also times a bare kernel start (start, run `1+1`, shut down) both ways, which is where
the sandbox's cost is (bwrap, the uid switch, the private folder). Not a test.
"""

from __future__ import annotations

import argparse
import asyncio
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

import nbformat  # noqa: E402

from conftest import copy_course, read, release_path, solution_path, solved  # noqa: E402
from instructor.common import use_venv_tools  # noqa: E402


def kernel_start(sandboxed: bool, cwd: Path) -> float:
    from jupyter_client.manager import AsyncKernelManager

    from instructor.sandbox import SandboxedKernelManager

    async def run():
        km = (SandboxedKernelManager if sandboxed else AsyncKernelManager)(kernel_name="python3")
        start = time.perf_counter()
        await km.start_kernel(cwd=str(cwd))
        kc = km.client()
        kc.start_channels()
        await kc.wait_for_ready(timeout=60)
        await kc.execute_interactive("1+1", timeout=60)
        kc.stop_channels()
        await km.shutdown_kernel(now=True)
        return time.perf_counter() - start

    return asyncio.run(run())


def grade_once(root: Path, assignment: str, sandboxed: bool) -> tuple[float, dict]:
    from instructor.autograde import autograde_all
    from instructor.grading_paths import marker_path

    for marker in marker_path(root, assignment, "x").parent.glob("*.json"):
        marker.unlink()
    start = time.perf_counter()
    rows = autograde_all(assignment, root=root, sandboxed=sandboxed)
    return time.perf_counter() - start, {r["student"]: r["score"] for r in rows}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--assignment", action="append", default=[])
    parser.add_argument("--students", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    use_venv_tools()
    from instructor import sandbox
    from instructor.regenerate import regenerate

    sandbox.require()
    assignments = args.assignment or ["01_interaction_control", "02_jacobian_transpose"]
    tmp = Path(tempfile.mkdtemp(prefix="bench-sandbox-"))
    try:
        root = copy_course(tmp / "course")
        regenerate(assignments, root)
        for assignment in assignments:
            nb = solved(read(release_path(assignment, root)), read(solution_path(assignment, root)))
            for k in range(args.students):
                dest = root / "grading" / "submitted" / f"s{k:02d}" / assignment
                dest.mkdir(parents=True, exist_ok=True)
                nbformat.write(nb, str(dest / f"{assignment}.ipynb"))
        starts = {True: [], False: []}
        for _ in range(5):
            for mode in (False, True):
                starts[mode].append(kernel_start(mode, root))
        print(f"kernel start + 1+1 + shutdown: unsandboxed {statistics.median(starts[False]):.2f} s, "
              f"sandboxed {statistics.median(starts[True]):.2f} s (median of 5)")
        totals = {True: 0.0, False: 0.0}
        same = True
        for assignment in assignments:
            per = {True: [], False: []}
            scores = {}
            grade_once(root, assignment, True)          # warm-up: caches, the gradebook
            for _ in range(args.rounds):
                for mode in (False, True):
                    seconds, got = grade_once(root, assignment, mode)
                    per[mode].append(seconds / args.students)
                    scores.setdefault(mode, got)
                    same &= got == scores[mode]
            same &= scores[True] == scores[False]
            a, b = statistics.median(per[False]), statistics.median(per[True])
            totals[False] += a
            totals[True] += b
            print(f"{assignment}: {a:.2f} s per notebook unsandboxed, {b:.2f} s sandboxed: ratio {b / a:.3f}")
        print(f"all: ratio {totals[True] / totals[False]:.3f} (sandboxed / unsandboxed, per notebook; aim <= 1.2); "
              f"scores {'identical' if same else 'DIFFER'}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
