"""Autograde a whole class in parallel, on every core, and write the instructor report.

    python instructor/grade_class.py 01_interaction_control            # the recommended autograde
    python instructor/grade_class.py 01_interaction_control 02_jacobian_transpose --jobs 4
    python instructor/grade_class.py 01_interaction_control --student alice --force
    python instructor/grade_class.py 02_jacobian_transpose --clear-manual   # resubmissions: auto scores count

Gives exactly the gradebook that serial `nbgrader autograde NN` gives, in a fraction
of the time, in four steps (the functions `plan`, `grade`, `record`, `report`):

1. plan: the parent makes sure the gradebook knows the assignment (generate_assignment
   on a fresh clone) and every submitting student, writes term.toml's due dates and
   extensions into it (instructor/term.py), refuses to grade an assignment whose
   solutions/NN changed since the gradebook's version was generated (run
   instructor/regenerate.py NN first), takes a snapshot of it, and lists who needs
   grading: everyone but the students whose current submission was graded against the
   current version of the assignment and their current deadline (`--force`: everyone;
   a resubmission, a changed test or points, a changed due date are each said), each
   with that student's grading seed (instructor/seeds.py). `--clear-manual` first
   removes the manual grades given to an earlier submission than the one graded;
2. grade: `--jobs` worker processes (default: every core this process may use), each
   importing nbgrader once, grade one student at a time: a copy of the snapshot
   becomes the student's PRIVATE gradebook and the worker runs nbgrader's
   `autograde NN --student S --force` (its API, i.e. what the CLI runs) against it,
   with COURSE_GRADING_SEED set to the student's seed for that run only (the kernel
   inherits it; neither worker nor kernel ever sees the course secret). It writes only
   that student's folder grading/autograded/S/NN/ and its private gradebook, so no two
   graders ever write one sqlite file. Each worker runs in a session of its own, with a
   wall-clock limit per student (`--student-timeout`), so a kernel that loops, kills
   its parent or its process group stops only that student (a fresh worker takes over).
   Workers die with the command (Linux PR_SET_PDEATHSIG): a killed run leaves no
   orphan grader behind;
3. record: the parent merges the student's rows (submission timestamp, per notebook
   the late penalty, per graded cell auto_score and needs_manual_grade, per answer
   cell the auto_comment) from the private gradebook into the main one, one student
   at a time, with nbgrader's Gradebook API (update_or_create_*, find_*). Merging sets
   values, so doing it twice changes nothing; manual grades already in the main
   gradebook are kept, as nbgrader keeps them. Then it writes the student's marker
   (hash of the submission, status, which worker graded it and when, the version and
   deadline it was graded against, the earlier submissions and the manual grades given
   to them; the layout is instructor/grading_state.py's). A run that crashed or was
   killed is simply started again: nothing is lost or counted twice. At the end, a
   WARNING lists the manual grades given to an earlier submission that still count
   (keep them with instructor/manual_grade.py, or regrade with --clear-manual);
4. report: the instructor report (instructor/report.py): grading/reports/report.csv
   and report.json, and NN_autograde.csv as instructor/autograde.py writes it.

Progress goes to stdout: students done, failures, elapsed time and time left.
Exit status: 0 when every submission was graded (--strict: and nothing flagged),
1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor import sandbox
from instructor.common import ROOT, check_assignments, ensure_assignment, load_config, nbgrader_api, use_venv_tools
from instructor.grading_state import (FAILED, GRADED, assignment_version, backup_gradebook, check_gradebook, db_file,
                                      clear_stale_manual, copy_db, deadline_of, describe_change, describe_manual,
                                      failure_status, graded_marker, instructor_lock, is_failed, read_log,
                                      read_marker, regrade_reason, stale_manual_notes, submission_hash, submitted_dir,
                                      submitted_students, symlinks_in, unsafe_id, work_dir, write_log, write_marker)
from instructor.integrity import Guard
from instructor.regenerate import generation_problem
from instructor.seeds import course_secret, environment_without_seed, grading_seed, seeded_environment
from instructor.term import sync_due_dates

#: Environment variable for the tests: a worker for this student raises (a simulated crash).
CRASH_ENV = "COURSE_GRADE_CLASS_CRASH_STUDENT"


def cpu_count() -> int:
    """The cores this process may run on (sched_getaffinity honours taskset/cgroups)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)



