"""A LivePlot on a static page (the course's website, COURSE_STATIC_WIDGETS=1: instructor/site.py):
its figure at the sliders' values and a note to open the notebook, no widget a page could not run."""

import matplotlib
matplotlib.use("Agg")
import ipywidgets  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from course_lib import widgets  # noqa: E402
from course_lib.widgets import LivePlot  # noqa: E402


def _ramp(slope):
    t = np.linspace(0, 1, 50)
    return {"p": {"y": (t, slope * t)}}


def _live():
    return LivePlot(_ramp, sliders={"slope": (0.0, 5.0, 0.1, 2.0)}, panels={"p": dict(xlabel="t (s)", ylabel="y (m)")})


def _shown(live, monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda *objects: shown.extend(objects))
    live.widget._ipython_display_()
    return shown


def test_on_a_static_page_the_widget_is_its_figure_and_a_note(monkeypatch):
    monkeypatch.setenv(widgets.STATIC_ENV, "1")
    live = _live()
    assert not isinstance(live.widget, ipywidgets.Widget)
    figure, note = _shown(live, monkeypatch)
    assert isinstance(figure, Figure) and figure is live.figure
    np.testing.assert_allclose(live.line_data("p", "y")[1][-1], 2.0)     # drawn at the slider's first value
    assert "Open the notebook to move the sliders" in note.data and "slope = 2" in note.data


def test_the_shown_values_follow_the_sliders(monkeypatch):
    monkeypatch.setenv(widgets.STATIC_ENV, "1")
    live = _live()
    live.set(slope=3.5)
    _, note = _shown(live, monkeypatch)
    assert "slope = 3.5" in note.data


def test_in_a_notebook_it_stays_a_widget(monkeypatch):
    monkeypatch.delenv(widgets.STATIC_ENV, raising=False)
    assert isinstance(_live().widget, ipywidgets.VBox)
