"""LivePlot: sliders change what is drawn, quickly, and bad values show an error instead of crashing."""

import matplotlib
matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import course_lib as cl  # noqa: E402
from course_lib.widgets import LivePlot  # noqa: E402


def sine(amplitude, frequency):
    t = np.linspace(0, 1, 200)
    if frequency > 9:
        raise ValueError("too fast")
    return {"signal": {"y": (t, amplitude * np.sin(2 * np.pi * frequency * t)), "hlines": {"limit": amplitude}}}


@pytest.fixture(autouse=True)
def _close_figures():
    """Each test's LivePlot figures closed after it (pyplot keeps them, and warns past 20 open)."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def make():
    return LivePlot(sine, sliders={"amplitude": (0.1, 10, 0.1, 1.0), "frequency": (1, 10, 1, 2)},
                    panels={"signal": dict(xlabel="time (s)", ylabel="y (m)")})


def test_moving_a_slider_changes_the_drawn_data():
    live = make()
    _, before = live.line_data("signal", "y")
    live.sliders["amplitude"].value = 3.0  # as a drag would
    _, after = live.line_data("signal", "y")
    np.testing.assert_allclose(after, 3.0 * before)
    assert live.axes["signal"].get_ylabel() == "y (m)"


def test_an_error_is_shown_not_raised():
    live = make()
    live.set(frequency=10)
    assert "too fast" in live.error.value
    live.set(frequency=3)
    assert live.error.value == ""


def test_bad_slider_specs_are_refused():
    with pytest.raises(ValueError, match="outside"):
        LivePlot(sine, sliders={"amplitude": (0, 1, 0.1, 5)}, panels={"signal": {}})
    with pytest.raises(ValueError, match=r"no slider named \['gain'\]"):
        make().set(gain=1)


def test_a_simulation_slider_redraws_fast():
    """Re-simulating 1 s of the arm and redrawing stays near a tenth of a second (the figure is
    not rebuilt); the exact time is the benchmark's business, this only guards gross regressions."""
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    q0 = plant.inverse_kinematics([0.57, 0.0])

    def compute(F):
        push = lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ np.array([F, 0.0])  # noqa: E731
        traj = cl.simulate(plant, push, 1.0, q0=q0)
        return {"force": {"F_x": (traj.t, traj.F[:, 0])}}
    live = LivePlot(compute, sliders={"F": (1, 20, 1, 5)}, panels={"force": dict(ylabel="force (N)")})
    live.set(F=12)
    assert live.line_data("force", "F_x")[1][-1] == pytest.approx(12, rel=0.02)
    assert live.last_update_cpu_seconds < 1.0


def test_values_that_cannot_be_simulated_leave_no_stale_curve():
    """The slider says the new values: the old values' curve must not stay under the error."""
    def unstable_after(gain):
        t = np.linspace(0, 1, 100)
        if gain > 2:
            raise cl.UnstableSimulationError("the simulation became unstable at step 942 (t = 0.942 s): runaway speed")
        return {"force": {"F": (t, gain * t)}}
    live = LivePlot(unstable_after, sliders={"gain": (0.1, 5, 0.1, 1.0)},
                    panels={"force": dict(xlabel="time (s)", ylabel="force (N)")})
    live.set(gain=3.0)
    assert "unstable" in live.error.value
    assert live.line_data("force", "F")[1].size == 0
    texts = [t.get_text() for t in live.axes["force"].texts]
    assert texts == ["unstable at t = 0.942 s"]
    live.set(gain=1.5)
    assert live.error.value == "" and len(live.axes["force"].texts) == 0
    np.testing.assert_allclose(live.line_data("force", "F")[1][-1], 1.5)


