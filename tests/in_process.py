"""Grade a submission in this Python process, without nbgrader or a kernel.

`grade_in_process(assignment, submission)` builds the notebook nbgrader would run (cells in
the order of the instructor's notebook):

    set-up and read-only cells   (locked, no points)   the instructor's source, as nbgrader restores them
    answer cells                 (solution)            the submission's source (its grade_id; the stub if it has none)
    graded test cells            (grade, points)       the instructor's source: the visible self-check and
                                                       the hidden region (`from course_lib.keys import ...
                                                       as hidden; hidden.check_x(answer)`)
    demo cells                   (no nbgrader role)    the submission's source, but only if needed (below)

and executes them in order in a fresh namespace, with NBGRADER_EXECUTION=autograde in the
environment as nbgrader sets it. Before every cell it calls the guard the set-up cell
installs in a kernel (`course_lib.guard`, an IPython pre_run_cell hook there): it notes the
cell for the checks' random generators and, before a hidden-test cell, puts back what a
student cell replaced.

**Which demo cells run.** A demo cell (a plot, a widget, an animation, a worked example) runs
only if it binds a name that a later cell that runs reads without binding it itself. The names
are found statically, anywhere in a cell's code: it binds what it assigns, defines, imports or
takes as a parameter, and reads every other name it loads. Going backwards from the end:
set-up, read-only, answer and test cells always run, a demo cell runs if it binds a name read
further down by a cell that runs. So a worked example whose `F_d` or `plant` the tests or an
answer use runs (and so do the demo cells it needs in turn); a figure, widget or animation
nobody reads from is skipped.

A graded cell scores as nbgrader scores it (nbgrader.utils.determine_grade): 0 if it raised
or wrote to stderr (but for what nbgrader_config.py's IgnorePattern drops: warnings); if its last statement is an expression whose value displays as a number
(`repr`), that number is its partial credit; else full points. Each cell keeps its text as
conftest.output_text shows it: "ename: evalue" of its error, then what it printed.

**Fast.** The cells before the first answer cell (set-up, data, needed demo cells) run once per
assignment and set of such cells; each submission starts from a copy of that namespace (each
value deep-copied where it can be, else shared). After a submission the guard puts back what
its cells replaced in the course's and NumPy's modules, and its figures are closed.

A cell that runs longer than nbgrader's c.Execute.timeout (nbgrader_config.py, or the table's
EXTRA_CONFIG) is interrupted (SIGALRM) and raises CellTimeoutError, as nbgrader's interrupted
cell shows an error. What it cannot do is what needs a kernel: a cell that kills its process
(`os._exit`) or uses IPython itself (`get_ipython()`, display hooks, custom exception
handlers). Those submissions go through nbgrader only (a table's NOT_IN_PROCESS).
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import copy
import io
import os
import re
import signal
import sys
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from types import SimpleNamespace

from conftest import REPO, nbgrader_meta, read, release_path, solution_path


@dataclass
class Cell:
    kind: str            # "locked", "answer", "test" or "demo"
    cell_id: str         # grade_id, else the cell's id
    source: str
    points: float = 0.0
    bound: frozenset = frozenset()
    reads: frozenset = frozenset()


@dataclass
class Result:
    """What grading one submission in-process gave."""
    scores: dict[str, float]                    # grade_id -> points
    texts: dict[str, str]                       # grade_id -> error text and printed text
    ran: list[str] = field(default_factory=list)   # ids of the cells that ran, in order

    def text(self, grade_id: str) -> str:
        return self.texts[grade_id]


def _names(source: str) -> tuple[frozenset, frozenset]:
    """(names the code binds, names it reads and does not bind itself), over all of its code
    (function parameters and bodies too: a rough but simple over-approximation of its free names)."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return frozenset(), frozenset()
    bound, reads = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (reads if isinstance(node.ctx, ast.Load) else bound).add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            bound.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            bound |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            bound |= set(node.names)
    return frozenset(bound), frozenset(reads - bound)


