"""LMS downloads: which layout a download has, and nbgrader collector plugins for Canvas and Moodle.

instructor/collect.py uses this module for every download; the two plugins also work with
nbgrader's own command (run from the course root, the zip in grading/downloaded/NN/archive/):

    nbgrader zip_collect 02_jacobian_transpose --collector=instructor.lms_collect.CanvasCollector
    nbgrader zip_collect 02_jacobian_transpose --collector=instructor.lms_collect.MoodleCollector

The three layouts (`LAYOUTS`), as the LMSs name the files of their downloads:

- ``canvas``: Canvas's "Download submissions" zip is flat, every file at the top, named
  ``<sortablename>_<canvas user id>_<attachment id>_<original file name>``
  (``doejane_12345_6789012_02_jacobian_transpose.ipynb``), with ``_LATE`` after the name when
  Canvas marked the submission late (``doejane_LATE_12345_...``); a file uploaded again keeps
  Canvas's renamed original name (``02_jacobian_transpose-1.ipynb``). Text and URL entries are
  ``<sortablename>_<user id>_text.html`` / ``_link.html``.
- ``moodle``: Moodle's "Download all submissions" zip has one folder per participant,
  ``<Full Name>_<participant id>_assignsubmission_file_/<original file name>`` (online text:
  ``..._assignsubmission_onlinetext_/onlinetext.html``); with "download submissions in folders"
  off, the same names are flat: ``<Full Name>_<participant id>_assignsubmission_file_<file name>``.
- ``folders``: one folder per student, named by the student id, with the notebook in it
  (``alice/NN.ipynb`` or nbgrader's ``alice/NN/NN.ipynb``), anywhere in the download.

Each plugin maps a file of its download to ``{"student_id": <the LMS's numeric id>, "file_id":
<the released notebook name>, "timestamp": <the zip entry's time in the course time zone>}``, plus
what else the file name says: ``file_name`` (the original name), ``name`` (Moodle: the full name;
Canvas: the sortable name), ``first_name``/``last_name`` (for nbgrader's gradebook) and ``late``
(Canvas's LATE mark). The timestamp is the date and time the LMS stored with the file in its zip,
read as a wall-clock time of the course time zone (term.toml's ``timezone``, UTC without it).
"""

from __future__ import annotations

import os
import re
import zipfile
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

from nbgrader.plugins import FileNameCollectorPlugin
from traitlets import List, Tuple, Unicode

LAYOUTS = ("folders", "canvas", "moodle")
TITLES = {"folders": "folder-per-student", "canvas": "Canvas", "moodle": "Moodle"}
#: Files and folders that are never part of a submission (macOS and Jupyter clutter).
CLUTTER = {".ipynb_checkpoints", "__MACOSX", "__pycache__"}

CANVAS_FILE = re.compile(r"^(?P<name>[^/]+?)(?P<late>_late)?_(?P<user>\d+)_(?P<attachment>\d+)_(?P<file>[^/]+)$",
                         re.IGNORECASE)
CANVAS_TEXT = re.compile(r"^(?P<name>[^/]+?)(?P<late>_late)?_(?P<user>\d+)_(?P<file>text|link)\.html$", re.IGNORECASE)
MOODLE_NAME = re.compile(r"^(?P<name>[^/]+)_(?P<user>\d+)_assignsubmission_(?P<plugin>[a-z]+)_(?P<file>[^/]*)$")
EXPECTED = ("Canvas's flat files <sortablename>_<user id>_<attachment id>_<file name>, "
            "Moodle's <Full Name>_<participant id>_assignsubmission_file_/<file name> (or the same flat), "
            "or one folder per student <student id>/NN.ipynb or <student id>/NN/NN.ipynb")
_VERSION = re.compile(r"^(?P<stem>.*?)(?:\s*[(\[](?P<n>\d+)[)\]])?(?:-(?P<dash>\d+))?\.ipynb$")


