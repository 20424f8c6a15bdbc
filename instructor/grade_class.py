"""Autograde a whole class in parallel, on every core, and write the instructor report.

    python instructor/grade_class.py 01_interaction_control            # the recommended autograde
    python instructor/grade_class.py 01_interaction_control 02_jacobian_transpose --jobs 4
    python instructor/grade_class.py 01_interaction_control --student alice --force

Gives exactly the gradebook that serial `nbgrader autograde NN` gives, in a fraction
of the time:

1. the parent makes sure the gradebook knows the assignment (generate_assignment
   on a fresh clone) and every submitting student, then takes a snapshot of it;
2. `--jobs` worker processes (default: every core this process may use), each
   importing nbgrader once, grade one student at a time: a copy of the snapshot
   becomes the student's PRIVATE gradebook and the worker runs nbgrader's
   `autograde NN --student S --force` (its API, i.e. what the CLI runs) against
   it. It writes only that student's own folder grading/autograded/S/NN/ and its
   private gradebook, so no two graders ever write one sqlite file; each worker
   runs in a session of its own, with a wall-clock limit per student
   (`--student-timeout`), so a kernel that loops, kills its parent or its process
   group stops only that student (a fresh worker takes over);
3. the parent merges the student's rows (submission timestamp, per notebook the
   late penalty, per graded cell auto_score and needs_manual_grade, per answer
   cell the auto_comment) from the private gradebook into the main one, one
   student at a time, with nbgrader's Gradebook API (update_or_create_*, find_*).
   Merging sets values, so doing it twice changes nothing; manual grades already in
   the main gradebook are kept, as nbgrader keeps them;
4. after each merge it records grading/.grade_class/NN/S.json (the hash of the
   submission and the status). A run that crashed or was killed is simply started
   again: students whose current submission was graded are skipped (`--force`
   regrades them), the others (new, changed, FAILED or never finished) are graded,
   and nothing is lost or counted twice. Workers die with the command (Linux
   PR_SET_PDEATHSIG), so a killed run leaves no orphan grader behind;
5. at the end it writes the instructor report (instructor/report.py):
   grading/reports/report.csv and report.json, and NN_autograde.csv as
   instructor/autograde.py does.

Progress goes to stdout: students done, failures, elapsed time and time left.
Exit status: 0 when every submission was graded (--strict: and nothing flagged),
1 otherwise.
"""

from __future__ import annotations

import argparse
import fcntl
import hashlib
import json
import os
import select
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT, check_assignments, grading_dir, load_config, nbgrader_api, submitted_students

#: Environment variable for the tests: a worker for this student raises (a simulated crash).
CRASH_ENV = "COURSE_GRADE_CLASS_CRASH_STUDENT"


