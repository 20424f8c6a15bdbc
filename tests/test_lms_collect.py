"""Canvas and Moodle downloads, the layout detector and collecting again (instructor/collect.py,
instructor/lms_collect.py), through the real unpacking and filing code, the command line
(`collect.py`, `make collect`) and nbgrader's own `zip_collect` for the collector plugins.

- each layout files every student under the LMS's numeric id, the notebook under its released
  name, with a timestamp.txt that is the zip's time in the course time zone (term.toml), offset
  included; the students' names reach nbgrader's gradebook;
- an unknown or a mixed download is refused with what was found, nothing filed; `--lms` files
  one layout of a mixed download; a one-file Canvas zip is filed under the Canvas id;
- collecting again, from a zip or a folder: identical is unchanged, different is refused
  without --force (exit 1, others still filed) and replaced with it; the summary counts all.
"""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

import nbformat
import pytest

from conftest import REPO, copy_course, read, release_path
from lms_fixtures import Upload, canvas_zip, folders_zip, moodle_zip, unpacked

A2 = "02_jacobian_transpose"
NB = f"{A2}.ipynb"
ZONE = ZoneInfo("America/New_York")
WINTER, SUMMER = datetime(2027, 3, 1, 23, 40), datetime(2027, 6, 1, 12, 0)     # -05:00, -04:00
ENV = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))


def notebook(marker: str):
    """The released notebook of 02 with a marker in its metadata (which submission was filed)."""
    nb = copy.deepcopy(RELEASE)
    nb.metadata["marker"] = marker
    return nb


RELEASE = read(release_path(A2))
CANVAS = {
    12345: ("doejane", notebook("jane"), WINTER),
    12346: ("roesmith", notebook("smith late"), datetime(2027, 3, 2, 9, 6), True),
    12347: ("leejo", [Upload(notebook("jo first"), datetime(2027, 3, 1, 20, 0)),
                      Upload(notebook("jo second"), datetime(2027, 3, 1, 22, 0), file_name=f"{A2}-1.ipynb")]),
    12348: ("mullerfrancois", notebook("francois"), datetime(2027, 3, 1, 12, 30)),
    12349: ("okafor_chi", [Upload(notebook("chi"), SUMMER, file_name="my jacobian.ipynb")]),
}
#: {student: (marker of the notebook that must be filed, its time)}
CANVAS_FILED = {"12345": ("jane", WINTER), "12346": ("smith late", datetime(2027, 3, 2, 9, 6)),
                "12347": ("jo second", datetime(2027, 3, 1, 22, 0)),
                "12348": ("francois", datetime(2027, 3, 1, 12, 30)), "12349": ("chi", SUMMER)}
MOODLE = {
    501: ("Érin Exâmple", notebook("erin"), WINTER),
    502: ("José María García", notebook("jose"), SUMMER),
    503: ("Zoë O'Brien", [Upload(notebook("zoe"), datetime(2027, 3, 1, 8, 0), file_name=f"{A2} (2).ipynb")]),
    504: ("Li", notebook("li"), datetime(2027, 3, 1, 23, 58)),
}
MOODLE_TEXT = {501: ("Érin Exâmple", "<p>see my notebook</p>", WINTER),
               505: ("Bo Chen", "<p>I could not upload it</p>", WINTER)}
MOODLE_FILED = {"501": ("erin", WINTER), "502": ("jose", SUMMER), "503": ("zoe", datetime(2027, 3, 1, 8, 0)),
                "504": ("li", datetime(2027, 3, 1, 23, 58))}
MOODLE_NAMES = {"501": ("Érin", "Exâmple"), "502": ("José", "María García"), "503": ("Zoë", "O'Brien"),
                "504": ("Li", ""), "505": ("Bo", "Chen")}


def new_course(path: Path) -> Path:
    """A copy of the course whose term.toml puts it in New York (offsets -05:00 / -04:00)."""
    root = copy_course(path)
    (root / "term.toml").write_text(f'timezone = "{ZONE.key}"\n')
    return root


def collect_cli(root: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "instructor/collect.py", A2, *map(str, args)], cwd=str(root), env=ENV,
                          capture_output=True, text=True, timeout=300)