# --- what a file name says ----------------------------------------------------------------
@dataclass
class Entry:
    """A file of an LMS download, as its name describes it."""
    student_id: str        # the LMS's id of the student (Canvas user id, Moodle participant id)
    file_name: str         # the name the student gave the file
    name: str              # the student's name as the LMS wrote it
    late: bool = False     # Canvas marked the submission late

    def gradebook_names(self, layout: str) -> dict:
        """nbgrader's Student fields from the name: Moodle's full name is first word + the rest;
        Canvas's sortable name ("doejane") cannot be split, it is the last name."""
        if layout == "canvas":
            return {"last_name": self.name}
        first, _, last = self.name.strip().partition(" ")
        return {"first_name": first, "last_name": last.strip()}


def canvas_entry(parts: tuple[str, ...]) -> Entry | None:
    """The Entry of a file at the top of a Canvas download (None if it is not named like one)."""
    if len(parts) != 1 or MOODLE_NAME.match(parts[0]):
        return None
    match = CANVAS_FILE.match(parts[0]) or CANVAS_TEXT.match(parts[0])
    if not match:
        return None
    file_name = match.group("file") + (".html" if match.re is CANVAS_TEXT else "")
    return Entry(match.group("user"), file_name, match.group("name"), bool(match.group("late")))


def moodle_entry(parts: tuple[str, ...]) -> Entry | None:
    """The Entry of a file of a Moodle download: in a participant folder at the top, or flat."""
    match = MOODLE_NAME.match(parts[0]) if parts else None
    if not match:
        return None
    folder = len(parts) > 1
    if folder == bool(match.group("file")):     # a folder's name ends in "_", a flat file's does not
        return None
    file_name = parts[-1] if folder else match.group("file")
    return Entry(match.group("user"), file_name, match.group("name").strip())


ENTRIES = {"canvas": canvas_entry, "moodle": moodle_entry}


def notebook_version(file_name: str) -> tuple[str, int]:
    """(stem, version) of a notebook name as LMSs rename resubmissions: "NN.ipynb" is version 1,
    "NN (2).ipynb" version 2, Canvas's "NN-1.ipynb" (its first renamed copy) version 2."""
    match = _VERSION.match(file_name)
    if not match:
        return Path(file_name).stem, 1
    number = int(match.group("n")) if match.group("n") else 1
    if match.group("dash"):
        number = max(number, int(match.group("dash")) + 1)
    return match.group("stem").strip(), number


def released_name(file_name: str, released: list[str]) -> str:
    """The released notebook a submitted file is a version of: the only one, when the assignment
    has one notebook; else the one with its stem ("NN (2).ipynb" -> "NN.ipynb"); else the name."""
    if len(released) == 1 and file_name.endswith(".ipynb"):
        return released[0]
    stem, _ = notebook_version(file_name)
    return f"{stem}.ipynb" if f"{stem}.ipynb" in released else file_name


# --- which layout ---------------------------------------------------------------------------
class LayoutError(Exception):
    """The download is not of the expected layout; the message shows what was found."""


def is_clutter(parts) -> bool:
    return any(p in CLUTTER or p.startswith(".") for p in parts)


def download_files(tree: Path) -> list[tuple[str, ...]]:
    """The files of an unpacked download (or a folder), as path parts relative to it, sorted;
    clutter left out. Symbolic links are listed (by their own name), never followed."""
    tree = Path(tree)
    found = []
    for folder, dirs, files in os.walk(tree):
        here = Path(folder).relative_to(tree).parts
        links = [d for d in dirs if os.path.islink(os.path.join(folder, d))]
        dirs[:] = sorted(d for d in dirs if d not in links and not is_clutter([d]))
        found += [(*here, name) for name in files + links if not is_clutter([name])]
    return sorted(found)


def _shown(files, limit: int = 5) -> str:
    """The first few files, those at the top first."""
    files = sorted(files, key=lambda f: (len(f), f))
    names = ", ".join(repr("/".join(f)) for f in files[:limit])
    return names + (f" ... ({len(files)} files in all)" if len(files) > limit else "") if files else "nothing"


