"""A zip unpacked safely (instructor/collect.py's LMS downloads): no entry outside the folder,
no symbolic link, no nested archive, at most `MAX_MEMBERS` entries, `MAX_FILE` bytes an entry
and `MAX_TOTAL` bytes in all, counted while unpacking (the sizes a zip states can lie)."""

from __future__ import annotations

import os
import re
import shutil
import stat
import zipfile
from pathlib import Path
from zoneinfo import ZoneInfo

from instructor.lms_collect import CLUTTER, entry_time

IGNORED = CLUTTER
MAX_MEMBERS = 10_000
MAX_FILE = 50 << 20          # bytes, one unpacked file
MAX_TOTAL = 1 << 30          # bytes, everything unpacked
ARCHIVES = (".zip", ".tar", ".tgz", ".gz", ".bz2", ".xz", ".7z", ".rar", ".jar", ".whl")


class UnsafeZip(Exception):
    pass


def _is_symlink(info: zipfile.ZipInfo) -> bool:
    return stat.S_ISLNK(info.external_attr >> 16)


def unpack(archive: Path, dest: Path, max_members=MAX_MEMBERS, max_file=MAX_FILE, max_total=MAX_TOTAL,
           zone: ZoneInfo | None = None) -> list[str]:
    """Unpack `archive` into `dest` (emptied first), safely; the entries left out, each with why.
    UnsafeZip when the whole zip is refused (too many entries, too large once unpacked).
    With `zone`, each file's modification time is its zip entry's time read in that zone."""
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
                continue
            when = entry_time(info, zone) if zone else None
            if when is not None:
                os.utime(target, (when.timestamp(), when.timestamp()))
    return notes
