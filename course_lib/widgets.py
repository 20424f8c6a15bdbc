"""Sliders that re-compute and redraw a plot: the course's one widget pattern.

    def compute(K_p, K_i):
        traj = cl.simulate(...)
        return {"force": {"F_x": (traj.t, traj.F[:, 0])}}

    live = LivePlot(compute, sliders={"K_p": (0, 5, 0.1, 1.0), "K_i": (0, 50, 1, 10)},
                    panels={"force": dict(xlabel="time (s)", ylabel="contact force (N)")})
    live.widget        # display this in the notebook

`compute(**values)` returns, for each panel, a dict of labelled `(x, y)` lines
(and optionally `"hlines": {label: y}` for reference levels). The figure is drawn
once; a slider change only replaces the lines' data and redraws, which keeps the
response within about a tenth of a second when `compute` is fast. With the ipympl
backend (`course_lib.notebook.setup()` picks it in JupyterLab) the figure itself is
the widget; elsewhere it is re-rendered into an output area, from the moment the
widget is first asked for (`live.widget`): what is set up before that (styles, legends,
a frozen layout, `redraw()`) is rendered once, as it is then, not once per step. On a static page (the
course's website, built with COURSE_STATIC_WIDGETS=1 by instructor/site.py) no kernel
moves the sliders: `live.widget` shows the figure at the sliders' values and a note
to open the notebook. While nbgrader runs the notebook (autograde, Validate) a LivePlot
computes its lines but draws nothing: neither the feedback page, the formgrader nor the
Validate dialog shows a widget, so a drawing there would only cost grading time.
"""

from __future__ import annotations

import html
import os
import re
import time

import ipywidgets
import matplotlib
import matplotlib.pyplot as plt
import numpy as np


def _slider(name, spec):
    if isinstance(spec, ipywidgets.Widget):
        return spec
    try:
        low, high, step, value = spec[:4]
    except (TypeError, ValueError):
        raise ValueError(f"slider {name!r}: give (min, max, step, value) or an ipywidgets slider, "
                         f"got {spec!r}") from None
    if not low <= value <= high:
        raise ValueError(f"slider {name!r}: its value {value} lies outside [{low}, {high}]")
    kind = spec[4] if len(spec) > 4 else "linear"
    style = {"description_width": "initial"}
    if kind == "log":  # min and max are the values at the ends, not exponents
        return ipywidgets.FloatLogSlider(value=value, base=10, min=np.log10(low), max=np.log10(high),
                                         step=step, description=name, continuous_update=False, style=style)
    return ipywidgets.FloatSlider(value=value, min=low, max=high, step=step, description=name,
                                  continuous_update=False, readout_format=".3g", style=style)


#: "1" when the notebook runs to become a static web page (instructor/site.py): no kernel behind the sliders
STATIC_ENV = "COURSE_STATIC_WIDGETS"


def _static_page():
    return os.environ.get(STATIC_ENV, "").strip() == "1"


class StaticView:
    """What a LivePlot shows on a static page: its figure at the sliders' values, and a note that the
    sliders move in the notebook."""

    def __init__(self, live):
        self.live = live

    def _ipython_display_(self):
        from IPython.display import HTML, display

        values = ", ".join(f"{name} = {slider.value:.3g}" for name, slider in self.live.sliders.items())
        display(self.live.figure)
        display(HTML(f"<p class='course-static-widget'>{self.live.error.value}<em>Open the notebook to move "
                     f"the sliders</em> (shown here at {html.escape(values)}).</p>"))


def _unseen():
    """True while nbgrader runs the notebook: what a widget draws then is shown to nobody."""
    from .checks import is_grading

    return is_grading()


def _uses_ipympl():
    return "ipympl" in matplotlib.get_backend() or "widget" in matplotlib.get_backend()


