"""The student release (`make release`, instructor/release.py), built from a fresh clone of this
repository (so only committed files count), holds no answers and works on its own:

- no solutions/, no instructor/, no course_lib/keys/, no solution or hidden-test marker in a notebook
  (course_lib.checks names the hidden-test marker: its guard looks for it);
- no file holds a line of a solution region or a hidden-test region of solutions/ (imports,
  lines the student notebooks show anyway, and a few generic lines, listed in `generic`, aside);
- no course_lib module defines a function or class with the name of one a student must
  write (the `def`s and `class`es of the solution cells);
- no course_lib module holds a working version of a graded controller or law, whatever its name:
  every function and class of the release's course_lib (imported from the release, without the
  keys) that can be called the way a check calls the exercise's answer is refused by that
  exercise's hidden test, run on the instructor's side; the instructor's own answer, called the
  same way, passes it (so the test can tell);
- its pyproject.toml asks for the same pinned ranges as this repository's;
- a copy of it passes its own README's test command (`python3 course.py test`: a new virtual
  environment, course_lib's student-side tests, every notebook run as a student would), in a folder
  where the student has left some notebooks as released, half done others and finished the rest: the
  command checks the set-up, never the answers. That installs the whole course from PyPI (pip's cache
  is reused) and takes a few minutes.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
MARKERS = ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")
#: methods of the simulation floor that share a name with an exercise: MuJoCo's own quantities of
#: the robot at a configuration q, which the notebooks introduce as given (not the exercise's function)
FLOOR_METHODS = {"RobotModel.task_space_inertia", "Plant.tip_jacobian"}
HAND_IN_CELL = "course-hand-in"


def _git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(clone, release): a fresh clone of the committed repository and the release built in it."""
    base = tmp_path_factory.mktemp("release")
    clone = base / "clone"
    _git("clone", "--quiet", str(REPO), str(clone), cwd=base)
    out = base / "release"
    result = subprocess.run([sys.executable, "instructor/release.py", "--out", str(out)], cwd=clone,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return clone, out


def _cells(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _region_lines(notebook: Path, begin: str, end: str) -> set[str]:
    lines, inside = set(), False
    for cell in _cells(notebook):
        for line in "".join(cell["source"]).splitlines():
            text = line.strip()
            if text.startswith("### " + begin):
                inside = True
            elif text.startswith("### " + end):
                inside = False
            elif inside:
                lines.add(text)
    return lines


def must_write(clone: Path) -> set[str]:
    """The functions and classes a student must write: the top-level `def`s and `class`es of the
    solution cells (cells with a solution region)."""
    names = set()
    for notebook in sorted(clone.glob("solutions/[0-9][0-9]_*/*.ipynb")):
        for cell in _cells(notebook):
            source = "".join(cell["source"])
            if cell["cell_type"] == "code" and "### BEGIN SOLUTION" in source:
                names |= {node.name for node in ast.parse(source).body
                          if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    return names


def _generic(line: str, names: set[str]) -> bool:
    """Lines that give nothing away: `return name`, the `def` line of a helper that is not an exercise
    (`def controller(state, model):`), and inputs turned into arrays (`x_r = np.asarray(x_r, dtype=float)`)."""
    if line.startswith(("import ", "from ")) or len(re.sub(r"\W", "", line)) < 8:
        return True
    if re.fullmatch(r"return \w+", line):
        return True
    match = re.fullmatch(r"def (\w+)\(.*\):", line)
    if match and match.group(1) not in names:
        return True
    match = re.fullmatch(r"([\w, ]+?) = (.+)", line)
    if match:
        targets = [name.strip() for name in match.group(1).split(",")]
        converted = re.findall(r"np\.asarray\((\w+), dtype=float\)", match.group(2))
        rest = re.sub(r"np\.asarray\(\w+, dtype=float\)", "", match.group(2)).strip(" ,()")
        if converted == targets and not rest:
            return True
    return False


def secret_lines(clone: Path) -> set[str]:
    """Every line of a solution or hidden-test region that the student notebooks do not show anyway."""
    secret = set()
    for notebook in sorted(clone.glob("solutions/[0-9][0-9]_*/*.ipynb")):
        secret |= _region_lines(notebook, "BEGIN SOLUTION", "END SOLUTION")
        secret |= _region_lines(notebook, "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")
    shown = {line.strip() for notebook in clone.glob("notebooks/[0-9][0-9]_*/*.ipynb")
             for cell in _cells(notebook) for line in "".join(cell["source"]).splitlines()}
    names = must_write(clone)
    return {line for line in secret - shown if not _generic(line, names)}


def _file_lines(path: Path):
    if path.suffix == ".ipynb":
        for k, cell in enumerate(_cells(path)):
            for line in "".join(cell["source"]).splitlines():
                yield f"cell {k}", line.strip()
        return
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return
    for number, line in enumerate(text.splitlines(), 1):
        yield f"line {number}", line.strip()


def _files(release: Path):
    return sorted(p for p in release.rglob("*") if p.is_file())


def test_the_release_has_its_parts_and_no_instructor_material(built):
    clone, release = built
    top = {p.name for p in release.iterdir()}
    assert top == {"README.md", "Makefile", "course.py", "pyproject.toml", "nbgrader_config.py", ".gitignore",
                   ".ci", "notebooks", "course_lib", "tests", "jupyter"}, top
    for path in release.rglob("*"):
        assert path.name not in ("solutions", "instructor", "grading", "keys", ".course_secret", ".git"), path
    assert os.access(release / ".ci" / "run", os.X_OK)
    assert (release / "jupyter" / "overrides.json").read_bytes() == (clone / "jupyter" / "overrides.json").read_bytes()
    settings = json.loads((release / "jupyter" / "overrides.json").read_text())
    assert settings["@jupyterlab/apputils-extension:notification"]["fetchNews"] == "false"
    notebooks = sorted(p.relative_to(clone / "notebooks") for p in clone.glob("notebooks/[0-9][0-9]_*/*.ipynb"))
    assert sorted(p.relative_to(release / "notebooks") for p in release.glob("notebooks/**/*.ipynb")) == notebooks
    for notebook in notebooks:
        # as committed, and one cell more at the end: how to hand it in
        committed = nbformat.read(str(clone / "notebooks" / notebook), as_version=4)
        for copy in (release / "notebooks" / notebook, release / "tests" / "notebooks" / notebook):
            released = nbformat.read(str(copy), as_version=4)
            assert released.cells[:-1] == committed.cells and released.metadata == committed.metadata, copy
            assert released.cells[-1].id == HAND_IN_CELL and released.cells[-1].cell_type == "markdown", copy
    first = f"{notebooks[0].parts[0]}/{notebooks[0].name}"
    assert f'FIRST = "{first}"' in (release / "course.py").read_text()
    assert "python3 course.py" in (release / "Makefile").read_text()


def test_no_file_holds_a_marker_or_a_line_of_a_solution_or_hidden_test(built):
    clone, release = built
    secret = secret_lines(clone)
    assert len(secret) > 100, "the solution regions were not found"
    found = []
    for path in _files(release):
        for where, line in _file_lines(path):
            if path.suffix == ".ipynb" and any(marker in line for marker in MARKERS):
                found.append(f"{path.relative_to(release)} {where}: marker {line!r}")
            elif line in secret:
                found.append(f"{path.relative_to(release)} {where}: {line!r}")
    assert not found, "the release holds answers:\n" + "\n".join(found)


def test_no_course_lib_module_defines_what_a_student_must_write(built):
    clone, release = built
    names = must_write(clone)
    assert {"tip_jacobian", "hop_phase", "GroundForcePI", "pi_force_step"} <= names
    found = []
    for path in sorted((release / "course_lib").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        methods = {id(node): f"{cls.name}.{node.name}" for cls in ast.walk(tree) if isinstance(cls, ast.ClassDef)
                   for node in cls.body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name in names:
                label = methods.get(id(node), node.name)
                if label not in FLOOR_METHODS:
                    found.append(f"{path.relative_to(release)}:{node.lineno} defines {label}")
    assert not found, "course_lib in the release defines what students must write:\n" + "\n".join(found)


def _only_words(value) -> bool:
    """A table of what the student reads ({mistake: message}, all strings): no wrong variant's law."""
    return isinstance(value, ast.Dict) and all(isinstance(v, ast.Constant) and isinstance(v.value, str)
                                               for v in value.values)


def hidden_check_code(course_lib_dir: Path) -> list[str]:
    """What of the grader's code a course_lib tree holds: a function with an `rng` parameter (a hidden
    check or a case generator; `exercise.hidden_rng` is the API the grading package calls), a call of
    `random_generator()` outside the checks' own API, a table of wrong variants (a module-level *VARIANT*
    name that holds more than the messages a student reads), or an import of the grading package."""
    found = []
    for path in sorted(course_lib_dir.rglob("*.py")):
        where = path.relative_to(course_lib_dir.parent)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                arguments = node.args.args + node.args.kwonlyargs + node.args.posonlyargs
                if any(a.arg == "rng" for a in arguments) and not (path.name == "exercise.py"
                                                                   and node.name == "hidden_rng"):
                    found.append(f"{where}:{node.lineno} def {node.name}(..., rng)")
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) \
                    == "random_generator" and path.name not in ("checks.py", "exercise.py"):
                found.append(f"{where}:{node.lineno} calls random_generator()")
            elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node in tree.body and not _only_words(node.value):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                found += [f"{where}:{node.lineno} {t.id}" for t in targets
                          if isinstance(t, ast.Name) and "VARIANT" in t.id.upper()]
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [node.module or ""] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
                names += [a.name for a in node.names] if isinstance(node, ast.ImportFrom) else []
                if any(n == "keys" or n.startswith("keys.") or "course_lib.keys" in n for n in names):
                    found.append(f"{where}:{node.lineno} imports the grading package")
    return found


def test_the_release_holds_no_hidden_check_code(built):
    """The grading package holds every hidden check, case generator and variant table; the release
    leaves it out, so none of it ships (the self-checks judge at fixed inputs)."""
    clone, release = built
    assert hidden_check_code(clone / "course_lib"), "the scan finds the grading package's code in the clone"
    found = hidden_check_code(release / "course_lib")
    assert not found, "the release holds the grader's code:\n" + "\n".join(found)


#: graded exercises whose answer is a controller or a law -> (assignment, module, notebook alias, check)
GRADED = {
    "joint_torques": ("02_jacobian_transpose", "force_feedback", "ff", "check_joint_torques"),
    "pi_force_step": ("02_jacobian_transpose", "force_feedback", "ff", "check_pi_step"),
    "PIForceController": ("02_jacobian_transpose", "force_feedback", "ff", "check_pi_controller"),
    "StrokeController": ("06_hybrid_control", "hybrid", "hyb", "check_stroke_controller"),
}
#: what the release's force_feedback and hybrid had before the graded laws moved to course_lib.keys
MOVED = {"force_feedback": ("_reference_torques", "_shared_torques"),
         "hybrid": ("HybridController", "reference_torques", "hybrid_controller")}


@pytest.fixture(scope="module")
def student_build(built):
    """{name: module} of the release's course_lib, imported from the release as the package
    `release_course_lib` (next to this process's instructor course_lib, which runs the checks)."""
    _, release = built
    package = release / "course_lib"
    spec = importlib.util.spec_from_file_location("release_course_lib", package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    modules = {p.stem: importlib.import_module(f"release_course_lib.{p.stem}") for p in sorted(package.glob("*.py"))
               if p.stem != "__init__"}
    for init in sorted(package.glob("*/__init__.py")):   # an assignment that is a package: it and each of its files
        name = init.parent.name
        modules[name] = importlib.import_module(f"release_course_lib.{name}")
        modules.update({f"{name}.{p.stem}": importlib.import_module(f"release_course_lib.{name}.{p.stem}")
                        for p in sorted(init.parent.glob("*.py")) if p.stem != "__init__"})
    assert importlib.util.find_spec("release_course_lib.keys") is None
    yield modules
    for name in [m for m in sys.modules if m == "release_course_lib" or m.startswith("release_course_lib.")]:
        del sys.modules[name]


def _signature(obj):
    try:
        return inspect.signature(obj)
    except (TypeError, ValueError):
        return None


def _as_answer(candidate, signature):
    """The candidate as an answer of `signature` (the exercise's), or None if it cannot be called so:
    with the answer's arguments in order if it takes exactly that many (no *args), else with those of
    its parameters that the answer has by name (two or more, and every parameter it needs)."""
    theirs = _signature(candidate)
    if theirs is None:
        return None
    names, parameters = list(signature.parameters), list(theirs.parameters.values())
    kinds = {p.kind for p in parameters}
    positional = (len(parameters) == len(names) and not kinds & {inspect.Parameter.VAR_POSITIONAL,
                                                                 inspect.Parameter.VAR_KEYWORD, inspect.Parameter.KEYWORD_ONLY})
    shared = [n for n in names if n in theirs.parameters]
    needed = {p.name for p in parameters if p.default is inspect.Parameter.empty
              and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    if not positional and (len(shared) < 2 or not needed <= set(shared)):
        return None

    def answer(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        if positional:
            return candidate(*bound.arguments.values())
        return candidate(**{n: v for n, v in bound.arguments.items() if n in shared})
    answer.__name__ = getattr(candidate, "__name__", "candidate")
    return answer


def _defined_callables(modules):
    """(label, object) of every function and class the modules define (not those they import)."""
    for name, module in modules.items():
        # an assignment as a package (course_lib/hybrid/): what its files define, under the package's name
        inside = [module] + [m for m in vars(module).values() if inspect.ismodule(m)
                             and m.__name__.startswith(module.__name__ + ".")]
        seen = set()
        for space in inside:
            for attr, obj in sorted(vars(space).items()):
                if (inspect.isfunction(obj) or inspect.isclass(obj)) and id(obj) not in seen and (
                        obj.__module__ == module.__name__ or obj.__module__.startswith(module.__name__ + ".")):
                    seen.add(id(obj))
                    yield f"course_lib.{name}.{attr}", obj


@pytest.mark.parametrize("exercise", list(GRADED))
def test_no_course_lib_module_holds_a_working_graded_controller(student_build, exercise):
    import matplotlib.pyplot as plt

    from course_lib.keys import record

    assignment, module_name, alias, check_name = GRADED[exercise]
    module = importlib.import_module(f"course_lib.{module_name}")
    check = getattr(importlib.import_module(f"course_lib.keys.{module_name}"), check_name)   # the hidden test
    solution = record.solution_answers(assignment, alias, module)[exercise]
    signature = _signature(solution)
    # the instructor's answer, called through the same adapter, passes: the test can tell a working answer
    check(_as_answer(solution, signature), rng=np.random.default_rng(17))
    tried, passed = [], []
    for label, candidate in _defined_callables(student_build):
        answer = _as_answer(candidate, signature)
        if answer is None:
            continue
        tried.append(label)
        try:
            check(answer, rng=np.random.default_rng(17))
        except AssertionError:
            continue
        passed.append(label)
    assert not passed, f"the student build holds working versions of {exercise}: {passed}"
    for name, moved in MOVED.items():   # in the module, or in any file of the package it became
        parts = [part for key, part in student_build.items() if key == name or key.startswith(f"{name}.")]
        assert parts and not [m for m in moved for part in parts if hasattr(part, m)], (name, moved)
    if exercise == "StrokeController":   # the demos' controllers are among those refused
        assert {"course_lib.hybrid.OpenLoopForceController", "course_lib.hybrid.open_loop_force_controller",
                "course_lib.hybrid.motion_only_controller"} <= set(tried), tried
    plt.close("all")   # what plotting functions among the candidates drew
    print(f"{exercise}: {len(tried)} candidates of the student build refused: {', '.join(tried)}")


def _dependencies(pyproject: Path) -> list[str]:
    text = pyproject.read_text()
    block = text.split("dependencies = [", 1)[1].split("]", 1)[0]
    return re.findall(r'"([^"]+)"', block)


#: what only the instructor's scripts use (instructor/ does not ship)
INSTRUCTOR_ONLY = ("filelock",)


def test_release_asks_for_the_course_s_pinned_dependencies(built):
    clone, release = built
    course = [d for d in _dependencies(clone / "pyproject.toml") if not d.startswith(INSTRUCTOR_ONLY)]
    assert _dependencies(release / "pyproject.toml") == course
    assert '"course_lib.keys"' not in (release / "pyproject.toml").read_text()


def _readme_test_command(release: Path) -> str:
    block = (release / "README.md").read_text().split("```bash", 1)[1].split("```", 1)[0]
    commands = [line.split("#", 1)[0].strip() for line in block.splitlines() if line.strip()]
    assert len(commands) == 2, commands
    return next(c for c in commands if "test" in c)


def _clean_environment() -> dict:
    """This process's environment without this repository's virtual environment, as on a student's machine."""
    venv_bin = str(REPO / ".venv" / "bin")
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "COURSE_GRADING_SEED", "MAKEFLAGS",
                        "MAKELEVEL", "MFLAGS") and not k.startswith(("PYTEST_", "NBGRADER_", "JPY_"))}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and Path(p).resolve() != Path(venv_bin).resolve())
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def test_a_fresh_copy_passes_its_own_readme_test_command(built, tmp_path):
    """One run of the README's test command, in a new environment, in a student's folder in every state at
    once: notebooks as released, half done and finished (the command checks the set-up, never the
    answers: it reads its own copies in tests/notebooks/, so a test that read notebooks/ would fail on the
    half-done ones)."""
    clone, release = built
    fresh = tmp_path / "course"
    shutil.copytree(release, fresh)
    command = _readme_test_command(fresh)
    assert command == "python3 course.py test"
    shares = _work_on(fresh, clone, shares=(0.0, 0.5, 1.0))
    assert set(shares.values()) == {0.0, 0.5, 1.0}, shares
    start = time.monotonic()
    result = subprocess.run(command, shell=True, cwd=fresh, env=_clean_environment(), capture_output=True,
                            text=True, timeout=45 * 60)
    took = time.monotonic() - start
    output = result.stdout + result.stderr
    assert result.returncode == 0, (f"`{command}` failed after {took:.0f} s in a folder where the student has "
                                    f"worked ({shares}):\n{result.stdout[-8000:]}\n--- stderr:\n{result.stderr[-2000:]}")
    summary = [line for line in output.splitlines() if re.search(r"\d+ passed", line)]
    assert summary and "failed" not in summary[-1], output[-3000:]
    assert "test_notebooks.py" in output, output[-3000:]
    python = fresh / ".venv" / "bin" / "python"
    probe = subprocess.run([str(python), "-c", "import course_lib, importlib.util; print(course_lib.__file__); "
                            "print(importlib.util.find_spec('course_lib.keys'))"],
                           cwd=tmp_path, capture_output=True, text=True, env=_clean_environment())
    assert probe.returncode == 0, probe.stderr
    where, keys = probe.stdout.split()
    assert Path(where).resolve().is_relative_to(fresh.resolve()) and keys == "None", probe.stdout
    print(f"make test in a fresh copy of the release: {took:.0f} s; {summary[-1].strip()}")


def _work_on(release: Path, clone: Path, shares: tuple[float, ...]) -> dict[str, float]:
    """The student's notebooks in `release`, the n-th with the first `shares[n % len(shares)]` of its answer
    cells filled in from the instructor's solutions (the rest as released; a share of 0 leaves the file as
    released); {notebook: share}."""
    import nbformat
    from conftest import solution_answers, with_answers

    done = {}
    for n, path in enumerate(sorted(release.glob("notebooks/[0-9][0-9]_*/*.ipynb"))):
        assignment, share = path.parent.name, shares[n % len(shares)]
        if share == 0:
            done[path.stem] = share
            continue
        answers = solution_answers(nbformat.read(str(clone / "solutions" / assignment / path.name), as_version=4))
        chosen = dict(list(answers.items())[:max(1, round(share * len(answers)))])
        released = nbformat.read(str(clone / "notebooks" / assignment / path.name), as_version=4)
        nbformat.write(with_answers(released, chosen), str(path))
        assert path.read_bytes() != (clone / "notebooks" / assignment / path.name).read_bytes(), path
        done[path.stem] = share
    return done


@pytest.mark.parametrize("end", ["oldest", "newest", "below the range"])
def test_every_dependency_has_wheels_for_the_oldest_and_newest_supported_python(built, end, tmp_path):
    """A student's laptop needs no compiler: pip finds a binary wheel of every dependency (and of theirs)
    for both ends of the Python range the release states, and not for the version below it (so the range
    is the real one). Only one Python is installed on this machine, so pip resolves for the other versions
    without installing (--dry-run, --python-version)."""
    import tomllib

    clone, release = built
    spec = importlib.util.spec_from_file_location("released_course", release / "course.py")
    course = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(course)
    low, high = course.SUPPORTED
    version = {"oldest": low, "newest": high, "below the range": (low[0], low[1] - 1)}[end]
    project = tomllib.loads((release / "pyproject.toml").read_text())["project"]
    result = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--dry-run", "--quiet", "--ignore-installed",
         "--disable-pip-version-check", "--only-binary=:all:", "--python-version", "%d.%d" % version,
         "--target", str(tmp_path / "target"), *project["dependencies"], *project["optional-dependencies"]["test"]],
        capture_output=True, text=True, timeout=600)
    errors = [line for line in result.stderr.splitlines() if line.startswith("ERROR")]
    if end == "below the range":
        assert result.returncode != 0 and errors, "Python %d.%d has every wheel: widen SUPPORTED" % version
    else:
        assert result.returncode == 0, "Python %d.%d: " % version + "\n".join(errors or [result.stderr[-2000:]])