def snapshot(db_url: str, dest: Path) -> Path:
    """A consistent copy of the gradebook (sqlite's backup API, safe while it is open)."""
    if dest.exists():
        dest.unlink()     # a leftover of a killed run may be anything
    return copy_db(db_file(db_url), dest)


# --- 1. plan: who needs grading --------------------------------------------------------------
@dataclass
class Task:
    """One student's submission of one assignment to grade."""
    assignment: str
    student: str
    submission: str        # hash of the submitted files, recorded in the marker
    snapshot: Path         # the gradebook the student's private copy starts from
    seed: str              # the student's grading seed (never the course secret)
    version: dict | None = None   # the assignment's version it is graded against (grading_state.assignment_version)


def add_students(api, students) -> None:
    """The main gradebook knows every student (before the snapshot is taken)."""
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(api.coursedir.db_url) as gb:
        for student in students:
            try:
                gb.find_student(student)
            except MissingEntry:
                gb.add_student(student)


def refusal(root: Path, assignment: str, student: str) -> str:
    """Why a student's submission is not graded at all ('' if it is): an unsafe id (nbgrader
    would match it as a pattern: `*` grades everyone), symbolic links (nbgrader would copy
    what they point to, e.g. the solutions)."""
    why = unsafe_id(student)
    if why:
        return f"{FAILED}: {why}"
    links = symlinks_in(submitted_dir(root, assignment, student))
    if links:
        return f"{FAILED}: the submission holds symbolic links, which are not graded: {', '.join(links[:5])}"
    return ""


def graded_in_gradebook(api, assignment: str, students) -> set[str]:
    """The students whose submission of `assignment` has grades in the gradebook."""
    from nbgrader.api import Gradebook, MissingEntry

    found = set()
    with Gradebook(api.coursedir.db_url) as gb:
        for student in students:
            try:
                submission = gb.find_submission(assignment, student)
            except MissingEntry:
                continue
            if any(nb.grades for nb in submission.notebooks):
                found.add(student)
    return found


def prepare_assignment(api, assignment: str, students, root: Path) -> dict:
    """Before grading `assignment` (the main gradebook is what every student is graded against): it knows
    the assignment (generate_assignment on a fresh clone) and every student, holds term.toml's due dates
    and extensions (instructor/term.py), and holds the assignment as solutions/NN generates it now: if not
    (a test edited, regenerate.py not run) SystemExit saying what to run. The assignment's version."""
    from nbgrader.api import Gradebook

    ensure_assignment(api, assignment)
    add_students(api, students)
    sync_due_dates(api.coursedir.db_url, assignment, list(students), root)
    problem = generation_problem(assignment, root, api.coursedir.db_url)
    if problem:
        raise SystemExit(problem)
    with Gradebook(api.coursedir.db_url) as gb:
        return assignment_version(gb, assignment, root)


def clear_manual_grades(gb, root: Path, assignment: str, student: str, digest: str, say=print) -> list[dict]:
    """--clear-manual for one student (grading_state.clear_stale_manual), said."""
    cleared = clear_stale_manual(gb, root, assignment, student, digest)
    if cleared:
        say(f"{assignment} {student}: cleared the manual grades given to an earlier submission (--clear-manual): "
            f"{describe_manual(cleared)}")
    return cleared


