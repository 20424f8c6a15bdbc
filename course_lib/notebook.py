"""Notebook set-up: the first code cell of every course notebook calls `setup()`.

    from course_lib.notebook import setup
    setup()

It makes the same notebook behave well in JupyterLab (interactive ipympl figures)
and headless (CI, nbval, nbgrader: static inline figures rendered by Agg), keeps
library warnings out of the output, and makes NumPy print short, readable numbers.
"""

from __future__ import annotations

import logging
import os
import warnings

import numpy as np

#: Set to "0" or "1" to force static or interactive figures (default: detect).
INTERACTIVE_ENV = "COURSE_INTERACTIVE"


def setup(interactive: bool | None = None) -> None:
    """Prepare this notebook for the course; returns None, prints nothing.

    interactive: True for live ipympl figures, False for static PNGs, None to
    decide from where the notebook runs (live only in a JupyterLab session, never
    under nbgrader, nbval or nbconvert).
    """
    quiet_warnings()
    np.set_printoptions(precision=4, suppress=True, linewidth=100,
                        **({"legacy": "1.25"} if np.lib.NumpyVersion(np.__version__) >= "2.0.0" else {}))
    _choose_matplotlib_backend(interactive)
    # Import the grading checks now, before any student cell runs, so they hold
    # trusted references to numpy, the builtins and course_lib (see course_lib.checks).
    from . import checks, guard  # noqa: F401  (checks: its trusted references are taken now)
    guard.protect_libraries()
    guard.install_guard()   # undo and flag tampering before every hidden-test cell


def quiet_warnings() -> None:
    """Hide the library warnings that would clutter cells (and zero graded ones).

    nbgrader gives a test cell 0 points when anything reaches its stderr. Library
    deprecation and style warnings say nothing useful to a student, so they are
    ignored; a RuntimeWarning (e.g. a division by zero in your own code) is still
    shown, once per place.
    """
    warnings.simplefilter("ignore")
    warnings.simplefilter("once", RuntimeWarning)
    for name in ("matplotlib", "mujoco", "PIL", "traitlets", "asyncio"):
        logging.getLogger(name).setLevel(logging.ERROR)


def is_interactive_session() -> bool:
    """True when a person is looking at the notebook in Jupyter (not a test run)."""
    forced = os.environ.get(INTERACTIVE_ENV, "").strip().lower()
    if forced in ("0", "1", "false", "true", "no", "yes"):
        return forced in ("1", "true", "yes")
    from .checks import is_grading
    if is_grading():                                 # nbgrader autograde / validate
        return False
    # jupyter_server names the session of every kernel it starts for a notebook;
    # nbclient, nbval and nbconvert do not.
    return bool(os.environ.get("JPY_SESSION_NAME"))


def _ipython_kernel():
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    ip = get_ipython()
    return ip if ip is not None and getattr(ip, "kernel", None) is not None else None


def _choose_matplotlib_backend(interactive: bool | None) -> None:
    import matplotlib

    ip = _ipython_kernel()
    if ip is None:
        # a plain Python process (a test, a script): draw off-screen
        matplotlib.use("Agg")
    else:
        if interactive is None:
            interactive = is_interactive_session()
        if interactive and _has_ipympl():
            ip.run_line_magic("matplotlib", "widget")
            hide_figure_headers()
        else:
            ip.run_line_magic("matplotlib", "inline")
            drawn_once_when_shown()
            from .checks import is_grading
            if is_grading():
                figures_as_a_note(ip)
    import matplotlib.pyplot as plt
    plt.rcParams.update({
        "figure.figsize": (7.0, 3.5),
        "figure.dpi": 100,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "legend.frameon": False,
    })


#: What a figure shows while nbgrader runs the notebook (autograde, Validate), instead of its picture
FIGURE_NOTE = "(a figure: drawn when you run the notebook, not while it is graded)"


def drawn_once_when_shown() -> None:
    """With static figures (the inline back-end) a figure is drawn when its cell's output shows it. pyplot's
    own hook after every cell (its REPL display hook, which `%matplotlib inline` installs) draws it once more
    before that, with Agg, to no effect: what shows is the picture drawn for the output (or, while nbgrader
    runs the notebook, a line of text: that drawing was most of a figure's cost there), and the back-end
    closes the cell's figures once shown. So the hook is taken out (`plt.ion()` or `%matplotlib` put it
    back)."""
    import matplotlib.pyplot as plt

    plt.uninstall_repl_displayhook()


def figures_as_a_note(ip) -> None:
    """While nbgrader runs the notebook, a figure is shown as one line of text, not drawn: nobody sees
    Validate's run, and drawing every figure (a layout pass, every text rasterised, a PNG encoded) took
    a good part of each grading. The figures themselves are still made, so a cell that builds one runs as
    it does for the student, and a check can still draw one on its own canvas. (Nor does pyplot draw them
    after each cell: `drawn_once_when_shown`.)"""
    from matplotlib.figure import Figure

    formatters = ip.display_formatter.formatters
    for mime in ("image/png", "image/jpeg", "image/svg+xml", "application/pdf", "text/html"):
        formatters[mime].pop(Figure, None)
    formatters["text/plain"].for_type(Figure, lambda figure, printer, cycle: printer.text(FIGURE_NOTE))


def hide_figure_headers() -> None:
    """Interactive figures without ipympl's "Figure N" title bar (its number grows on every re-run)."""
    try:
        from ipympl.backend_nbagg import Canvas
    except ImportError:
        return
    Canvas.header_visible.default_value = False
    # traitlets keeps the default of an immutable trait in a per-class cache as well
    getattr(Canvas, "_static_immutable_initial_values", {})["header_visible"] = False


def _has_ipympl() -> bool:
    try:
        import ipympl  # noqa: F401
    except ImportError:
        return False
    return True