def test_limits_hold_while_the_curves_fit_them():
    """After the first drawing a panel keeps its limits while its curves stay inside them and fill at least
    KEEP_VIEW of them; it follows them when they shrink below that, and grows past them by HEADROOM of
    the span when they leave the frame."""
    from course_lib.redraw import HEADROOM, KEEP_VIEW

    live = make()
    ax = live.axes["signal"]
    first = ax.get_ylim()
    live.set(amplitude=0.9)                       # inside, and still most of the frame
    assert ax.get_ylim() == first
    live.set(amplitude=0.9 * KEEP_VIEW)           # inside, but less than KEEP_VIEW of it: the frame shrinks
    assert ax.get_ylim()[1] < first[1]
    live.set(amplitude=3.0)                       # out of the frame: it grows past the curve, with headroom
    top = 3.0 + 0.05 * 6.0                        # autoscaled: matplotlib's 5 % margin
    assert ax.get_ylim() == pytest.approx((-top - HEADROOM * 2 * top, top + HEADROOM * 2 * top), rel=1e-3)
    live.set(amplitude=3.5)                       # and so the next step up still fits
    assert ax.get_ylim() == pytest.approx((-top - HEADROOM * 2 * top, top + HEADROOM * 2 * top), rel=1e-3)
    assert ax.get_xlim() == pytest.approx((-0.05, 1.05))   # the time axis as autoscaled, all along


#: a LivePlot in ipympl's canvas, as JupyterLab shows it (in a process of its own: the back-end is chosen once)
IPYMPL_REDRAWS = r"""
import json, sys
import matplotlib
matplotlib.use("module://ipympl.backend_nbagg")
import matplotlib.pyplot
import numpy as np
from matplotlib._pylab_helpers import Gcf
from course_lib.widgets import LivePlot
from course_lib import direct_force, impedance, monopod


def two_panels(gain, log_gain):
    t = np.linspace(0, 1, 300)
    w = np.logspace(0, 3, 100)
    return {"time": {"y": (t, gain * np.sin(6 * t)), "hlines": {"limit": gain}},
            "bode": {"|G|": (w, log_gain / (1 + w / 30.0))}}


def synthetic():
    return LivePlot(two_panels, sliders={"gain": (0.1, 10, 0.1, 1.0), "log_gain": (0.1, 100, 0.02, 1.0, "log")},
                    panels={"time": dict(xlabel="time (s)", ylabel="y"),
                            "bode": dict(xlabel="w", ylabel="|G|", xscale="log", yscale="log")}, title="check")


def legends_over_the_curves():
    # each legend in the middle of its panel, where the curves pass under it: a redraw draws it over them
    live = synthetic()
    for ax in live.axes.values():
        ax.legend(loc="center")
    live.redraw()
    return live


def pixels(canvas):
    return np.asarray(canvas.get_renderer().buffer_rgba()).copy()


def idle_asks(asked):
    # the drawings asked for by what the kernel runs after every message from the browser (a comm message
    # triggers IPython's post_execute, where pyplot asks every stale figure for a drawing)
    asked.clear()
    Gcf.draw_all()
    return len(asked)


seen = {}
for name, make, moves in (("synthetic", synthetic, [{"gain": 0.95}, {"gain": 0.9}, {"gain": 4.0}, {"log_gain": 0.9},
                                                     {"log_gain": 50.0}, {"gain": 3.8}]),
                          ("legends beside (07)", lambda: monopod.legends_beside(synthetic()),
                           [{"gain": 0.95}, {"gain": 4.0}]),
                          ("legends over the curves", legends_over_the_curves, [{"gain": 0.95}, {"gain": 0.9}]),
                          ("03", impedance.impedance_explorer, [{"m_d": 1.05}, {"m_d": 1.1}, {"k_d": 4000.0}]),
                          ("05", direct_force.force_widget, [{"K_p": 1.9e-5}, {"K_v": 2.1e-7}, {"K_p": 1.0e-4}])):
    live = make()
    live.widget                           # shown in the page
    canvas = live.figure.canvas
    canvas.syncing_data_url = False       # what ipympl does once JupyterLab's front-end is there
    asked, drawn = [], []
    canvas.draw_idle = lambda: asked.append(1)   # the browser answers draw_idle by asking for canvas.draw()
    canvas.mpl_connect("draw_event", lambda event: drawn.append(1))
    canvas.draw()
    first_asks, rows = idle_asks(asked), []
    for values in moves:
        asked.clear()
        drawn.clear()
        live.set(**values)
        full, move_asks = bool(drawn), len(asked)
        idle = idle_asks(asked)
        shown = pixels(canvas)
        canvas.draw()                     # a full drawing of the same figure
        again = pixels(canvas)
        live.figure.savefig(buffer := __import__("io").BytesIO(), format="rgba", dpi=live.figure.dpi)
        saved = np.frombuffer(buffer.getvalue(), np.uint8).reshape(again.shape)
        # pixels more than one level of 255 apart: legends beside the panels leave the layout's last digits
        # (1e-10 of a pixel) to settle, which can move an antialiased edge by one level
        apart = np.abs(shown.astype(int) - again.astype(int)).max(axis=2) > 1
        rows.append({"full": full, "move_asks": move_asks, "idle_asks": idle, "differ": int(apart.sum()),
                     "saved_differ": int((saved != again).any(axis=2).sum())})
    canvas.draw()                                      # (saving the figure left it stale)
    before_hand = idle_asks(asked)
    next(iter(live.axes.values())).set_ylim(-20, 20)   # a change by hand, in a cell of its own: drawn after it
    seen[name] = {"first_asks": first_asks, "moves": rows, "before_hand_asks": before_hand,
                  "by_hand_asks": idle_asks(asked)}
    matplotlib.pyplot.close(live.figure)   # pyplot's stale figures: this widget's only
print(json.dumps(seen))
"""