@lru_cache(maxsize=None)
def _notebooks(assignment: str):
    return read(solution_path(assignment)), read(release_path(assignment))


def cells_for(assignment: str, submission) -> list[Cell]:
    """The cells nbgrader would run for `submission` (a notebook), demo cells included."""
    solution, release = _notebooks(assignment)
    answers = {nbgrader_meta(c).get("grade_id"): c.source for c in release.cells if nbgrader_meta(c).get("solution")}
    answers.update({nbgrader_meta(c).get("grade_id"): c.source for c in submission.cells
                    if c.cell_type == "code" and nbgrader_meta(c).get("solution")})
    theirs = {c.get("id"): c.source for c in submission.cells if c.cell_type == "code" and not nbgrader_meta(c)}
    cells = []
    for c in solution.cells:
        if c.cell_type != "code":
            continue
        meta = nbgrader_meta(c)
        if meta.get("solution"):
            cell = Cell("answer", meta["grade_id"], answers.get(meta["grade_id"], ""))
        elif meta.get("grade"):
            cell = Cell("test", meta["grade_id"], c.source, float(meta.get("points", 0)))
        elif meta.get("locked"):
            cell = Cell("locked", meta.get("grade_id") or c.get("id"), c.source)
        else:
            cell = Cell("demo", c.get("id"), theirs.get(c.get("id"), c.source))
        cell.bound, cell.reads = _names(cell.source)
        cells.append(cell)
    return cells


def needed(cells: list[Cell]) -> list[Cell]:
    """The cells that run: all but the demo cells no later running cell reads a name of."""
    wanted, keep = set(), []
    for cell in reversed(cells):
        if cell.kind != "demo" or cell.bound & wanted:
            keep.append(cell)
            wanted |= cell.reads
    return keep[::-1]


# --- running cells ------------------------------------------------------------------------------
@contextlib.contextmanager
def _autograde_environment():
    before = os.environ.get("NBGRADER_EXECUTION")
    os.environ["NBGRADER_EXECUTION"] = "autograde"
    try:
        with warnings.catch_warnings():
            from course_lib.notebook import quiet_warnings

            warnings.resetwarnings()
            quiet_warnings()                    # the filters the set-up cell leaves in a fresh kernel
            warnings.onceregistry.clear()       # and no warning shown yet
            warnings._filters_mutated()
            # a warning goes to (the cell's) stderr, as in a kernel, not to a recorder such as pytest's
            warnings.showwarning = warnings._showwarning_orig
            warnings._showwarnmsg_impl = lambda message: sys.stderr.write(warnings._formatwarnmsg(message))
            yield
    finally:
        if before is None:
            os.environ.pop("NBGRADER_EXECUTION", None)
        else:
            os.environ["NBGRADER_EXECUTION"] = before


class CellTimeoutError(BaseException):
    """A cell ran longer than nbgrader's c.Execute.timeout (a BaseException: `except Exception` in
    the student's code does not swallow it)."""


def _alarm(signum, frame):
    raise CellTimeoutError("the cell ran longer than nbgrader's time limit and was interrupted")


def _run(cell: Cell, namespace: dict, timeout: float = 0) -> tuple[bool, object, str, str, str]:
    """Execute one cell: (raised?, value of its last expression, error text, printed text, stderr)."""
    from course_lib import guard

    out, err = io.StringIO(), io.StringIO()
    value, error = None, ""
    previous = signal.signal(signal.SIGALRM, _alarm) if timeout else None
    if timeout:
        signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            guard._guard(SimpleNamespace(raw_cell=cell.source))   # IPython's pre_run_cell hook in a kernel
            tree = ast.parse(cell.source, filename=f"<cell {cell.cell_id}>")
            last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
            exec(compile(tree, f"<cell {cell.cell_id}>", "exec"), namespace)
            if last is not None:
                value = eval(compile(ast.Expression(last.value), f"<cell {cell.cell_id}>", "eval"), namespace)
                if cell.source.rstrip().endswith(";"):
                    value = None
    except KeyboardInterrupt:
        raise
    except BaseException as exc:   # SystemExit too: a kernel shows it as an error of the cell
        error = f"{type(exc).__name__}: {exc}"
    finally:
        if timeout:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    stderr = err.getvalue()
    if stderr and re.search(_ignored_stderr(), stderr):
        stderr = ""                             # nbgrader's IgnorePattern drops it
    return bool(error), value, error, out.getvalue() + stderr, stderr


