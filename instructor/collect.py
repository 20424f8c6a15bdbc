"""Place a class's submissions where nbgrader grades them: grading/submitted/<student>/<assignment>/.

    python instructor/collect.py 01_interaction_control path/to/folder
    python instructor/collect.py 01_interaction_control path/to/lms-download.zip

A folder holds one sub-folder per student, named by the student id, with the
notebook inside, either directly (<student>/01_interaction_control.ipynb) or in
nbgrader's own layout (<student>/01_interaction_control/01_interaction_control.ipynb).
A renamed notebook ("01_interaction_control (2).ipynb") is filed under its released
name when the assignment has a single notebook.

A .zip (an LMS download) holds the same: one folder per student, anywhere in the zip
(`class/alice/NN.ipynb`, `alice/NN/NN.ipynb`). It is unpacked here, safely, into
grading/downloaded/<assignment>/extracted/ and then filed like a folder. With
JupyterHub's exchange, use `nbgrader collect <assignment>` instead.

What is refused, and named in the printed report:

- student ids other than letters, digits and . _ @ - (`*`, `a?ice`, spaces, `..`):
  nbgrader matches ids as patterns, so they would grade or hit other students;
- symbolic links, in a folder or a zip (a link to the solutions would be filed as the
  submission): never followed;
- in a zip: entries outside the extraction folder (`../x`, `/etc/x`), more than
  `MAX_MEMBERS` entries, an entry larger than `MAX_FILE` or a total larger than
  `MAX_TOTAL` once unpacked (sizes are counted while unpacking, not believed from the zip),
  and nested archives (a zip in the zip is not unpacked).

Resubmissions: several versions of one notebook from one student (`NN.ipynb`,
`NN (2).ipynb`, `NN (3).ipynb`, as LMSs name them) are resolved per student: the latest
wins (the highest number; between equal numbers the newest file), and the report says
which was kept and which were left out.
"""

from __future__ import annotations

import argparse
import re
import shutil
import stat
import sys
import zipfile
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, check_assignments
from instructor.grading_state import downloaded_dir, instructor_lock, submitted_dir, unsafe_id

IGNORED = {".ipynb_checkpoints", "__MACOSX", "__pycache__"}
MAX_MEMBERS = 10_000
MAX_FILE = 50 << 20          # bytes, one unpacked file
MAX_TOTAL = 1 << 30          # bytes, everything unpacked
ARCHIVES = (".zip", ".tar", ".tgz", ".gz", ".bz2", ".xz", ".7z", ".rar", ".jar", ".whl")
_VERSION = re.compile(r"^(?P<stem>.*?)(?:\s*[(\[](?P<n>\d+)[)\]])?(?:-\d+)?\.ipynb$")


def released_notebooks(assignment: str, root: Path = ROOT) -> list[str]:
    return sorted(p.name for p in (Path(root) / "notebooks" / assignment).glob("*.ipynb"))


def student_notebooks(folder: Path, assignment: str) -> list[Path]:
    """A student's notebooks, from <student>/<assignment>/ if it exists, else <student>/."""
    inner = folder / assignment
    base = inner if inner.is_dir() and not inner.is_symlink() else folder
    return sorted(p for p in base.glob("*.ipynb") if not p.name.startswith("."))


def _version(path: Path) -> tuple[int, float]:
    match = _VERSION.match(path.name)
    number = int(match.group("n")) if match and match.group("n") else 1
    return number, path.stat().st_mtime


def resolve_versions(notebooks: list[Path], released: list[str]) -> tuple[dict[str, Path], list[str]]:
    """({released name: the file to file as it}, notes): one file per released notebook, the
    latest of a student's versions of it; a single-notebook assignment takes any name."""
    groups: dict[str, list[Path]] = {}
    for nb in notebooks:
        if len(released) == 1:
            target = released[0]
        else:
            stem = (_VERSION.match(nb.name).group("stem") if _VERSION.match(nb.name) else nb.stem).strip()
            target = f"{stem}.ipynb" if f"{stem}.ipynb" in released else nb.name
        groups.setdefault(target, []).append(nb)
    chosen, notes = {}, []
    for target, versions in groups.items():
        versions.sort(key=_version)
        latest = versions[-1]
        chosen[target] = latest
        if len(versions) > 1:
            notes.append(f"resubmitted {len(versions)} versions: kept {latest.name!r} (the latest), left out "
                         + ", ".join(repr(v.name) for v in versions[:-1]))
        elif latest.name != target:
            notes.append(f"{latest.name} filed as {target}")
    return chosen, notes