def test_under_ipympl_a_redraw_from_the_saved_background_is_a_full_drawing():
    """In JupyterLab (ipympl) a move whose limits stay redraws only the curves and what lies over them on the
    saved background: the pixels sent are exactly those of a full drawing, and so is the saved figure (its
    curves are "animated" for blitting); a move that changes the limits is drawn in full at once, without
    asking the browser for a drawing (draw_idle: a round trip before the drawing starts); once drawn,
    the figure asks for no drawing while it sits idle, and a change by hand (a cell that sets a panel's limits)
    asks for one."""
    import json
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", IPYMPL_REDRAWS], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    for name, widget in seen.items():
        rows = widget["moves"]
        # drawn, a figure asks for no drawing of its own while it sits idle (else each drawing's reply from
        # the browser asks for the next: a kernel drawing without end); a change by hand is drawn once
        assert widget["first_asks"] == 0 and all(row["idle_asks"] == 0 for row in rows), (name, widget)
        assert all(row["move_asks"] == 0 for row in rows), (name, "a move asked the browser for a drawing", rows)
        assert (widget["before_hand_asks"], widget["by_hand_asks"]) == (0, 1), (name, widget)
        # (a full drawing after new limits may lay the panels out again a little: its ticks changed)
        assert all(row["differ"] == 0 for row in rows if not row["full"]), (name, rows)
        assert all(row["saved_differ"] == 0 for row in rows), (name, rows)
        assert not all(row["full"] for row in rows), (name, "no move was redrawn from the background", rows)
    assert [row["full"] for row in seen["synthetic"]["moves"]] == [False, False, True, False, True, False], seen


