"""No legend on top of plotted data, where matplotlib can tell (course_lib.plotting.legend_overlaps).

The figures course_lib draws for the notebooks, made as the notebooks make them (their default
arguments; the Agg backend): every legend must leave the lines, points and bars of its axes free.
`loc="best"` is not enough where the curves fill the axes: place the legend beside or outside.
The notebooks' own figures are measured the same way while nbval runs each solution notebook
(tests/test_nbgrader_pipeline.py, which runs their simulations anyway); what they show in JupyterLab is
screenshotted by tests/test_browser.py (test-artifacts/browser/figure-*.png).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from course_lib.plotting import legend_overlaps  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# -- the measure itself ---------------------------------------------------------------------------

def test_a_legend_on_a_line_is_found_and_one_beside_the_axes_is_not():
    fig, ax = plt.subplots(figsize=(6, 4))
    t = np.linspace(0, 1, 200)
    ax.plot(t, np.ones_like(t), label="flat at the top")
    ax.plot(t, t - 1, label="ramp")
    ax.legend(loc="upper left")
    (covered,) = legend_overlaps(fig)
    assert covered and covered.artists == ["flat at the top"] and covered.length > 10, covered
    assert "flat at the top" in str(covered)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))   # beside the axes
    fig.set_layout_engine("constrained")
    (beside,) = legend_overlaps(fig)
    assert not beside, beside


def test_a_straight_line_through_the_legend_counts_without_a_vertex_inside():
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([0, 1], [0, 1], label="data")
    ax.axhline(0.9, color="k", label="level")         # two vertices, both at the axes' edges
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(loc="upper center")
    (covered,) = legend_overlaps(fig)
    assert "level" in covered.artists and covered.length > 20, covered


def test_scatter_points_bars_and_a_figure_legend_count():
    fig, (ax_s, ax_b) = plt.subplots(1, 2, figsize=(8, 3))
    ax_s.scatter([0.05, 0.5], [0.95, 0.5], label="points")
    ax_s.set_xlim(0, 1)
    ax_s.set_ylim(0, 1)
    ax_s.legend(loc="upper left")
    ax_b.bar([0, 1, 2], [3, 3, 3], label="bars")
    ax_b.legend(loc="upper right")
    scatter, bars = legend_overlaps(fig)
    assert scatter.points == 1 and scatter.artists == ["points"], scatter
    assert bars.bars >= 1 and bars.artists == ["bars"], bars
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([0, 1], [1, 1], label="top")
    ax.set_ylim(0, 1.02)
    ax.set_position([0.1, 0.1, 0.85, 0.88])             # up to the figure's top edge, where its legend sits
    fig.legend(loc="upper center")
    assert any(legend_overlaps(fig)), legend_overlaps(fig)


def test_dashed_and_marker_only_lines_and_nan_gaps():
    fig, ax = plt.subplots(figsize=(6, 4))
    x = np.linspace(0, 1, 50)
    y = np.where(x < 0.5, np.nan, 0.05)                 # drawn only in the right half, at the bottom
    ax.plot(x, y, "--", label="right half, bottom")
    ax.plot([0.05], [0.95], "o", label="one marker")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(loc="lower left")                         # over the gap: covers nothing
    assert not legend_overlaps(fig)[0], legend_overlaps(fig)[0]
    ax.legend(loc="upper left")
    assert legend_overlaps(fig)[0].artists == ["one marker"]


# -- the figures course_lib draws for the notebooks --------------------------------------------------

def _sketch_scene():        # 01 demo-sketch: ic.sketch_scene()
    from course_lib import interaction as ic
    return ic.sketch_scene().figure


def _force_feedback_widget():   # 02 widget: ff.force_widget(PIForceController)
    from course_lib import force_feedback as ff
    from test_force_feedback import PIForceController
    return ff.force_widget(PIForceController).figure


def _impedance_explorer():  # 03 widget: imp.impedance_explorer()
    from course_lib import impedance as imp
    return imp.impedance_explorer().figure


def _admittance_explorer():  # 04 widget: adm.admittance_explorer()
    from course_lib import admittance as adm
    return adm.admittance_explorer().figure


def _direct_force_widget():  # 05 widget: df.force_widget()
    from course_lib import direct_force as df
    return df.force_widget().figure


def _sketch_contact_frames():  # 06 frames-figure: hyb.sketch_contact_frames()
    from course_lib import hybrid as hyb
    return hyb.sketch_contact_frames()


def _plot_stroke():          # 06 tilt-run: hyb.plot_stroke({"hybrid (open-loop force)": ..., "motion only": ...})
    from course_lib import hybrid as hyb
    tilt = 0.03
    return hyb.plot_stroke({"hybrid (open-loop force)": hyb.run_stroke(hyb.open_loop_force_controller(), tilt=tilt),
                            "motion only": hyb.run_stroke(hyb.motion_only_controller(), tilt=tilt)},
                           title="Table tilted by +0.03 rad")


def _stroke_widget():        # 06 widget: hyb.stroke_widget(StrokeController)
    from course_lib import hybrid as hyb
    from test_hybrid import StrokeController
    return hyb.stroke_widget(StrokeController).figure


def _plot_contact_force():   # course_lib.plotting on a press of 02's arm
    import course_lib as cl
    from course_lib import force_feedback as ff
    from test_force_feedback import PIForceController
    return cl.plot_contact_force(ff.press(PIForceController([10.0, 0.0])), F_d=[10.0, 0.0]).figure


FIGURES = {   # the function that draws it (as named in the report): how the notebook makes it
    "interaction.sketch_scene": _sketch_scene,
    "force_feedback.force_widget": _force_feedback_widget,
    "impedance.impedance_explorer": _impedance_explorer,
    "admittance.admittance_explorer": _admittance_explorer,
    "direct_force.force_widget": _direct_force_widget,
    "hybrid.sketch_contact_frames": _sketch_contact_frames,
    "hybrid.plot_stroke": _plot_stroke,
    "hybrid.stroke_widget": _stroke_widget,
    "plotting.plot_contact_force": _plot_contact_force,
}


@pytest.mark.parametrize("name", list(FIGURES))
def test_no_legend_covers_plotted_data(name):
    fig = FIGURES[name]()
    covered = [str(o) for o in legend_overlaps(fig) if o]
    assert covered == [], f"{name}: legends on top of data:\n" + "\n".join(covered)


def test_a_liveplot_moves_a_legend_that_covers_its_curves_beside_its_panels():
    """LivePlot's "best" legend on curves that fill a panel moves beside it, every panel's alike (their
    time axes stay aligned); a legend that covers nothing stays where "best" put it."""
    from course_lib.widgets import LivePlot

    t = np.linspace(0.0, 1.0, 200)
    filling = LivePlot(lambda a: {"top": {"sine": (t, np.sin(2 * np.pi * 3 * t)), "cosine": (t, np.cos(2 * np.pi * 3 * t)),
                                          "ramp": (t, 2 * t - 1), "down": (t, 1 - 2 * t)},
                                  "bottom": {"flat": (t, a * np.ones_like(t))}},
                       sliders={"a": (0.0, 2.0, 0.1, 1.0)}, panels={"top": {}, "bottom": {}})
    assert not any(legend_overlaps(filling.figure)), [str(o) for o in legend_overlaps(filling.figure) if o]
    boxes = [ax.get_position() for ax in filling.axes.values()]
    assert abs(boxes[0].x1 - boxes[1].x1) < 0.01, "the panels' right edges differ: the legends moved unlike"
    for ax in filling.axes.values():
        legend = ax.get_legend().get_window_extent()
        assert legend.x0 >= ax.get_window_extent().x1 - 1, "the legend is not beside its panel"
    free = LivePlot(lambda a: {"p": {"low": (t, a * t)}}, sliders={"a": (0.0, 1.0, 0.1, 0.5)}, panels={"p": {}})
    free.axes["p"].set_ylim(0, 2)
    free.update()
    legend = free.axes["p"].get_legend().get_window_extent()
    assert legend.x1 <= free.axes["p"].get_window_extent().x1 + 1, "a legend that covered nothing moved"
