"""What the student release says about handing in (instructor/hand_in.py, term.toml's [course]), and the
release's own entry point course.py (set-up on Windows, macOS and Linux, without make)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
import tomllib
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from instructor import hand_in, release  # noqa: E402
from instructor.term import TermError  # noqa: E402

TERM = '''timezone = "Europe/Zurich"
[late_penalty]
method = "per_day"
percent = 10
[due]
"01_interaction_control" = "2027-03-01 23:59"
[extensions."01_interaction_control"]
student_with_extension = "+2d"
[course]
name = "Robot force control, spring 2027"
hand_in = "Upload the notebook to Moodle, Robot force control, Assignments."
new_assignments = "New assignments are announced on Moodle."
'''


def course_root(tmp_path: Path, term: str | None) -> Path:
    """A course with what the release is built from, and `term` as its term.toml."""
    root = tmp_path / "course"
    for folder in ("notebooks", "course_lib", "jupyter"):
        shutil.copytree(ROOT / folder, root / folder, ignore=shutil.ignore_patterns("__pycache__", "keys"))
    (root / "solutions").mkdir()
    for assignment in (ROOT / "notebooks").glob("[0-9][0-9]_*"):
        (root / "solutions" / assignment.name).mkdir()       # the assignment's name is all release.py reads
        (root / "solutions" / assignment.name / f"{assignment.name}.ipynb").write_text("{}")
    (root / "tests").mkdir()
    for name in release.STUDENT_TESTS:
        shutil.copy2(ROOT / "tests" / name, root / "tests" / name)
    if term is not None:
        (root / "term.toml").write_text(term, encoding="utf-8")
    return root


def load_course_py(folder: Path):
    spec = importlib.util.spec_from_file_location("course_entry", folder / "course.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_release_says_how_and_by_when_in_its_readme_and_at_every_notebook_s_end(tmp_path):
    root = course_root(tmp_path, TERM)
    out = release.build(tmp_path / "release", root=root)
    readme = (out / "README.md").read_text(encoding="utf-8")
    assert "# Robot force control, spring 2027" in readme
    assert "Upload the notebook to Moodle, Robot force control, Assignments." in readme
    assert "| `01_interaction_control` | 2027-03-01 23:59 CET (Europe/Zurich) |" in readme
    assert "10 % of a notebook's max score per started day late" in readme
    assert "New assignments are announced on Moodle." in readme
    for path in out.glob("notebooks/*/*.ipynb"):
        last = nbformat.read(str(path), as_version=4).cells[-1]
        assert last.cell_type == "markdown" and last.id == release.HAND_IN_CELL, path
        assert "Upload the notebook to Moodle" in last.source, path
        if path.parent.name == "01_interaction_control":
            assert "Due: **2027-03-01 23:59 CET (Europe/Zurich)**." in last.source
            assert "Late work: 10 %" in last.source
        else:
            assert "Due:" not in last.source, path      # no due date in term.toml: none stated
    every = "\n".join(p.read_text(encoding="utf-8", errors="replace") for p in out.rglob("*") if p.is_file())
    assert "student_with_extension" not in every     # extensions are the instructor's


def test_without_a_course_table_the_release_promises_nothing_it_does_not_know(tmp_path):
    out = release.build(tmp_path / "release", root=course_root(tmp_path, None))
    readme = (out / "README.md").read_text(encoding="utf-8")
    assert hand_in.UNSET in readme and hand_in.UNSET_NEW in readme and "Due:" not in readme
    last = nbformat.read(str(next(out.glob("notebooks/01_*/*.ipynb"))), as_version=4).cells[-1]
    assert hand_in.UNSET in last.source


@pytest.mark.parametrize("table, message", [
    ('[course]\nhandin = "x"\n', "course.handin is not an entry; [course] holds name, hand_in, new_assignments"),
    ('[course]\nhand_in = 3\n', "course.hand_in = 3; write it as text"),
    ('[course]\nhand_in = "  "\n', "course.hand_in = '  '; write it as text"),
    ('course = "Moodle"\n', "course must be a table ([course])"),
])
def test_a_wrong_course_table_is_named(tmp_path, table, message):
    (tmp_path / "term.toml").write_text(table, encoding="utf-8")
    with pytest.raises(TermError, match=__import__("re").escape(message)):
        hand_in.load(tmp_path)


def test_the_example_term_file_has_a_course_table_that_loads(tmp_path):
    shutil.copy(ROOT / "docs" / "term.example.toml", tmp_path / "term.toml")
    info = hand_in.load(tmp_path)
    assert info.how and info.name and info.new_assignments
    assert tomllib.loads((ROOT / "docs" / "term.example.toml").read_text())["course"]["hand_in"] == info.how


# -- course.py, the release's two commands ----------------------------------------------------------------

@pytest.fixture(scope="module")
def course_py():
    return load_course_py(ROOT / "instructor" / "release_files")


def test_course_py_refuses_a_python_too_old_and_names_the_range(course_py, capsys):
    low, high = course_py.SUPPORTED
    with pytest.raises(SystemExit, match=rf"Python 3\.{low[1] - 1} is too old: the course needs Python "
                                         rf"3\.{low[1]} to 3\.{high[1]}"):
        course_py.check_python((3, low[1] - 1, 0))
    course_py.check_python((3, high[1] + 1, 0))          # newer: a warning, not a refusal
    assert "newer than the course was tested with" in capsys.readouterr().out
    course_py.check_python((3, low[1], 0))


def test_the_supported_pythons_are_the_ones_the_project_and_readmes_state(course_py):
    low, high = course_py.SUPPORTED
    for pyproject in (ROOT / "pyproject.toml", ROOT / "instructor" / "release_files" / "pyproject.toml"):
        assert tomllib.loads(pyproject.read_text())["project"]["requires-python"] == f">={low[0]}.{low[1]}"
    for readme in (ROOT / "README.md", ROOT / "instructor" / "release_files" / "README.md"):
        assert f"Python {low[0]}.{low[1]} to {high[0]}.{high[1]}" in readme.read_text(encoding="utf-8"), readme


def test_course_py_stamps_only_the_kernel_description_and_only_once(course_py, tmp_path):
    folder = tmp_path / "notebooks"
    shutil.copytree(ROOT / "notebooks" / "01_interaction_control", folder / "01_interaction_control")
    path = folder / "01_interaction_control" / "01_interaction_control.ipynb"
    before = json.loads(path.read_text(encoding="utf-8"))
    assert course_py.stamp_notebooks(Path(sys.executable), folder) == [path]
    after = json.loads(path.read_text(encoding="utf-8"))
    from ipykernel.ipkernel import IPythonKernel
    assert after["metadata"]["language_info"] == json.loads(json.dumps(IPythonKernel.language_info))
    after["metadata"]["language_info"] = before["metadata"]["language_info"]
    assert after == before                               # cells, answers, outputs untouched
    assert nbformat.validate(nbformat.read(str(path), as_version=4)) is None
    assert course_py.stamp_notebooks(Path(sys.executable), folder) == []    # the next start changes nothing


def test_course_py_installs_the_shipped_settings_where_jupyterlab_reads_them(tmp_path):
    out = release.build(tmp_path / "release", ["01_interaction_control"])
    course = load_course_py(out)
    course.install_settings(tmp_path / "prefix")
    assert set(course.SETTINGS) == {p.name for p in (out / "jupyter").iterdir()}
    for name, where in course.SETTINGS.items():
        assert (tmp_path / "prefix" / where).read_bytes() == (out / "jupyter" / name).read_bytes(), name
    page = json.loads((out / "jupyter" / "page_config.json").read_text())["disabledExtensions"]
    assert page["@jupyter/nbgrader:menu"] and "@jupyter/nbgrader:validate-assignment" not in page


def test_the_released_course_py_opens_the_first_assignment(tmp_path):
    out = release.build(tmp_path / "release", ["02_jacobian_transpose", "01_interaction_control"])
    course = load_course_py(out)
    command = course.lab_command(Path("python"))
    assert command[:3] == ["python", "-m", "jupyterlab"]
    assert "--LabApp.default_url=/lab/tree/01_interaction_control/01_interaction_control.ipynb" in command
    assert "--ServerApp.root_dir=notebooks" in command
    assert course.environment_python(Path("v")).as_posix() in ("v/bin/python", "v/Scripts/python.exe")
    assert course.main(["bogus"]) == 2