#: 03's explorer (its legends beside the panels) in ipympl's canvas, through moves that change the limits
LEGENDS_BESIDE_REDRAWS = IPYMPL_REDRAWS[:IPYMPL_REDRAWS.index("def two_panels")] + r"""
from matplotlib.legend import Legend

drawn = []
legend_draw = Legend.draw
Legend.draw = lambda self, renderer: (drawn.append(self), legend_draw(self, renderer))[1]
live = impedance.impedance_explorer()
live.widget
canvas = live.figure.canvas
canvas.syncing_data_url = False
full = []
canvas.mpl_connect("draw_event", lambda event: full.append(1))
canvas.draw()
rows = []
for case, change, k_d in (("names change", None, 2000.0), ("same legends", None, 10000.0),
                          ("same legends", None, 2000.0), ("a text changed", "text", 10000.0),
                          ("a text under a legend", "under", 2000.0),
                          ("a text under a legend", None, 10000.0)):
    time_legend = live.axes["time"].get_legend()
    if change == "text":
        time_legend.texts[0].set_text("changed")
    elif change == "under":
        # a text of the panel's, outside it and below its curves (so in the background), under the legend
        box = time_legend.get_window_extent().transformed(live.axes["time"].transAxes.inverted())
        live.axes["time"].text(box.x0 + 0.3 * box.width, box.y0 + 0.3 * box.height, "under", fontsize=6,
                               transform=live.axes["time"].transAxes, zorder=1, clip_on=False)
    drawn.clear(), full.clear()
    live.set(k_d=k_d)
    panels = {id(ax.get_legend()): name for name, ax in live.axes.items()}
    legends = sorted(panels.get(id(legend), "?") for legend in drawn)
    shown = np.asarray(canvas.get_renderer().buffer_rgba()).copy()
    live.figure.savefig(buffer := __import__("io").BytesIO(), format="rgba", dpi=live.figure.dpi)
    saved = np.frombuffer(buffer.getvalue(), np.uint8).reshape(shown.shape)
    rows.append({"case": case, "full": bool(full), "legends_drawn": legends,
                 "differ": int((shown != saved).any(axis=2).sum())})
    canvas.draw()                      # (saving left it stale)
print(json.dumps(rows))
"""


def test_a_full_redraw_puts_back_the_legends_beside_that_stayed_the_same():
    """A move that changes the limits draws the figure in full, but a legend beside its panel that looks as
    it did (same artist, place, texts) and lies on the figure's face alone, then as now, is put back from its
    last drawing: its text costs about a third of such a redraw. A legend made anew, a text changed in it, or
    anything drawn under it has it drawn again. Every time the pixels are those of the figure saved."""
    import json
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LEGENDS_BESIDE_REDRAWS], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(row["full"] for row in rows), rows
    assert all(row["differ"] == 0 for row in rows), rows
    # at 03's defaults the two crossovers coincide and share one name: once k_d moved, each has its own (a new
    # legend for the Bode panel)
    assert [row["legends_drawn"] for row in rows] == [["bode"], [], [], ["time"], ["time"], ["time"]], rows


#: a LivePlot under constrained layout in ipympl's canvas, through moves whose tick labels grow
LAYOUT_HELD = IPYMPL_REDRAWS[:IPYMPL_REDRAWS.index("def two_panels")] + r"""
def signal(amplitude):
    t = np.linspace(0, 1, 200)
    return {"top": {"y": (t, amplitude * np.sin(6 * t))}, "bottom": {"z": (t, amplitude * np.cos(6 * t))}}


live = LivePlot(signal, sliders={"amplitude": (0.1, 1e6, 0.1, 1.0)},
                panels={"top": dict(xlabel="time (s)", ylabel="y (m)"),
                        "bottom": dict(xlabel="time (s)", ylabel="z (m)")})
for ax in live.axes.values():
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)   # labels as wide as their numbers
live.widget
canvas = live.figure.canvas
canvas.syncing_data_url = False
engine = live._layout
layouts, full = [], []
execute = engine.execute
engine.execute = lambda figure: (layouts.append(1), execute(figure))[1]
canvas.mpl_connect("draw_event", lambda event: full.append(1))
canvas.draw()
rows = []
for amplitude in (2.0, 3.0, 300000.0, 500000.0, "redraw"):
    layouts.clear(), full.clear()
    live.redraw() if amplitude == "redraw" else live.set(amplitude=amplitude)
    shown = np.asarray(canvas.get_renderer().buffer_rgba()).copy()
    live.figure.savefig(buffer := __import__("io").BytesIO(), format="rgba", dpi=live.figure.dpi)
    saved = np.frombuffer(buffer.getvalue(), np.uint8).reshape(shown.shape)
    rows.append({"amplitude": amplitude, "full": bool(full), "laid_out": len(layouts),
                 "fits": live._layout_holds(), "differ": int((shown != saved).any(axis=2).sum())})
    canvas.draw()                      # (saving left it stale)
print(json.dumps({"engine": type(engine).__name__, "rows": rows}))
"""


