"""Sliders that re-compute and redraw a plot: the course's one widget pattern.

    def compute(K_p, K_i):
        traj = cl.simulate(...)
        return {"force": {"F_x": (traj.t, traj.F[:, 0])}}

    live = LivePlot(compute, sliders={"K_p": (0, 5, 0.1, 1.0), "K_i": (0, 50, 1, 10)},
                    panels={"force": dict(xlabel="time (s)", ylabel="contact force (N)")})
    live.widget        # display this in the notebook

`compute(**values)` returns, for each panel, a dict of labelled `(x, y)` lines
(and optionally `"hlines": {label: y}` for reference levels). The figure is drawn
once; a slider change only replaces the lines' data and redraws. A panel keeps its
limits while the new curves stay inside them and fill at least half of them (redraw.KEEP_VIEW),
and grows past the curves with some headroom when they leave it: the frame holds still
while a slider moves a little. With the ipympl backend (`course_lib.notebook.setup()`
picks it in JupyterLab) the figure itself is the widget, and a move that keeps the limits
redraws only the curves and what lies over them on the figure's saved background (the
axes, ticks and labels: their text costs most of a full drawing), pixel for pixel what a
full drawing gives; a move that changes them is drawn in full at once, in the layout of the
figure's first showing while its ticks and labels fit in it, with the legends beside the
panels put back from their last drawing where they stayed the same. Elsewhere it is
re-rendered into an output area, from the moment the widget is first asked for
(`live.widget`): what is set up before that (styles, legends, a frozen layout, `redraw()`)
is rendered once, as it is then, not once per step. On a static page (the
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

from .redraw import CURVES, legend_look, lies_beside, over_the_background, still_fits, with_headroom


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
        self._scaled = False          # autoscaled once: from then on limits are kept while the curves fit them
        self._background = None       # (what it shows, the saved pixels) of the figure without its curves
        self._with_legends = None     # (the legends beside the panels, the pixels): the background with them
        self._legend_pixels = {}      # panel -> (its legend beside, its look, its pixels): see `_put_beside`
        self._draw_event = None       # the draw_event connection that saves it (ipympl)
        self._layout = None           # the layout engine held back while ipympl shows the figure: `_lay_out`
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
            if self._output is None:
                self._start_blitting()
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
            self._rescale(ax)
        self._scaled = True

    def _rescale(self, ax):
        """Autoscale `ax` to its lines, but keep its limits while the new curves stay inside them and fill at
        least KEEP_VIEW of them along each axis (in the axis's own scale): the frame holds still while a
        slider moves a little, and the figure is then redrawn from its saved background (see `_blit`)."""
        old = ax.get_xlim(), ax.get_ylim()
        ax.relim()
        ax.autoscale_view()
        if not self._scaled:
            return
        for axis, before, now, data, set_limits in (
                (ax.xaxis, old[0], ax.get_xlim(), ax.dataLim.intervalx, ax.set_xlim),
                (ax.yaxis, old[1], ax.get_ylim(), ax.dataLim.intervaly, ax.set_ylim)):
            log = axis.get_scale() == "log"
            if now == before:
                continue
            if still_fits(before, data, log):
                set_limits(before, auto=None)
            else:
                set_limits(with_headroom(before, now, log), auto=None)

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
        self._background = None
        if self._layout is not None:    # laid out again as well, for what changed
            self._layout.execute(self.figure)
        self._draw()

    def _draw(self):
        if _unseen():              # nbgrader runs the notebook: nobody sees the widget
            self._stale = True
            return
        if self._output is None:
            if self._shown:
                self._blit()
            else:              # ipympl draws it when the browser first shows it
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

    def _blit(self):
        """Redraw the figure for ipympl. If nothing below the curves changed since the last full drawing
        (limits, layout, size), its saved background is put back (with the legends beside the panels:
        `_restore`) and the curves and what lies over them (spines, legends inside a panel, texts) are drawn
        on it in the order of a full drawing; the canvas then sends the changed pixels. Else the whole figure
        is drawn now and sent (`_drawn` saves the new background): not asked of the browser (`draw_idle`),
        which would answer with a request to draw, a round trip of its own (about 0.1 s in JupyterLab) before
        the drawing starts. An Agg drawing of every text of the figure costs most of a full redraw, the curves
        alone a small part.

        Those artists are "animated" (matplotlib's blitting): a change of their data then asks ipympl for no
        full drawing of its own; every full drawing ends with them (`_drawn`), and saving the figure
        (the inline back-end, a static page) draws them as always."""
        canvas = self.figure.canvas
        self._start_blitting()
        overlays, _ = self._overlays()
        if self._background is None or self._background[0] != self._background_shows():
            self._lay_out()
            canvas.draw()
            return
        self._paint_on_background(overlays)
        canvas.blit(self.figure.bbox)
        self._drawn_as_it_is()

    def _lay_out(self):
        """Before a full redraw under ipympl: the figure keeps the layout of its first showing while every
        panel's ticks and labels, as they are now, still fit in it (inside the figure and clear of the
        other panels); else its layout engine lays it out again. Constrained layout measures every text
        of the figure, and a full redraw cost about twice as much with it."""
        if self._layout is not None and not self._layout_holds():
            self._layout.execute(self.figure)

    def _layout_holds(self):
        """True if each panel's tight box (its ticks, labels and title; legends left out) lies inside the
        figure and clear of every other panel's."""
        renderer = self.figure.canvas.get_renderer()
        boxes = [ax.get_tightbbox(renderer, bbox_extra_artists=[]) for ax in self.axes.values()]
        whole = self.figure.bbox
        inside = all(whole.x0 <= box.x0 and box.x1 <= whole.x1 and whole.y0 <= box.y0 and box.y1 <= whole.y1
                     for box in boxes)
        return inside and not any(a.overlaps(b) for k, a in enumerate(boxes) for b in boxes[k + 1:])

    def _paint_on_background(self, overlays):
        """The saved background put back with the legends beside the panels (`_restore`), and the other
        `overlays` drawn on it in their order."""
        beside, over = [], []
        for ax, artist in overlays:
            (beside if lies_beside(ax, artist) else over).append((ax, artist))
        self._restore(beside)
        for ax, artist in over:
            ax.draw_artist(artist)

    def _restore(self, beside):
        """Put the saved background back, with the legends beside the panels (`beside`: (panel, legend))
        on it: from the second saved background while they are the same legends, else put on it now
        (`_put_beside`) and that one saved again."""
        canvas = self.figure.canvas
        saved = self._with_legends
        if saved is not None and len(saved[0]) == len(beside) and all(
                a is b for a, (_, b) in zip(saved[0], beside)):
            canvas.restore_region(saved[1])
            return
        canvas.restore_region(self._background[1])
        for ax, legend in beside:
            self._put_beside(ax, legend)
        self._with_legends = ([artist for _, artist in beside], canvas.copy_from_bbox(self.figure.bbox))

    def _put_beside(self, ax, legend):
        """Draw a legend beside its panel on the restored background, or put back its pixels of the last
        drawing of it where it looks the same and lay on the same one colour then as now (`legend_look`):
        the pixels are then those a drawing gives. A full redraw (new limits) leaves the legends beside as
        they were, and their text cost about a third of it."""
        canvas = self.figure.canvas
        look, box = legend_look(canvas, legend)
        kept = self._legend_pixels.get(ax)
        if look is not None and kept is not None and kept[0] is legend and kept[1] == look:
            canvas.restore_region(kept[2])
            return
        ax.draw_artist(legend)
        if look is None:
            self._legend_pixels.pop(ax, None)
        else:
            self._legend_pixels[ax] = (legend, look, canvas.copy_from_bbox(box))

    def _start_blitting(self):
        """From the widget's first showing under ipympl: the artists over the background are animated before
        the browser's first full drawing, which then saves the background (`_drawn`)."""
        if self._draw_event is not None:
            return
        # Legends beside the panels (under constrained layout) take one drawing to settle: the layout uses
        # where the last drawing put them. Settled now, so the browser's first drawing is the one every
        # later drawing gives, and a redraw on its background is pixel for pixel a full drawing.
        self.figure.draw_without_rendering()
        engine = self.figure.get_layout_engine()
        if engine is not None and type(engine).__name__ != "PlaceHolderLayoutEngine":
            self._layout = engine            # from now on laid out only when needed (`_lay_out`)
            self.figure.set_layout_engine("none")
        self._overlays()
        self._draw_event = self.figure.canvas.mpl_connect("draw_event", self._drawn)
        # pyplot's interactive mode asks for a full drawing whenever an artist changes (new data, limits set
        # again to the same values): a LivePlot draws its figure itself after every change it makes
        self.figure.stale_callback = None

    def _overlays(self):
        """(panel, artist) of what is drawn on the saved background, marked animated (see `_blit`), and
        whether any of them was not animated yet (made since the last redraw)."""
        found = [(ax, artist) for ax in self.axes.values() for artist in over_the_background(ax)]
        new = [artist for _, artist in found if not artist.get_animated()]
        for artist in new:
            artist.set_animated(True)
        return found, bool(new)

    def _drawn(self, event):
        """After a full drawing on the screen (not a saved figure): save what it drew (every animated artist
        left out) as the background, then draw those artists on it."""
        canvas = self.figure.canvas
        if event.canvas is not canvas or canvas.is_saving():
            return
        overlays, drawn_below = self._overlays()
        # an artist made since the last redraw (and so not animated yet) is in this drawing: no background then
        self._background = None if drawn_below else (self._background_shows(), canvas.copy_from_bbox(self.figure.bbox))
        self._with_legends = None
        if self._background is None:
            for ax, artist in overlays:
                ax.draw_artist(artist)
        else:
            self._paint_on_background(overlays)     # and the background with the legends beside saved
        self._drawn_as_it_is()

    def _drawn_as_it_is(self):
        """The figure on the screen is the figure as it is now: not stale. Else pyplot, which after every
        message from the browser (each of ipympl's replies, each slider move) asks every stale figure for a
        drawing, would ask for one after each drawing, and the kernel would draw without end."""
        self.figure.stale = False

    def _background_shows(self):
        """What the saved background depends on: the canvas's size, and per panel its place, limits,
        scales, labels and the artists drawn below the curves."""
        size = self.figure.canvas.get_width_height(physical=True)
        title = self.figure.get_suptitle()
        # a panel's place to a hundredth of a pixel: the layout of a saved copy differs in the last digits
        return (size, self.figure.dpi, title, tuple(
            (tuple(round(v * n, 2) for v, n in zip(ax.get_position().bounds, size * 2)),
             ax.get_xlim(), ax.get_ylim(), ax.get_xscale(), ax.get_yscale(),
             ax.get_xlabel(), ax.get_ylabel(), sum(1 for a in ax.get_children() if a.get_zorder() < CURVES))
            for ax in self.axes.values()))

    def line_data(self, panel, label):
        """The `(x, y)` data currently drawn for a line (for tests and self-checks)."""
        line = self._lines[(panel, label)]
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
