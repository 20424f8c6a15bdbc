"""course_lib.notebook.setup(): quiet, headless-safe, and the same in every notebook.
(Inside a real kernel it runs first in every solution notebook, see test_nbgrader_pipeline.py.)"""

import subprocess
import sys
import textwrap

from course_lib import notebook


def run_python(code, **env):
    import os
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=120)


def test_setup_in_plain_python_is_silent_headless_and_quiet():
    result = run_python("""
        import warnings
        import numpy as np
        from course_lib.notebook import setup
        assert setup() is None
        import matplotlib
        assert matplotlib.get_backend().lower() == "agg", matplotlib.get_backend()
        warnings.warn("old API", DeprecationWarning)
        warnings.warn("style", UserWarning)
        print(repr(np.float64(1.5)), np.array([1 / 3, 1e-12]))
        import course_lib.checks  # imported by setup(), before any student code
    """)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    assert result.stdout.strip() == "1.5 [0.3333 0.    ]"


def test_interactive_only_in_a_jupyter_session(monkeypatch):
    for name in ("COURSE_INTERACTIVE", "NBGRADER_EXECUTION", "JPY_SESSION_NAME"):
        monkeypatch.delenv(name, raising=False)
    assert not notebook.is_interactive_session()
    monkeypatch.setenv("JPY_SESSION_NAME", "/home/me/01_interaction_control.ipynb")
    assert notebook.is_interactive_session()
    monkeypatch.setenv("NBGRADER_EXECUTION", "autograde")
    assert not notebook.is_interactive_session()
    monkeypatch.setenv("COURSE_INTERACTIVE", "1")
    assert notebook.is_interactive_session()


def test_interactive_figures_have_no_numbered_title_bar():
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend()      # importing ipympl's back end switches to it: put it back after
    try:
        from ipympl.backend_nbagg import Canvas
        from matplotlib.figure import Figure

        notebook.hide_figure_headers()
        assert Canvas(Figure()).header_visible is False
    finally:
        plt.switch_backend(backend)


def test_while_nbgrader_grades_a_figure_is_a_note_and_is_not_drawn(monkeypatch):
    """In a kernel under autograde or Validate (NBGRADER_EXECUTION), a cell that makes a figure runs as it
    does for the student and shows one line saying so instead of a picture (nobody sees Validate's run,
    and the drawing took a good part of every grading), and no figure is drawn but one a cell draws itself;
    a check can still draw the figure on its own canvas. Outside nbgrader the same cells show the figure as
    a PNG, each figure drawn only for it (pyplot's hook after each cell drew it once more)."""
    import json

    import nbformat
    from nbclient import NotebookClient

    from course_lib.notebook import FIGURE_NOTE

    cells = ["from course_lib.notebook import setup\nsetup()\nimport matplotlib.pyplot as plt\n"
             "import matplotlib.figure\ndrawn = []\ndraw = matplotlib.figure.Figure.draw\n"
             "matplotlib.figure.Figure.draw = lambda figure, renderer: "
             "(drawn.append(figure.get_label()), draw(figure, renderer))[1]",
             "fig, ax = plt.subplots(num='first')\nax.plot([0, 1], [0, 2], label='line')\nax.legend();",
             "fig2 = plt.figure('second')\nfig2.add_subplot().plot([1, 2])\nplt.show()",
             "fig3 = plt.figure('third')\nfig3.add_subplot().plot([1, 2])\nfig3.canvas.draw()\n"
             "print('drawn', fig3.canvas.get_renderer().width > 0)",
             "print('figures drawn:', sorted(set(drawn)))",
             # how often the inline back-end draws a figure for its PNG, as its output formatter does
             "from IPython.core.pylabtools import print_figure\nfrom matplotlib_inline.config import InlineBackend\n"
             "probe = plt.figure('probe')\nprobe.add_subplot().plot([1, 2])\nbefore = len(drawn)\n"
             "print_figure(probe, 'png', **InlineBackend.instance().print_figure_kwargs)\nplt.close(probe)\n"
             "import json\nfrom collections import Counter\n"
             "print(json.dumps({**Counter(drawn[:before]), 'one PNG': len(drawn) - before}))"]
    for name in ("MPLBACKEND", "COURSE_INTERACTIVE", "NBGRADER_EXECUTION"):
        monkeypatch.delenv(name, raising=False)
    for mode in ("autograde", "validate", None):
        if mode:
            monkeypatch.setenv("NBGRADER_EXECUTION", mode)
        else:
            monkeypatch.delenv("NBGRADER_EXECUTION", raising=False)
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
        NotebookClient(nb, timeout=120, kernel_name="python3").execute()
        shown = [[o for o in cell.outputs if o.output_type in ("display_data", "execute_result")] for cell in nb.cells]
        stderr = [o for cell in nb.cells for o in cell.outputs if o.get("name") == "stderr"]
        assert not stderr, (mode, stderr)
        printed = ["".join(o.get("text", "") for o in cell.outputs if o.get("name") == "stdout") for cell in nb.cells]
        assert "drawn True" in printed[3], mode
        # graded, only the figure a cell draws itself is drawn; else a figure is drawn for its PNG only (not
        # also by pyplot's hook after each cell, before the PNG)
        assert f"figures drawn: {['third'] if mode else ['first', 'second', 'third']}" in printed[4], (mode, printed[4])
        draws = json.loads(printed[5])
        assert draws["one PNG"] >= 1 and (mode or draws["first"] == draws["second"] == draws["one PNG"]), (mode, draws)
        for outputs in shown[1:4]:
            assert len(outputs) == 1, (mode, outputs)
            if mode:
                assert outputs[0]["data"] == {"text/plain": FIGURE_NOTE}, mode
            else:
                assert "image/png" in outputs[0]["data"], outputs[0]["data"].keys()
