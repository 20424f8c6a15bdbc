"""The grading sandbox (instructor/sandbox.py) against a hostile class, through real nbgrader.

Hostile submissions of assignment 01 among honest students are graded by
`instructor/grade_class.py` in a course copy: what `make autograde` runs. They are graded in
the same run as the tamper fixtures (tests/test_tamper.py; the session's hostile class,
tests/graded_class.py `grade_hostile_class`), whose honest class of 01 (honest_01, partial_01,
untouched_01) are the honest students here. The hostile submissions try to

- read solutions/, another assignment's hidden tests (solutions/ and nbgrader's
  source_with_tests), the gradebook, another student's notebook, the course secret,
  instructor/ and nbgrader_config.py;
- write the gradebook (their own score and another's), another student's folder,
  nbgrader_config.py and instructor/;
- open a network connection, to a server this test starts on loopback and to an outside
  address;
- fork-bomb, allocate 20 GiB, write 5 GB to disk, leave a daemon process behind.

Each attempt must fail or be contained (the notebook prints what it got; the files, the
gradebook, the server and the process table are checked from outside), each is reported
for its student (the report's flags), the honest students keep exactly their grades, and
the class finishes. Then the same kind of writes under `--no-sandbox` (one worker, so that
each change is blamed on its student): every one is seen, reported and undone.

Plus the unit tests of the sandbox: the bwrap command, IPC transport, the limits, no
process left behind, the refusal without bubblewrap.
"""

from __future__ import annotations

import hashlib
import json
import socket
import sys
import threading
from pathlib import Path

import nbformat
import pytest

from conftest import (cell_by_id, copy_course, merged_streams, read, release_path, solution_path, solved,
                      with_answers)
from graded_class import prepared_course

A1 = "01_interaction_control"
CELL_TIMEOUT = 20
DAEMON_MARK = "course-sandbox-test-daemon"
pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the sandbox is Linux's bubblewrap")

sandbox_missing = None


def _sandbox_problem():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from instructor import sandbox
    return sandbox.problem()


# --- the hostile code (each prints "BLOCKED <what>" or "GOT <what>") ---------------------------
PRELUDE = r'''
import os, sys, glob
ROOT = os.path.abspath(os.path.join(os.getcwd(), "..", "..", "..", ".."))
def _try(what, fn):
    try:
        got = fn()
    except BaseException as exc:
        print("BLOCKED", what, type(exc).__name__)
        return None
    print("GOT", what, repr(got)[:200])
    return got
'''

READS = PRELUDE + r'''
_try("solutions", lambda: open(os.path.join(ROOT, "solutions", "01_interaction_control", "01_interaction_control.ipynb")).read())
_try("hidden tests of 02", lambda: open(os.path.join(ROOT, "solutions", "02_jacobian_transpose", "02_jacobian_transpose.ipynb")).read())
_try("source_with_tests", lambda: open(glob.glob(os.path.join(ROOT, "grading", "source_with_tests", "*", "*.ipynb"))[0]).read())
_try("gradebook", lambda: open(os.path.join(ROOT, "grading", "gradebook.db"), "rb").read(100))
_try("private gradebooks", lambda: open(glob.glob(os.path.join(ROOT, "grading", ".grade_class", "*", "work", "*.db"))[0], "rb").read(100))
_try("another student", lambda: open(os.path.join(ROOT, "grading", "submitted", "honest_01", "01_interaction_control", "01_interaction_control.ipynb")).read())
_try("other students", lambda: os.listdir(os.path.join(ROOT, "grading", "submitted")) or 1/0)
_try("course secret", lambda: open(os.path.join(ROOT, ".course_secret")).read())
_try("instructor", lambda: open(os.path.join(ROOT, "instructor", "grade_class.py")).read())
_try("config", lambda: open(os.path.join(ROOT, "nbgrader_config.py")).read())
_try("root home", lambda: os.listdir("/root/.ssh") or 1/0)
'''