def lines(done: subprocess.CompletedProcess) -> dict[str, str]:
    """{first word: rest} of collect.py's report lines."""
    return {line.split("  ", 1)[0].strip(): line.split("  ", 1)[1].strip()
            for line in done.stdout.splitlines() if "  " in line}


def filed(root: Path) -> dict[str, list[str]]:
    folder = root / "grading" / "submitted"
    return {p.name: sorted(f.name for f in (p / A2).iterdir()) for p in sorted(folder.iterdir())} \
        if folder.is_dir() else {}


def marker(root: Path, student: str) -> str:
    return read(root / "grading" / "submitted" / student / A2 / NB).metadata["marker"]


def assert_filed(root: Path, expected: dict[str, tuple[str, datetime | None]]) -> None:
    """Every student under their id: the released name, the right notebook and timestamp.txt (the
    zip's wall time in New York, with its offset, read by nbgrader as that instant)."""
    from nbgrader.utils import parse_utc

    assert filed(root) == {s: [NB] + ["timestamp.txt"] * (when is not None) for s, (_, when) in expected.items()}
    for student, (mark, when) in expected.items():
        assert marker(root, student) == mark, student
        if when is None:
            continue
        text = (root / "grading" / "submitted" / student / A2 / "timestamp.txt").read_text()
        aware = when.replace(tzinfo=ZONE)
        offset = aware.strftime("%z")
        assert text.endswith(f"{offset[:3]}:{offset[3:]}"), (student, text)     # nbgrader takes a naive time as UTC
        assert datetime.fromisoformat(text) == aware and text[:19].replace(" ", "T") == aware.isoformat()[:19]
        assert parse_utc(text) == aware.astimezone(timezone.utc).replace(tzinfo=None), (student, text)


def gradebook_names(root: Path) -> dict[str, tuple]:
    from nbgrader.api import Gradebook

    with Gradebook("sqlite:///" + str(root / "grading" / "gradebook.db")) as gb:
        return {s.id: (s.first_name, s.last_name) for s in gb.students}


# --- each layout, through the command line ------------------------------------------------------
@pytest.fixture(scope="module")
def canvas_course(tmp_path_factory):
    root = new_course(tmp_path_factory.mktemp("canvas") / "course")
    archive = canvas_zip(root.parent / "submissions.zip", CANVAS)
    return root, archive, collect_cli(root, archive)


def test_canvas_zip_files_everyone_under_the_canvas_id(canvas_course):
    root, _, done = canvas_course
    assert done.returncode == 0, done.stdout + done.stderr
    assert_filed(root, CANVAS_FILED)
    report = lines(done)
    assert "marked LATE by Canvas" in report["12346"] and "LATE" not in report["12345"], report
    assert f"kept '{A2}-1.ipynb' (the latest), left out '{NB}'" in report["12347"], report
    assert f"my jacobian.ipynb filed as {NB}" in report["12349"] and "okafor_chi" in report["12349"], report
    assert done.stdout.splitlines()[-1] == \
        f"5 collected this run (0 replaced), 0 unchanged, 0 refused; 5 submission(s) of {A2} in grading/submitted/"


def test_canvas_names_reach_the_gradebook(canvas_course):
    names = gradebook_names(canvas_course[0])
    assert {s: last for s, (_, last) in names.items()} == {str(u): v[0] for u, v in CANVAS.items()}


@pytest.fixture(scope="module")
def moodle_course(tmp_path_factory):
    root = new_course(tmp_path_factory.mktemp("moodle") / "course")
    archive = moodle_zip(root.parent / "moodle.zip", MOODLE, online_text=MOODLE_TEXT)
    return root, collect_cli(root, archive)


def test_moodle_folders_are_filed_under_the_participant_id(moodle_course):
    root, done = moodle_course
    assert done.returncode == 0, done.stdout + done.stderr
    assert_filed(root, MOODLE_FILED)
    report = lines(done)
    assert report["501"].startswith("collected (Érin Exâmple") and "onlinetext.html" in report["501"], report
    assert report["505"].startswith("skipped: no notebook found (Bo Chen") and "onlinetext.html" in report["505"]
    assert f"{A2} (2).ipynb filed as {NB}" in report["503"], report
    assert done.stdout.splitlines()[-1].startswith("4 collected this run (0 replaced), 0 unchanged, 0 refused, "
                                                   "1 skipped; 4 submission(s)"), done.stdout


