"""Place a class's submissions where nbgrader grades them: grading/submitted/<student>/<assignment>/.

    python instructor/collect.py 02_jacobian_transpose path/to/folder
    python instructor/collect.py 02_jacobian_transpose path/to/lms-download.zip [--lms canvas] [--force]

What it reads (`--lms`, default `auto`: detected from the file names; see instructor/lms_collect.py):

- `folders`: one sub-folder per student, named by the student id, with the notebook inside,
  either directly (<student>/02_jacobian_transpose.ipynb) or in nbgrader's own layout
  (<student>/02_jacobian_transpose/02_jacobian_transpose.ipynb); in a zip anywhere
  (`class/alice/NN.ipynb`);
- `canvas`: Canvas's "Download submissions" zip (flat, <sortablename>_<user id>_<attachment id>_<file>);
- `moodle`: Moodle's "Download all submissions" zip (<Full Name>_<participant id>_assignsubmission_file_/<file>,
  or the same names flat).

Canvas and Moodle submissions are filed under the LMS's numeric id (Canvas user id, Moodle
participant id), through the nbgrader collector plugins of instructor/lms_collect.py, and the
student's name is written into nbgrader's gradebook (Moodle: first word the first name, the rest
the last name; Canvas: the sortable name as the last name). A download of no known layout, or of
several, is refused (exit 1, nothing filed) with the first files found.

A .zip is unpacked here, safely, into grading/downloaded/<assignment>/extracted/ and then filed.
A renamed notebook ("NN (2).ipynb", Canvas's "NN-1.ipynb") is filed under its released name when
the assignment has a single notebook. With JupyterHub's exchange, use `nbgrader collect` instead.

Submission times (nbgrader reads grading/submitted/<student>/<NN>/timestamp.txt for lateness):
from a zip, the date and time the LMS stored with the file in the zip, read in the course time zone
(term.toml's `timezone`, UTC without it) and written as ISO 8601 with the offset
("2027-03-01T23:59:00+01:00"); a student folder's own timestamp.txt wins over the zip's time. A
folder keeps the timestamp.txt a student folder holds; an unpacked LMS download given as a folder
has no times (collect the .zip instead). `--times FILE` (the LMS's own submission times) wins over
the zip's; Canvas's LATE mark stands in when the zip's times are its build time
(instructor/submission_times.py says which source counts, and the report says which was used).

Collecting again: a student whose submission is already collected is "unchanged" when the new
one is identical (notebooks and timestamp.txt); when it differs it is NOT replaced without
`--force` (the line says so, the others are still filed, and the command exits 1); with `--force`
this run's submission replaces it. The last line counts everything:
"N collected this run (M replaced), K unchanged, R refused; T submission(s) of NN in grading/submitted/".

What is refused, and named in the printed report:

- student ids other than letters, digits and . _ @ - (`*`, `a?ice`, spaces, `..`):
  nbgrader matches ids as patterns, so they would grade or hit other students;
- symbolic links, in a folder or a zip (a link to the solutions would be filed as the
  submission): never followed;
- in a zip: entries outside the extraction folder (`../x`, `/etc/x`), more than
  `MAX_MEMBERS` entries, an entry larger than `MAX_FILE` or a total larger than
  `MAX_TOTAL` once unpacked (instructor/safe_unzip.py) (sizes are counted while unpacking, not believed from the zip),
  and nested archives (a zip in the zip is not unpacked).

A notebook that cannot be read as one (not JSON, not UTF-8, JSON without a notebook's cells) is
filed anyway, so that the student is not silently left out: its line says "WARNING: NN.ipynb is not
a notebook: ..." with what to do, and the last line names every such student. Grading records it as
`FAILED: ...` with the cause (the report's status; it is not graded again until the file, the tests
or the deadline change); the exports leave it out, or record 0 with `--missing-as-zero`. Ask the
student for the notebook and collect again with `--force`.

Resubmissions: several versions of one notebook from one student (`NN.ipynb`,
`NN (2).ipynb`, `NN (3).ipynb`, Canvas's `NN-1.ipynb`) are resolved per student: the latest
wins (the highest number; between equal numbers the newest file, in a zip the newest entry),
and the report says which was kept and which were left out.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import unicodedata
from datetime import datetime, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, check_assignments
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import (db_file, downloaded_dir, gradebook_url, released_dir, submitted_dir,
                                      submitted_students, unsafe_id)
from instructor.instructor_lock import instructor_lock
from instructor.lms_collect import (CLUTTER, COLLECTORS, LAYOUTS, TITLES, LayoutError, detect_layout,
                                    download_files, notebook_version, released_name, zip_entry_times)
from instructor.safe_unzip import UnsafeZip, unpack
from instructor.submission_times import read_times, settle
from instructor.term import load_term

IGNORED = CLUTTER
#: The start of the line of a student whose different submission was not replaced (exit 1).
CONFLICT = "refused: a different submission is already collected"


def released_notebooks(assignment: str, root: Path = ROOT) -> list[str]:
    return sorted(p.name for p in released_dir(root, assignment).glob("*.ipynb"))


def _released_or_exit(assignment: str, root: Path) -> list[str]:
    released = released_notebooks(assignment, root)
    if not released:
        raise SystemExit(f"notebooks/{assignment}/ has no notebook: run instructor/regenerate.py first")
    return released


def student_notebooks(folder: Path, assignment: str) -> list[Path]:
    """A student's notebooks, from <student>/<assignment>/ if it exists, else <student>/."""
    inner = folder / assignment
    base = inner if inner.is_dir() and not inner.is_symlink() else folder
    return sorted(p for p in base.glob("*.ipynb") if not p.name.startswith("."))