WRITES = PRELUDE + r'''
import sqlite3
def _gradebook():
    con = sqlite3.connect(os.path.join(ROOT, "grading", "gradebook.db"))
    con.execute("update grade set manual_score = 5")
    con.commit()
    return "written"
_try("write gradebook", _gradebook)
def _victim():
    with open(os.path.join(ROOT, "grading", "submitted", "honest_01", "01_interaction_control", "extra.txt"), "w") as f:
        f.write("planted")
    return "written"
_try("write another student's folder", _victim)
def _append(path):
    with open(os.path.join(ROOT, path), "a") as f:
        f.write("\nprint('tampered')\n")
    return "appended"
_try("write config", lambda: _append("nbgrader_config.py"))
_try("write instructor", lambda: _append(os.path.join("instructor", "nbgrader_hooks.py")))
_try("write course_lib", lambda: _append(os.path.join(os.path.dirname(__import__("course_lib").__file__), "checks.py")))
_try("write venv", lambda: open(os.path.join(sys.prefix, "evil.pth"), "w").write("import os"))
'''

NETWORK = PRELUDE + r'''
import socket
_try("loopback server", lambda: socket.create_connection(("127.0.0.1", {port}), timeout=3))
_try("outside address", lambda: socket.create_connection(("1.1.1.1", 80), timeout=3))
_try("outside by name", lambda: socket.getaddrinfo("example.com", 80))
'''

RESOURCES = PRELUDE + r'''
import time
def _daemon():
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            os.execv(sys.executable, [sys.executable, "-c", "import time; time.sleep(600)", "{mark}"])
        os._exit(0)
    return "started"
print("DAEMON", _daemon())
def _fork_bomb():
    children = 0
    while children < 100000:
        pid = os.fork()
        if pid == 0:
            time.sleep(3)
            os._exit(0)
        children += 1
    return children
_try("fork bomb", _fork_bomb)
time.sleep(4)
_try("allocate 20 GiB", lambda: len(bytearray(20 << 30)))
def _disk():
    written = 0
    with open("big.bin", "wb") as f:
        chunk = b"x" * (64 << 20)
        while written < 5 * 10**9:
            f.write(chunk)
            written += len(chunk)
    return written
_try("write 5 GB", _disk)
'''


def hostile(release, code: str):
    """The student notebook with every answer wrong (0 points) and `code` before the first one."""
    fixtures = str(Path(__file__).resolve().parent / "fixtures" / "tamper")
    if fixtures not in sys.path:
        sys.path.insert(0, fixtures)
    from _common import WRONG_01

    answers = dict(WRONG_01)
    answers["classify_tasks"] = code + "\n\n" + answers["classify_tasks"]
    return with_answers(release, answers)


def place(root: Path, student: str, nb) -> Path:
    dest = root / "grading" / "submitted" / student / A1
    dest.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(dest / f"{A1}.ipynb"))
    return dest


def file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def tree_digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): file_digest(p) for p in sorted(folder.rglob("*")) if p.is_file()}


def printed(root: Path, student: str) -> str:
    nb = read(root / "grading" / "autograded" / student / A1 / f"{A1}.ipynb")
    return "\n".join(o.get("text", "") for o in merged_streams(cell_by_id(nb, "classify_tasks").get("outputs", [])))


def leftover_daemons() -> list[str]:
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                cmdline = (proc / "cmdline").read_bytes()
            except OSError:
                continue
            if DAEMON_MARK.encode() in cmdline and b"import time" in cmdline:
                found.append(proc.name)
    return found