class LivePlot:
    """A figure of one or more panels whose lines follow a set of sliders."""

    def __init__(self, compute, sliders, panels, title=None, figsize=None):
        self.compute = compute
        self.sliders = {name: _slider(name, spec) for name, spec in sliders.items()}
        self.panels = dict(panels)
        self.last_update_seconds = None      # wall-clock time of the last redraw, s
        self.last_update_cpu_seconds = None  # its CPU time in this process (other jobs do not count), s
        self.last_compute_cpu_seconds = None  # the part of it that `compute` took, s
        self.error = ipywidgets.HTML()
        interactive = plt.isinteractive()
        plt.ioff()  # the figure is shown by the widget, not by the cell's output
        try:
            self.figure, axes = plt.subplots(len(self.panels), 1, squeeze=False,
                                             figsize=figsize or (7, 2.8 * len(self.panels)),
                                             layout="constrained")
        finally:
            if interactive:
                plt.ion()
        if not _uses_ipympl():
            # pyplot lets go of it (the output area shows it): else the inline back-end would also show
            # it as a stray picture under a later cell that changes it (a `set`, new legends) or plots
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            plt.close(self.figure)
            FigureCanvasAgg(self.figure)   # drawn off-screen, as before (close left it a bare canvas)
        self.axes = dict(zip(self.panels, axes[:, 0]))
        for name, ax in self.axes.items():
            options = self.panels[name]
            ax.set_xlabel(options.get("xlabel", ""))
            ax.set_ylabel(options.get("ylabel", ""))
            ax.set_xscale(options.get("xscale", "linear"))
            ax.set_yscale(options.get("yscale", "linear"))
            ax.grid(True, alpha=0.3, which="both")
        if title:
            self.figure.suptitle(title)
        self._lines = {}
        self._output = None if _uses_ipympl() else ipywidgets.Output()
        if self._output is None:
            self.figure.canvas.header_visible = False  # ipympl's "Figure 1" title bar
        self._holding = False
        self._failure_marks = []
        # the output area is rendered into once the widget is asked for (nobody sees it before): until
        # then a redraw only marks it stale; on a static page never (StaticView shows the figure itself)
        self._shown, self._stale = False, False
        for slider in self.sliders.values():
            slider.observe(self._moved, names="value")
        self.update()
        self._legends_beside_covered_data()
        view = self.figure.canvas if self._output is None else self._output
        self._widget = ipywidgets.VBox([ipywidgets.VBox(list(self.sliders.values())), self.error, view])
        if _static_page():
            self._widget = StaticView(self)

    @property
    def widget(self):
        """What to display: the sliders, the error line and the figure (on a static page, a `StaticView`)."""
        if not self._shown and not isinstance(self._widget, StaticView):
            self._shown = True
            if self._stale:   # the last update's drawing, done now: its time counts in the update's
                started, started_cpu = time.perf_counter(), time.process_time()
                self._draw()
                if self.last_update_seconds is not None:
                    self.last_update_seconds += time.perf_counter() - started
                    self.last_update_cpu_seconds += time.process_time() - started_cpu
        return self._widget

    @property
    def values(self):
        return {name: slider.value for name, slider in self.sliders.items()}

    def set(self, **values):
        """Move sliders from code (tests, worked examples) and redraw once."""
        unknown = set(values) - set(self.sliders)
        if unknown:
            raise ValueError(f"no slider named {sorted(unknown)}; the sliders are {sorted(self.sliders)}")
        self._holding = True  # one redraw for all the moves, not one per slider
        try:
            for name, value in values.items():
                self.sliders[name].value = value
        finally:
            self._holding = False
        self.update()

    def _moved(self, change):
        if not self._holding:
            self.update()

    def update(self):
        """Re-compute with the sliders' values and replace the drawn data."""
        started, started_cpu = time.perf_counter(), time.process_time()
        try:
            result = self.compute(**self.values)
        except Exception as error:  # show it next to the sliders, and never the previous values' curves
            self.error.value = (f"<span style='color:#b00'>These values could not be simulated: "
                                f"{html.escape(type(error).__name__)}: {html.escape(str(error))}</span>")
            self._show_failure(error)
            return
        computed_cpu = time.process_time()
        self.error.value = ""
        self._clear_failure()
        self._draw_lines(result)
        self._draw()
        self.last_update_seconds = time.perf_counter() - started
        self.last_update_cpu_seconds = time.process_time() - started_cpu
        self.last_compute_cpu_seconds = computed_cpu - started_cpu

    def freeze_layout(self):
        """Lay the figure out once, for the sliders' first values, and keep that layout: a redraw then
        costs no layout pass (constrained layout measures every text of the figure on every draw)."""
        engine = self.figure.get_layout_engine()
        if engine is not None:
            engine.execute(self.figure)
            self.figure.set_layout_engine("none")

    def _draw_lines(self, result):
        for panel, lines in result.items():
            ax = self.axes[panel]
            for label, data in lines.items():
                if label == "hlines":
                    for ref_label, level in data.items():
                        self._hline(ax, panel, ref_label, level)
                    continue
                x, y = data
                key = (panel, label)
                if key not in self._lines:
                    self._lines[key], = ax.plot(x, y, label=label)
                    ax.legend(loc="best", fontsize="small")
                else:
                    self._lines[key].set_data(x, y)
            ax.relim()
            ax.autoscale_view()

    def _legends_beside_covered_data(self):
        """If a legend covers curves at the sliders' first values, every panel's legend moves beside its
        panel, to the right (constrained layout narrows the panels alike, so that their time axes stay
        aligned): where curves fill a panel, "best" is not enough. Figures laid out by hand (no layout
        engine) keep their legends."""
        from .plotting import legend_overlaps

        if _unseen() or self.figure.get_layout_engine() is None or not any(
                ax.get_legend() for ax in self.axes.values()):
            return
        if any(legend_overlaps(self.figure)):
            for ax in self.axes.values():
                if ax.get_legend() is not None:
                    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", borderaxespad=0.0)

    def _show_failure(self, error):
        """Blank the curves of the values that failed (or draw the part that ran, if the error
        carries it as `partial`, a dict like compute's), and mark where and why it stopped."""
        for key, line in self._lines.items():
            if key[1] != "hline":
                line.set_data([], [])
        partial = getattr(error, "partial", None) or getattr(error.__cause__, "partial", None)
        if isinstance(partial, dict):
            self._draw_lines({panel: lines for panel, lines in partial.items() if panel in self.axes})
        stopped = re.search(r"t = ([0-9.]+) s", str(error))
        why = "unstable" if "unstable" in str(error) else "stopped"
        self._clear_failure()
        for ax in self.axes.values():
            label = f"{why} at t = {stopped.group(1)} s" if stopped else f"{why}: no curve for these values"
            marks = [ax.text(0.5, 0.5, label, transform=ax.transAxes, ha="center", va="center",
                             color="#b00", fontsize="large", bbox=dict(fc="white", ec="#b00", alpha=0.9))]
            if stopped and ax.get_xlabel().startswith("time"):
                marks.append(ax.axvline(float(stopped.group(1)), color="#b00", ls=":", lw=1.5))
            self._failure_marks.extend(marks)
        self._draw()

    def _clear_failure(self):
        for mark in self._failure_marks:
            mark.remove()
        self._failure_marks = []

    def _hline(self, ax, panel, label, level):
        key = (panel, "hline", label)
        if key not in self._lines:
            self._lines[key] = ax.axhline(level, ls="--", color="0.4", lw=1, label=label)
            ax.legend(loc="best", fontsize="small")
        else:
            self._lines[key].set_ydata([level, level])

    def redraw(self):
        """Draw the figure again as it is now, without re-computing (after a change of style or legends)."""
        self._draw()

    def _draw(self):
        if _unseen():              # nbgrader runs the notebook: nobody sees the widget
            self._stale = True
            return
        if self._output is None:
            self.figure.canvas.draw_idle()
            return
        if not self._shown:        # the output area is not shown yet: render it when it is (see widget)
            self._stale = True
            return
        self._stale = False
        from IPython.display import display
        with self._output:
            self._output.clear_output(wait=True)
            display(self.figure)

    def line_data(self, panel, label):
        """The `(x, y)` data currently drawn for a line (for tests and self-checks)."""
        line = self._lines[(panel, label)]
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