def test_under_ipympl_the_layout_is_kept_while_the_labels_fit_in_it():
    """Under ipympl a figure keeps the layout of its first showing through full redraws while every panel's
    ticks and labels fit in it: constrained layout measures every text of the figure, and a full redraw
    cost about twice as much with it. Tick labels grown past the figure's edge have it laid out again,
    once, and then they fit; `redraw()` lays it out too. Every time the pixels are those of the figure saved."""
    import json
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LAYOUT_HELD], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    rows = seen["rows"]
    assert seen["engine"] == "ConstrainedLayoutEngine", seen
    assert [row["full"] for row in rows] == [True] * 5, rows
    assert [row["laid_out"] for row in rows] == [0, 0, 1, 0, 1], rows   # "-300000" does not fit; "redraw"
    assert all(row["fits"] and row["differ"] == 0 for row in rows), rows


def test_a_failure_may_carry_the_part_that_ran():
    def partial_run(gain):
        t = np.linspace(0, 1, 100)
        if gain > 2:
            error = RuntimeError("stopped at t = 0.5 s")
            error.partial = {"force": {"F": (t[:50], gain * t[:50])}}
            raise error
        return {"force": {"F": (t, gain * t)}}
    live = LivePlot(partial_run, sliders={"gain": (0.1, 5, 0.1, 1.0)},
                    panels={"force": dict(xlabel="time (s)", ylabel="force (N)")})
    live.set(gain=4.0)
    x, y = live.line_data("force", "F")
    assert x.size == 50 and y[-1] == pytest.approx(4.0 * x[-1])
    assert "stopped at t = 0.5 s" in live.axes["force"].texts[0].get_text()


def drag_cpu_seconds(live, moves, tries=3, before=None):
    """The kernel's CPU time of each drag in `moves` ({slider: value}), the least of `tries`: the update
    (compute and new data) plus one Agg draw of the whole figure, what a drag costs under ipympl when it
    changes a panel's limits (one that keeps them redraws from the saved background: bench_widgets.py).
    `before()` runs ahead of every try (e.g. to clear a cache that a real first drag would not find filled)."""
    import time

    times = []
    for values in moves:
        tries_seen = []
        for _ in range(tries):
            live.set(**{name: live.sliders[name].value for name in values})
            if before is not None:
                before()
            started = time.process_time()
            live.set(**values)
            live.figure.canvas.draw()
            tries_seen.append(time.process_time() - started)
            assert live.error.value == "", live.error.value
        times.append(min(tries_seen))
    return times


def test_a_frozen_layout_keeps_the_first_layout():
    live = make()
    live.figure.canvas.draw()
    position = live.axes["signal"].get_position().bounds
    live.freeze_layout()
    assert live.figure.get_layout_engine() is None or type(live.figure.get_layout_engine()).__name__ == "PlaceHolderLayoutEngine"
    live.set(amplitude=9.0)
    live.figure.canvas.draw()
    np.testing.assert_allclose(live.axes["signal"].get_position().bounds, position, atol=0.02)
    assert live.last_compute_cpu_seconds <= live.last_update_cpu_seconds


