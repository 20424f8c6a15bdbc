"""Is the set-up right? Every notebook as you got it, run the way nbgrader's Validate button runs it.

This checks your installation, not your answers: it runs the copies of the notebooks kept in
tests/notebooks/ (as released), never your own notebooks in notebooks/, so it passes whether you have
done none, some or all of the exercises. An untouched notebook must run cleanly up to its first
exercise and fail only where an exercise still says `raise NotImplementedError()`: an error of any
other kind, a warning on stderr, or a failure before the first exercise means the set-up is not right
(tell the course staff what this test printed). Whether your answers are right, the self-checks in
each notebook tell you."""

from __future__ import annotations

import shutil
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "tests" / "notebooks").glob("[0-9][0-9]_*/[0-9][0-9]_*.ipynb"))
STUB = "raise NotImplementedError()"


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebook in {ROOT / 'tests' / 'notebooks'}: restore that folder from the release"


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_cleanly_up_to_its_first_stub(notebook, tmp_path):
    from nbgrader.validator import Validator
    from traitlets.config import Config

    copy = tmp_path / notebook.name            # the released copy is not touched either
    shutil.copy2(notebook, copy)
    config = Config()
    config.Execute.timeout = 120
    results = Validator(config=config, validate_all=True).validate(str(copy))
    assert set(results) <= {"failed"}, results
    failed = results.get("failed", [])
    assert failed, f"{notebook.name}: no exercise failed, but every one still says {STUB}"

    cells = nbformat.read(str(notebook), as_version=4).cells
    sources = [c.source for c in cells if c.cell_type == "code"]
    first_stub = next(i for i, source in enumerate(sources) if STUB in source)
    first_failure = min(sources.index(cell["source"]) if cell["source"] in sources else len(sources)
                        for cell in failed)
    assert first_failure > first_stub, (
        f"{notebook.name}: a cell before the first exercise failed:\n{failed[0]['source'][:500]}\n---\n"
        f"{failed[0]['raw_error'][-1500:]}")
    for cell in failed:
        assert "NotImplementedError" in cell["raw_error"], (
            f"{notebook.name}: a cell failed for another reason than an unanswered exercise (or wrote to stderr):\n"
            f"{cell['source'][:500]}\n---\n{cell['raw_error'][-1500:]}")