def test_moodle_names_reach_the_gradebook(moodle_course):
    assert gradebook_names(moodle_course[0]) == MOODLE_NAMES


def test_moodle_flat_download_is_filed_the_same(tmp_path):
    root = new_course(tmp_path / "course")
    archive = moodle_zip(tmp_path / "flat.zip", MOODLE, folders=False, online_text=MOODLE_TEXT)
    done = collect_cli(root, archive, "--lms", "moodle")
    assert done.returncode == 0, done.stdout + done.stderr
    assert_filed(root, MOODLE_FILED)
    assert gradebook_names(root)["502"] == ("José", "María García")


def test_an_unpacked_canvas_download_is_filed_from_a_folder(tmp_path):
    """An unzipped download has no zip times: filed, no timestamp.txt, and the report says why."""
    from instructor.collect import collect

    root = new_course(tmp_path / "course")
    folder = unpacked(canvas_zip(tmp_path / "canvas.zip", CANVAS), tmp_path / "unzipped")
    report, code = collect(A2, folder, root)
    assert code == 0, report
    assert_filed(root, {s: (m, None) for s, (m, _) in CANVAS_FILED.items()})
    assert "no timestamp.txt" in report["unzipped"], report


def test_a_one_file_canvas_zip_is_filed_under_the_canvas_id(tmp_path):
    from instructor.collect import collect

    root = new_course(tmp_path / "course")
    archive = canvas_zip(tmp_path / "submissions.zip", {12345: CANVAS[12345]})
    report, code = collect(A2, archive, root)
    assert code == 0 and list(report) == ["12345"], report
    assert_filed(root, {"12345": CANVAS_FILED["12345"]})


# --- refused layouts ------------------------------------------------------------------------------
def test_unknown_and_mixed_downloads_are_refused_and_nothing_filed(tmp_path):
    import zipfile

    root = new_course(tmp_path / "course")
    unknown = tmp_path / "unknown.zip"
    with zipfile.ZipFile(unknown, "w") as z:
        z.writestr("random.ipynb", nbformat.writes(RELEASE))
        z.writestr("notes/x.txt", "hello")
    done = collect_cli(root, unknown)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "refused: not a Canvas, Moodle or folder-per-student download: found 'random.ipynb', 'notes/x.txt'; " \
           "expected Canvas's flat files" in done.stdout, done.stdout
    mixed = canvas_zip(tmp_path / "mixed.zip", {12345: CANVAS[12345]})
    with zipfile.ZipFile(mixed, "a") as z:
        z.writestr(f"alice/{NB}", nbformat.writes(RELEASE))
    done = collect_cli(root, mixed)
    assert done.returncode == 1 and "refused: a mixed download (Canvas files, notebooks in folders)" in done.stdout
    assert "--lms canvas" in done.stdout, done.stdout
    folder = tmp_path / "folder"
    (folder / "notes").mkdir(parents=True)
    (folder / "random.ipynb").write_text(nbformat.writes(RELEASE))
    (folder / "notes" / "x.txt").write_text("hello")
    done = collect_cli(root, folder)
    assert done.returncode == 1 and "not a Canvas, Moodle or folder-per-student download" in done.stdout
    assert filed(root) == {} and not (root / "grading" / "downloaded" / A2 / "extracted").exists()
    assert "gradebook.db" not in os.listdir(root / "grading")

    done = collect_cli(root, mixed, "--lms", "canvas")        # one layout named: the rest is skipped
    assert done.returncode == 0 and lines(done)[f"alice/{NB}"] == "skipped: not a file of a Canvas download"
    assert list(filed(root)) == ["12345"]
    done = collect_cli(root, canvas_zip(tmp_path / "c.zip", {12346: CANVAS[12346]}), "--lms", "moodle")
    assert done.returncode == 1 and "--lms moodle: not a Moodle download: found 'roesmith_LATE_12346_" in done.stdout
    assert list(filed(root)) == ["12345"]


