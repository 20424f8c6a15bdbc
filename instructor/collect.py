"""Place a class's submissions where nbgrader grades them: grading/submitted/<student>/<assignment>/.

    python instructor/collect.py 01_interaction_control path/to/folder
    python instructor/collect.py 01_interaction_control path/to/lms-download.zip

A folder holds one sub-folder per student, named by the student id, with the
notebook inside, either directly (<student>/01_interaction_control.ipynb) or in
nbgrader's own layout (<student>/01_interaction_control/01_interaction_control.ipynb).
A renamed notebook ("01_interaction_control (2).ipynb") is filed under its released
name when the assignment has a single notebook.

A .zip goes through `nbgrader zip_collect`: it is copied to
grading/downloaded/<assignment>/archive/ and collected with the file-name pattern
of nbgrader_config.py (one folder per student inside the zip; adapt the pattern to
your LMS). With JupyterHub's exchange, use `nbgrader collect <assignment>` instead.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, check_assignments, use_venv_tools
from instructor.grading_state import downloaded_dir, submitted_dir

IGNORED = {".ipynb_checkpoints", "__MACOSX", "__pycache__"}


def released_notebooks(assignment: str, root: Path = ROOT) -> list[str]:
    return sorted(p.name for p in (Path(root) / "notebooks" / assignment).glob("*.ipynb"))


def student_notebooks(folder: Path, assignment: str) -> list[Path]:
    """A student's notebooks, from <student>/<assignment>/ if it exists, else <student>/."""
    inner = folder / assignment
    base = inner if inner.is_dir() else folder
    return sorted(p for p in base.glob("*.ipynb") if not p.name.startswith("."))


def collect_folder(assignment: str, source: Path, root: Path = ROOT, force=False) -> dict[str, str]:
    """Copy every student's notebook(s) into grading/submitted/; return {student: what happened}."""
    released = released_notebooks(assignment, root)
    if not released:
        raise SystemExit(f"notebooks/{assignment}/ has no notebook: run instructor/regenerate.py first")
    report = {}
    for folder in sorted(p for p in Path(source).iterdir() if p.is_dir() and p.name not in IGNORED):
        student = folder.name.strip()
        if not student or "+" in student:
            report[folder.name] = "skipped: not a usable student id"
            continue
        notebooks = student_notebooks(folder, assignment)
        if not notebooks:
            report[student] = "skipped: no notebook found"
            continue
        dest = submitted_dir(root, assignment, student)
        if dest.exists():
            if not force:
                report[student] = "kept the earlier submission (use --force to replace it)"
                continue
            shutil.rmtree(dest)
        dest.mkdir(parents=True)
        notes = []
        for nb in notebooks:
            name = nb.name
            if name not in released and len(released) == 1 and len(notebooks) == 1:
                notes.append(f"{name} filed as {released[0]}")
                name = released[0]
            shutil.copy2(nb, dest / name)
        timestamp = nb.parent / "timestamp.txt"
        if timestamp.is_file():
            shutil.copy2(timestamp, dest / "timestamp.txt")
        report[student] = "collected" + (f" ({'; '.join(notes)})" if notes else "")
    return report


def collect_zip(assignment: str, archive: Path, root: Path = ROOT) -> int:
    """Hand an LMS zip to `nbgrader zip_collect`; return its exit status."""
    target = downloaded_dir(root, assignment) / "archive"
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    shutil.copy2(archive, target / Path(archive).name)
    use_venv_tools()
    return subprocess.call([sys.executable, "-m", "nbgrader", "zip_collect", assignment, "--force"],
                           cwd=str(root))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("source", type=Path, help="a folder with one sub-folder per student, or a .zip")
    parser.add_argument("--force", action="store_true", help="replace submissions collected before")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    if not args.source.exists():
        raise SystemExit(f"{args.source} does not exist")
    if args.source.is_file() and args.source.suffix.lower() == ".zip":
        return collect_zip(args.assignment, args.source)
    if not args.source.is_dir():
        raise SystemExit(f"{args.source} is neither a folder nor a .zip file")
    report = collect_folder(args.assignment, args.source, force=args.force)
    width = max((len(s) for s in report), default=0)
    for student, what in report.items():
        print(f"{student:<{width}}  {what}")
    print(f"{sum(v.startswith('collected') for v in report.values())} submission(s) in grading/submitted/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
