"""Set up the course and open it, or check the set-up: the same on Windows, macOS and Linux.

    python course.py          set up .venv/, then open JupyterLab at the first assignment
    python course.py test     set up .venv/, then check it: course_lib's tests and every notebook as released

(`py course.py` on Windows, `python3 course.py` where `python` is not Python 3.) Only Python's
standard library is used here; everything else is installed into `.venv/` from pyproject.toml, once,
and again only when pyproject.toml changes. `make course` and `make test` call this file.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

HERE = Path(__file__).resolve().parent
VENV = HERE / ".venv"
FIRST = "{{first_assignment}}"
SUPPORTED = ((3, 11), (3, 14))   # the oldest and newest Python with wheels of every dependency (mujoco 4: >= 3.11)
#: the course's JupyterLab settings (jupyter/) -> where in the environment JupyterLab reads them
SETTINGS = {
    "overrides.json": Path("share", "jupyter", "lab", "settings", "overrides.json"),    # no news prompt, ...
    "page_config.json": Path("etc", "jupyter", "labconfig", "page_config.json"),         # of nbgrader: Validate
    "jupyter_server_config.json": Path("etc", "jupyter", "jupyter_server_config.d", "zz_course_student.json"),
}


def say(message: str) -> None:
    print(f"course.py: {message}", flush=True)


def check_python(version=sys.version_info) -> None:
    low, high = SUPPORTED
    if tuple(version[:2]) < low:
        raise SystemExit(f"course.py: Python {version[0]}.{version[1]} is too old: the course needs Python "
                         f"{low[0]}.{low[1]} to {high[0]}.{high[1]}. Install one (python.org) and run it with "
                         f"that Python, e.g. `py -3.12 course.py` on Windows or `python3.12 course.py`.")
    if tuple(version[:2]) > high:
        say(f"warning: Python {version[0]}.{version[1]} is newer than the course was tested with "
            f"({low[0]}.{low[1]} to {high[0]}.{high[1]}); if the installation fails, use one of those.")


def environment_python(prefix: Path = VENV) -> Path:
    """The Python of the course's virtual environment (Scripts\\python.exe on Windows)."""
    return prefix / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def set_up(prefix: Path = VENV) -> Path:
    """Create the environment and install the course into it, unless it is already up to date."""
    check_python()
    python = environment_python(prefix)
    if not python.exists():
        say(f"creating the virtual environment {prefix.name}/ ...")
        venv.EnvBuilder(with_pip=True).create(prefix)
    stamp = prefix / ".installed"
    wanted = hashlib.sha256((HERE / "pyproject.toml").read_bytes()).hexdigest()
    if not stamp.exists() or stamp.read_text().strip() != wanted:
        say("installing the course's dependencies (the first time takes a few minutes) ...")
        pip = [str(python), "-m", "pip", "--disable-pip-version-check"]
        _run(pip + ["install", "--quiet", "--upgrade", "pip"])
        _run(pip + ["install", "--quiet", "-e", ".[test]"])
        stamp.write_text(wanted + "\n")
    install_settings(prefix)
    stamp_notebooks(python)
    return python


def install_settings(prefix: Path = VENV) -> None:
    """Copy the course's JupyterLab settings (jupyter/) to where the environment's JupyterLab reads them."""
    for name, where in SETTINGS.items():
        target = prefix / where
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(HERE / "jupyter" / name, target)


def language_info(python: Path) -> dict:
    """What the environment's Python kernel reports about itself, as JupyterLab stores it in a notebook."""
    code = "import json; from ipykernel.ipkernel import IPythonKernel; print(json.dumps(IPythonKernel.language_info))"
    out = subprocess.run([str(python), "-c", code], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def stamp_notebooks(python: Path, folder: Path = HERE / "notebooks") -> list[Path]:
    """Write this environment's kernel description into the notebooks' metadata.

    JupyterLab writes it into a notebook as soon as the kernel starts; a notebook that does not hold
    it yet then shows as changed ("unsaved") although nobody touched it. Only that metadata entry is
    written; cells, answers and outputs stay as they are. Returns the notebooks it changed."""
    info = language_info(python)
    changed = []
    for path in sorted(folder.rglob("*.ipynb")):
        if ".ipynb_checkpoints" in path.parts:
            continue
        try:
            notebook = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue            # not readable as a notebook: JupyterLab will say so, not the set-up
        metadata = notebook.setdefault("metadata", {})
        if metadata.get("language_info") == info:
            continue
        metadata["language_info"] = info
        path.write_text(json.dumps(notebook, indent=1, sort_keys=True, ensure_ascii=False) + "\n",
                        encoding="utf-8")
        changed.append(path)
    return changed


def lab_command(python: Path) -> list[str]:
    """JupyterLab on notebooks/, opening (and printing the address of) the first assignment."""
    command = [str(python), "-m", "jupyterlab", "--ServerApp.root_dir=notebooks",
               f"--LabApp.default_url=/lab/tree/{FIRST}"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")
    return command


def _run(command: list[str]) -> None:
    result = subprocess.run(command, cwd=HERE)
    if result.returncode:
        raise SystemExit(f"course.py: `{' '.join(command)}` failed (exit {result.returncode}); "
                         f"see the lines above. The Troubleshooting table of README.md lists the usual causes.")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv not in ([], ["test"]):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    python = set_up()
    if argv == ["test"]:
        return subprocess.run([str(python), "-m", "pytest"], cwd=HERE).returncode
    try:
        return subprocess.run(lab_command(python), cwd=HERE).returncode
    except KeyboardInterrupt:       # Ctrl+C stops JupyterLab: that is how one ends the session
        return 0


if __name__ == "__main__":
    sys.exit(main())