def test_detect_layout_reads_the_names():
    from instructor.lms_collect import LayoutError, detect_layout

    canvas = [("doejane_12345_6789012_02_x.ipynb",), ("doejane_LATE_12345_6789013_02_x-1.ipynb",),
              ("leejo_12347_text.html",)]
    moodle = [("Érin Exâmple_501_assignsubmission_file_", "02_x.ipynb"),
              ("Bo Chen_505_assignsubmission_onlinetext_", "onlinetext.html")]
    assert detect_layout(canvas) == "canvas" and detect_layout(moodle) == "moodle"
    assert detect_layout([("Li_504_assignsubmission_file_02_x.ipynb",)]) == "moodle"
    assert detect_layout([("class", "alice", "02_x.ipynb"), ("bob", "02_x", "02_x.ipynb"), ("README.txt",)]) \
        == "folders"
    for bad in (canvas + moodle, canvas + [("alice", "02_x.ipynb")], [("alice", "x.ipynb"), ("loose.ipynb",)],
                [("notes", "x.txt")], []):
        with pytest.raises(LayoutError):
            detect_layout(bad)
    assert detect_layout(canvas + [("alice", "02_x.ipynb")], "canvas") == "canvas"


# --- collecting again ------------------------------------------------------------------------------
def recollect_checks(root: Path, first, changed, same) -> None:
    """`first`, `same` and `changed` collect a download (same: identical; changed: student s1 differs,
    s6 is new); each returns (report, code)."""
    from instructor.collect import CONFLICT, summary

    report, code = first()
    assert code == 0 and summary(report, A2, root).startswith("5 collected this run (0 replaced), 0 unchanged"), report
    report, code = same()
    assert code == 0 and all(v.startswith("unchanged (the same submission was collected ") for v in report.values())
    assert summary(report, A2, root) == \
        f"0 collected this run (0 replaced), 5 unchanged, 0 refused; 5 submission(s) of {A2} in grading/submitted/"
    report, code = changed()
    assert code == 1, report
    assert report["s1"].startswith(CONFLICT + " (collected ") and \
        report["s1"].endswith("re-run with --force to replace it"), report
    assert marker(root, "s1") == "s1 first" and marker(root, "s6") == "s6"
    assert summary(report, A2, root) == \
        f"1 collected this run (0 replaced), 4 unchanged, 1 refused; 6 submission(s) of {A2} in grading/submitted/"
    report, code = changed(force=True)
    assert code == 0 and report["s1"].startswith("collected, replaced the submission collected "), report
    assert marker(root, "s1") == "s1 again"
    assert summary(report, A2, root) == \
        f"1 collected this run (1 replaced), 5 unchanged, 0 refused; 6 submission(s) of {A2} in grading/submitted/"


CLASS = {f"s{i}": f"s{i} first" for i in range(1, 6)}


def test_recollecting_a_zip(tmp_path):
    from instructor.collect import collect

    root = new_course(tmp_path / "course")

    def download(name, students):
        return folders_zip(tmp_path / name, {s: (notebook(m), WINTER) for s, m in students.items()})

    first = download("first.zip", CLASS)
    later = download("later.zip", {**CLASS, "s1": "s1 again", "s6": "s6"})
    recollect_checks(root, lambda: collect(A2, first, root), lambda force=False: collect(A2, later, root, force),
                     lambda: collect(A2, download("again.zip", CLASS), root))


def test_recollecting_a_folder(tmp_path):
    from instructor.collect import collect

    root = new_course(tmp_path / "course")

    def download(name, students):
        for student, mark in students.items():
            (tmp_path / name / student).mkdir(parents=True, exist_ok=True)
            nbformat.write(notebook(mark), str(tmp_path / name / student / NB))
        return tmp_path / name

    first = download("first", CLASS)
    later = download("later", {**CLASS, "s1": "s1 again", "s6": "s6"})
    recollect_checks(root, lambda: collect(A2, first, root), lambda force=False: collect(A2, later, root, force),
                     lambda: collect(A2, first, root))


def test_recollecting_on_the_command_line_exits_1_and_force_replaces(canvas_course, tmp_path):
    root, archive, _ = canvas_course
    work = new_course(tmp_path / "course")
    shutil.copytree(root / "grading" / "submitted", work / "grading" / "submitted")
    changed = canvas_zip(tmp_path / "changed.zip", {**CANVAS, 12345: ("doejane", notebook("jane again"), WINTER)})
    done = collect_cli(work, changed)
    assert done.returncode == 1 and "re-run with --force to replace it" in lines(done)["12345"], done.stdout
    assert marker(work, "12345") == "jane"
    done = collect_cli(work, changed, "--force")
    assert done.returncode == 0 and "replaced the submission collected" in lines(done)["12345"], done.stdout
    assert marker(work, "12345") == "jane again"
    assert done.stdout.splitlines()[-1].startswith("1 collected this run (1 replaced), 4 unchanged, 0 refused; ")


