"""Build the student release of the course: `release/`, a self-contained course without answers.

    python instructor/release.py                       # every assignment -> release/
    python instructor/release.py 01_interaction_control 02_jacobian_transpose   # only these, so far
    python instructor/release.py --out /tmp/course     # somewhere else (the folder is replaced)

`make release` runs the first form. The release holds

    notebooks/NN_name/NN_name.ipynb   the student notebooks, as committed in notebooks/
    course_lib/                       the package without course_lib/keys/ (answer keys, reference answers)
    tests/                            course_lib's student-side unit tests and a run of every notebook
    jupyter/                          the course's JupyterLab settings (overrides.json, as for `make course`
                                      here) and the student's view of nbgrader (Validate only)
    course.py, README.md, Makefile, pyproject.toml, nbgrader_config.py, .ci/run, .gitignore
                                      from the templates in instructor/release_files/; course.py sets
                                      up and opens the course on Windows, macOS and Linux

Every notebook ends with a "Handing in" cell (how, where, the due date and the late rule), and the
README with the same for every assignment: from term.toml's [course] and [due] (instructor/hand_in.py).

and nothing else: no solutions/, no instructor/, no grading/. Everything is copied from the
repository or generated from the templates, so the same commit gives the same release. The
command refuses to write a release in which a notebook still holds a solution or hidden-test
marker, or course_lib still holds its keys. tests/test_release.py checks the rest (no line of
a solution or hidden test anywhere, no course_lib function a student must write, and that a
fresh copy passes its own README test command). docs/INSTRUCTOR.md, "Publishing the student
release", says how to publish and update it.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor import hand_in
from instructor.common import ROOT, assignments

TEMPLATES = Path(__file__).resolve().parent / "release_files"
#: course_lib's unit tests that need neither the keys nor the solutions: they ship with the release.
STUDENT_TESTS = ["test_arm.py", "test_leg.py", "test_sim.py", "test_bad_input.py", "test_plotting.py",
                 "test_widgets.py", "test_notebook.py", "test_checks.py"]
#: template -> where it goes in the release
GENERATED = {
    "README.md": "README.md",
    "Makefile": "Makefile",
    "pyproject.toml": "pyproject.toml",
    "nbgrader_config.py": "nbgrader_config.py",
    "gitignore": ".gitignore",
    "ci/run": ".ci/run",
    "tests/test_notebooks.py": "tests/test_notebooks.py",
    "tests/conftest.py": "tests/conftest.py",
    "jupyter/page_config.json": "jupyter/page_config.json",
    "jupyter/jupyter_server_config.json": "jupyter/jupyter_server_config.json",
    "course.py": "course.py",
}
#: never copied into the release's course_lib
#: the notebooks as released, which the release's set-up check runs (never the student's own copies)
PRISTINE = Path("tests") / "notebooks"
LEFT_OUT = ("keys", "__pycache__", "*.pyc", "*.egg-info", ".ipynb_checkpoints")
MARKERS = ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")


class ReleaseError(RuntimeError):
    pass


#: the id of the cell the release appends to every notebook (how to hand it in)
HAND_IN_CELL = "course-hand-in"


def with_hand_in(text: str, info: hand_in.HandIn, assignment: str) -> str:
    """The notebook `text` with a last markdown cell saying how to hand it in and when it is due."""
    import nbformat

    notebook = nbformat.reads(text, as_version=4)
    cell = nbformat.v4.new_markdown_cell("\n".join(["## Handing in", ""] + info.lines(assignment)))
    cell.id = HAND_IN_CELL
    notebook.cells.append(cell)
    return nbformat.writes(notebook) + "\n"


def _first_assignment(chosen: list[str]) -> str:
    return f"{chosen[0]}/{chosen[0]}.ipynb"


def build(out: Path, chosen: list[str] | None = None, root: Path = ROOT) -> Path:
    """Write the release of the `chosen` assignments (default: all) to `out` (replaced); returns `out`."""
    root, out = Path(root).resolve(), Path(out).resolve()
    every = assignments(root)
    chosen = sorted(chosen or every)
    unknown = sorted(set(chosen) - set(every))
    if unknown:
        raise ReleaseError(f"no such assignment in solutions/: {', '.join(unknown)} (there are: {', '.join(every)})")
    if out == root or (root in out.parents and out != root / "release"):
        raise ReleaseError(f"{out} is inside the course repository: write the release to release/ or outside it.")
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)

    info = hand_in.load(root)
    for assignment in chosen:
        notebook = root / "notebooks" / assignment / f"{assignment}.ipynb"
        if not notebook.is_file():
            raise ReleaseError(f"{notebook} is missing: run `make notebooks` first.")
        text = notebook.read_text(encoding="utf-8")
        found = [m for m in MARKERS if m in text]
        if found:
            raise ReleaseError(f"{notebook} still holds {', '.join(found)}: regenerate it (`make notebooks`).")
        if '"after_grading"' in text or "<details" in text:
            raise ReleaseError(f"{notebook} holds an explanation of a graded answer (a <details> block or an "
                               "after_grading cell): explanations go in solutions/ only (docs/TEMPLATE.md), "
                               "regenerate it (`make notebooks`).")
        released = with_hand_in(text, info, assignment)
        for folder in (out / "notebooks", out / PRISTINE):   # the student's copy, and the set-up check's
            (folder / assignment).mkdir(parents=True)
            (folder / assignment / notebook.name).write_text(released, encoding="utf-8")

    shutil.copytree(root / "course_lib", out / "course_lib", ignore=shutil.ignore_patterns(*LEFT_OUT))
    if (out / "course_lib" / "keys").exists():
        raise ReleaseError("course_lib/keys/ reached the release")
    (out / "jupyter").mkdir()
    shutil.copy2(root / "jupyter" / "overrides.json", out / "jupyter" / "overrides.json")

    (out / "tests").mkdir(exist_ok=True)
    for name in STUDENT_TESTS:
        shutil.copy2(root / "tests" / name, out / "tests" / name)
    values = {"first_assignment": _first_assignment(chosen),
              "assignment_list": "\n".join(f"| {a[:2]} | `notebooks/{a}/{a}.ipynb` |" for a in chosen),
              "course_name": info.name or "Robot force control",
              "hand_in": "\n".join(info.lines())}
    for template, target in GENERATED.items():
        text = (TEMPLATES / template).read_text(encoding="utf-8")
        for key, value in values.items():
            text = text.replace("{{" + key + "}}", value)
        path = out / target
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    (out / ".ci" / "run").chmod(0o755)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("assignments", nargs="*", help="assignment folders to release (default: all)")
    parser.add_argument("--out", type=Path, default=ROOT / "release", help="where to write it (default: release/)")
    args = parser.parse_args(argv)
    try:
        out = build(args.out, args.assignments)
    except ReleaseError as error:
        print(f"release: {error}", file=sys.stderr)
        return 1
    if not hand_in.load().how:
        print("release: term.toml has no [course] hand_in, so the release only says that the course will tell "
              "students how to hand in; docs/term.example.toml shows the [course] table", file=sys.stderr)
    files = sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file())
    print(f"wrote the student release to {out} ({len(files)} files): "
          f"{', '.join(sorted({p.parts[0] for p in files}))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