def regrade_messages(assignment: str, why: dict[str, list], version: dict) -> list[str]:
    """What plan says about the students it grades again: {reason: [(student, marker)]} (reasons of
    grading_state.regrade_reason)."""
    lines = []
    if why.get("resubmitted"):
        names = [s for s, _ in why["resubmitted"]]
        lines.append(f"{assignment}: {len(names)} student(s) resubmitted since they were graded: grading the newest "
                     f"submission ({', '.join(names[:10])}{', ...' if len(names) > 10 else ''})")
    earlier: dict[str, list] = {}
    for student, marker in why.get("version", []):
        earlier.setdefault(marker["version"].get("hash"), []).append(marker["version"])
    for versions in earlier.values():
        lines.append(f"{assignment} changed since {len(versions)} student(s) were graded "
                     f"({describe_change(versions[0], version)}): regrading them")
    if why.get("unversioned"):
        lines.append(f"{assignment}: {len(why['unversioned'])} student(s) were graded before the markers recorded "
                     "which version of the assignment (tests, points) they were graded against: regrading them")
    if why.get("deadline"):
        lines.append(f"{assignment}: the due date or late penalty (term.toml) of {len(why['deadline'])} student(s) "
                     "changed since they were graded: regrading them")
    return lines


def plan(assignments, students, root: Path, api, force=False, say=print, clear_manual=False):
    """(tasks, statuses): what to grade, and the recorded status of the students skipped
    because their current submission was graded already against the current version of the
    assignment and their current deadline (a marker whose grades are missing from the gradebook
    is not believed: that student is graded again), or refused (unsafe id, symbolic links:
    `refusal`). Who is graded again, and why, is said. `clear_manual`: the manual grades given to
    an earlier submission are removed first, and those students regraded."""
    from nbgrader.api import Gradebook

    secret = course_secret(root)
    tasks, statuses = [], {}
    for assignment in check_assignments(list(assignments), root):
        who = list(students) or submitted_students(assignment, root)
        statuses[assignment] = {}
        if not who:
            say(f"{assignment}: no submissions in grading/submitted/*/{assignment}/")
            continue
        usable = []
        for student in who:
            why = refusal(root, assignment, student)
            if why:
                statuses[assignment][student] = why
                say(f"{assignment} {student!r}: {why}")
                if not unsafe_id(student):
                    write_marker(root, assignment, student, {"submission": "", "status": why})
            else:
                usable.append(student)
        if not usable:
            continue
        version = prepare_assignment(api, assignment, usable, root)
        in_gradebook = graded_in_gradebook(api, assignment, usable)
        todo, distrusted, reasons = [], [], {}
        with Gradebook(api.coursedir.db_url) as gb:
            for student in usable:
                digest, marker = submission_hash(root, assignment, student), read_marker(root, assignment, student)
                reason = regrade_reason(marker, digest, version, deadline_of(gb, assignment, student, root))
                cleared = clear_manual_grades(gb, root, assignment, student, digest, say) if clear_manual else []
                if not force and not reason and not cleared:
                    if student in in_gradebook:
                        statuses[assignment][student] = marker.get("status", GRADED)
                        continue
                    distrusted.append(student)
                if reason:
                    reasons.setdefault(reason, []).append((student, marker))
                todo.append((student, digest))
        if distrusted:
            say(f"WARNING: {assignment}: {len(distrusted)} student(s) marked as graded have no grades in the "
                f"gradebook (was it replaced or deleted?); grading them again: {', '.join(distrusted[:10])}")
        if not force:
            for line in regrade_messages(assignment, reasons, version):
                say(line)
        if len(todo) < len(usable):
            say(f"{assignment}: {len(usable) - len(todo)} student(s) already graded, skipped (--force regrades them)")
        snap = snapshot(api.coursedir.db_url, work_dir(root, assignment) / "snapshot.db")
        tasks += [Task(assignment, student, digest, snap, grading_seed(secret, student, assignment), version)
                  for student, digest in todo]
    return tasks, statuses