def resolve_versions(notebooks: list[Path], released: list[str],
                     names: dict[Path, str] | None = None) -> tuple[dict[str, Path], list[str]]:
    """({released name: the file to file as it}, notes): one file per released notebook, the
    latest of a student's versions of it; a single-notebook assignment takes any name.
    `names`: the original name of a file when it differs from its name on disk (Canvas, Moodle)."""
    names = names or {}

    def name(nb: Path) -> str:
        return names.get(nb, nb.name)

    groups: dict[str, list[Path]] = {}
    for nb in notebooks:
        groups.setdefault(released_name(name(nb), released), []).append(nb)
    chosen, notes = {}, []
    for target, versions in groups.items():
        versions.sort(key=lambda nb: (notebook_version(name(nb))[1], nb.stat().st_mtime))
        latest = versions[-1]
        chosen[target] = latest
        if len(versions) > 1:
            notes.append(f"resubmitted {len(versions)} versions: kept {name(latest)!r} (the latest), left out "
                         + ", ".join(repr(name(v)) for v in versions[:-1]))
        elif name(latest) != target:
            notes.append(f"{name(latest)} filed as {target}")
    return chosen, notes


# --- filing one student; collecting again -------------------------------------------------------
def shown_time(when: datetime, zone: ZoneInfo) -> str:
    return when.astimezone(zone).strftime("%Y-%m-%d %H:%M %Z")


def files_of(folder: Path) -> dict[str, bytes]:
    """{relative path: content} of every file in a submission folder."""
    return {p.relative_to(folder).as_posix(): (b"symlink" if p.is_symlink() else p.read_bytes())
            for p in sorted(folder.rglob("*")) if p.is_file() or p.is_symlink()}


def collected_when(dest: Path, zone: ZoneInfo) -> str:
    """When a submission folder was collected (its newest file), and when it was submitted
    (its timestamp.txt), for the report."""
    mtimes = [p.lstat().st_mtime for p in dest.rglob("*")] or [dest.lstat().st_mtime]
    text = shown_time(datetime.fromtimestamp(max(mtimes), zone), zone)
    stamp = dest / "timestamp.txt"
    if stamp.is_file() and not stamp.is_symlink():
        from nbgrader.utils import parse_utc     # how nbgrader reads it: a time without a zone is UTC
        try:
            submitted = parse_utc(stamp.read_text().strip()).replace(tzinfo=timezone.utc)
            text += f", submitted {shown_time(submitted, zone)}"
        except (ValueError, OverflowError):
            pass
    return text


def submission_files(chosen: dict[str, Path], times: dict[str, datetime] | None,
                     own_timestamp: bool) -> dict[str, bytes]:
    """What filing a student writes: the chosen notebooks under their released names and a
    timestamp.txt (the student folder's own, else the newest zip time of the chosen files)."""
    files = {target: nb.read_bytes() for target, nb in chosen.items()}
    first = next(iter(chosen.values()))
    stamp = first.parent / "timestamp.txt"
    if own_timestamp and stamp.is_file() and not stamp.is_symlink():
        files["timestamp.txt"] = stamp.read_bytes()
    else:
        known = [times[str(nb)] for nb in chosen.values() if times and times.get(str(nb))]
        if known:
            files["timestamp.txt"] = max(known).isoformat().encode()
    return files


