"""Build the course's website: every notebook of the student release as a page, executed once.

    python instructor/site.py                 # the student site in site/, from the student release
    python instructor/site.py --solutions     # the instructor's site in site-solutions/: worked solutions
                                              # and the explanations given after grading, no hidden test
    python instructor/site.py --out DIR       # somewhere else (the folder is replaced)

`make site` runs the first form, `make site SOLUTIONS=1` the second. The site is built by Sphinx with
MyST-NB and the Sphinx Book theme (configuration: instructor/site/conf.py): MyST-NB executes each
notebook once, in its own folder, with this environment's kernel, and keeps its outputs (figures,
Bode plots, the animations' players); the theme gives the navigation bar in lesson order, the search
box and a download button. Each page starts with a link to its notebook and the release's two commands
that run it; the home page is the release's README, and the student site offers the whole release as
course.zip. The pages ask no other host for anything (MathJax 3 is served from the site).

The student site is made from what instructor/release.py builds, never from solutions/: the
notebooks run with the release's course_lib (no keys); up to the first exercise every cell must run
cleanly, and after it a check, or a cell that uses an answer, fails as it does for a student who has not
answered yet. A LivePlot shows its
figure at the sliders' first values and a note to open the notebook (COURSE_STATIC_WIDGETS=1,
course_lib/widgets.py). The instructor's site runs solutions/ with the hidden tests stripped
(nbgrader's ClearHiddenTests, as generate_assignment strips them); no cell may fail there.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor import hand_in, release
from instructor.common import ROOT, assignments

CONF = Path(__file__).resolve().parent / "site"
#: the cell tag with which MyST-NB lets a cell fail and shows its error (the student's unanswered checks)
MAY_FAIL = "raises-exception"
COURSE_ZIP = "course.zip"
HIDDEN = ("BEGIN HIDDEN TESTS", "END HIDDEN TESTS")


class SiteError(RuntimeError):
    pass


def run_commands(readme: str) -> list[str]:
    """The release's two commands, as its README's "Two commands" section gives them."""
    section = readme.split("## Two commands", 1)[-1]
    block = re.search(r"```\w*\n(.*?)```", section, re.S)
    if not block:
        raise SiteError("the release's README has no code block under \"## Two commands\"")
    return [line.strip() for line in block.group(1).splitlines() if line.strip()]


def _run_line(commands: list[str]) -> str:
    """The commands as HTML: `python3 course.py` (what it does); ..."""
    import html

    parts = []
    for line in commands:
        command, _, what = line.partition("#")
        parts.append(f"<code>{html.escape(command.strip())}</code> ({html.escape(what.strip())})")
    return "; ".join(parts)


def _tagged(notebook):
    """The student notebook with every code cell from its first exercise on allowed to fail: it runs cleanly
    up to its first `raise NotImplementedError()` (as the release's own test command checks), and after it
    a check, or a cell that uses an answer, fails as it does for a student who has not answered yet."""
    answering = False
    for cell in notebook.cells:
        answering = answering or bool(cell.get("metadata", {}).get("nbgrader", {}).get("solution"))
        if answering and cell.cell_type == "code":
            tags = cell.metadata.setdefault("tags", [])
            if MAY_FAIL not in tags:
                tags.append(MAY_FAIL)
    return notebook


def _without_hidden_tests(notebook):
    from nbgrader.preprocessors import ClearHiddenTests

    notebook, _ = ClearHiddenTests().preprocess(notebook, {})
    return notebook


def _index(readme: str, pages: list[str], note: str = "") -> str:
    title, _, rest = readme.partition("\n")
    toctree = "\n".join(["", "```{toctree}", ":maxdepth: 1", ":caption: Assignments", "", *pages, "```", ""])
    return "\n".join([title, "", note, rest.strip(), toctree]) if note else "\n".join([title, rest, toctree])


def prepare(src: Path, solutions: bool, root: Path = ROOT) -> dict:
    """Write the Sphinx sources to `src`; returns what the build needs to know (see build)."""
    work = src.parent
    chosen = assignments(root)
    shipped = release.build(work / "release", chosen, root=root)   # its README, its course_lib, its notebooks
    readme = (shipped / "README.md").read_text(encoding="utf-8")
    pages, originals = [], {}
    for assignment in chosen:
        page = f"notebooks/{assignment}/{assignment}"
        if solutions:
            original = root / "solutions" / assignment / f"{assignment}.ipynb"
            notebook = _without_hidden_tests(nbformat.read(str(original), as_version=4))
            for cell in notebook.cells:
                if any(marker in cell.source for marker in HIDDEN):
                    raise SiteError(f"{original}: a hidden test is left in a cell after stripping")
            text = nbformat.writes(notebook) + "\n"
            originals[page + ".ipynb"] = text
        else:
            text = (shipped / f"{page}.ipynb").read_text(encoding="utf-8")
            originals[page + ".ipynb"] = text
            notebook = _tagged(nbformat.reads(text, as_version=4))
        (src / page).parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(notebook, str(src / f"{page}.ipynb"))
        pages.append(page)
    info = hand_in.load(root)
    name = info.name or "Robot force control"
    note = ("*The instructor's edition: the worked solutions and the explanations students see after grading, "
            "hidden tests left out. Do not publish it to students.*") if solutions else ""
    (src / "index.md").write_text(_index(readme, pages, note), encoding="utf-8")
    return {"title": name + (" (solutions)" if solutions else ""),
            "run": _run_line(run_commands(readme)), "zip": not solutions,
            "release": str(shipped), "originals": originals,
            "pythonpath": str(root if solutions else shipped)}


def _zip(folder: Path, target: Path) -> None:
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                archive.write(path, Path("course") / path.relative_to(folder))


def build(out: Path, solutions: bool = False, root: Path = ROOT, quiet: bool = True) -> dict:
    """Build the site into `out` (replaced); returns {"seconds": build time, "pages": [...]}."""
    root, out = Path(root).resolve(), Path(out).resolve()
    if out == root or out in root.parents:
        raise SiteError(f"refusing to replace {out}: give a folder of its own")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="course-site-") as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        info = prepare(src, solutions, root)
        settings = Path(tmp) / "site.json"
        settings.write_text(json.dumps({key: info[key] for key in ("title", "run", "zip")}), encoding="utf-8")
        env = dict(os.environ, COURSE_SITE=str(settings), COURSE_STATIC_WIDGETS="1", COURSE_INTERACTIVE="0",
                   PYTHONPATH=os.pathsep.join([info["pythonpath"], os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
                   MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1")
        env.pop("JPY_SESSION_NAME", None)
        used = subprocess.run([sys.executable, "-c", "import course_lib; print(course_lib.__file__)"], env=env,
                              cwd=src, capture_output=True, text=True).stdout.strip()
        if Path(info["pythonpath"]) not in Path(used).resolve().parents:   # the release's course_lib, not this one
            raise SiteError(f"the notebooks would import course_lib from {used or 'nowhere'}, not from {info['pythonpath']}")
        built = Path(tmp) / "html"
        command = [sys.executable, "-m", "sphinx", "-b", "html", "-c", str(CONF), "-d", str(Path(tmp) / "doctrees"),
                   "--fail-on-warning", "--keep-going", *(["-q"] if quiet else []), str(src), str(built)]
        result = subprocess.run(command, env=env, cwd=src, capture_output=quiet, text=True)
        if result.returncode:
            raise SiteError("sphinx-build failed" + (f":\n{result.stdout}{result.stderr}" if quiet else ""))
        for page, text in info["originals"].items():   # what a page offers for download: the notebook as given
            (built / "_sources" / page).write_text(text, encoding="utf-8")
        if not solutions:
            _zip(Path(info["release"]), built / COURSE_ZIP)
        leaks = [str(p.relative_to(built)) for p in built.rglob("*") if p.is_file() and p.suffix in (".html", ".ipynb", ".txt", ".js")
                 and any(m in p.read_text(encoding="utf-8", errors="replace")
                         for m in (HIDDEN if solutions else release.MARKERS))]
        if leaks:
            raise SiteError(f"the built site holds a {'hidden-test' if solutions else 'solution or hidden-test'} "
                            f"marker: {', '.join(sorted(leaks))}")
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(built, out)
    return {"seconds": time.perf_counter() - started, "pages": sorted(info["originals"])}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solutions", action="store_true",
                        help="the instructor's site: worked solutions and explanations (default out: site-solutions/)")
    parser.add_argument("--out", type=Path, help="where to write it (default: site/ or site-solutions/)")
    parser.add_argument("--verbose", action="store_true", help="show Sphinx's output")
    args = parser.parse_args(argv)
    out = args.out or ROOT / ("site-solutions" if args.solutions else "site")
    try:
        done = build(out, args.solutions, quiet=not args.verbose)
    except (SiteError, release.ReleaseError) as error:
        print(f"site: {error}", file=sys.stderr)
        return 1
    print(f"wrote the {'instructor' if args.solutions else 'student'} site to {out} ({len(done['pages'])} notebooks, "
          f"built in {done['seconds']:.0f} s): open {out / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