# --- 2. grade: the workers --------------------------------------------------------------------
@dataclass
class WorkerResult:
    student: str
    returncode: int
    seconds: float
    private_db: Path
    timed_out: bool = False
    worker: dict | None = None     # the worker's own account: pid, started, finished (epoch seconds)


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
        env = environment_without_seed()     # a seed comes with each request, for that student only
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

    def grade(self, request: dict, timeout: float) -> dict:
        """The worker's reply: {"returncode": 0 graded, 1 nbgrader failed, other: the worker
        died, "timed_out": bool, and from a worker that finished: "pid", "started", "finished"}."""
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
            return {"returncode": -signal.SIGKILL, "timed_out": True}
        line = self.proc.stdout.readline()
        if not line:                     # the worker died while grading
            code = self._kill()
            return {"returncode": code if code not in (0, None) else -signal.SIGKILL, "timed_out": False}
        return {**json.loads(line), "timed_out": False}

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
    stdin, {assignment, student, private_db, seed}; one JSON reply per line on stdout."""
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)                 # whatever else is printed must not mix with the replies
    sys.stdout = sys.stderr
    for line in sys.stdin:
        request = json.loads(line)
        assignment, student = request["assignment"], request["student"]
        if os.environ.get(CRASH_ENV) == student:   # the tests' simulated crash of a worker
            raise RuntimeError("simulated grader crash")
        config = load_config(root)
        config.CourseDirectory.db_url = f"sqlite:///{request['private_db']}"
        started = time.time()
        with seeded_environment(request["seed"]):     # inherited by this student's kernel only
            result = nbgrader_api(root, config).autograde(assignment, student, force=True, create=True)
        finished = time.time()
        write_log(root, assignment, student, result.get("log", "") + (result.get("error", "") or ""))
        reply.write(json.dumps({"returncode": 0 if result["success"] else 1, "pid": os.getpid(),
                                "started": started, "finished": finished}) + "\n")
    return 0


_WORKERS = threading.local()
#: (assignment, student) being graded right now, for naming who else may have changed something.
IN_FLIGHT: set = set()
_IN_FLIGHT_LOCK = threading.Lock()


def grade_student(task: Task, root: Path, timeout: float, workers: list) -> WorkerResult:
    """Grade one student in this thread's worker, against a private copy of the gradebook."""
    with _IN_FLIGHT_LOCK:
        IN_FLIGHT.add((task.assignment, task.student))
    try:
        return _grade_student(task, root, timeout, workers)
    except BaseException:
        with _IN_FLIGHT_LOCK:
            IN_FLIGHT.discard((task.assignment, task.student))
        raise


def _grade_student(task: Task, root: Path, timeout: float, workers: list) -> WorkerResult:
    private = work_dir(root, task.assignment) / f"{task.student}.db"
    shutil.copyfile(task.snapshot, private)
    write_log(root, task.assignment, task.student, "")
    worker = getattr(_WORKERS, "worker", None)
    if worker is None or worker.root != Path(root):
        worker = _WORKERS.worker = Worker(root)
        workers.append(worker)
    start = time.monotonic()
    reply = worker.grade({"assignment": task.assignment, "student": task.student, "private_db": str(private),
                          "seed": task.seed}, timeout)
    return WorkerResult(task.student, int(reply["returncode"]), time.monotonic() - start, private,
                        reply["timed_out"], {k: reply[k] for k in ("pid", "started", "finished") if k in reply}
                        or None)


def grade(tasks, root: Path, jobs: int, timeout: float):
    """Grade the tasks on `jobs` workers; yield (task, WorkerResult) as each one finishes."""
    workers: list[Worker] = []
    with ThreadPoolExecutor(max_workers=max(1, min(jobs, len(tasks) or 1))) as pool:
        futures = {pool.submit(grade_student, task, root, timeout, workers): task for task in tasks}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            for worker in workers:
                worker.stop()


# --- 3. record: merge into the gradebook, write the marker --------------------------------------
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
            "extension": theirs.extension,   # term.toml's, written by CourseLatePenalty into the private copy
            "notebooks": {nb.name: {
                "late_submission_penalty": nb.late_submission_penalty,
                "grades": {g.name: (g.auto_score, g.needs_manual_grade) for g in nb.grades},
                "comments": {c.name: c.auto_comment for c in nb.comments},
            } for nb in theirs.notebooks},
        }
    with Gradebook(main_url) as gb:
        gb.update_or_create_student(student)   # the private copy may know a student the main one does not
        gb.update_or_create_submission(assignment, student, extension=rows["extension"],
                                       **({"timestamp": rows["timestamp"]} if rows["timestamp"] is not None else {}))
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


