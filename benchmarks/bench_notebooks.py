"""Where students wait: Run All of each student notebook until its first exercise, and Validate of a
finished notebook, against a floor measured in the same run.

    .venv/bin/python benchmarks/bench_notebooks.py                  # every assignment
    .venv/bin/python benchmarks/bench_notebooks.py 04 06 --cells    # two of them, with each cell's time

Run All: a fresh kernel (as JupyterLab starts one, with interactive ipympl figures:
COURSE_INTERACTIVE=1) runs the student notebook's cells in order and stops at the first error,
which is the first exercise's stub; the time is wall clock from the kernel's start. Validate:
a fresh kernel as nbgrader's Validate runs it (NBGRADER_EXECUTION=validate, static figures)
runs the whole solution notebook (every exercise finished). The floor: a fresh kernel that
runs as many empty cells, so the ratio is what the notebook adds over starting a kernel and
sending it cells. Each measurement is the least of --repeat runs (default 1), and the floor is
measured between them, so a machine busy with other work slows both alike. The targets are
10 s for both (students' laptops are about this machine's speed). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

import nbformat  # noqa: E402
from nbclient import NotebookClient  # noqa: E402
from nbclient.exceptions import CellExecutionError  # noqa: E402

TARGET_SECONDS = 10.0


def _assignments(wanted):
    names = sorted(p.name for p in (REPO / "solutions").glob("[0-9][0-9]_*") if p.is_dir())
    return [n for n in names if not wanted or any(n.startswith(w) for w in wanted)]


def run_cells(nb, cwd, env, stop_at_error):
    """Start a kernel, run the code cells of `nb` in order; (seconds in all, [(cell id, seconds)])."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(cwd)}},
                                allow_errors=False)
        started = time.perf_counter()
        cells = []
        with client.setup_kernel():
            for index, cell in enumerate(nb.cells):
                if cell.cell_type != "code":
                    continue
                t0 = time.perf_counter()
                try:
                    client.execute_cell(cell, index)
                except CellExecutionError:
                    cells.append((cell.get("id", str(index)), time.perf_counter() - t0, "stopped"))
                    if stop_at_error:
                        break
                    raise
                cells.append((cell.get("id", str(index)), time.perf_counter() - t0, ""))
            total = time.perf_counter() - started
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return total, cells


def empty_like(nb):
    empty = nbformat.v4.new_notebook(metadata=nb.metadata)
    empty.cells = [nbformat.v4.new_code_cell("") for c in nb.cells if c.cell_type == "code"]
    return empty


def measure(name, repeat, show_cells):
    student = nbformat.read(str(REPO / "notebooks" / name / f"{name}.ipynb"), as_version=4)
    solution = nbformat.read(str(REPO / "solutions" / name / f"{name}.ipynb"), as_version=4)
    live = {"COURSE_INTERACTIVE": "1"}
    validate = {"NBGRADER_EXECUTION": "validate", "COURSE_INTERACTIVE": "0"}
    floors, run_all, checks = [], [], []
    for _ in range(repeat):
        floors.append(run_cells(empty_like(student), REPO / "notebooks" / name, live, True)[0])
        run_all.append(run_cells(student.copy(), REPO / "notebooks" / name, live, True))
        floors.append(run_cells(empty_like(solution), REPO / "solutions" / name, validate, True)[0])
        checks.append(run_cells(solution.copy(), REPO / "solutions" / name, validate, False))
    floor = min(floors)
    best_run, best_validate = min(run_all, key=lambda r: r[0]), min(checks, key=lambda r: r[0])
    if show_cells:
        for label, (_, cells) in (("Run All", best_run), ("Validate", best_validate)):
            slow = sorted(cells, key=lambda c: -c[1])[:8]
            print(f"  {name} {label}, slowest cells: "
                  + ", ".join(f"{cid} {sec:.2f}s{' (' + note + ')' if note else ''}" for cid, sec, note in slow))
    return floor, best_run[0], best_validate[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("assignments", nargs="*", help="assignment numbers or names (default: all)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each; the least counts")
    parser.add_argument("--cells", action="store_true", help="also print the slowest cells of each")
    args = parser.parse_args()
    print(f"wall clock, least of {args.repeat}; floor: a fresh kernel running as many empty cells; "
          f"target {TARGET_SECONDS:.0f} s")
    print(f"{'assignment':<26}{'floor':>7}{'Run All':>9}{'ratio':>7}{'Validate':>10}{'ratio':>7}")
    for name in _assignments(args.assignments):
        floor, run_all, validate = measure(name, args.repeat, args.cells)
        flag = lambda s: " " if s <= TARGET_SECONDS else "!"  # noqa: E731
        print(f"{name:<26}{floor:6.1f}s{run_all:8.1f}s{flag(run_all)}{run_all / floor:5.1f}x"
              f"{validate:9.1f}s{flag(validate)}{validate / floor:5.1f}x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
