"""The grading kernel in a sandbox (bubblewrap): a student's code sees only what it needs.

nbgrader runs every submission in a Jupyter kernel. Here that kernel (not nbgrader:
nbgrader must stay able to write the gradebook) is started inside `bwrap`:

    bwrap --unshare-pid --unshare-net --unshare-ipc --unshare-uts --die-with-parent
          --ro-bind /usr /usr --ro-bind /etc /etc (symlinks /bin, /lib, ... as on the host)
          --ro-bind <python's prefix> --ro-bind <the virtual environment> --ro-bind <course_lib>
          --tmpfs <debugpy's folder> --remount-ro <it> (an empty folder: see UNUSED_IN_GRADING)
          --dev /dev --proc /proc --tmpfs /tmp (size-limited)
          --tmpfs <the notebook's folder> (size-limited, writable; the files nbgrader put there
                                           bound into it read-only)
          --bind <a private folder with the connection file and the kernel's IPC sockets>
          -- python -c <drop to an unprivileged uid, set the limits> python -m ipykernel_launcher -f ...

So the student's code

- sees a read-only view of the environment (the system, Python, the virtual environment,
  course_lib) and its own working folder, which is writable (a size-limited tmpfs: what it
  writes never reaches the disk). Nothing else of the course is there: no solutions/, no
  grading/ (source_with_tests, the gradebook and its private copies, other students'
  folders), no instructor/, no nbgrader_config.py, no .course_secret;
- has no network (its own network namespace, loopback only). The kernel's ZMQ channels use
  IPC transport: unix sockets in the private folder, which nbgrader reaches from outside;
- runs as an unprivileged uid of its own (one per grading process, so a fork bomb of one
  student cannot starve the kernel of another), without capabilities, under the limits of
  `Limits` (address space, processes and threads, file size, CPU time);
- leaves nothing behind: its own PID namespace dies with the kernel (bwrap's init is PID 1
  there, so a daemon that forked away is killed with it), and with the grader
  (--die-with-parent).

nbgrader_config.py installs `SandboxedExecute` as the autograde executor, so every way of
autograding the course (instructor/grade_class.py, instructor/autograde.py, plain
`nbgrader autograde`, the formgrader) runs sandboxed, and seeded: the executor gives the
kernel, and only the kernel, the student's grading seed (instructor/seeds.py). Without
bubblewrap the grading refuses to start and says how to install it (`make sandbox`, or
`apt-get install bubblewrap`). `--no-sandbox`
(or COURSE_NO_SANDBOX=1 for plain nbgrader) grades with nbgrader's ordinary kernel, for
trusted submissions only; the report then says so for every student.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

from jupyter_client.manager import AsyncKernelManager
from jupyter_core.utils import run_sync
from nbgrader.coursedir import CourseDirectory
from nbgrader.preprocessors import Execute
from traitlets import Bool, Integer, Unicode, default

from instructor.seeds import SEED_ENV, course_secret, grading_seed

#: Set to 1 in the grader's environment to grade without the sandbox (trusted submissions only).
NO_SANDBOX_ENV = "COURSE_NO_SANDBOX"
#: What the report says of every student graded without the sandbox.
NO_SANDBOX_WARNING = ("graded WITHOUT the sandbox (--no-sandbox): the student's code ran with the instructor's "
                      "rights; use only for trusted submissions")
INSTALL_HINT = ("bubblewrap (bwrap) is needed to grade in a sandbox. Install it: `make sandbox` (as root on "
                "Debian/Ubuntu it runs `apt-get install bubblewrap`), or your system's package `bubblewrap`. "
                "For trusted submissions only, grade without it: --no-sandbox")
#: First uid of the sandboxed kernels; each grading process uses BASE_UID + its pid.
BASE_UID = 1_500_000_000
#: Environment variables the kernel gets from the grader (everything else is dropped).
KEPT_ENV = ("PATH", "LANG", "LANGUAGE", "TZ", "TERM", "MUJOCO_GL", "PYOPENGL_PLATFORM", "MPLBACKEND",
            "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NBGRADER_EXECUTION",
            SEED_ENV, "PYDEVD_DISABLE_FILE_VALIDATION", "JPY_SESSION_NAME")
KEPT_ENV_PREFIXES = ("LC_",)

GiB, MiB = 1 << 30, 1 << 20


@dataclass(frozen=True)
class Limits:
    """The kernel's resource limits (setrlimit, soft = hard; the tmpfs sizes are bwrap's)."""
    memory: int = 6 * GiB          # RLIMIT_AS of each process: a 20 GiB allocation raises MemoryError
    processes: int = 256           # RLIMIT_NPROC of the kernel's uid: processes and threads
    file_size: int = 256 * MiB     # RLIMIT_FSIZE: a larger write fails (EFBIG)
    cpu_seconds: int = 900         # RLIMIT_CPU of each process: SIGKILL/SIGXCPU beyond
    workdir_size: int = 512 * MiB  # the writable working folder (tmpfs)
    tmp_size: int = 256 * MiB      # /tmp (tmpfs)


# Runs inside the sandbox, as root without any file of the course: set the limits, become
# the kernel's uid (no groups, no capabilities: bwrap set no_new_privs), exec the kernel.
_LAUNCHER = """\
import json, os, resource, sys
cfg = json.loads(sys.argv[1])
for name, value in cfg["rlimits"].items():
    resource.setrlimit(getattr(resource, name), (value, value))
