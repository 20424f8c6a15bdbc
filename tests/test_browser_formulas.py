"""Every formula of every notebook renders: solutions/*/ and notebooks/*/, as JupyterLab shows them.

Two checks of the same formulas:

* `test_markdown_math_has_no_known_breaking_pattern` (fast tier, no browser, well under a second):
  finds the math of every markdown cell as JupyterLab's markdown renderer does (`$...$`, `$$...$$`,
  `\\(...\\)`, `\\[...\\]`, `\\begin{env}...\\end{env}`; `$` inside code spans and fenced code is no
  math) and names each cell whose math holds a pattern MathJax 3 cannot typeset: backticked code
  (or a bare `_`, `^`, `&`, `#`) inside `\\text{...}` (MathJax: "'_' allowed only in math mode"),
  unbalanced braces, a `$` that opens math and never closes, a `\\begin` without its `\\end`.
* `test_every_formula_renders_in_jupyterlab` (browser tier): opens each of the 14 notebooks in
  JupyterLab as shipped (a fresh settings dir, jupyter/overrides.json, 1366x768, one server and one
  browser for the module, no code run), waits until MathJax has typeset every `.jp-RenderedMarkdown`
  (with the shipped `windowingMode: "none"` every cell is in the page; the test scrolls through the
  notebook anyway) and collects, per cell, every formula that did not render:
  MathJax's error node (`mjx-merror`, with the TeX error in `data-mjx-error`: red text on yellow in
  the page), an undefined macro (MathJax's noundefined extension draws it as red `mjx-mtext`), and
  TeX left as raw text outside any typeset formula (an unbalanced `$`, a broken delimiter). The
  findings go to test-artifacts/browser/formulas-<folder>-<assignment>.json, a screenshot of the
  first failing formula to formulas-<folder>-<assignment>.png.
  `test_a_broken_formula_is_found` proves the browser check can fail, on each kind of failure.
"""

from __future__ import annotations

import json
import re
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest

from test_browser import ARTIFACTS, ROOT, browser, course, lab, laptop_page  # noqa: F401 (fixtures)

# the page opens one notebook after the other through JupyterLab's own command (window.jupyterapp), instead
# of loading JupyterLab again for each: the server only exposes the app object to the page
LAB_ARGS = ["--LabApp.expose_app_in_browser=True"]

NOTEBOOKS = [(folder, p.name) for folder in ("solutions", "notebooks")
             for p in sorted((ROOT / folder).glob("[0-9][0-9]_*")) if p.is_dir()]


def notebook_path(folder, assignment, root=ROOT):
    return root / folder / assignment / f"{assignment}.ipynb"


# -- the fast pre-check: math found in the markdown source ------------------------------------------

FENCE = re.compile(r"^(`{3,}|~{3,})[^\n]*\n.*?^\1[`~]*[ \t]*$", re.M | re.S)
CODE_SPAN = re.compile(r"(^|[^\\])(`+)([^\n]*?[^`\n])\2(?!`)", re.M)
# the tokens of JupyterLab's removeMath (packages/rendermime/src/latex.ts): delimiters, braces, line breaks
MATH_SPLIT = re.compile(r"(\$\$?|\\(?:begin|end)\{[a-z]*\*?\}|\\[{}$]|[{}]|(?:\n\s*)+|\\\\(?:\(|\)|\[|\]))", re.I)


def math_spans(source: str) -> tuple[list[str], list[str]]:
    """(the formulas of a markdown cell as MathJax receives them, the problems of its delimiters):
    a Python transcription of JupyterLab's removeMath."""
    hidden = FENCE.sub(lambda m: m.group(0).replace("$", "\0"), source)
    hidden = CODE_SPAN.sub(lambda m: m.group(0).replace("$", "\0"), hidden)
    blocks = MATH_SPLIT.split(hidden)
    formulas, problems = [], []
    start = end = None
    braces = 0
    i = 1
    while i < len(blocks):
        block = blocks[i]
        if block and block[0] == "@":
            pass
        elif start is not None:
            if block == end:
                if braces:
                    i += 2
                    continue
                formulas.append("".join(blocks[start:i + 1]).replace("\0", "$"))
                start = end = None
                braces = 0
            elif re.match(r"\n.*\n", block):
                # a blank line ends a paragraph: the formula never closed
                problems.append(f"{blocks[start]!r} opens a formula that the paragraph never closes: "
                                f"{''.join(blocks[start:i])[:80]!r}")
                start = end = None
                braces = 0
            elif block == "{":
                braces += 1
            elif block == "}" and braces:
                braces -= 1
        elif block in ("$", "$$"):
            start, end, braces = i, block, 0
        elif block in ("\\\\(", "\\\\["):
            start, end, braces = i, ("\\\\)" if block.endswith("(") else "\\\\]"), 0
        elif block[:7] == "\\begin{":
            start, end, braces = i, "\\end" + block[6:], 0
        i += 2
    if start is not None:
        problems.append(f"{blocks[start]!r} opens a formula that never closes: {''.join(blocks[start:])[:80]!r}")
    return formulas, problems