def file_student(assignment: str, student: str, notebooks: list[Path], released: list[str], root: Path,
                 force: bool, extras=()) -> str:
    """Copy one student's notebooks into grading/submitted/; what happened."""
    why = unsafe_id(student)
    if why:
        return f"refused: {why}"
    links = [nb.name for nb in notebooks if nb.is_symlink()]
    notebooks = [nb for nb in notebooks if not nb.is_symlink()]
    if links and not notebooks:
        return f"refused: symbolic link(s), not followed: {', '.join(links)}"
    if not notebooks:
        return "skipped: no notebook found"
    dest = submitted_dir(root, assignment, student)
    if dest.exists():
        if not force:
            return "kept the earlier submission (use --force to replace it)"
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    chosen, notes = resolve_versions(notebooks, released)
    for target, nb in chosen.items():
        shutil.copyfile(nb, dest / target, follow_symlinks=False)
    timestamp = notebooks[0].parent / "timestamp.txt"
    if timestamp.is_file() and not timestamp.is_symlink():
        shutil.copyfile(timestamp, dest / "timestamp.txt")
    if links:
        notes.append(f"refused symbolic link(s), not followed: {', '.join(links)}")
    notes += list(extras)
    return "collected" + (f" ({'; '.join(notes)})" if notes else "")


def collect_folder(assignment: str, source: Path, root: Path = ROOT, force=False) -> dict[str, str]:
    """Copy every student's notebook(s) into grading/submitted/; return {student: what happened}."""
    released = released_notebooks(assignment, root)
    if not released:
        raise SystemExit(f"notebooks/{assignment}/ has no notebook: run instructor/regenerate.py first")
    report = {}
    for folder in sorted(p for p in Path(source).iterdir() if p.name not in IGNORED):
        if folder.is_symlink():
            report[folder.name] = "refused: a symbolic link, not followed"
            continue
        if not folder.is_dir():
            continue
        student = folder.name.strip()
        if not student or unsafe_id(student):
            report[folder.name] = f"refused: {unsafe_id(student) or 'not a usable student id'}"
            continue
        inner = folder / assignment
        if inner.is_symlink():
            report[student] = f"refused: {assignment}/ is a symbolic link, not followed"
            continue
        report[student] = file_student(assignment, student, student_notebooks(folder, assignment), released,
                                       Path(root), force)
    return report


# --- LMS zips -------------------------------------------------------------------------------------
class UnsafeZip(Exception):
    pass


def _is_symlink(info: zipfile.ZipInfo) -> bool:
    return stat.S_ISLNK(info.external_attr >> 16)