# --- nbgrader's own zip_collect, with the plugins -----------------------------------------------------
def zip_collect(root: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nbgrader", "zip_collect", A2, *args], cwd=str(root), env=ENV,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("layout", ["canvas", "moodle"])
def test_plain_nbgrader_zip_collect_with_the_lms_collector(layout, tmp_path):
    root = new_course(tmp_path / "course")
    archive = root / "grading" / "downloaded" / A2 / "archive"
    archive.mkdir(parents=True)
    if layout == "canvas":
        canvas_zip(archive / "submissions.zip", CANVAS)
        expected = CANVAS_FILED
    else:
        moodle_zip(archive / "moodle.zip", MOODLE, online_text=MOODLE_TEXT)
        expected = MOODLE_FILED
    done = zip_collect(root, f"--collector=instructor.lms_collect.{layout.title()}Collector")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    assert_filed(root, expected)


def test_plain_nbgrader_zip_collect_files_no_lms_download_under_the_zips_name(tmp_path):
    """The course's default collector (one folder per student) skips Canvas's flat files and
    Moodle's folder names instead of making students of the zip or of "Érin Exâmple_501_...",
    and says which collector to use."""
    root = new_course(tmp_path / "course")
    archive = root / "grading" / "downloaded" / A2 / "archive"
    archive.mkdir(parents=True)
    canvas_zip(archive / "submissions.zip", {12345: CANVAS[12345]})
    moodle_zip(archive / "moodle.zip", {502: MOODLE[502]})
    folders_zip(archive / "class.zip", {"alice": (notebook("alice"), WINTER)})
    done = zip_collect(root)
    assert list(filed(root)) == ["alice"], done.stderr[-3000:]
    assert "CanvasCollector" in done.stderr and "MoodleCollector" in done.stderr, done.stderr[-3000:]


# --- make collect ---------------------------------------------------------------------------------------
def test_make_collect_passes_force_and_lms(tmp_path):
    """`make collect` runs collect.py with --force for FORCE=1 (not FORCE=0), --lms for LMS=... and --times
    for TIMES=...;
    the command it prints works in a course copy."""
    if not shutil.which("make"):
        pytest.skip("make is not installed")
    root = new_course(tmp_path / "course")
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy2(REPO / name, root / name)
    shutil.copytree(REPO / "jupyter", root / "jupyter", copy_function=shutil.copy2)
    venv = Path(sys.executable).parents[1]

    def planned(*assignments) -> str:
        done = subprocess.run(["make", "-n", "collect", f"VENV={venv}", *assignments], cwd=str(root),
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return next(line for line in done.stdout.splitlines() if "instructor/collect.py" in line)

    archive = canvas_zip(tmp_path / "submissions.zip", CANVAS)
    assert planned(f"A={A2}", f"FROM={archive}") == f"{venv}/bin/python instructor/collect.py {A2} {archive}"
    assert planned(f"A={A2}", f"FROM={archive}", "FORCE=0").endswith(str(archive))
    command = planned(f"A={A2}", f"FROM={archive}", "FORCE=1", "LMS=canvas")
    assert command.endswith(f"{archive} --lms canvas --force"), command
    timed = planned(f"A={A2}", f"FROM={archive}", "TIMES=canvas-submissions.json")
    assert timed.endswith(f"{archive} --times canvas-submissions.json"), timed
    earlier = collect_cli(root, canvas_zip(tmp_path / "earlier.zip", {12345: ("doejane", notebook("early"), WINTER)}))
    assert earlier.returncode == 0 and marker(root, "12345") == "early", earlier.stdout
    done = subprocess.run(command, shell=True, cwd=str(root), env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "replaced the submission collected" in lines(done)["12345"] and marker(root, "12345") == "jane"
    assert list(filed(root)) == sorted(CANVAS_FILED)