def _text_arguments(formula: str):
    """The arguments of every \\text-like command (\\text, \\textrm, \\mbox, ...), braces matched."""
    for match in re.finditer(r"\\(?:text(?:rm|bf|it|tt|sf)?|mbox|mathrm\{\\text)\s*\{", formula):
        depth, j = 1, match.end()
        while j < len(formula) and depth:
            if formula[j] == "\\":
                j += 2
                continue
            depth += {"{": 1, "}": -1}.get(formula[j], 0)
            j += 1
        yield formula[match.end():j - 1]


def formula_problems(formula: str) -> list[str]:
    """What in one formula MathJax 3 cannot typeset (an empty list: nothing known)."""
    problems = []
    body = re.sub(r"\\\\|\\[{}$&#_^%]", "", formula)   # escaped characters are fine
    depth = 0
    for ch in body:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        if depth < 0:
            break
    if depth:
        problems.append(f"unbalanced braces ({'a } too many' if depth < 0 else f'{depth} {{ never closed'})")
    for text in _text_arguments(formula):
        plain = re.sub(r"\$[^$]*\$", "", re.sub(r"\\[{}$&#_^%\\]", "", text))  # math inside \text is fine
        if "`" in plain:
            problems.append(f"backticked code inside \\text{{{text}}} (MathJax: \"'_' allowed only in math mode\"; "
                            f"write the name outside the formula, or \\texttt{{...}} with \\_)")
        elif re.search(r"[_^&#]", plain):
            problems.append(f"a bare {re.search(r'[_^&#]', plain).group(0)!r} inside \\text{{{text}}} "
                            f"(MathJax: allowed only in math mode)")
    for env in set(re.findall(r"\\begin\{([a-z]*\*?)\}", formula)):
        if formula.count(f"\\begin{{{env}}}") != formula.count(f"\\end{{{env}}}"):
            problems.append(f"\\begin{{{env}}} without its \\end{{{env}}}")
    return problems


def markdown_math_problems(nb) -> list[str]:
    found = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        formulas, problems = math_spans(cell.source)
        where = f"cell {index} ({cell.get('id', '?')})"
        found += [f"{where}: {p}" for p in problems]
        found += [f"{where}: {p} in {f[:160]!r}" for f in formulas for p in formula_problems(f)]
    return found


def test_the_pre_check_finds_each_breaking_pattern():
    """Each pattern the pre-check knows is found, and good math passes."""
    good = ("$x_1 + \\frac{a}{b}$, $$\\tau = J^\\mathsf{T} F \\quad \\text{(the law of $x_1$)}$$ "
            "and `a $ in code` and \\begin{align} a &= b \\end{align}")
    assert math_spans(good)[1] == [] and [formula_problems(f) for f in math_spans(good)[0]] == [[], [], []]
    assert len(math_spans(good)[0]) == 3
    assert "backticked code" in formula_problems("\\text{(see `laws.pi_force_step`)}")[0]
    assert "bare '_'" in formula_problems("\\text{x_1}")[0]
    assert "unbalanced braces" in formula_problems("\\frac{a}{b")[0]
    assert "unbalanced braces" in formula_problems("a}")[0]
    assert "never closes" in math_spans("a lone $x_1 here")[1][0]
    assert "paragraph never closes" in math_spans("a lone $x_1 here\n\nnext $y$")[1][0]
    assert math_spans("a lone $x_1 here\n\nnext $y$")[0] == ["$y$"]
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("fine $a$"), nbformat.v4.new_markdown_cell("$\\text{`x_1`}$")]
    assert [p.split(":")[0] for p in markdown_math_problems(nb)] == [f"cell 1 ({nb.cells[1].id})"]


