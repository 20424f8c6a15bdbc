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