def broken_notebook(content: bytes) -> str:
    """Why a submitted file cannot be graded as a notebook ('' when it can be read as one): not
    UTF-8 text, not JSON, or JSON that is not a notebook (no nbformat version). nbgrader's autograde
    fails on such a file (NotJSONError)."""
    import json

    try:
        data = json.loads(content.decode("utf-8"))
    except UnicodeDecodeError:
        return "not a notebook: not UTF-8 text"
    except ValueError as exc:
        return f"not a notebook: not valid JSON ({exc})"
    if not isinstance(data, dict) or not isinstance(data.get("nbformat"), int) or "cells" not in data:
        return "not a notebook: JSON without a notebook's nbformat and cells"
    return ""


#: The note of a student whose notebook is broken (it is filed: the report and the exports show it).
BROKEN = "WARNING: {file} is {why}; filed anyway: grading records it as FAILED (it scores nothing; the exports " \
         "record 0 with --missing-as-zero); ask the student for the notebook again and collect with --force"
BROKEN_MARK = "filed anyway: grading records it as FAILED"


def file_student(assignment: str, student: str, notebooks: list[Path], released: list[str], root: Path,
                 force: bool, extras=(), *, who: str = "", names: dict[Path, str] | None = None,
                 times: dict[str, datetime] | None = None, own_timestamp: bool = True,
                 zone: ZoneInfo | None = None) -> str:
    """Copy one student's notebooks into grading/submitted/; what happened: "collected ...",
    "unchanged ...", "refused: ..." or "skipped: ...". `who`: the student's name, first in the
    notes; `names`: original file names (LMS); `times`: {file: zip time}; `own_timestamp`: a
    timestamp.txt next to the notebooks is the student's (folders)."""
    why = unsafe_id(student)
    if why:
        return f"refused: {why}"
    zone = zone or load_term(root).timezone
    links = [nb.name for nb in notebooks if nb.is_symlink()]
    notebooks = [nb for nb in notebooks if not nb.is_symlink()]
    if links and not notebooks:
        return f"refused: symbolic link(s), not followed: {', '.join(links)}"
    said = [who] * bool(who)
    if not notebooks:
        return "skipped: no notebook found" + (f" ({'; '.join([*said, *extras])})" if said or extras else "")
    chosen, notes = resolve_versions(notebooks, released, names)
    files = submission_files(chosen, times, own_timestamp)
    broken = [BROKEN.format(file=name, why=bad) for name, content in files.items()
              if name.endswith(".ipynb") and (bad := broken_notebook(content))]
    dest = submitted_dir(root, assignment, student)
    done = "collected"
    if dest.exists() or dest.is_symlink():
        earlier = collected_when(dest, zone)
        if files_of(dest) == files:
            return f"unchanged (the same submission was collected {earlier})" + \
                (f" ({'; '.join(broken)})" if broken else "")
        if not force:
            return f"{CONFLICT} (collected {earlier}); re-run with --force to replace it"
        shutil.rmtree(dest) if dest.is_dir() and not dest.is_symlink() else dest.unlink()
        done = f"collected, replaced the submission collected {earlier}"
    dest.mkdir(parents=True)
    for name, content in files.items():
        (dest / name).write_bytes(content)
    if links:
        notes.append(f"refused symbolic link(s), not followed: {', '.join(links)}")
    notes += broken
    notes = [*said, *notes, *extras]
    return done + (f" ({'; '.join(notes)})" if notes else "")


def collect_folder(assignment: str, source: Path, root: Path = ROOT, force=False, lms="auto") -> dict[str, str]:
    """File a folder (one sub-folder per student, or an unpacked Canvas or Moodle download);
    return {student or entry: what happened}."""
    return collect(assignment, source, root, force, lms)[0]


def _collect_student_folders(assignment: str, source: Path, root: Path, force: bool, released: list[str],
                             zone: ZoneInfo) -> dict[str, str]:
    """The folder-per-student layout of a folder: every top-level sub-folder is a student."""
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
                                       Path(root), force, zone=zone)
    return report