@pytest.mark.parametrize("folder,assignment", NOTEBOOKS, ids=[f"{f}-{a[:2]}" for f, a in NOTEBOOKS])
def test_markdown_math_has_no_known_breaking_pattern(folder, assignment):
    """The fast pre-check of the browser test: every markdown cell's math, read from the source."""
    nb = nbformat.read(str(notebook_path(folder, assignment)), as_version=4)
    problems = markdown_math_problems(nb)
    assert problems == [], f"{folder}/{assignment}: math MathJax cannot typeset:\n" + "\n".join(problems)


# -- the browser check: what MathJax made of every formula in the page ------------------------------

# Per rendered markdown: MathJax's error nodes, undefined macros (red mtext), TeX left as text outside
# any formula, and how many formulas were typeset. Cells are indexed as in the notebook.
FORMULAS_JS = r"""() => {
  const cells = [...document.querySelectorAll('.jp-Notebook .jp-Cell')];
  const latex = e => { const m = e.closest('mjx-math'); return m ? m.getAttribute('data-latex') : e.textContent; };
  const failures = [];
  let typeset = 0, rendered = 0;
  for (const md of document.querySelectorAll('.jp-RenderedMarkdown')) {
    rendered += 1;
    const cell = cells.indexOf(md.closest('.jp-Cell'));
    typeset += md.querySelectorAll('mjx-container').length;
    for (const e of md.querySelectorAll('mjx-container mjx-merror'))
      failures.push({cell, kind: 'MathJax error', error: e.getAttribute('data-mjx-error'), tex: latex(e)});
    for (const e of md.querySelectorAll('mjx-container mjx-mtext'))
      if (/red/.test(e.getAttribute('style') || '') && !e.closest('mjx-merror'))
        failures.push({cell, kind: 'undefined macro', error: e.getAttribute('data-latex') || e.textContent,
                       tex: latex(e)});
    const walker = document.createTreeWalker(md, NodeFilter.SHOW_TEXT, {acceptNode: n =>
        n.parentElement.closest('mjx-container, code, pre, script, style') ? NodeFilter.FILTER_REJECT
                                                                           : NodeFilter.FILTER_ACCEPT});
    for (let n = walker.nextNode(); n; n = walker.nextNode()) {
      const raw = n.textContent.match(/\$|\\(?:[a-zA-Z]+|[()\[\]])/);
      if (raw) failures.push({cell, kind: 'raw TeX in the text', error: `${raw[0]} outside any formula`,
                              tex: n.textContent.trim().slice(0, 200)});
    }
  }
  return {cells: cells.length, rendered, typeset, failures};
}"""


def _kernels(lab, method="GET", kernel=""):
    request = urllib.request.Request(f"{lab.url}/api/kernels{kernel}?token={lab.token}", method=method)
    with urllib.request.urlopen(request, timeout=30) as answer:
        body = answer.read()
    return json.loads(body) if body else None


def open_rendered(page, lab, path, expected_formulas, timeout=90.0):
    """Open a notebook (no code run), scroll through it and wait until MathJax has typeset its formulas:
    `expected_formulas` mjx-containers (the pre-check's count), or no change for 5 s after the last one."""
    if not page.evaluate("() => !!window.jupyterapp"):
        page.goto(f"{lab.url}/lab/workspaces/f{int(time.time() * 1000)}/tree/{path}?reset&token={lab.token}")
        page.wait_for_function("() => !!window.jupyterapp")
    else:   # the page's JupyterLab opens it, as File > Open from Path would, the last notebook closed
        page.evaluate("""async path => {
            const app = window.jupyterapp;
            for (const w of [...app.shell.widgets('main')]) { if (w.context) w.context.model.dirty = false; w.dispose(); }
            await app.commands.execute('docmanager:open', {path, factory: 'Notebook'});
        }""", path)
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    page.wait_for_function("p => window.jupyterapp.shell.currentWidget?.context?.path === p", arg=path)
    page.wait_for_function("() => document.querySelectorAll('.jp-RenderedMarkdown').length > 0")
    deadline, last, since = time.monotonic() + timeout, None, time.monotonic()
    while time.monotonic() < deadline:
        # through the notebook, as a reader scrolls (in case a cell renders only when it is in view)
        page.evaluate("""() => { const cells = [...document.querySelectorAll('.jp-Notebook .jp-MarkdownCell')];
                                 for (const c of cells) c.scrollIntoView({block: 'center'}); }""")
        seen = page.evaluate(FORMULAS_JS)
        if seen["typeset"] >= expected_formulas:
            time.sleep(0.5)   # the last formula's errors are in the page with it
            return page.evaluate(FORMULAS_JS)
        if seen["typeset"] != last:
            last, since = seen["typeset"], time.monotonic()
        elif time.monotonic() - since > 5 and seen["typeset"] > 0:
            return seen
        time.sleep(0.5)
    return page.evaluate(FORMULAS_JS)