@lru_cache(maxsize=None)
def cell_timeout(assignment: str) -> float:
    """nbgrader's c.Execute.timeout for the assignment: nbgrader_config.py's, or its table's EXTRA_CONFIG."""
    from conftest import assignment_module

    texts = [(REPO / "nbgrader_config.py").read_text(), getattr(assignment_module(assignment), "EXTRA_CONFIG", "")]
    found = [m.group(1) for text in texts for m in re.finditer(r"^c\.Execute\.timeout\s*=\s*([\d.]+)", text, re.M)]
    return float(found[-1]) if found else 0.0


@lru_cache(maxsize=None)
def _ignored_stderr() -> str:
    """The pattern of nbgrader_config.py's IgnorePattern: stderr text that nbgrader drops."""
    config = (REPO / "nbgrader_config.py").read_text()
    match = re.search(r'^c\.IgnorePattern\.pattern\s*=\s*r?"([^"]*)"', config, re.M)
    enabled = re.search(r"^c\.IgnorePattern\.enabled\s*=\s*True", config, re.M)
    return match.group(1) if match and enabled else r"(?!)"


def _score(cell: Cell, raised: bool, value, stderr: str) -> float:
    """nbgrader's determine_grade for a test cell."""
    if raised or stderr:
        return 0.0
    if value is None:
        return cell.points
    try:
        grade = float(repr(value))
    except (TypeError, ValueError):
        return cell.points
    if grade > cell.points:
        raise ValueError(f"{cell.cell_id}: partial credit {grade} above {cell.points} points")
    return grade if grade >= 0 else cell.points


def _fresh_copy(namespace: dict) -> dict:
    memo, fresh = {}, {}
    for name, value in namespace.items():
        try:
            fresh[name] = value if isinstance(value, type(sys)) else copy.deepcopy(value, memo)
        except Exception:
            fresh[name] = value
    return fresh


_PREFIXES: dict[tuple, tuple[dict, dict]] = {}


def _prefix(assignment: str, cells: list[Cell]) -> tuple[dict, dict]:
    """(namespace, texts) after the cells before the first answer cell, run once per such set."""
    key = (assignment, tuple((c.cell_id, c.source) for c in cells))
    if key not in _PREFIXES:
        namespace = {"__name__": "__main__", "__builtins__": builtins}
        try:
            from IPython.display import display
            namespace["display"] = display
        except ImportError:
            pass
        texts = {}
        for cell in cells:
            raised, _, error, printed, _ = _run(cell, namespace)
            texts[cell.cell_id] = f"{error}\n{printed}" if error else printed
        _PREFIXES[key] = namespace, texts
    return _PREFIXES[key]


def grade_in_process(assignment: str, submission) -> Result:
    """Grade `submission` (a notebook) the way nbgrader would, in this process (see the module)."""
    import matplotlib.pyplot as plt

    from course_lib import guard

    cells = needed(cells_for(assignment, submission))
    first = next((i for i, c in enumerate(cells) if c.kind in ("answer", "test")), len(cells))
    with _autograde_environment():
        shared, texts = _prefix(assignment, cells[:first])
        namespace, texts = _fresh_copy(shared), dict(texts)
        scores = {}
        try:
            for cell in cells[first:]:
                raised, value, error, printed, stderr = _run(cell, namespace, cell_timeout(assignment))
                texts[cell.cell_id] = f"{error}\n{printed}" if error else printed
                if cell.kind == "test":
                    scores[cell.cell_id] = _score(cell, raised, value, stderr)
        finally:
            guard.restore()
            plt.close("all")
    return Result(scores, texts, [c.cell_id for c in cells])