os.setgroups([])
os.setgid(cfg["uid"])
os.setuid(cfg["uid"])
os.umask(0o077)
os.execv(sys.argv[2], sys.argv[2:])
"""


def enabled() -> bool:
    """Whether grading is sandboxed (it is, unless COURSE_NO_SANDBOX=1 is set)."""
    return os.environ.get(NO_SANDBOX_ENV, "") in ("", "0")


@functools.lru_cache(maxsize=None)
def _probe(bwrap: str) -> str:
    """'' if bwrap can build the sandbox on this machine, else why not."""
    try:
        done = subprocess.run([bwrap, "--ro-bind", "/", "/", "--unshare-pid", "--unshare-net", "--dev", "/dev",
                               "--proc", "/proc", "--die-with-parent", "true"],
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return str(exc)
    return "" if done.returncode == 0 else (done.stderr.strip() or f"bwrap exited with {done.returncode}")


def bwrap_path() -> str | None:
    return shutil.which("bwrap")


def problem() -> str:
    """'' if the sandbox can be used here, else a message that says how to fix it."""
    bwrap = bwrap_path()
    if bwrap is None:
        return INSTALL_HINT
    if os.geteuid() != 0:
        return ("grading in the sandbox runs as root (it gives each kernel an unprivileged uid of its own); "
                "run the grading as root, or, for trusted submissions only, with --no-sandbox")
    why = _probe(bwrap)
    return f"bubblewrap cannot build the sandbox here ({why}). {INSTALL_HINT}" if why else ""


def require() -> None:
    """SystemExit with the message of `problem()` when grading cannot be sandboxed."""
    why = problem()
    if why:
        raise SystemExit(why)


@contextlib.contextmanager
def mode(sandboxed: bool = True):
    """Grade sandboxed (SystemExit saying how to install bubblewrap when it cannot be used),
    or, with `sandboxed=False`, not: COURSE_NO_SANDBOX=1 meanwhile (the workers and kernel
    managers read it), and afterwards what was there before."""
    before = os.environ.get(NO_SANDBOX_ENV)
    if sandboxed:
        os.environ.pop(NO_SANDBOX_ENV, None)
        require()
    else:
        os.environ[NO_SANDBOX_ENV] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(NO_SANDBOX_ENV, None)
        else:
            os.environ[NO_SANDBOX_ENV] = before


def course_lib_folder() -> Path | None:
    spec = importlib.util.find_spec("course_lib")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0]).resolve()


def environment_folders() -> list[Path]:
    """What the kernel must be able to read besides the system: Python's installation,
    the virtual environment, course_lib (each once, outermost first)."""
    folders = []
    for path in (sys.base_prefix, sys.prefix, sys.exec_prefix, os.path.realpath(sys.base_prefix),
                 course_lib_folder()):
        if path:
            path = Path(path)
            if not any(path == f or f in path.parents for f in folders):
                folders.append(path)
    # an editable install may look course_lib up through a path of its own
    return [f for f in folders if f.exists() and not str(f).startswith("/usr/")]


#: Packages of the environment that a grading kernel never uses: ipykernel imports its debugger (debugpy) at
#: start, about 0.1 s of every student's grading, for JupyterLab's debugger panel, which nobody opens there
UNUSED_IN_GRADING = ("debugpy",)


@functools.lru_cache(maxsize=None)
def hidden_folders() -> tuple[Path, ...]:
    """The folders of `UNUSED_IN_GRADING` found in the environment (found, not imported): the sandbox shows
    each as an empty read-only folder, so ipykernel starts without its debugger."""
    folders = []
    for name in UNUSED_IN_GRADING:
        spec = importlib.util.find_spec(name)
        for location in (spec.submodule_search_locations or []) if spec else []:
            path = Path(location).resolve()
            if any(path == f or f in path.parents for f in environment_folders()):
                folders.append(path)
    return tuple(folders)


def _system_args() -> list[str]:
    args = ["--ro-bind", "/usr", "/usr", "--ro-bind", "/etc", "/etc"]
    for top in ("/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32"):
        if os.path.islink(top):
            args += ["--symlink", os.readlink(top), top]
        elif os.path.isdir(top):
            args += ["--ro-bind", top, top]
    return args


def _parents(path: str, made: set[str]) -> list[str]:
    """bwrap arguments that create the parent folders of `path` traversable (mode 0755: bwrap
    would make them 0700, which the kernel's uid could not pass)."""
    args = []
    for parent in reversed(Path(path).parents):
        parent = str(parent)
        if parent != "/" and parent not in made:
            made.add(parent)
            args += ["--perms", "0755", "--dir", parent]
    return args


def bwrap_command(kernel_cmd: list[str], cwd: str, private: str, uid: int, limits: Limits = Limits()) -> list[str]:
    """The command that runs `kernel_cmd` in the sandbox, in working folder `cwd` (a fresh
    tmpfs with the files of the host's `cwd` bound in, read-only), with the connection
    file and IPC sockets in `private` (bound read-write)."""
    bwrap = bwrap_path()
    if bwrap is None:
        raise RuntimeError(INSTALL_HINT)
    args = [bwrap, "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try",
            "--die-with-parent", "--new-session", "--hostname", "grading"] + _system_args()
    made: set[str] = set()
    # /tmp first: the environment and the course may live under /tmp (a clone there, as CI may
    # have it), and a tmpfs mounted after them would hide them
    args += ["--dev", "/dev", "--proc", "/proc",
             "--perms", "1777", "--size", str(limits.tmp_size), "--tmpfs", "/tmp",
             "--perms", "1777", "--dir", "/tmp/home"]
    made.add("/tmp")
    for folder in environment_folders():
        args += _parents(str(folder), made) + ["--ro-bind", str(folder), str(folder)]
    for folder in hidden_folders():
        args += ["--tmpfs", str(folder), "--remount-ro", str(folder)]
    if cwd:
        args += _parents(cwd, made) + ["--perms", "1777", "--size", str(limits.workdir_size), "--tmpfs", cwd]
        for entry in sorted(os.listdir(cwd)):
            path = os.path.join(cwd, entry)
            if os.path.islink(path):
                continue    # never follow a link into the sandbox
            args += ["--ro-bind", path, path]
        args += ["--chdir", cwd]
    args += _parents(private, made) + ["--bind", private, private, "--setenv", "JPY_PARENT_PID", "1",   # no parent poller (its parent is PID 1 here), no banner
            
             "--setenv", "HOME", "/tmp/home", "--setenv", "MPLCONFIGDIR", os.path.join(private, "mpl"),
             "--setenv", "IPYTHONDIR", os.path.join(private, "ipython"),
             "--setenv", "JUPYTER_RUNTIME_DIR", os.path.join(private, "runtime"),
             "--setenv", "TMPDIR", "/tmp", "--"]
    rlimits = {"RLIMIT_AS": limits.memory, "RLIMIT_NPROC": limits.processes, "RLIMIT_FSIZE": limits.file_size,
               "RLIMIT_CPU": limits.cpu_seconds, "RLIMIT_CORE": 0}
    config = json.dumps({"uid": uid, "rlimits": rlimits}, separators=(",", ":"))
    return args + [sys.executable, "-c", _LAUNCHER, config] + list(kernel_cmd)


def kernel_uid() -> int:
    """The uid of this grading process's kernels: one of its own, never one of the host's users."""
    return BASE_UID + os.getpid()


def _matplotlib_cache() -> Path | None:
    """matplotlib's font cache of the grader, copied into each kernel's private folder so
    that the kernel does not rebuild it (seconds) on every start."""
    try:
        import matplotlib
        folder = Path(matplotlib.get_cachedir())
    except Exception:
        return None
    return folder if folder.is_dir() else None


class SandboxedKernelManager(AsyncKernelManager):
    """nbgrader's kernel manager, with the kernel in the sandbox and IPC transport."""

    sandboxed = Bool(True, help="start the kernel in the bubblewrap sandbox").tag(config=True)
    memory_limit = Integer(Limits.memory).tag(config=True)
    process_limit = Integer(Limits.processes).tag(config=True)
    file_size_limit = Integer(Limits.file_size).tag(config=True)
    cpu_limit = Integer(Limits.cpu_seconds).tag(config=True)
    workdir_size = Integer(Limits.workdir_size).tag(config=True)
    tmp_size = Integer(Limits.tmp_size).tag(config=True)
    private_root = Unicode("", help="where the private folders of the kernels go (default: the system's temp)"
                           ).tag(config=True)

    _private: str | None = None
    _cwd: str = ""

    def limits(self) -> Limits:
        return Limits(self.memory_limit, self.process_limit, self.file_size_limit, self.cpu_limit,
                      self.workdir_size, self.tmp_size)

    def _use_sandbox(self) -> bool:
        return self.sandboxed and enabled()

    async def _async_pre_start_kernel(self, **kw):
        if not self._use_sandbox():
            return await super()._async_pre_start_kernel(**kw)
        why = problem()
        if why:
            raise RuntimeError(why)
        uid = kernel_uid()
        if self._private is None:
            self._private = tempfile.mkdtemp(prefix="course-kernel-", dir=self.private_root or None)
            for sub in ("mpl", "ipython", "runtime"):
                os.mkdir(os.path.join(self._private, sub))
            cache = _matplotlib_cache()
            if cache is not None:
                for item in cache.glob("fontlist-*.json"):
                    shutil.copy(item, os.path.join(self._private, "mpl", item.name))
            for dirpath, dirnames, filenames in os.walk(self._private):
                for name in [dirpath] + [os.path.join(dirpath, n) for n in dirnames + filenames]:
                    os.chown(name, uid, uid)
        self.transport = "ipc"
        self.connection_file = os.path.join(self._private, "kernel.json")
        self.ip = os.path.join(self._private, "kernel-ipc")
        self._cwd = kw.get("cwd") or ""
        env = kw.get("env") or dict(os.environ)
        kw["env"] = {k: v for k, v in env.items() if k in KEPT_ENV or k.startswith(KEPT_ENV_PREFIXES)}
        return await super()._async_pre_start_kernel(**kw)

    def format_kernel_cmd(self, extra_arguments=None):
        cmd = super().format_kernel_cmd(extra_arguments)
        if not self._use_sandbox():
            return cmd
        uid = kernel_uid()
        os.chown(self.connection_file, uid, uid)     # written (mode 0600) just before this
        return bwrap_command(cmd, self._cwd, self._private, uid, self.limits())

    async def _async_interrupt_kernel(self):
        # The kernel is bwrap's grandchild, in a session and PID namespace of its own: a
        # signal to bwrap's process group would stop bwrap (and the kernel with it). Ask the
        # kernel over its control channel instead; ipykernel then interrupts itself.
        if not self._use_sandbox():
            return await super()._async_interrupt_kernel()
        if self.has_kernel:
            msg = self.session.msg("interrupt_request", content={})
            self._connect_control_socket()
            self.session.send(self._control_socket, msg)

    interrupt_kernel = _async_interrupt_kernel     # AsyncKernelManager binds the name to its own

    async def _async_cleanup_resources(self, restart: bool = False):
        await super()._async_cleanup_resources(restart=restart)
        if not restart and self._private:
            shutil.rmtree(self._private, ignore_errors=True)
            self._private = None

    cleanup_resources = _async_cleanup_resources


class SandboxedExecute(Execute):
    """nbgrader's Execute preprocessor with the kernel in the sandbox (nbgrader_config.py), seeded:
    the kernel of the student nbgrader grades gets COURSE_GRADING_SEED, the grading seed of
    nbgrader's own student and assignment ids (`resources["nbgrader"]`), computed here from the
    course secret (instructor/seeds.py). The seed goes into that kernel's environment only (the
    `env` the kernel manager starts it with), never into this process's; the secret never
    reaches the kernel. So plain `nbgrader autograde`, the formgrader's button and the course's
    scripts, sandboxed or not (COURSE_NO_SANDBOX=1), give a student the same hidden inputs."""

    def __init__(self, *args, **kwargs):
        kwargs["kernel_manager_class"] = SandboxedKernelManager
        super().__init__(*args, **kwargs)

    @default("shutdown_kernel")
    def _shutdown_kernel_default(self):
        # When the last cell has replied, every output the grade depends on is in: the kernel is
        # killed (SIGKILL to bwrap, whose PID namespace dies with it) instead of being asked to shut
        # down, which costs a second per student (ipykernel's shutdown, Python's teardown) and runs
        # the student's atexit code. c.Execute.shutdown_kernel = "graceful" brings nbclient's back.
        return "immediate"

    def course_root(self) -> Path:
        """The course root of the nbgrader run (its CourseDirectory), which holds `.course_secret`."""
        parent = self.parent
        while parent is not None:
            coursedir = getattr(parent, "coursedir", None)
            if coursedir is not None:
                return Path(coursedir.root)
            parent = getattr(parent, "parent", None)
        return Path(CourseDirectory(config=self.config).root)

    def kernel_seed(self) -> str | None:
        """The grading seed of the student and assignment being graded (None without both ids)."""
        ids = (getattr(self, "resources", None) or {}).get("nbgrader") or {}
        student, assignment = ids.get("student"), ids.get("assignment")
        if not student or not assignment:
            return None
        return grading_seed(course_secret(self.course_root()), str(student), str(assignment))

    async def async_start_new_kernel(self, **kwargs):
        env = dict(kwargs.get("env") or os.environ)     # a copy: os.environ itself is never changed
        seed = self.kernel_seed()
        env.pop(SEED_ENV, None)                          # whatever the grader inherited does not count
        if seed is not None:
            env[SEED_ENV] = seed
        kwargs["env"] = env
        return await super().async_start_new_kernel(**kwargs)

    start_new_kernel = run_sync(async_start_new_kernel)   # nbclient binds the name to its own


def describe(limits: Limits = Limits()) -> dict:
    """The sandbox's settings, for the report and the docs."""
    return {"sandboxed": enabled(), **asdict(limits)}