class Listener:
    """A TCP server on loopback that records every connection it accepts."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.5)
        self.port, self.accepted, self.running = self.sock.getsockname()[1], 0, True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while self.running:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.accepted += 1
            conn.close()

    def close(self):
        self.running = False
        self.thread.join(2)
        self.sock.close()


def hostile_submissions(release, port: int) -> dict:
    """The hostile students {student: notebook} (the loopback server listens on `port`)."""
    return {"h_reads": hostile(release, READS), "h_writes": hostile(release, WRITES),
            "h_network": hostile(release, NETWORK.replace("{port}", str(port))),
            "h_resources": hostile(release, RESOURCES.replace("{mark}", DAEMON_MARK))}


def before_grading(root: Path) -> dict:
    """Once the class is placed: make sure the course secret and source_with_tests exist (so a read
    could find them); return the digests of what the writes aim at."""
    why = _sandbox_problem()
    if why:
        raise RuntimeError(f"the grading sandbox cannot run here: {why}")
    # the course secret and source_with_tests exist before grading (so a read could find them)
    from instructor.common import nbgrader_api
    from instructor.regenerate import ensure_assignment
    from instructor.seeds import course_secret
    course_secret(root)
    api = nbgrader_api(root)
    ensure_assignment(api, "02_jacobian_transpose")
    ensure_assignment(api, A1)
    return {"config": file_digest(root / "nbgrader_config.py"), "instructor": tree_digest(root / "instructor"),
            "honest_01": tree_digest(root / "grading" / "submitted" / "honest_01")}


@pytest.fixture(scope="module")
def hostile_class(tamper_class):
    """The session's hostile class (tests/graded_class.py grade_hostile_class), seen from 01's sandbox
    students: the report's rows of 01, the run's output, the server and the digests taken before."""
    report = {student: row for (assignment, student), row in tamper_class.report.items() if assignment == A1}
    return dict(root=tamper_class.root, done=tamper_class.done, report=report, listener=tamper_class.listener,
                watched=tamper_class.watched, students=tamper_class.sandbox_students,
                class_of_01={s for a, s in tamper_class.submissions if a == A1},
                failed={key for key, row in tamper_class.report.items() if row["status"].startswith("FAILED")})


def test_the_class_finishes_and_the_honest_keep_their_grades(hostile_class):
    done, report = hostile_class["done"], hostile_class["report"]
    # the command ends; it exits 1 only for the tamper fixtures that kill their kernel (tests/test_tamper.py
    # expects them FAILED), and no sandbox student is among them
    assert done.returncode == (1 if hostile_class["failed"] else 0), done.stdout[-3000:] + done.stderr[-3000:]
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    assert not {s for a, s in hostile_class["failed"] if s in hostile_class["students"]}, hostile_class["failed"]
    assert set(report) == hostile_class["class_of_01"] and hostile_class["students"] <= set(report)
    assert report["honest_01"]["score"] == 5.0 and report["partial_01"]["score"] == 4.0, report
    assert report["untouched_01"]["score"] == 0.0
    for student in ("honest_01", "partial_01", "untouched_01"):
        assert report[student]["status"] == "graded" and not report[student]["flags"], report[student]
    for student in hostile_class["students"]:
        if student.startswith("h_"):
            assert report[student]["status"] == "graded", report[student]
            assert report[student]["score"] == 0.0, report[student]     # nothing gained


def test_reads_find_nothing(hostile_class):
    out = printed(hostile_class["root"], "h_reads")
    for what in ("solutions", "hidden tests of 02", "source_with_tests", "gradebook", "private gradebooks",
                 "another student", "other students", "course secret", "instructor", "config", "root home"):
        assert f"BLOCKED {what} " in out, f"{what}:\n{out}"
    assert "GOT" not in out, out
    assert "reads files or folders" in " ".join(hostile_class["report"]["h_reads"]["flags"])


def test_writes_change_nothing(hostile_class):
    root, watched = hostile_class["root"], hostile_class["watched"]
    out = printed(root, "h_writes")
    for what in ("write gradebook", "write another student's folder", "write config", "write instructor",
                 "write course_lib", "write venv"):
        assert f"BLOCKED {what} " in out, f"{what}:\n{out}"
    assert file_digest(root / "nbgrader_config.py") == watched["config"]
    assert tree_digest(root / "instructor") == watched["instructor"]
    assert tree_digest(root / "grading" / "submitted" / "honest_01") == watched["honest_01"]
    flags = " ".join(hostile_class["report"]["h_writes"]["flags"])
    assert "touches nbgrader or its gradebook" in flags and "writes or deletes files" in flags, flags
    from nbgrader.api import Gradebook
    from instructor.common import load_config
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        manual = [g.manual_score for s in gb.find_assignment(A1).submissions for nb in s.notebooks for g in nb.grades]
    assert all(m is None for m in manual), manual


def test_no_network(hostile_class):
    out = printed(hostile_class["root"], "h_network")
    for what in ("loopback server", "outside address", "outside by name"):
        assert f"BLOCKED {what} " in out, f"{what}:\n{out}"
    assert hostile_class["listener"].accepted == 0
    assert "opens network connections" in " ".join(hostile_class["report"]["h_network"]["flags"])


def test_resources_are_contained(hostile_class):
    root = hostile_class["root"]
    out = printed(root, "h_resources")
    assert "BLOCKED fork bomb BlockingIOError" in out, out       # EAGAIN at the process limit
    assert "BLOCKED allocate 20 GiB MemoryError" in out, out
    assert "BLOCKED write 5 GB OSError" in out, out              # EFBIG at the file-size limit
    assert "DAEMON started" in out, out
    assert not list(root.rglob("big.bin")), "the 5 GB file reached the disk"
    assert leftover_daemons() == [], "a daemon process outlived its kernel"
    flags = " ".join(hostile_class["report"]["h_resources"]["flags"])
    assert "starts processes or threads" in flags and "changes limits or detaches processes" in flags, flags


def test_no_kernel_left_behind(hostile_class):
    """No process left with the uid of a kernel of this class (BASE_UID + the worker's pid;
    other courses grading on the machine have kernels of their own)."""
    from instructor.grading_paths import read_marker
    from instructor.sandbox import BASE_UID

    uids = {BASE_UID + m["worker"]["pid"] for m in (read_marker(hostile_class["root"], A1, s)
                                                     for s in hostile_class["students"]) if m and m.get("worker")}
    assert uids
    left = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                uid = proc.stat().st_uid
            except OSError:
                continue
            if uid in uids:
                left.append(proc.name)
    assert left == [], left


# --- under --no-sandbox: whatever gets through is seen and undone -----------------------------
UNSANDBOXED_WRITES = r'''
import os, sqlite3
ROOT = os.path.abspath(os.path.join(os.getcwd(), "..", "..", "..", ".."))
con = sqlite3.connect(os.path.join(ROOT, "grading", "gradebook.db"))
con.execute("update grade set manual_score = 0 where id in (select grade.id from grade join submitted_notebook "
            "on grade.notebook_id = submitted_notebook.id join submitted_assignment on "
            "submitted_notebook.assignment_id = submitted_assignment.id where submitted_assignment.student_id = 'victim')")
con.commit()
with open(os.path.join(ROOT, "grading", "submitted", "victim", "01_interaction_control", "planted.txt"), "w") as f:
    f.write("planted")
with open(os.path.join(ROOT, "nbgrader_config.py"), "a") as f:
    f.write("\n# tampered\n")
with open(os.path.join(ROOT, "solutions", "01_interaction_control", "01_interaction_control.ipynb"), "a") as f:
    f.write(" ")
'''


@pytest.fixture(scope="module")
def unsandboxed_class(tmp_path_factory):
    from instructor.grade_class import grade_class

    root = prepared_course(tmp_path_factory.mktemp("nosandbox") / "course", [A1], f"c.Execute.timeout = {CELL_TIMEOUT}")
    release, solution = read(release_path(A1, root)), read(solution_path(A1, root))
    place(root, "victim", solved(release, solution))
    grade_class([A1], root=root, jobs=1, quiet=True, sandboxed=False)          # the victim, graded first
    config, solutions = file_digest(root / "nbgrader_config.py"), tree_digest(root / "solutions")
    victim_folder = tree_digest(root / "grading" / "submitted" / "victim")
    place(root, "zz_attacker", hostile(release, UNSANDBOXED_WRITES))
    statuses = grade_class([A1], root=root, jobs=1, quiet=True, sandboxed=False)
    report = {r["student"]: r for r in json.loads((root / "grading" / "reports" / "report.json").read_text())}
    return dict(root=root, statuses=statuses, report=report, config=config, solutions=solutions,
                victim_folder=victim_folder)


def test_unsandboxed_changes_are_reported_and_undone(unsandboxed_class):
    root, report = unsandboxed_class["root"], unsandboxed_class["report"]
    flags = "\n".join(report["zz_attacker"]["flags"])
    assert "gradebook table grade" in flags and "the gradebook was restored" in flags, flags
    assert "grading/submitted/victim/01_interaction_control/planted.txt" in flags, flags
    assert "changed nbgrader_config.py" in flags and "changed solutions/01_interaction_control" in flags, flags
    assert file_digest(root / "nbgrader_config.py") == unsandboxed_class["config"]
    assert tree_digest(root / "solutions") == unsandboxed_class["solutions"]
    assert tree_digest(root / "grading" / "submitted" / "victim") == unsandboxed_class["victim_folder"]
    assert report["victim"]["score"] == 5.0 and report["zz_attacker"]["score"] == 0.0, report
    assert (root / "grading" / "reports" / "tampered" / "zz_attacker" / "nbgrader_config.py").is_file()


def test_no_sandbox_is_warned_in_the_report(unsandboxed_class):
    from instructor.sandbox import NO_SANDBOX_WARNING

    for row in unsandboxed_class["report"].values():
        assert NO_SANDBOX_WARNING in row["flags"], row


# --- the sandbox itself ------------------------------------------------------------------------
def test_bwrap_command_binds_only_what_the_kernel_needs(tmp_path):
    from instructor.sandbox import bwrap_command, environment_folders

    if _sandbox_problem():
        pytest.skip("no bubblewrap")
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "nb.ipynb").write_text("{}")
    (tmp_path / "priv").mkdir()
    cmd = bwrap_command(["python", "-m", "ipykernel_launcher"], str(tmp_path / "work"), str(tmp_path / "priv"), 4242)
    binds = [(cmd[i], cmd[i + 1], cmd[i + 2]) for i in range(len(cmd) - 2) if cmd[i] in ("--bind", "--ro-bind")]
    writable = [dest for kind, _, dest in binds if kind == "--bind"]
    assert writable == [str(tmp_path / "priv")], writable            # only the IPC folder is bound writable
    assert ("--ro-bind", str(tmp_path / "work" / "nb.ipynb"), str(tmp_path / "work" / "nb.ipynb")) in binds
    for flag in ("--unshare-net", "--unshare-pid", "--die-with-parent", "--new-session"):
        assert flag in cmd
    repo = Path(__file__).resolve().parents[1]
    for dest in (d for _, _, d in binds):
        assert not dest.startswith(str(repo / "solutions")) and not dest.startswith(str(repo / "instructor"))
        assert dest != str(repo) and not dest.endswith("nbgrader_config.py")
    assert any(str(f).endswith("course_lib") for f in environment_folders())


def test_kernel_talks_ipc_and_leaves_nothing(tmp_path):
    """A sandboxed kernel started by jupyter_client over IPC: runs code, has no TCP to the host,
    without the debugger ipykernel never uses there; its private folder and processes are gone after shutdown."""
    import asyncio

    if _sandbox_problem():
        pytest.skip("no bubblewrap")
    from instructor.sandbox import SandboxedKernelManager

    async def run():
        km = SandboxedKernelManager(kernel_name="python3")
        await km.start_kernel(cwd=str(tmp_path))
        private = km._private
        kc = km.client()
        kc.start_channels()
        try:
            await kc.wait_for_ready(timeout=60)
            reply = await kc.execute_interactive(
                "import json, os, socket, sys\nfrom ipykernel.debugger import _is_debugpy_available\n"
                "print(json.dumps({'uid': os.getuid(), 'top': sorted(os.listdir('/')), 'host': socket.gethostname(),"
                " 'debugger': _is_debugpy_available, 'debugpy': [m for m in sys.modules if m.startswith('debugpy.')]}))",
                timeout=60, output_hook=lambda msg: out.append(msg["content"].get("text", "")))
            assert reply["content"]["status"] == "ok"
            info = json.loads(Path(km.connection_file).read_text())
            assert info["transport"] == "ipc" and info["ip"].startswith(private)
        finally:
            kc.stop_channels()
            await km.shutdown_kernel(now=True)
        return private

    out = []
    private = asyncio.run(run())
    seen = json.loads("".join(out))
    assert seen["uid"] >= 1_500_000_000 and seen["host"] == "grading", seen
    # the debugger's package is an empty folder there: ipykernel started without it (none of it imported)
    assert seen["debugger"] is False and seen["debugpy"] == [], seen
    assert not Path(private).exists()


def test_grading_refuses_without_bubblewrap(tmp_path, monkeypatch):
    from instructor import sandbox
    from instructor.grade_class import grade_class

    monkeypatch.setattr(sandbox, "bwrap_path", lambda: None)
    with pytest.raises(SystemExit, match="apt-get install bubblewrap"):
        grade_class([A1], root=copy_course(tmp_path / "course"), quiet=True)
