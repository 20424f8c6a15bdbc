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
os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")

import nbformat  # noqa: E402
from nbclient import NotebookClient  # noqa: E402
from nbclient.exceptions import CellExecutionError  # noqa: E402

TARGET_SECONDS = 10.0


def _assignments(wanted):
    names = sorted(p.name for p in (REPO / "solutions").glob("[0-9][0-9]_*") if p.is_dir())
    return [n for n in names if not wanted or any(n.startswith(w) for w in wanted)]


def _cpu(pid):
    """CPU seconds (user and system) the process `pid` has used so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_cells(nb, cwd, env, stop_at_error):
    """Start a kernel, run the code cells of `nb` in order; (wall seconds in all, kernel CPU seconds in all,
    [(cell id, wall seconds, kernel CPU seconds, note)])."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        # the kernel's own log below ERROR (its warning that it listens on TCP) would clutter the table
        client = NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(cwd)}},
                                allow_errors=False, extra_arguments=["--IPKernelApp.log_level=ERROR"])
        started = time.perf_counter()
        cells = []
        with client.setup_kernel():
            pid = client.km.provisioner.pid
            for index, cell in enumerate(nb.cells):
                if cell.cell_type != "code":
                    continue
                t0, c0 = time.perf_counter(), _cpu(pid)
                try:
                    client.execute_cell(cell, index)
                except CellExecutionError:
                    cells.append((cell.get("id", str(index)), time.perf_counter() - t0, _cpu(pid) - c0, "stopped"))
                    if stop_at_error:
                        break
                    raise
                cells.append((cell.get("id", str(index)), time.perf_counter() - t0, _cpu(pid) - c0, ""))
            total, cpu = time.perf_counter() - started, _cpu(pid)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return total, cpu, cells


def empty_like(nb):
    empty = nbformat.v4.new_notebook(metadata=nb.metadata)
    empty.cells = [nbformat.v4.new_code_cell("") for c in nb.cells if c.cell_type == "code"]
    return empty


def measure(name, repeat, show_cells):
    """(floor, Run All, Validate) of one assignment, each a (wall s, kernel CPU s) pair, least of `repeat`."""
    student = nbformat.read(str(REPO / "notebooks" / name / f"{name}.ipynb"), as_version=4)
    solution = nbformat.read(str(REPO / "solutions" / name / f"{name}.ipynb"), as_version=4)
    live = {"COURSE_INTERACTIVE": "1"}
    validate = {"NBGRADER_EXECUTION": "validate", "COURSE_INTERACTIVE": "0"}
    floors, run_all, checks = [], [], []
    for _ in range(repeat):
        floors.append(run_cells(empty_like(student), REPO / "notebooks" / name, live, True))
        run_all.append(run_cells(student.copy(), REPO / "notebooks" / name, live, True))
        floors.append(run_cells(empty_like(solution), REPO / "solutions" / name, validate, True))
        checks.append(run_cells(solution.copy(), REPO / "solutions" / name, validate, False))
    least = lambda runs: min(runs, key=lambda r: r[0])  # noqa: E731
    floor, best_run, best_validate = least(floors), least(run_all), least(checks)
    if show_cells:
        for label, (_, _, cells) in (("Run All", best_run), ("Validate", best_validate)):
            slow = sorted(cells, key=lambda c: -c[1])[:8]
            print(f"  {name} {label}, slowest cells (wall/kernel CPU): "
                  + ", ".join(f"{cid} {wall:.2f}/{cpu:.2f}s{' (' + note + ')' if note else ''}"
                              for cid, wall, cpu, note in slow))
    return floor[:2], best_run[:2], best_validate[:2]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("assignments", nargs="*", help="assignment numbers or names (default: all)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each; the least counts")
    parser.add_argument("--cells", action="store_true", help="also print the slowest cells of each")
    args = parser.parse_args()
    print(f"least of {args.repeat}; floor: a fresh kernel running as many empty cells; wall clock s "
          f"(kernel CPU s); target {TARGET_SECONDS:.0f} s")
    print(f"{'assignment':<24}{'floor':>12}{'Run All':>14}{'ratio':>7}{'Validate':>14}{'ratio':>7}")
    for name in _assignments(args.assignments):
        (floor, floor_cpu), (run, run_cpu), (check, check_cpu) = measure(name, args.repeat, args.cells)
        flag = lambda s: " " if s <= TARGET_SECONDS else "!"  # noqa: E731
        print(f"{name:<24}{floor:5.1f} ({floor_cpu:4.1f}){run:6.1f}{flag(run)}({run_cpu:4.1f}){run / floor:6.1f}x"
              f"{check:6.1f}{flag(check)}({check_cpu:4.1f}){check / floor:6.1f}x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