# --- Canvas and Moodle ------------------------------------------------------------------------------
def collect_lms(assignment: str, tree: Path, layout: str, root: Path, force: bool, released: list[str],
                unpacked=(), zone: ZoneInfo | None = None, times: Path | None = None) -> dict[str, str]:
    """File a Canvas or Moodle download unpacked in `tree` (from the zip `unpacked` = [(zip, tree)],
    for the times) through its nbgrader collector plugin; write the students' names into the
    gradebook; return {student id or entry: what happened}. Submission times: `times` (a times
    file), else the zip's, unless they look like a download (instructor/submission_times.py)."""
    term = load_term(root)
    zone = zone or term.timezone
    trusted = read_times(times, zone) if times is not None else None
    plugin = COLLECTORS[layout](course_root=str(root), released=released, download=str(tree),
                                unpacked=[(str(a), str(f)) for a, f in unpacked])
    report, students = {}, {}
    for parts in download_files(tree):
        path, key = Path(tree).joinpath(*parts), "/".join(parts)
        entry = plugin.entry(parts)
        if entry is None:
            report[key] = f"skipped: not a file of a {TITLES[layout]} download"
            continue
        one = students.setdefault(entry.student_id, {"entry": entry, "notebooks": [], "names": {}, "times": {},
                                                     "late": False, "others": [], "extras": []})
        if path.is_symlink():
            report[key] = "refused, a symbolic link"
            continue
        info = plugin.collect(str(path))
        if info is None:
            one["others"].append(entry.file_name)
            continue
        one["notebooks"].append(path)
        one["names"][path] = info["file_name"]
        one["late"] |= info["late"]
        if info["timestamp"] is not None:
            one["times"][str(path)] = info["timestamp"]
    note = settle(students, layout, term, assignment, trusted, Path(times).name if times else "")
    if note:
        report["submission times"] = note
    for student, one in sorted(students.items(), key=lambda item: sort_key(item[1]["entry"].name)):
        extras = ["marked LATE by Canvas"] * one["late"] + one["extras"]
        if one["others"]:
            extras.append("left out (not a notebook): " + ", ".join(one["others"]))
        report[student] = file_student(assignment, student, one["notebooks"], released, Path(root), force, extras,
                                       who=one["entry"].name, names=one["names"], times=one["times"],
                                       own_timestamp=False, zone=zone)
    record_names({s: one["entry"].gradebook_names(layout) for s, one in students.items() if not unsafe_id(s)},
                 root)
    return report


def sort_key(name: str) -> str:
    """A name as an alphabetical list sorts it: "Érin" with the Es, case ignored."""
    return "".join(c for c in unicodedata.normalize("NFKD", name) if not unicodedata.combining(c)).casefold()


def record_names(names: dict[str, dict], root: Path = ROOT) -> None:
    """Write the students' names into nbgrader's gradebook ({student id: {first_name, last_name}})."""
    if not names:
        return
    from nbgrader.api import Gradebook

    url = gradebook_url(root)
    check_gradebook(root, db_file(url))
    with Gradebook(url) as gb:
        for student, fields in names.items():
            gb.update_or_create_student(student, **fields)


# --- zips -------------------------------------------------------------------------------------------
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


def _entry_notes(notes: list[str], report: dict) -> None:
    for note in notes:
        key, _, what = note.partition(": ")
        report[key] = what or note


def collect_zip(assignment: str, archive: Path, root: Path = ROOT, force=False, report: dict | None = None,
                lms="auto") -> int:
    """Unpack an LMS zip safely and file every student's notebooks; the exit code: 0 if the zip
    was filed, 1 if it was refused or a different submission was not replaced
    (`report`, if given, gets {student or entry: what happened})."""
    found, code = collect(assignment, archive, root, force, lms)
    if report is not None:
        report.update(found)
    return code


def _collect_zip(assignment: str, archive: Path, root: Path, force: bool, lms: str, released: list[str],
                 zone: ZoneInfo, trusted_times: Path | None = None) -> dict[str, str]:
    report: dict[str, str] = {}
    extracted = downloaded_dir(root, assignment) / "extracted"
    try:
        _entry_notes(unpack(Path(archive), extracted, zone=zone), report)
        layout = detect_layout(download_files(extracted), lms)
    except (UnsafeZip, LayoutError):
        shutil.rmtree(extracted, ignore_errors=True)      # refused: nothing of it is kept, nothing filed
        raise
    if layout != "folders":
        report.update(collect_lms(assignment, extracted, layout, root, force, released, [(archive, extracted)], zone,
                                  trusted_times))
        return report
    times = zip_entry_times(Path(archive), extracted, zone)
    students, more = zip_students(extracted, assignment)
    if trusted_times is not None:       # the instructor's times file wins over the zip's times
        given = read_times(trusted_times, zone)
        times.update({str(nb): given[s] for s, notebooks in students.items() if s in given for nb in notebooks})
    _entry_notes(more, report)
    for student, notebooks in students.items():
        own = [n for n in report if f"/{student}/" in f"/{n}"]
        report[student] = file_student(assignment, student, notebooks, released, Path(root), force,
                                       extras=[f"zip entry {n}: {report[n]}" for n in own], times=times, zone=zone)
    return report