def cpu_count() -> int:
    """The cores this process may run on (sched_getaffinity honours taskset/cgroups)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def state_dir(root: Path, assignment: str) -> Path:
    return grading_dir(root) / ".grade_class" / assignment


def log_path(root: Path, assignment: str, student: str) -> Path:
    return grading_dir(root) / "reports" / "logs" / assignment / f"{student}.log"


def submission_hash(root: Path, assignment: str, student: str) -> str:
    digest = hashlib.sha256()
    folder = grading_dir(root) / "submitted" / student / assignment
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _db_path(db_url: str) -> Path:
    assert db_url.startswith("sqlite:///"), f"only sqlite gradebooks are supported, got {db_url}"
    return Path(db_url[len("sqlite:///"):])


def snapshot(db_url: str, dest: Path) -> Path:
    """A consistent copy of the gradebook (sqlite's backup API, safe while it is open)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    if dest.exists():
        dest.unlink()
    src = sqlite3.connect(str(_db_path(db_url)))
    try:
        out = sqlite3.connect(str(dest))
        with out:
            src.backup(out)
        out.close()
    finally:
        src.close()
    return dest


def prepare(assignment: str, students, root: Path, api) -> None:
    """The main gradebook knows the assignment and every student (before the snapshot)."""
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(api.coursedir.db_url) as gb:
        try:
            gb.find_assignment(assignment)
            known = True
        except MissingEntry:
            known = False
    if not known:
        print(f"{assignment} is not in the gradebook yet: running generate_assignment first", flush=True)
        result = api.generate_assignment(assignment, force=True, create=True)
        if not result["success"]:
            raise SystemExit(result.get("log", "") + result.get("error", ""))
    with Gradebook(api.coursedir.db_url) as gb:
        for student in students:
            try:
                gb.find_student(student)
            except MissingEntry:
                gb.add_student(student)


@dataclass
class WorkerResult:
    student: str
    returncode: int
    seconds: float
    private_db: Path
    log: Path
    timed_out: bool = False


def _die_with_parent():
    """In the worker (Linux): get SIGKILL when the grading command dies, so that a killed
    or crashed run leaves no orphan grader writing a student's folder."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except Exception:
        pass


class Worker:
    """A long-lived grading process: nbgrader is imported once, then it grades one student
    after the other (`nbgrader autograde NN --student S --force` through nbgrader's API,
    with the db_url of that student's private gradebook). It runs in a session of its
    own and dies with this process. If a notebook kills it (its kernel's parent) or it
    hangs past the time limit, that student FAILED and a fresh worker takes over."""

    def __init__(self, root: Path):
        self.root, self.proc = Path(root), None

    def _start(self):
        env = dict(os.environ)
        env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", str(self.root)], cwd=str(self.root),
            env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            bufsize=1, start_new_session=True, preexec_fn=_die_with_parent)

    def _kill(self):
        if self.proc is None:
            return None
        try:   # the worker and whatever it started (the kernel): nothing outlives it
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.wait()
        code, self.proc = self.proc.returncode, None
        return code

    def grade(self, request: list, timeout: float):
        """(returncode, timed_out): 0 graded, 1 nbgrader failed, other: the worker died."""
        for attempt in (1, 2):
            if self.proc is None or self.proc.poll() is not None:
                self._kill()
                self._start()
            try:
                self.proc.stdin.write(json.dumps(request) + "\n")
                self.proc.stdin.flush()
                break
            except (BrokenPipeError, OSError):
                self._kill()
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self._kill()
            return -signal.SIGKILL, True
        line = self.proc.stdout.readline()
        if not line:                     # the worker died while grading
            code = self._kill()
            return (code if code not in (0, None) else -signal.SIGKILL), False
        return int(json.loads(line)["returncode"]), False

    def stop(self):
        if self.proc is not None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                pass
            self._kill()


def worker_main(root: Path) -> int:
    """The worker's loop (`grade_class.py --worker ROOT`): one JSON request per line on
    stdin, [assignment, student, private_db, log]; one JSON reply per line on stdout."""
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)                 # whatever else is printed must not mix with the replies
    sys.stdout = sys.stderr
    for line in sys.stdin:
        assignment, student, private, log = json.loads(line)
        if os.environ.get(CRASH_ENV) == student:   # the tests' simulated crash of a worker
            raise RuntimeError("simulated grader crash")
        config = load_config(root)
        config.CourseDirectory.db_url = f"sqlite:///{private}"
        result = nbgrader_api(root, config).autograde(assignment, student, force=True, create=True)
        Path(log).write_text(result.get("log", "") + (result.get("error", "") or ""))
        reply.write(json.dumps({"returncode": 0 if result["success"] else 1}) + "\n")
    return 0


_WORKERS = threading.local()


def grade_student(assignment: str, student: str, root: Path, snapshot_db: Path, timeout: float,
                  workers: list) -> WorkerResult:
    """Grade one student in this thread's worker, against a private copy of the gradebook."""
    work = state_dir(root, assignment) / "work"
    private = work / f"{student}.db"
    shutil.copyfile(snapshot_db, private)
    log = log_path(root, assignment, student)
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("")
    worker = getattr(_WORKERS, "worker", None)
    if worker is None or worker.root != Path(root):
        worker = _WORKERS.worker = Worker(root)
        workers.append(worker)
    start = time.monotonic()
    code, timed_out = worker.grade([assignment, student, str(private), str(log)], timeout)
    return WorkerResult(student, code, time.monotonic() - start, private, log, timed_out)


def merge(assignment: str, student: str, private_db: Path, main_url: str) -> bool:
    """Copy one student's autograde results from the private gradebook into the main one.

    Idempotent: it sets values (never adds), so merging twice gives the same gradebook.
    Returns False if the private gradebook holds no submission of this student.
    """
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(f"sqlite:///{private_db}") as private:
        try:
            theirs = private.find_submission(assignment, student)
        except MissingEntry:
            return False
        rows = {
            "timestamp": theirs.timestamp,
            "notebooks": {nb.name: {
                "late_submission_penalty": nb.late_submission_penalty,
                "grades": {g.name: (g.auto_score, g.needs_manual_grade) for g in nb.grades},
                "comments": {c.name: c.auto_comment for c in nb.comments},
            } for nb in theirs.notebooks},
        }
    with Gradebook(main_url) as gb:
        gb.update_or_create_submission(assignment, student, timestamp=rows["timestamp"]) \
            if rows["timestamp"] is not None else gb.update_or_create_submission(assignment, student)
        for nb_name, data in rows["notebooks"].items():
            notebook = gb.find_submission_notebook(nb_name, assignment, student)
            notebook.late_submission_penalty = data["late_submission_penalty"]
            for name, (auto_score, needs_manual) in data["grades"].items():
                grade = gb.find_grade(name, nb_name, assignment, student)
                grade.auto_score, grade.needs_manual_grade = auto_score, needs_manual
            for name, auto_comment in data["comments"].items():
                gb.find_comment(name, nb_name, assignment, student).auto_comment = auto_comment
        gb.db.commit()
    return True


def course_lib_files() -> dict[Path, bytes]:
    """The source files of the course_lib the kernels import (a student's code could
    rewrite them on disk, e.g. the checks, for itself and every later student)."""
    import importlib.util

    spec = importlib.util.find_spec("course_lib")
    if spec is None or not spec.submodule_search_locations:
        return {}
    folder = Path(list(spec.submodule_search_locations)[0])
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and p.suffix in (".py", ".xml")}


def changed_files(originals: dict[Path, bytes]) -> list[str]:
    """The course_lib files whose content differs from `originals` (names). Only reported,
    never written back: the instructor decides (someone may be editing course_lib)."""
    changed = []
    for path, content in originals.items():
        try:
            same = path.read_bytes() == content
        except OSError:
            same = False
        if not same:
            changed.append(path.name)
    return changed


def failure_reason(result: WorkerResult) -> str:
    """Why nbgrader could not grade this student (from its log), or '' if it did."""
    text = result.log.read_text(errors="replace") if result.log.is_file() else ""
    if result.timed_out:
        return f"FAILED: grading took longer than the limit ({result.seconds:.0f} s); the worker was stopped"
    if "DeadKernelError" in text or "Kernel died" in text or "kernel died" in text:
        return "FAILED: the kernel died (the notebook stops or kills its own process)"
    if result.returncode and result.returncode < 0:
        return f"FAILED: the grader process was killed (signal {-result.returncode}), e.g. by the student's code"
    if result.returncode:
        errors = [line for line in text.splitlines() if "ERROR" in line or "Error" in line]
        return "FAILED: " + (errors[-1] if errors else f"nbgrader exited with status {result.returncode}")[:200]
    return ""


def _fmt_time(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60} min {seconds % 60:02d} s" if seconds >= 60 else f"{seconds} s"


def grade_class(assignments, students=(), root: Path = ROOT, jobs: int | None = None, force=False,
                student_timeout: float | None = None, quiet=False, report=True) -> dict[str, dict[str, str]]:
    """Grade every (assignment, student) in parallel; return {assignment: {student: status}}."""
    from instructor.common import use_venv_tools

    use_venv_tools()
    root = Path(root).resolve()
    lock_path = grading_dir(root) / ".grade_class" / "lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "w") as lock:
        try:   # one run at a time merges into a gradebook
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SystemExit("another instructor/grade_class.py run is grading this course; wait for it") from None
        return _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, report)


def _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, report):
    jobs = jobs or cpu_count()
    config = load_config(root)
    api = nbgrader_api(root, config)
    main_url = api.coursedir.db_url
    if student_timeout is None:   # generous: several cells may each run up to the cell timeout
        student_timeout = max(600.0, 10.0 * float(config.Execute.get("timeout", 60) or 60))
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))

    tasks, statuses = [], {}
    for assignment in check_assignments(list(assignments), root):
        who = list(students) or submitted_students(assignment, root)
        statuses[assignment] = {}
        if not who:
            say(f"{assignment}: no submissions in grading/submitted/*/{assignment}/")
            continue
        prepare(assignment, who, root, api)
        state = state_dir(root, assignment)
        (state / "work").mkdir(parents=True, exist_ok=True)
        todo = []
        for student in who:
            marker = state / f"{student}.json"
            digest = submission_hash(root, assignment, student)
            if not force and marker.is_file():
                try:
                    done = json.loads(marker.read_text())
                    if done.get("submission") == digest and not done.get("status", "").startswith("FAILED"):
                        statuses[assignment][student] = done.get("status", "graded")
                        continue
                except ValueError:
                    pass
            todo.append((student, digest))
        if len(todo) < len(who):
            say(f"{assignment}: {len(who) - len(todo)} student(s) already graded, skipped (--force regrades them)")
        snap = snapshot(main_url, state / "work" / "snapshot.db")
        tasks += [(assignment, student, digest, snap) for student, digest in todo]

    total, done, failed = len(tasks), 0, 0
    originals = course_lib_files()
    start = time.monotonic()
    if total:
        say(f"grading {total} submission(s) with {min(jobs, total)} worker(s) ({cpu_count()} core(s) available)")
    workers: list[Worker] = []
    with ThreadPoolExecutor(max_workers=max(1, min(jobs, total or 1))) as pool:
        futures = {pool.submit(grade_student, a, s, root, snap, student_timeout, workers): (a, s, digest)
                   for a, s, digest, snap in tasks}
        for future in as_completed(futures):
            assignment, student, digest = futures[future]
            result = future.result()
            status = failure_reason(result)
            merged = merge(assignment, student, result.private_db, main_url)
            if not merged and not status:
                status = "FAILED: nbgrader recorded no submission"
            status = status or "graded"
            statuses[assignment][student] = status
            files_changed = changed_files(originals)
            if files_changed:   # report each change once, with the student(s) graded at that moment
                say(f"WARNING: course_lib files changed on disk while grading {student}: {files_changed}; "
                    "check them (git diff course_lib/) and regrade the students graded meanwhile with --force")
                originals = course_lib_files()
            (state_dir(root, assignment) / f"{student}.json").write_text(json.dumps(
                {"submission": digest, "status": status, "seconds": round(result.seconds, 2),
                 "returncode": result.returncode, "timed_out": result.timed_out,
                 "files_changed": files_changed}))
            try:
                result.private_db.unlink()
            except FileNotFoundError:
                pass
            done += 1
            failed += status.startswith("FAILED")
            elapsed = time.monotonic() - start
            left = elapsed / done * (total - done)
            say(f"[{done}/{total}] {assignment} {student}: {status} ({result.seconds:.1f} s) - "
                f"elapsed {_fmt_time(elapsed)}, about {_fmt_time(left)} left"
                + (f", {failed} failed" if failed else ""))
        for worker in workers:
            worker.stop()
    if total:
        say(f"graded {total} submission(s) in {_fmt_time(time.monotonic() - start)}")
    if report:
        from instructor.report import build_report, write_reports
        rows = build_report((), root=root)
        paths = write_reports(rows, root=root)
        if not quiet:
            flagged = [r for r in rows if r["flags"]]
            say(f"report: {', '.join(str(p.relative_to(root)) for p in paths)}; "
                f"{len(flagged)} submission(s) flagged for review")
    return statuses


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--worker"]:
        return worker_main(Path(argv[1]))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignments", nargs="*", help="assignment folders (default: all)")
    parser.add_argument("--student", action="append", default=[], help="only this student (repeatable)")
    parser.add_argument("--jobs", "-j", type=int, default=None, help=f"parallel workers (default: {cpu_count()})")
    parser.add_argument("--force", action="store_true", help="regrade students already graded")
    parser.add_argument("--student-timeout", type=float, default=None,
                        help="stop grading one student after this many seconds (default: 10 x the cell timeout)")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a submission is flagged for review")
    args = parser.parse_args(argv)
    statuses = grade_class(args.assignments, args.student, jobs=args.jobs, force=args.force,
                           student_timeout=args.student_timeout)
    failed = [s for per in statuses.values() for s in per.values() if s.startswith("FAILED")]
    flagged = False
    if args.strict:
        from instructor.report import build_report
        flagged = any(r["flags"] for r in build_report(list(statuses)))
    return 1 if failed or flagged else 0


if __name__ == "__main__":
    sys.exit(main())
