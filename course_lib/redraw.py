"""How a LivePlot redraws (see `course_lib.widgets`): when a panel keeps its limits, and, under ipympl, what is
drawn on the figure's saved background: the artists that lie over it, the legends that lie beside their panels,
and when a legend's pixels of an earlier drawing may be put back instead of drawing it again."""

from __future__ import annotations

import numpy as np

#: a panel keeps its limits while its new curves stay inside them and span at least this share of them
KEEP_VIEW = 0.5
#: when the curves leave a panel, its limits grow past them by this share of their span on that side
HEADROOM = 0.15


def still_fits(before, data, log):
    """True if the interval `data` (the curves' extent) lies inside the limits `before` and spans at least
    KEEP_VIEW of them (in log10 on a log axis)."""
    with np.errstate(all="ignore"):
        (b0, b1), (n0, n1) = (np.sort(np.log10(v) if log else np.asarray(v, dtype=float)) for v in (before, data))
    if not np.all(np.isfinite([b0, b1, n0, n1])) or b1 <= b0:
        return False
    return b0 <= n0 and n1 <= b1 and (n1 - n0) >= KEEP_VIEW * (b1 - b0)


def with_headroom(before, now, log):
    """The new limits `now`, widened by HEADROOM of their span on each side where they grew past `before`
    (in log10 on a log axis): the next moves in the same direction then still fit."""
    with np.errstate(all="ignore"):
        (b0, b1), (n0, n1) = (np.log10(v) if log else np.asarray(v, dtype=float) for v in (before, now))
    if not np.all(np.isfinite([b0, b1, n0, n1])) or n1 == n0:
        return now
    grow = HEADROOM * (n1 - n0)
    low, high = (n0 - grow if n0 < b0 else n0), (n1 + grow if n1 > b1 else n1)
    return (10 ** low, 10 ** high) if log else (low, high)


#: the z-order of the curves (Line2D's default): a redraw draws what is at or above it on the saved background
CURVES = 2


def over_the_background(ax):
    """The visible artists of `ax` that a redraw draws on the saved background, in the order Axes.draw
    draws them: from the curves' z-order up (lines, spines, texts, legends), not the axes' own patch and axes."""
    below = (ax.patch, ax.xaxis, ax.yaxis)
    return sorted((a for a in ax.get_children()
                   if all(a is not b for b in below) and a.get_visible() and a.get_zorder() >= CURVES),
                  key=lambda a: a.get_zorder())


def lies_beside(ax, artist):
    """True for a legend wholly outside its panel. The curves are clipped to the panel, so nothing they draw
    lands on it: a redraw takes it from a second saved background, the first with the legends beside drawn
    on it, while they stay the same (their text costs about half of a redraw)."""
    from matplotlib.legend import Legend

    if not isinstance(artist, Legend) or not all(line.get_clip_on() for line in ax.lines):
        return False
    return not artist.get_window_extent().overlaps(ax.bbox)


#: whole pixels around a legend beside its panel that its drawing may reach (its frame's antialiased edge)
LEGEND_EDGE = 3


def artist_style(artist):
    """What a legend's text or handle looks like, as far as its getters tell (for `legend_look`)."""
    return (type(artist).__name__, artist.get_visible(), *(
        str(getattr(artist, getter)()) for getter in ("get_text", "get_color", "get_fontsize", "get_linestyle",
                                                     "get_linewidth", "get_marker", "get_facecolor",
                                                     "get_edgecolor", "get_alpha") if hasattr(artist, getter)))


def legend_look(canvas, legend):
    """(look, box) of a legend beside its panel: how it looks on the canvas (the box of its pixels, its
    texts and handles, the canvas's size, and the one colour of the canvas in that box now, before it is
    drawn), and that box; (None, None) where the legend lies off the canvas or the box is not of one colour
    (something else is drawn there: a title, ticks, another legend)."""
    from matplotlib.transforms import Bbox

    extent = legend.get_window_extent(canvas.get_renderer())
    # on whole pixels: the canvas copies a box from the whole pixels its edges fall in, its top and right
    # edges left out
    box = Bbox.intersection(Bbox.from_extents(np.floor(extent.x0) - LEGEND_EDGE, np.floor(extent.y0) - LEGEND_EDGE,
                                              np.ceil(extent.x1) + LEGEND_EDGE, np.ceil(extent.y1) + LEGEND_EDGE),
                            canvas.figure.bbox)
    if box is None:
        return None, None
    under = np.asarray(canvas.copy_from_bbox(box)).reshape(-1, 4)
    if under.size == 0 or (under != under[0]).any():
        return None, None
    return (box.bounds, canvas.get_width_height(physical=True), canvas.figure.dpi, tuple(under[0]),
            tuple(artist_style(text) for text in legend.texts),
            tuple(artist_style(handle) for handle in legend.legend_handles)), box