def formula_report(nb, seen) -> list[str]:
    out = []
    for f in seen["failures"]:
        cell = nb.cells[f["cell"]] if 0 <= f["cell"] < len(nb.cells) else None
        where = f"cell {f['cell']} ({cell.get('id', '?') if cell else '?'})"
        out.append(f"{where}: {f['kind']} ({f['error']}): {f['tex']}")
    return out


@pytest.fixture(scope="module")
def reader(browser, lab):
    """One page for the module's notebooks, opened in turn; each notebook's kernel is shut down after it."""
    with laptop_page(browser) as page:
        yield page


def look_at_formulas(page, lab, folder, assignment):
    nb = nbformat.read(str(notebook_path(folder, assignment, lab.root)), as_version=4)
    expected = sum(len(math_spans(c.source)[0]) for c in nb.cells if c.cell_type == "markdown")
    before = {k["id"] for k in _kernels(lab)}
    started = time.monotonic()
    try:
        seen = open_rendered(page, lab, f"{folder}/{assignment}/{assignment}.ipynb", expected)
    finally:
        for kernel in _kernels(lab):
            if kernel["id"] not in before:
                _kernels(lab, "DELETE", "/" + kernel["id"])
    seen["seconds"] = round(time.monotonic() - started, 1)
    seen["expected"] = expected
    seen["markdown_cells"] = sum(c.cell_type == "markdown" for c in nb.cells)
    seen["report"] = formula_report(nb, seen)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    name = f"formulas-{folder}-{assignment}"
    (ARTIFACTS / f"{name}.json").write_text(json.dumps(seen, indent=1, ensure_ascii=False))
    (ARTIFACTS / f"{name}.png").unlink(missing_ok=True)
    if seen["failures"]:
        bad = page.locator(".jp-RenderedMarkdown mjx-merror, .jp-RenderedMarkdown mjx-container").first
        if seen["failures"][0]["kind"] == "MathJax error":
            bad = page.locator(".jp-RenderedMarkdown mjx-merror").first
        else:
            bad = page.locator(".jp-Notebook .jp-Cell").nth(seen["failures"][0]["cell"])
        bad.evaluate("e => e.scrollIntoView({block: 'center'})")
        time.sleep(0.3)
        page.screenshot(path=str(ARTIFACTS / f"{name}.png"))
    return nb, seen


@pytest.mark.browser
@pytest.mark.parametrize("folder,assignment", NOTEBOOKS, ids=[f"{f}-{a[:2]}" for f, a in NOTEBOOKS])
def test_every_formula_renders_in_jupyterlab(reader, lab, folder, assignment):
    nb, seen = look_at_formulas(reader, lab, folder, assignment)
    assert seen["rendered"] >= seen["markdown_cells"], (
        f"only {seen['rendered']} of {seen['markdown_cells']} markdown cells rendered in the page")
    assert seen["failures"] == [], (f"{folder}/{assignment}: {len(seen['failures'])} formulas do not render "
                                    f"(see test-artifacts/browser/formulas-{folder}-{assignment}.png):\n"
                                    + "\n".join(seen["report"]))
    assert seen["typeset"] >= seen["expected"], (
        f"MathJax typeset {seen['typeset']} formulas, the markdown holds {seen['expected']}")


BROKEN = {   # a markdown cell: the kind of failure the browser check must report
    "fine $x_1 + \\frac{a}{b}$ and $$\\tau = J^T F$$": None,
    "backticks $\\text{`x_1`}$ here": "MathJax error",
    "undefined $\\foo{x}$ here": "undefined macro",
    "unbalanced $\\frac{a}{b$ here": "raw TeX in the text",
    "display $$\\tau = \\text{(see `laws.pi_force_step`)}$$": "MathJax error",
}


@pytest.mark.browser
def test_a_broken_formula_is_found(reader, lab):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell(source) for source in BROKEN]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    (lab.root / "scratch" / "broken_formulas").mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(notebook_path("scratch", "broken_formulas", lab.root)))
    _, seen = look_at_formulas(reader, lab, "scratch", "broken_formulas")
    found = {(f["cell"], f["kind"]) for f in seen["failures"]}
    assert found == {(i, kind) for i, kind in enumerate(BROKEN.values()) if kind}, seen["report"]
    assert any("'_' allowed only in math mode" in line for line in seen["report"]), seen["report"]