def unpack(archive: Path, dest: Path, max_members=MAX_MEMBERS, max_file=MAX_FILE, max_total=MAX_TOTAL) -> list[str]:
    """Unpack `archive` into `dest` (emptied first), safely; the entries left out, each with why.
    UnsafeZip when the whole zip is refused (too many entries, too large once unpacked)."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    base = dest.resolve()
    notes, total = [], 0
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise UnsafeZip(f"{archive.name} is not a readable zip ({exc})") from None
    with zf:
        members = zf.infolist()
        if len(members) > max_members:
            raise UnsafeZip(f"{archive.name} holds {len(members)} entries (at most {max_members} are unpacked)")
        for info in members:
            name = info.filename
            parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
            if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name) or ".." in parts:
                notes.append(f"{name}: refused, a path outside the zip's folder")
                continue
            if _is_symlink(info):
                notes.append(f"{name}: refused, a symbolic link")
                continue
            if any(p in IGNORED or p.startswith("._") for p in parts) or not parts:
                continue
            target = base.joinpath(*parts)
            if not str(target.resolve()).startswith(str(base) + "/"):
                notes.append(f"{name}: refused, a path outside the zip's folder")
                continue
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            if name.lower().endswith(ARCHIVES):
                notes.append(f"{name}: not unpacked (an archive inside the archive)")
                continue
            if info.file_size > max_file:
                notes.append(f"{name}: refused, {info.file_size} bytes unpacked (at most {max_file})")
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            written = 0
            with zf.open(info) as src, open(target, "wb") as out:
                while True:   # count what really comes out: the sizes in a zip can lie
                    chunk = src.read(1 << 20)
                    if not chunk:
                        break
                    written += len(chunk)
                    total += len(chunk)
                    if written > max_file:
                        break
                    if total > max_total:
                        raise UnsafeZip(f"{archive.name} unpacks to more than {max_total} bytes: refused "
                                        "(a zip bomb?)")
                    out.write(chunk)
            if written > max_file:
                target.unlink()
                notes.append(f"{name}: refused, more than {max_file} bytes unpacked")
    return notes


def zip_students(folder: Path, assignment: str) -> tuple[dict[str, list[Path]], list[str]]:
    """{student: notebooks} of an unpacked LMS zip: a notebook's folder names the student
    (or the folder above, in nbgrader's layout <student>/<assignment>/<notebook>)."""
    found: dict[str, list[Path]] = {}
    notes = []
    for nb in sorted(folder.rglob("*.ipynb")):
        rel = nb.relative_to(folder).parts
        if nb.name.startswith("."):
            continue
        owner = rel[:-1]
        if owner and owner[-1] == assignment:
            owner = owner[:-1]
        if not owner:
            notes.append(f"{'/'.join(rel)}: no student folder around it, skipped")
            continue
        found.setdefault(owner[-1], []).append(nb)
    return found, notes


def collect_zip(assignment: str, archive: Path, root: Path = ROOT, force=False, report: dict | None = None) -> int:
    """Unpack an LMS zip safely and file every student's notebooks; 0 if the zip was filed
    (`report`, if given, gets {student or entry: what happened})."""
    released = released_notebooks(assignment, root)
    if not released:
        raise SystemExit(f"notebooks/{assignment}/ has no notebook: run instructor/regenerate.py first")
    report = {} if report is None else report
    extracted = downloaded_dir(root, assignment) / "extracted"
    try:
        notes = unpack(Path(archive), extracted)
    except UnsafeZip as exc:
        shutil.rmtree(extracted, ignore_errors=True)
        report[Path(archive).name] = f"refused: {exc}"
        return 1
    for note in notes:
        report[note.split(":", 1)[0]] = note.split(": ", 1)[1] if ": " in note else note
    students, more = zip_students(extracted, assignment)
    for note in more:
        report[note.split(":", 1)[0]] = note.split(": ", 1)[1]
    for student, notebooks in students.items():
        own = [f"{n}" for n in notes if f"/{student}/" in f"/{n.split(':', 1)[0]}"]
        report[student] = file_student(assignment, student, notebooks, released, Path(root), force,
                                       extras=[f"zip entry {n}" for n in own])
    return 0


def print_report(report: dict) -> None:
    width = max((len(s) for s in report), default=0)
    for student, what in report.items():
        print(f"{student:<{width}}  {what}")
    print(f"{sum(v.startswith('collected') for v in report.values())} submission(s) in grading/submitted/")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("source", type=Path, help="a folder with one sub-folder per student, or a .zip")
    parser.add_argument("--force", action="store_true", help="replace submissions collected before")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    if not args.source.exists():
        raise SystemExit(f"{args.source} does not exist")
    with instructor_lock(ROOT, "collect.py"):
        if args.source.is_file() and args.source.suffix.lower() == ".zip":
            report: dict = {}
            code = collect_zip(args.assignment, args.source, force=args.force, report=report)
            print_report(report)
            return code
        if not args.source.is_dir():
            raise SystemExit(f"{args.source} is neither a folder nor a .zip file")
        print_report(collect_folder(args.assignment, args.source, force=args.force))
    return 0


if __name__ == "__main__":
    sys.exit(main())