def test_the_output_area_is_drawn_once_when_the_widget_is_shown(monkeypatch):
    """Headless (no ipympl), the figure is rendered into the output area from the moment the widget is
    asked for: what a notebook sets up before that (styles, legends, positions, `redraw()`) costs one
    render, not one per step; that render counts in `last_update_seconds`; every update after it renders."""
    import time

    import IPython.display

    from course_lib import widgets

    monkeypatch.delenv(widgets.STATIC_ENV, raising=False)
    rendered = []

    def display(*objects, **kwargs):
        time.sleep(0.05)                 # a render that takes its time
        rendered.extend(objects)
    monkeypatch.setattr(IPython.display, "display", display)
    live = make()
    assert rendered == []                # nobody sees the output area yet
    live.axes["signal"].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    live.redraw()
    live.update()
    assert rendered == []
    computed = live.last_update_seconds  # the last update's own time, without a render
    live.widget
    assert rendered == [live.figure] and live.last_update_seconds >= computed + 0.05   # the render counts
    live.widget
    assert rendered == [live.figure]     # asking again draws nothing new
    live.set(amplitude=2.0)
    assert rendered == [live.figure] * 2
    live.redraw()
    assert rendered == [live.figure] * 3


def test_on_a_static_page_the_output_area_is_never_drawn(monkeypatch):
    """The static page shows the figure itself (StaticView): rendering the unused output area is work saved."""
    import IPython.display

    from course_lib import widgets

    monkeypatch.setenv(widgets.STATIC_ENV, "1")
    rendered = []
    monkeypatch.setattr(IPython.display, "display", lambda *objects, **kwargs: rendered.extend(objects))
    live = make()
    assert isinstance(live.widget, widgets.StaticView)
    live.set(amplitude=2.0)
    assert rendered == []


def test_nothing_is_drawn_while_nbgrader_runs_the_notebook(monkeypatch):
    """Under autograde and Validate no page shows a widget (feedback, formgrader and the Validate dialog
    render none): a LivePlot computes its lines, so that what the notebook reads from it is there, and
    draws nothing; outside nbgrader the same calls draw."""
    import IPython.display

    from course_lib import widgets

    monkeypatch.delenv(widgets.STATIC_ENV, raising=False)
    rendered = []
    monkeypatch.setattr(IPython.display, "display", lambda *objects, **kwargs: rendered.extend(objects))
    for mode in ("autograde", "validate"):
        monkeypatch.setenv("NBGRADER_EXECUTION", mode)
        live = make()
        live.widget
        live.set(amplitude=2.0)
        live.redraw()
        assert rendered == [], mode
        x, y = live.line_data("signal", "y")
        assert np.max(np.abs(y)) == pytest.approx(2.0, rel=1e-3), mode   # the lines follow the sliders
    monkeypatch.delenv("NBGRADER_EXECUTION")
    live = make()
    live.widget
    assert rendered == [live.figure]


def test_a_widget_s_figure_is_never_a_stray_picture_under_a_later_cell(tmp_path, monkeypatch):
    """In a kernel with the inline back-end (nbval, the website's build, nbgrader, a plain nbconvert run),
    the next cell that draws a plot shows that plot alone, and so does a later one that also moves a
    slider from code: the widget's figure belongs to its output area, not to pyplot's figures to show
    (which the inline back-end shows, all of them, after the next cell that plots)."""
    import nbformat
    from nbclient import NotebookClient

    from course_lib import widgets

    for name in ("MPLBACKEND", "NBGRADER_EXECUTION", widgets.STATIC_ENV, "COURSE_INTERACTIVE"):
        monkeypatch.delenv(name, raising=False)
    cells = ["import matplotlib.pyplot as plt\nimport numpy as np\nfrom course_lib.notebook import setup\n"
             "from course_lib.widgets import LivePlot\nsetup()",
             "live = LivePlot(lambda a: {'p': {'y': (np.arange(3.0), a * np.arange(3.0))}},\n"
             "                sliders={'a': (0.0, 2.0, 0.1, 1.0)}, panels={'p': dict(xlabel='t (s)', ylabel='y (m)')})\n"
             "live.widget",
             "fig, ax = plt.subplots()\nax.plot([0, 1], [0, 1], label='a line')\nax.legend()",
             "live.set(a=2.0)\nplt.plot([0, 1], [1, 0])"]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    for cell in nb.cells[2:]:
        pictures = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        assert len(pictures) == 1, (cell.source, [list(o.get("data", {})) for o in cell.outputs])