class CourseLibWatch:
    """course_lib's files as they were when last looked at: `changes()` names what changed since."""

    def __init__(self):
        self.files = course_lib_files()

    def changes(self) -> list[str]:
        changed = changed_files(self.files)
        if changed:   # each change is reported once, with the student(s) graded at that moment
            self.files = course_lib_files()
        return changed


def write_graded_marker(root: Path, assignment: str, student: str, fields: dict, version: dict | None,
                        db_url: str) -> dict:
    """After the student's grades were merged into the gradebook at `db_url`: write the marker
    (grading_state.graded_marker: `fields` plus when, version, deadline, history, stale manual grades)."""
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        marker = graded_marker(gb, root, assignment, student, fields, version)
    write_marker(root, assignment, student, marker)
    return marker


def stale_manual_warning(db_url: str, root: Path, statuses: dict) -> list[str]:
    """The end-of-run WARNING: every manual grade given to an earlier submission that still counts for the
    students of `statuses` ({assignment: {student: status}}); [] when there is none."""
    from nbgrader.api import Gradebook

    lines = []
    with Gradebook(db_url) as gb:
        for assignment, per in statuses.items():
            for student in per:
                if not unsafe_id(student):
                    lines += [f"  {assignment} {student}: {note}"
                              for note in stale_manual_notes(gb, root, assignment, student)]
    if not lines:
        return []
    return ["WARNING: manual grades given to an earlier submission still count for the newest one "
            "(nbgrader keeps a manual grade over a regrade):"] + lines


def record(task: Task, result: WorkerResult, root: Path, main_url: str, files_changed=(), tampered=(),
           sandboxed: bool = True) -> str:
    """Merge the student's grades into the main gradebook and write the marker; the status."""
    status = failure_status(read_log(root, task.assignment, task.student), result.returncode,
                            result.timed_out, result.seconds)
    if not merge(task.assignment, task.student, result.private_db, main_url) and not status:
        status = f"{FAILED}: nbgrader recorded no submission"
    status = status or GRADED
    write_graded_marker(root, task.assignment, task.student, {
        "submission": task.submission, "status": status, "seconds": round(result.seconds, 2),
        "returncode": result.returncode, "timed_out": result.timed_out, "files_changed": list(files_changed),
        "tampered": list(tampered), "sandboxed": sandboxed, "worker": result.worker}, task.version, main_url)
    try:
        result.private_db.unlink()
    except FileNotFoundError:
        pass
    return status


# --- 4. report ----------------------------------------------------------------------------------
def report(root: Path, say=print) -> list[dict]:
    """The instructor report of every assignment in the gradebook (instructor/report.py)."""
    from instructor.report import build_report, write_reports

    rows = build_report((), root=root)
    paths = write_reports(rows, root=root)
    say(f"report: {', '.join(str(p.relative_to(root)) for p in paths)}; "
        f"{sum(1 for r in rows if r['flags'])} submission(s) flagged for review")
    return rows


# --- the command ----------------------------------------------------------------------------------
def _fmt_time(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60} min {seconds % 60:02d} s" if seconds >= 60 else f"{seconds} s"


def grade_class(assignments, students=(), root: Path = ROOT, jobs: int | None = None, force=False,
                student_timeout: float | None = None, quiet=False, report=True,
                sandboxed: bool = True, clear_manual: bool = False) -> dict[str, dict[str, str]]:
    """Grade every (assignment, student) in parallel; return {assignment: {student: status}}.
    `sandboxed=False` (--no-sandbox): the kernels run unconfined, for trusted submissions only.
    `clear_manual` (--clear-manual): remove the manual grades given to an earlier submission (so the
    newest submission's automatic scores count) and regrade those students."""
    use_venv_tools()
    root = Path(root).resolve()
    with instructor_lock(root, "grade_class.py"), sandbox.mode(sandboxed):
        return _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, report, sandboxed,
                            clear_manual)


