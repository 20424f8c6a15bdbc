"""Regenerate the student notebooks (notebooks/) from the instructor ones (solutions/).

    python instructor/regenerate.py                          # every assignment
    python instructor/regenerate.py 01_interaction_control   # just these
    python instructor/regenerate.py --check                  # is notebooks/ up to date? (exit 1 if not)

This is `nbgrader generate_assignment NAME --force` for each assignment, which
also records the assignment in the gradebook (grading/gradebook.db) so that it
can be autograded: the tests (hidden ones included), read-only cells and points
that grading uses. So after changing a test or its points in solutions/NN/, run
this before grading again: the graders refuse to grade while the gradebook holds
another version of solutions/NN than it generates (`generation_problem`), and then
regrade every student graded against the earlier version. Before that it clears outputs and execution counts that
JupyterLab saved into solutions/, so commits of solutions/ stay small. nbgrader's
output is deterministic: running this twice gives byte-identical notebooks/.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import sys
import tempfile
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT, check_assignments, load_config, nbgrader_api, solution_notebooks
from instructor.failure_rules import real_cause
from instructor.gradebook_safety import copy_db
from instructor.grading_paths import db_file, gradebook_path, grading_dir, solutions_dir
from instructor.staleness import assignment_version, describe_change, tree_hash


def clear_outputs(notebook: Path) -> bool:
    """Remove outputs, execution counts and execution timings saved in a solution
    notebook; True if it changed."""
    nb = nbformat.read(str(notebook), as_version=4)
    changed = False
    for cell in nb.cells:
        if cell.cell_type == "code" and (cell.outputs or cell.execution_count is not None):
            cell.outputs, cell.execution_count = [], None
            changed = True
        if "execution" in cell.metadata:  # JupyterLab's "record timing" setting
            del cell.metadata["execution"]
            changed = True
    if changed:
        nbformat.write(nb, str(notebook))
    return changed


def regenerate(names=(), root: Path = ROOT, release_dir: Path | None = None, clean=True) -> list[str]:
    """Run nbgrader generate_assignment for `names` (default: all); return the names.

    With `release_dir`, write the student notebooks there instead of notebooks/ and
    leave the gradebook alone (used by --check and the tests).
    """
    names = check_assignments(names, root)
    config = load_config(root)
    if release_dir is not None:
        config.CourseDirectory.release_directory = str(Path(release_dir).resolve())
        config.GenerateAssignment.no_database = True
        config.SaveCells.enabled = False
    api = nbgrader_api(root, config)
    for name in names:
        if clean:
            for notebook in solution_notebooks(name, root):
                if clear_outputs(notebook):
                    print(f"cleared saved outputs in {notebook.relative_to(root)}")
        result = api.generate_assignment(name, force=True, create=release_dir is None)
        if not result["success"]:
            raise SystemExit(f"nbgrader generate_assignment {name} failed:\n"
                             f"{result.get('log', '')}\n{result.get('error', '')}")
        if release_dir is None:
            remember_generated(name, root, config.CourseDirectory.db_url)
    return names


# --- is the gradebook's version of an assignment the one solutions/NN generates? -------------------
def generated_record_path(assignment: str, root: Path = ROOT) -> Path:
    return grading_dir(root) / ".grade_class" / "generated" / f"{assignment}.json"


def _gradebook_version(db_url: str, assignment: str, root: Path) -> dict:
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        return assignment_version(gb, assignment, root)


def remember_generated(assignment: str, root: Path = ROOT, db_url: str | None = None) -> None:
    """Record that the gradebook's version of `assignment` is what solutions/NN generates as it is now
    (so the next grading run need not generate it again to know)."""
    db_url = db_url or f"sqlite:///{gradebook_path(root)}"
    record = {"solutions": tree_hash(solutions_dir(root, assignment)),
              "version": _gradebook_version(db_url, assignment, root)["hash"]}
    path = generated_record_path(assignment, root)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record))


def _remembered(assignment: str, root: Path, current: dict) -> bool:
    try:
        record = json.loads(generated_record_path(assignment, root).read_text())
    except (OSError, ValueError):
        return False
    return record == {"solutions": tree_hash(solutions_dir(root, assignment)), "version": current["hash"]}


def ensure_assignment(api, assignment: str) -> bool:
    """Make sure the gradebook knows the assignment: on a fresh clone (grading/ is not in
    git) run generate_assignment first. True if it had to."""
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(api.coursedir.db_url) as gb:
        try:
            gb.find_assignment(assignment)
            return False
        except MissingEntry:
            pass
    print(f"{assignment} is not in the gradebook yet: running generate_assignment first", flush=True)
    result = api.generate_assignment(assignment, force=True, create=True)
    if not result["success"]:
        raise SystemExit(result.get("log", "") + (result.get("error", "") or ""))
    remember_generated(assignment, Path(api.coursedir.root), api.coursedir.db_url)
    return True


def generation_problem(assignment: str, root: Path = ROOT, db_url: str | None = None) -> str:
    """"" when the gradebook holds `assignment` as solutions/NN generates it now; else what changed and
    what to run. Found out by nbgrader itself: generate_assignment into a copy of the gradebook (and a
    temporary release folder), then the two versions compared (instructor/staleness.py
    `assignment_version`). A match is remembered until solutions/NN or the gradebook changes."""
    root = Path(root)
    db_url = db_url or f"sqlite:///{gradebook_path(root)}"
    current = _gradebook_version(db_url, assignment, root)
    if _remembered(assignment, root, current):
        return ""
    with tempfile.TemporaryDirectory() as tmp:
        copy = copy_db(db_file(db_url), Path(tmp) / "gradebook.db")
        config = load_config(root)
        config.CourseDirectory.release_directory = str(Path(tmp) / "release")
        config.CourseDirectory.db_url = f"sqlite:///{copy}"
        result = nbgrader_api(root, config).generate_assignment(assignment, force=True, create=True)
        if not result["success"]:
            cause = real_cause(result.get("log", "") + (result.get("error", "") or "")) or "see its log"
            return (f"nbgrader cannot generate solutions/{assignment} as it is now ({cause}): fix it or undo "
                    f"the change (git diff solutions/{assignment}), then grade again")
        fresh = _gradebook_version(f"sqlite:///{copy}", assignment, root)
    if fresh["hash"] == current["hash"]:
        remember_generated(assignment, root, db_url)
        return ""
    return (f"solutions/{assignment} changed since it was generated ({describe_change(current, fresh)}): run "
            f".venv/bin/python instructor/regenerate.py {assignment} (and commit notebooks/{assignment}), "
            "then grade again")


def differences(names=(), root: Path = ROOT) -> list[str]:
    """What differs between notebooks/ and a fresh regeneration (empty: up to date)."""
    every = not names
    names = check_assignments(names, root)
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        regenerate(names, root, release_dir=Path(tmp), clean=False)
        for name in names:
            fresh, committed = Path(tmp) / name, Path(root) / "notebooks" / name
            if not committed.is_dir():
                problems.append(f"notebooks/{name}/ is missing")
                continue
            fresh_files = {p.relative_to(fresh) for p in fresh.rglob("*") if p.is_file()}
            committed_files = {p.relative_to(committed) for p in committed.rglob("*")
                               if p.is_file() and ".ipynb_checkpoints" not in p.parts}
            for rel in sorted(fresh_files - committed_files):
                problems.append(f"notebooks/{name}/{rel} is missing")
            for rel in sorted(committed_files - fresh_files):
                problems.append(f"notebooks/{name}/{rel} is not generated from solutions/{name}/")
            for rel in sorted(fresh_files & committed_files):
                if not filecmp.cmp(fresh / rel, committed / rel, shallow=False):
                    problems.append(f"notebooks/{name}/{rel} differs from a fresh regeneration")
    release = Path(root) / "notebooks"
    if every and release.is_dir():
        problems += [f"notebooks/{p.name}/ has no solutions/{p.name}/"
                     for p in sorted(release.iterdir()) if p.is_dir() and p.name not in names]
    return problems


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignment folders of solutions/ (default: all)")
    parser.add_argument("--check", action="store_true",
                        help="only compare notebooks/ with a fresh regeneration; exit 1 if they differ")
    args = parser.parse_args(argv)
    if args.check:
        problems = differences(args.assignments)
        for p in problems:
            print(p)
        if problems:
            print("run `python instructor/regenerate.py` and commit notebooks/")
            return 1
        print("notebooks/ is up to date with solutions/")
        return 0
    for name in regenerate(args.assignments):
        print(f"notebooks/{name}/ regenerated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