def detect_layout(files: list[tuple[str, ...]], wanted: str = "auto") -> str:
    """Which of LAYOUTS the download with these `files` (from download_files) is.

    `wanted` "auto": every file must be of one LMS layout (Canvas or Moodle), or every notebook
    must be in a folder (folder-per-student, other files allowed); anything else is unknown or
    mixed. `wanted` a layout: it must have at least one file of that layout (the others are
    then skipped by the caller). LayoutError otherwise, with the first few files found."""
    if wanted not in ("auto", *LAYOUTS):
        raise LayoutError(f"--lms {wanted!r}: use one of auto, {', '.join(LAYOUTS)}")
    kinds = {layout: [f for f in files if entry(f)] for layout, entry in ENTRIES.items()}
    other = [f for f in files if not any(entry(f) for entry in ENTRIES.values())]
    notebooks = [f for f in other if f[-1].lower().endswith(".ipynb")]
    kinds["folders"] = [f for f in notebooks if len(f) >= 2]
    loose = [f for f in notebooks if len(f) == 1]
    if wanted != "auto":
        if kinds[wanted]:
            return wanted
        raise LayoutError(f"--lms {wanted}: not a {TITLES[wanted]} download: found {_shown(files)}; "
                          f"expected {EXPECTED}")
    lms = [layout for layout in ENTRIES if kinds[layout]]
    if len(lms) == 1 and not other:
        return lms[0]
    if not lms and kinds["folders"] and not loose:
        return "folders"
    present = [TITLES[k] + " files" for k in ("canvas", "moodle") if kinds[k]]
    present += ["notebooks in folders"] * bool(kinds["folders"]) + ["loose notebooks"] * bool(loose)
    present += ["other files"] * bool(set(other) - set(notebooks))
    if lms and len(present) > 1 or kinds["folders"] and loose:
        example = "canvas" if "Canvas files" in present else "moodle" if lms else "folders"
        raise LayoutError(f"a mixed download ({', '.join(present)}): found {_shown(files)}; expected one of "
                          f"{EXPECTED}; to file only one layout, name it, e.g. --lms {example} "
                          "(the other files are then skipped)")
    raise LayoutError(f"not a Canvas, Moodle or folder-per-student download: found {_shown(files)}; "
                      f"expected {EXPECTED}")


# --- the LMS's times -------------------------------------------------------------------------
def entry_parts(name: str) -> tuple[str, ...]:
    """A zip entry's name as path parts (how instructor/collect.py and nbgrader unpack it)."""
    return tuple(p for p in name.replace("\\", "/").split("/") if p not in ("", "."))


def entry_time(info: zipfile.ZipInfo, zone: ZoneInfo) -> datetime | None:
    """The date and time a zip stores with an entry (a wall-clock time, no zone), in `zone`;
    None when the zip holds no valid time."""
    try:
        return datetime(*info.date_time).replace(tzinfo=zone)
    except (TypeError, ValueError):
        return None


def zip_entry_times(archive: Path, folder: Path, zone: ZoneInfo) -> dict[str, datetime]:
    """{path of an unpacked file: its zip entry's time in `zone`} for `archive` unpacked into
    `folder` (paths as os.path.join(folder, *parts), absolute)."""
    base = os.path.abspath(folder)
    times = {}
    try:
        with zipfile.ZipFile(archive) as zf:
            for info in zf.infolist():
                when = entry_time(info, zone)
                if when is not None and not info.is_dir():
                    times[os.path.join(base, *entry_parts(info.filename))] = when
    except (zipfile.BadZipFile, OSError):
        return {}
    return times


def nbgrader_unpacked(app) -> list[tuple[str, str]]:
    """(zip, folder it is unpacked into) of every zip of an `nbgrader zip_collect` run:
    nbgrader unpacks archive/<dir>/<name>.zip into extracted/<dir>/<name>/."""
    try:
        archive = app._format_collect_path(app.archive_directory)
        extracted = app._format_collect_path(app.extracted_directory)
    except AttributeError:       # not run by ZipCollectApp
        return []
    pairs = []
    for folder, _, files in os.walk(archive):
        for name in files:
            if name.lower().endswith(".zip"):
                rel = os.path.relpath(folder, archive)
                pairs.append((os.path.join(folder, name),
                              os.path.normpath(os.path.join(extracted, rel, os.path.splitext(name)[0]))))
    return sorted(pairs)