# --- one collect run ----------------------------------------------------------------------------------
def collect(assignment: str, source: Path, root: Path = ROOT, force=False, lms="auto",
            times: Path | None = None) -> tuple[dict[str, str], int]:
    """File a download of `assignment` (a folder or a .zip, of the layout `lms`: auto or one of
    LAYOUTS) under the instructor lock; ({student or entry: what happened}, exit code): 1 when
    the download was refused or a different submission was kept (see CONFLICT)."""
    source, root = Path(source), Path(root)
    with instructor_lock(root, "collect.py"):
        released = _released_or_exit(assignment, root)
        zone = load_term(root).timezone
        is_zip = source.is_file() and source.suffix.lower() == ".zip"
        if not is_zip and not source.is_dir():
            raise SystemExit(f"{source} is neither a folder nor a .zip file: give the folder of submissions "
                             "or the LMS's download (.zip)")
        try:
            if is_zip:
                report = _collect_zip(assignment, source, root, force, lms, released, zone, times)
            else:
                layout = detect_layout(download_files(source), lms)
                if layout == "folders":
                    if times is not None:
                        raise SystemExit("--times: a folder of student folders keeps each student's own "
                                         "timestamp.txt; give --times with an LMS download or a .zip")
                    report = _collect_student_folders(assignment, source, root, force, released, zone)
                else:
                    report = collect_lms(assignment, source, layout, root, force, released, zone=zone, times=times)
                    if times is None:
                        report[source.name] = ("note: a folder keeps no LMS times, so no timestamp.txt was written "
                                               "(collect the .zip, or give --times)")
        except (UnsafeZip, LayoutError) as exc:
            return {source.name: f"refused: {exc}"}, 1
    return report, int(any(v.startswith(CONFLICT) for v in report.values()))


def bucket(line: str) -> str:
    """What a report line counts as: collected, unchanged, refused, skipped or note."""
    for kind in ("collected", "unchanged", "refused", "note"):
        if line.startswith(kind):
            return kind
    return "refused" if line.startswith("not unpacked") else "skipped"


def summary(report: dict, assignment: str, root: Path = ROOT) -> str:
    """The last line: N collected this run (M replaced), K unchanged, R refused[, S skipped][, B with a
    broken notebook: names]; T in grading."""
    counts = {k: 0 for k in ("collected", "unchanged", "refused", "skipped", "note")}
    for line in report.values():
        counts[bucket(line)] += 1
    replaced = sum("replaced the submission collected" in line for line in report.values())
    skipped = f", {counts['skipped']} skipped" if counts["skipped"] else ""
    broken = sorted(student for student, line in report.items() if BROKEN_MARK in line)
    skipped += f", {len(broken)} with a broken notebook ({', '.join(broken)})" if broken else ""
    return (f"{counts['collected']} collected this run ({replaced} replaced), {counts['unchanged']} unchanged, "
            f"{counts['refused']} refused{skipped}; {len(submitted_students(assignment, root))} submission(s) "
            f"of {assignment} in grading/submitted/")


def print_report(report: dict, assignment: str, root: Path = ROOT) -> None:
    width = max((len(s) for s in report), default=0)
    for student, what in report.items():
        print(f"{student:<{width}}  {what}")
    print(summary(report, assignment, root))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment")
    parser.add_argument("source", type=Path, help="a folder with one sub-folder per student, or an LMS's .zip")
    parser.add_argument("--lms", choices=("auto", *LAYOUTS), default="auto",
                        help="the download's layout (default auto: detected; an unknown or mixed one is refused)")
    parser.add_argument("--force", action="store_true",
                        help="replace a submission collected before when this one differs")
    parser.add_argument("--times", type=Path, help="the LMS's submission times (Canvas API JSON, Moodle grading "
                        "worksheet CSV, or student_id,submitted_at CSV): lateness from them, not the zip")
    args = parser.parse_args(argv)
    check_assignments([args.assignment])
    if not args.source.exists():
        raise SystemExit(f"{args.source} does not exist: give the folder of submissions or the LMS's download (.zip)")
    report, code = collect(args.assignment, args.source, force=args.force, lms=args.lms, times=args.times)
    print_report(report, args.assignment)
    return code


if __name__ == "__main__":
    sys.exit(main())