def _grade_class(assignments, students, root, jobs, force, student_timeout, quiet, write_report, sandboxed=True,
                 clear_manual=False):
    jobs = jobs or cpu_count()
    config = load_config(root)
    check_gradebook(root, db_file(config.CourseDirectory.db_url))
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    if not sandboxed:
        say(f"WARNING: {sandbox.NO_SANDBOX_WARNING}")
    backup_gradebook(root)
    api = nbgrader_api(root, config)
    if student_timeout is None:   # generous: several cells may each run up to the cell timeout
        student_timeout = max(600.0, 10.0 * float(config.Execute.get("timeout", 60) or 60))

    tasks, statuses = plan(assignments, students, root, api, force, say, clear_manual)
    total, done, failed = len(tasks), 0, 0
    watch = CourseLibWatch()
    todo = {(t.assignment, t.student) for t in tasks}
    guard = Guard(root, db_file(api.coursedir.db_url), work_dir(root, tasks[0].assignment) if tasks else
                  work_dir(root, "_"), [(a, s) for a, per in statuses.items() for s in per if (a, s) not in todo])
    start = time.monotonic()
    if total:
        say(f"grading {total} submission(s) with {min(jobs, total)} worker(s) ({cpu_count()} core(s) available)")
    for task, result in grade(tasks, root, jobs, student_timeout):
        files_changed = watch.changes()
        if files_changed:
            say(f"WARNING: course_lib files changed on disk while grading {task.student}: {files_changed}; "
                "check them (git diff course_lib/) and regrade the students graded meanwhile with --force")
        with _IN_FLIGHT_LOCK:
            IN_FLIGHT.discard((task.assignment, task.student))
            others = sorted(s for a, s in IN_FLIGHT)
        tampered = guard.check(task.student)
        if tampered:
            if others:
                tampered = [f"{t} (or by a student graded at the same time: {', '.join(others[:5])})"
                            for t in tampered]
            say(f"WARNING: while grading {task.student}, something that grading must not change was changed "
                f"and undone: {tampered[0]}" + (f" (+{len(tampered) - 1} more)" if len(tampered) > 1 else ""))
        status = statuses[task.assignment][task.student] = record(task, result, root, api.coursedir.db_url,
                                                                  files_changed, tampered, sandboxed)
        guard.accept(task.assignment, task.student)
        done += 1
        failed += is_failed(status)
        elapsed = time.monotonic() - start
        say(f"[{done}/{total}] {task.assignment} {task.student}: {status} ({result.seconds:.1f} s) - "
            f"elapsed {_fmt_time(elapsed)}, about {_fmt_time(elapsed / done * (total - done))} left"
            + (f", {failed} failed" if failed else ""))
    if total:
        say(f"graded {total} submission(s) in {_fmt_time(time.monotonic() - start)}")
    for line in stale_manual_warning(api.coursedir.db_url, root, statuses):
        say(line)
    if write_report:
        report(root, say)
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
    parser.add_argument("--clear-manual", action="store_true",
                        help="remove the manual grades (scores, extra credit, comments) given to an earlier submission "
                             "than the one graded, so its automatic scores count, and regrade those students")
    parser.add_argument("--student-timeout", type=float, default=None,
                        help="stop grading one student after this many seconds (default: 10 x the cell timeout)")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a submission is flagged for review")
    parser.add_argument("--no-sandbox", action="store_true",
                        help="run the kernels without the bubblewrap sandbox: TRUSTED submissions only "
                             "(the report warns for every student)")
    args = parser.parse_args(argv)
    statuses = grade_class(args.assignments, args.student, jobs=args.jobs, force=args.force,
                           student_timeout=args.student_timeout, sandboxed=not args.no_sandbox,
                           clear_manual=args.clear_manual)
    failed = [s for per in statuses.values() for s in per.values() if is_failed(s)]
    flagged = False
    if args.strict:
        from instructor.report import build_report
        flagged = any(r["flags"] for r in build_report(list(statuses)))
    return 1 if failed or flagged else 0


if __name__ == "__main__":
    sys.exit(main())