# --- the nbgrader plugins ---------------------------------------------------------------------
class LmsCollector(FileNameCollectorPlugin):
    """Base of the LMS collectors: a file of the download -> what its name says (`layout`'s Entry).

    Configured by nbgrader's ZipCollectApp (its parent) when nbgrader runs it; instructor/collect.py
    sets `course_root`, `released` and `unpacked` itself."""

    layout = ""
    course_root = Unicode("", help="The course root, for term.toml's time zone (default: nbgrader's "
                                   "course directory, else this repository)").tag(config=True)
    released = List(Unicode(), help="The released notebooks of the assignment (default: nbgrader's release "
                                    "folder of the assignment)").tag(config=True)
    download = Unicode("", help="The folder holding the download (unpacked), which file names are relative "
                                "to (default: nbgrader's extracted/ folder)").tag(config=True)
    unpacked = List(Tuple(Unicode(), Unicode()), help="(zip, folder it was unpacked into) pairs, for the "
                    "files' times (default: nbgrader's archive/ and extracted/ folders)").tag(config=True)

    def _coursedir(self):
        return getattr(self.parent, "coursedir", None)

    def _zone(self) -> ZoneInfo:
        if not hasattr(self, "_zone_cache"):
            from instructor.common import ROOT
            from instructor.term import load_term
            coursedir = self._coursedir()
            root = self.course_root or (coursedir.root if coursedir is not None else "") or ROOT
            self._zone_cache = load_term(Path(root)).timezone
        return self._zone_cache

    def _released(self) -> list[str]:
        if self.released:
            return list(self.released)
        coursedir = self._coursedir()
        if coursedir is None:
            return []
        folder = coursedir.format_path(coursedir.release_directory, ".", coursedir.assignment_id)
        return sorted(f for f in os.listdir(folder) if f.endswith(".ipynb")) if os.path.isdir(folder) else []

    def _pairs(self) -> list[tuple[str, str]]:
        return [tuple(p) for p in self.unpacked] or nbgrader_unpacked(self.parent)

    def _times(self) -> dict[str, datetime]:
        if not hasattr(self, "_times_cache"):
            self._times_cache = {}
            for archive, folder in self._pairs():
                self._times_cache.update(zip_entry_times(Path(archive), Path(folder), self._zone()))
        return self._times_cache

    def _download(self) -> str:
        if self.download:
            return self.download
        try:
            return self.parent._format_collect_path(self.parent.extracted_directory)
        except AttributeError:
            return ""

    def parts(self, submitted_file: str) -> tuple[str, ...]:
        """The file's path inside the download it came from: relative to the folder its zip was
        unpacked into, else to the download folder, else its bare name."""
        path = os.path.abspath(submitted_file)
        bases = [folder for _, folder in self._pairs()] + [self._download()]
        for base in sorted((os.path.abspath(b) for b in bases if b), key=len, reverse=True):
            if path.startswith(base + os.sep):
                return Path(os.path.relpath(path, base)).parts
        return (os.path.basename(path),)

    def entry(self, parts: tuple[str, ...]) -> Entry | None:
        """The Entry of a file of this layout's download (None: not one of its files)."""
        return ENTRIES[self.layout](parts)

    def collect(self, submitted_file: str) -> dict | None:
        """nbgrader's collector API: {student_id, file_id, timestamp, ...} of a notebook of the
        download, None for any other file (skipped)."""
        parts = self.parts(submitted_file)
        if is_clutter(parts) or os.path.splitext(submitted_file)[1] not in self.valid_ext:
            return None
        entry = self.entry(parts)
        if entry is None:
            self.log.warning("Skipping %s: not named like a file of a %s download", submitted_file,
                             TITLES[self.layout])
            return None
        file_id = released_name(entry.file_name, self._released())
        if file_id != entry.file_name:
            self.log.info("Filing %s of student %s as %s", entry.file_name, entry.student_id, file_id)
        return {"student_id": entry.student_id, "file_id": file_id, "file_name": entry.file_name,
                "timestamp": self._times().get(os.path.abspath(submitted_file)), "name": entry.name,
                "late": entry.late, **entry.gradebook_names(self.layout)}


class CanvasCollector(LmsCollector):
    """`nbgrader zip_collect` collector for Canvas's flat "Download submissions" zip."""
    layout = "canvas"


class MoodleCollector(LmsCollector):
    """`nbgrader zip_collect` collector for Moodle's "Download all submissions" zip (folders or flat)."""
    layout = "moodle"


COLLECTORS = {"canvas": CanvasCollector, "moodle": MoodleCollector}
