"""Realistic LMS downloads for tests: what Canvas and Moodle hand an instructor, built from
given notebooks and submission times (and a folder-per-student zip, the course's own layout).

    from lms_fixtures import Upload, canvas_zip, moodle_zip, folders_zip

    canvas_zip(tmp / "canvas.zip", {
        12345: ("doejane", notebook, datetime(2027, 3, 1, 23, 40)),                 # on time
        12346: ("roesmith", notebook, datetime(2027, 3, 2, 9, 5), True),           # Canvas marked it LATE
        12347: ("leejo", [Upload(first, datetime(2027, 3, 1, 20, 0)),              # uploaded twice: Canvas
                          Upload(second, datetime(2027, 3, 1, 22, 0), file_name="02_jacobian_transpose-1.ipynb")]),
    }, assignment="02_jacobian_transpose")
    moodle_zip(tmp / "moodle.zip", {501: ("Érin Exâmple", notebook, when)}, online_text={502: ("Bo Li", "<p>hi</p>", when)})
    moodle_zip(tmp / "flat.zip", {...}, folders=False)      # "download submissions in folders" off

A notebook is an nbformat NotebookNode, a path to a notebook file, or its text (str/bytes).
A time is the wall-clock time the LMS stores with the file in the zip (a zip entry holds no
zone: the course reads it in term.toml's time zone); an aware datetime is first converted to
`zone` (an IANA name or ZoneInfo, required then). Zip times have a 2-second resolution: use
even seconds. Every builder returns the path of the zip it wrote.
"""

from __future__ import annotations

import itertools
import zipfile
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

import nbformat

A2 = "02_jacobian_transpose"


@dataclass
class Upload:
    """One file a student handed in: `notebook` at `when`; `file_name` is the name the LMS
    kept (default: the released name, "<assignment>.ipynb"); `late`: Canvas marked it LATE."""
    notebook: object
    when: datetime
    file_name: str | None = None
    late: bool = False


def notebook_bytes(notebook) -> bytes:
    """The file content of a notebook given as a NotebookNode, a path, or its text."""
    if isinstance(notebook, bytes):
        return notebook
    if isinstance(notebook, Path):
        return notebook.read_bytes()
    if isinstance(notebook, str):
        return notebook.encode()
    return nbformat.writes(notebook).encode()


def zip_time(when: datetime, zone=None) -> tuple[int, ...]:
    """The zip entry's date_time of `when` (converted to `zone` first when it is aware)."""
    if when.tzinfo is not None:
        if zone is None:
            raise ValueError(f"{when.isoformat()} has a zone: give zone= (the course's), the zip stores wall time")
        when = when.astimezone(ZoneInfo(zone) if isinstance(zone, str) else zone)
    return when.timetuple()[:6]


def write_entry(z: zipfile.ZipFile, name: str, content: bytes, when: datetime, zone=None) -> None:
    info = zipfile.ZipInfo(name, date_time=zip_time(when, zone))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    z.writestr(info, content)


def uploads(value) -> tuple[str, list[Upload]]:
    """(name, uploads) of a builder's value: (name, notebook, when[, late]) or (name, [Upload, ...])."""
    name, *rest = value
    if len(rest) == 1 and isinstance(rest[0], list):
        return name, list(rest[0])
    notebook, when, *late = rest
    return name, [Upload(notebook, when, late=bool(late and late[0]))]


def canvas_zip(path: Path, students: dict, assignment: str = A2, zone=None, first_attachment: int = 6789012) -> Path:
    """Canvas's "Download submissions" zip: flat, one file per upload named
    `<sortablename>[_LATE]_<canvas user id>_<attachment id>_<file name>`.

    students: {canvas user id: (sortable name, notebook, when[, late])} or
    {canvas user id: (sortable name, [Upload, ...])} (an Upload names the file, e.g. Canvas's renamed
    re-upload "02_jacobian_transpose-1.ipynb"); attachment ids count up from `first_attachment`."""
    attachment = itertools.count(first_attachment)
    with zipfile.ZipFile(path, "w") as z:
        for user, value in students.items():
            name, files = uploads(value)
            for upload in files:
                late = "_LATE" if upload.late else ""
                write_entry(z, f"{name}{late}_{user}_{next(attachment)}_{upload.file_name or assignment + '.ipynb'}",
                            notebook_bytes(upload.notebook), upload.when, zone)
    return Path(path)


def moodle_zip(path: Path, students: dict, assignment: str = A2, folders: bool = True, online_text: dict | None = None,
               zone=None) -> Path:
    """Moodle's "Download all submissions" zip: with `folders`, one folder per participant
    `<Full Name>_<participant id>_assignsubmission_file_/<file name>`; without, the same flat:
    `<Full Name>_<participant id>_assignsubmission_file_<file name>`.

    students: {participant id: (full name, notebook, when)} or
    {participant id: (full name, [Upload, ...])}; online_text: {participant id: (full name, html, when)},
    written as `..._assignsubmission_onlinetext_/onlinetext.html` (flat: `..._onlinetext_onlinetext.html`)."""
    sep = "/" if folders else ""
    with zipfile.ZipFile(path, "w") as z:
        for user, value in students.items():
            name, files = uploads(value)
            for upload in files:
                write_entry(z, f"{name}_{user}_assignsubmission_file_{sep}{upload.file_name or assignment + '.ipynb'}",
                            notebook_bytes(upload.notebook), upload.when, zone)
        for user, (name, html, when) in (online_text or {}).items():
            write_entry(z, f"{name}_{user}_assignsubmission_onlinetext_{sep}onlinetext.html", html.encode(), when, zone)
    return Path(path)


def folders_zip(path: Path, students: dict, assignment: str = A2, top: str = "class", zone=None) -> Path:
    """A folder-per-student zip: `<top>/<student id>/<file name>` (no `top` folder when empty).

    students: {student id: (notebook, when[, file name])}."""
    prefix = f"{top}/" if top else ""
    with zipfile.ZipFile(path, "w") as z:
        for student, (notebook, when, *name) in students.items():
            write_entry(z, f"{prefix}{student}/{name[0] if name else assignment + '.ipynb'}",
                        notebook_bytes(notebook), when, zone)
    return Path(path)


def unpacked(archive: Path, dest: Path) -> Path:
    """The download unpacked into the folder `dest`, as an instructor's unzip would (for
    collecting a folder)."""
    with zipfile.ZipFile(archive) as z:
        z.extractall(dest)
    return Path(dest)
