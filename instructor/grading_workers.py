"""Step 2 of grading (instructor/grade_class.py): the workers. Each is a long-lived process that
imports nbgrader once and grades one student after the other against that student's private copy
of the gradebook (the student's grading seed is the executor's business: instructor/sandbox.py);
it runs in a session of its own, dies with the grading command and is replaced when a notebook
kills it or hangs past the per-student limit.

    python instructor/grading_workers.py ROOT      one worker (started by `grade`, not by hand)
"""

from __future__ import annotations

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

from instructor.common import load_config, nbgrader_api
from instructor.grading_paths import work_dir, write_log

#: Environment variable for the tests: a worker for this student raises (a simulated crash).
CRASH_ENV = "COURSE_GRADE_CLASS_CRASH_STUDENT"


def cpu_count() -> int:
    """The cores this process may run on (sched_getaffinity honours taskset/cgroups)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass
class Task:
    """One student's submission of one assignment to grade."""
    assignment: str
    student: str
    submission: str        # hash of the submitted files, recorded in the marker
    snapshot: Path         # the gradebook the student's private copy starts from
    version: dict | None = None   # the assignment's version it is graded against (staleness.assignment_version)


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

    def __init__(self, root: Path, start: bool = False):
        self.root, self.proc = Path(root), None
        self.taken = False       # by a grading thread of `grade`
        if start:        # started ahead (`start_workers`): it warms up while the parent plans
            self._start()

    def _start(self):
        env = dict(os.environ)
        env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), str(self.root)], cwd=str(self.root),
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


def warm_up(root: Path) -> None:
    """What every worker's first student would otherwise wait for, done before the first request
    (while the parent plans): nbgrader's and the course's executor's imports (the course's
    nbgrader_config.py, read again for every student), nbgrader's autograde converter, and the
    matplotlib font cache the executor copies into each kernel's private folder. It grades nothing
    and writes nothing (nbgrader_config.py makes grading/ if it is missing)."""
    from nbgrader.converters import Autograde  # noqa: F401

    from instructor import sandbox

    load_config(root)
    sandbox._matplotlib_cache()


def worker_main(root: Path) -> int:
    """The worker's loop (`grading_workers.py ROOT`): one JSON request per line on
    stdin, {assignment, student, private_db}; one JSON reply per line on stdout."""
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)                 # whatever else is printed must not mix with the replies
    sys.stdout = sys.stderr
    warm_up(root)
    for line in sys.stdin:
        request = json.loads(line)
        assignment, student = request["assignment"], request["student"]
        if os.environ.get(CRASH_ENV) == student:   # the tests' simulated crash of a worker
            raise RuntimeError("simulated grader crash")
        config = load_config(root)
        config.CourseDirectory.db_url = f"sqlite:///{request['private_db']}"
        started = time.time()
        result = nbgrader_api(root, config).autograde(assignment, student, force=True, create=True)
        finished = time.time()
        write_log(root, assignment, student, result.get("log", "") + (result.get("error", "") or ""))
        reply.write(json.dumps({"returncode": 0 if result["success"] else 1, "pid": os.getpid(),
                                "started": started, "finished": finished}) + "\n")
    return 0


_WORKERS = threading.local()
#: (assignment, student) being graded right now, for naming who else may have changed something.
IN_FLIGHT: set = set()
IN_FLIGHT_LOCK = threading.Lock()


def grade_student(task: Task, root: Path, timeout: float, workers: list) -> WorkerResult:
    """Grade one student in this thread's worker, against a private copy of the gradebook."""
    with IN_FLIGHT_LOCK:
        IN_FLIGHT.add((task.assignment, task.student))
    try:
        return _grade_student(task, root, timeout, workers)
    except BaseException:
        with IN_FLIGHT_LOCK:
            IN_FLIGHT.discard((task.assignment, task.student))
        raise


def _grade_student(task: Task, root: Path, timeout: float, workers: list) -> WorkerResult:
    private = work_dir(root, task.assignment) / f"{task.student}.db"
    shutil.copyfile(task.snapshot, private)
    write_log(root, task.assignment, task.student, "")
    worker = getattr(_WORKERS, "worker", None)
    if worker is None or worker.root != Path(root):
        with IN_FLIGHT_LOCK:      # one started ahead by `start_workers`, or a new one
            spare = [w for w in workers if w.root == Path(root) and not w.taken]
            if spare:
                worker = spare[0]
            else:
                worker = Worker(root)
                workers.append(worker)
            worker.taken = True
        _WORKERS.worker = worker
    start = time.monotonic()
    reply = worker.grade({"assignment": task.assignment, "student": task.student, "private_db": str(private)},
                         timeout)
    return WorkerResult(task.student, int(reply["returncode"]), time.monotonic() - start, private,
                        reply["timed_out"], {k: reply[k] for k in ("pid", "started", "finished") if k in reply}
                        or None)


def start_workers(root: Path, count: int) -> list[Worker]:
    """`count` workers started now, for `grade` (`started`): each imports nbgrader and warms up
    (`warm_up`) while the caller plans; `grade` stops them, used or not."""
    return [Worker(root, start=True) for _ in range(max(0, count))]


def grade(tasks, root: Path, jobs: int, timeout: float, started=()):
    """Grade the tasks on `jobs` workers (the `started` ones first: `start_workers`); yield
    (task, WorkerResult) as each one finishes. Every worker, used or not, is stopped at the end."""
    workers: list[Worker] = list(started)
    with ThreadPoolExecutor(max_workers=max(1, min(jobs, len(tasks) or 1))) as pool:
        futures = {pool.submit(grade_student, task, root, timeout, workers): task for task in tasks}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            for worker in workers:
                if worker.taken:
                    worker.stop()
                else:             # started ahead but not needed: it holds no student's work
                    worker._kill()


if __name__ == "__main__":
    sys.exit(worker_main(Path(sys.argv[1])))
