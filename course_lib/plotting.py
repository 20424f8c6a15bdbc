"""Plots of a `Trajectory`, every axis labelled with its unit.

Each function draws on the `ax` (or axes) you pass, or makes a new figure, and
returns what it drew on, so notebooks can combine and restyle them.
`legend_overlaps(fig)` tells which legends cover plotted data (tests/test_figures.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np

AXIS_NAMES = {"planar arm": ("x", "z"), "boom leg": ("z",)}


def _axes(ax, rows=1, height=2.6, sharex=True):
    if ax is not None:
        return ax
    fig, axes = plt.subplots(rows, 1, figsize=(7, height * rows), sharex=sharex, squeeze=False,
                             layout="constrained")
    return axes[:, 0] if rows > 1 else axes[0, 0]


def plot_contact_force(traj, F_d=None, ax=None, label=None):
    """Measured contact force (on the environment) vs time, with `F_d` dashed if given."""
    ax = _axes(ax)
    names = AXIS_NAMES.get(traj.plant.name, [str(i) for i in range(traj.F.shape[1])])
    desired = None if F_d is None else np.broadcast_to(np.asarray(F_d, float), (traj.F.shape[1],))
    for i, name in enumerate(names):
        line, = ax.plot(traj.t, traj.F[:, i], label=f"$F_{name}$" + (f" ({label})" if label else ""))
        if desired is not None:
            ax.axhline(desired[i], ls="--", color=line.get_color(), lw=1, label=f"desired $F_{name}$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force (N)")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_trajectory(traj, F_d=None, axes=None):
    """Four panels: joint angles, tip position, contact force, commanded torques."""
    axes = _axes(axes, rows=4, height=2.0)
    names = AXIS_NAMES.get(traj.plant.name, [str(i) for i in range(traj.x.shape[1])])
    for i, joint in enumerate(traj.plant.joint_names):
        axes[0].plot(traj.t, traj.q[:, i], label=joint)
    axes[0].set_ylabel("joints (rad or m)")
    for i, name in enumerate(names):
        axes[1].plot(traj.t, traj.x[:, i], label=name)
    axes[1].set_ylabel("tip position (m)")
    plot_contact_force(traj, F_d=F_d, ax=axes[2])
    axes[2].set_xlabel("")
    for i in range(traj.tau.shape[1]):
        axes[3].plot(traj.t, traj.tau[:, i], label=f"actuator {i + 1}")
    axes[3].set_ylabel("command (N·m or N)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    return axes


def plot_hopping(traj, phase=None, axes=None):
    """The monopod's hop: hip height, leg length, ground force and (if logged) phase vs time.

    `phase` is the name of a logged signal (e.g. "phase") or an array, shown as a step plot.
    """
    rows = 4 if phase is not None else 3
    axes = _axes(axes, rows=rows, height=1.8)
    hip = traj.q[:, 0] if traj.q.shape[1] == 2 else np.full(len(traj.t), traj.plant.params.hip_height)
    axes[0].plot(traj.t, hip)
    axes[0].set_ylabel("hip height (m)")
    axes[1].plot(traj.t, traj.q[:, -1])
    axes[1].set_ylabel("leg length (m)")
    axes[2].plot(traj.t, -traj.F[:, 0])
    axes[2].set_ylabel("ground force (N)")
    if phase is not None:
        values = traj.log[phase] if isinstance(phase, str) else np.asarray(phase)
        axes[3].step(traj.t, values, where="post")
        axes[3].set_ylabel("phase")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def style_bode_lines(ax) -> None:
    """The course's look of a magnitude plot drawn as: the exact curve, three asymptotes, two
    corner frequencies (in that order): a thick curve, dashed asymptotes, dotted grey corners."""
    lines = ax.get_lines()
    lines[0].set_linewidth(2.5)
    for line in lines[1:4]:
        line.set_linestyle("--")
    for line, grey in zip(lines[4:6], ("0.2", "0.55")):
        line.set_linestyle(":")
        line.set_color(grey)


@dataclass
class LegendOverlap:
    """How much of the drawn data one legend covers (`legend_overlaps`)."""
    axes: object                 # the matplotlib Axes (for a figure legend: the axes it covers)
    where: str                   # a readable name: the axes' title or y label
    points: int = 0              # data points inside the legend: line vertices, markers, bar corners
    length: float = 0.0          # display pixels of drawn line inside the legend's box
    bars: int = 0                # bars (and other patches) whose area meets the legend's box
    artists: list = field(default_factory=list)   # labels of the artists it covers

    def __bool__(self):
        return bool(self.points or self.length > 0 or self.bars)

    def __str__(self):
        return (f"{self.where}: the legend covers {', '.join(map(repr, self.artists))} "
                f"({self.points} points, {self.length:.0f} px of line, {self.bars} bars)")


def _clip_length(p, q, box):
    """Length of the segment p-q inside the box (x0, y0, x1, y1): Liang-Barsky clipping."""
    (x0, y0, x1, y1), (dx, dy) = box, (q[0] - p[0], q[1] - p[1])
    low, high = 0.0, 1.0
    for step, room in ((-dx, p[0] - x0), (dx, x1 - p[0]), (-dy, p[1] - y0), (dy, y1 - p[1])):
        if step == 0:
            if room < 0:
                return 0.0
            continue
        t = room / step
        if step < 0:
            low = max(low, t)
        else:
            high = min(high, t)
        if low > high:
            return 0.0
    return (high - low) * float(np.hypot(dx, dy))


def _inside(points, box):
    x0, y0, x1, y1 = box
    points = points[np.isfinite(points).all(axis=1)]
    return points[(points[:, 0] > x0) & (points[:, 0] < x1) & (points[:, 1] > y0) & (points[:, 1] < y1)]


def _box(bbox):
    return (bbox.x0, bbox.y0, bbox.x1, bbox.y1)


def _overlap(legend, ax, where):
    """The data of `ax` inside `legend`'s window extent, clipped to the axes where the data is clipped."""
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Bbox

    renderer = ax.figure._get_renderer()
    extent = legend.get_window_extent(renderer)
    axes_box = ax.get_window_extent(renderer)
    found = LegendOverlap(ax, where)

    def box_for(artist):   # drawn data is clipped to the axes unless the artist says otherwise
        box = Bbox.intersection(extent, axes_box) if artist.get_clip_on() else extent
        return None if box is None else _box(box)

    containers = {id(patch): container.get_label() for container in ax.containers for patch in container
                  if patch is not None}

    for artist in ax.get_children():
        if not artist.get_visible() or artist is legend:
            continue
        label = str(containers.get(id(artist), artist.get_label()))
        if label.startswith("_"):
            label = f"an unlabelled {type(artist).__name__}"
        if isinstance(artist, Line2D):
            box = box_for(artist)
            if box is None:
                continue
            xy = artist.get_transform().transform(artist.get_path().vertices)
            line = artist.get_linestyle() not in ("None", "", " ") and artist.get_linewidth() > 0
            markers = artist.get_marker() not in (None, "None", "", " ")
            points = len(_inside(xy, box)) if line or markers else 0
            length = 0.0
            if line:
                length = sum(_clip_length(p, q, box) for p, q in zip(xy[:-1], xy[1:])
                             if np.isfinite(p).all() and np.isfinite(q).all())
            if points or length > 0.5:
                found.points += points
                found.length += length
                found.artists.append(label)
        elif isinstance(artist, PathCollection):   # scatter
            box = box_for(artist)
            offsets = np.asarray(artist.get_offsets(), float)
            if box is None or not len(offsets):
                continue
            inside = len(_inside(artist.get_offset_transform().transform(offsets), box))
            if inside:
                found.points += inside
                found.artists.append(label)
        elif isinstance(artist, Rectangle) and artist is not ax.patch:   # bars
            box = box_for(artist)
            if box is None:
                continue
            corners = artist.get_transform().transform(artist.get_path().vertices)
            x0, y0 = np.nanmin(corners, axis=0)
            x1, y1 = np.nanmax(corners, axis=0)
            if x0 < box[2] and x1 > box[0] and y0 < box[3] and y1 > box[1] and (x1 - x0) * (y1 - y0) > 0:
                found.bars += 1
                found.points += len(_inside(corners, box))
                if label not in found.artists:
                    found.artists.append(label)
    return found


def legend_overlaps(fig) -> list[LegendOverlap]:
    """The legends of `fig` and the drawn data each one covers, one entry per legend.

    Draws the figure (`fig.draw_without_rendering()`: the layout and `loc="best"` settle as in
    `fig.canvas.draw()`, and an ipympl canvas that is not shown yet is left alone), then
    for the legend of every axes (and every figure legend, against every axes) counts, in display
    coordinates inside the legend's window extent: the vertices of the lines (and the pixels of line
    between them: a straight line through the legend counts even with both ends outside), scatter
    points, and bars. Data is clipped to its axes as matplotlib draws it, so a legend placed beside
    the axes covers nothing. An entry is true when the legend covers something; `str(entry)` names
    the axes and the artists:

        problems = [str(o) for o in legend_overlaps(fig) if o]

    What matplotlib cannot tell is left out: images, filled areas, text and annotations.
    """
    # a draw that renders nothing: the layout and "best" settle as in `fig.canvas.draw()`, and an
    # interactive canvas (ipympl) is not touched before it is shown
    fig.draw_without_rendering()
    out = []
    for index, ax in enumerate(fig.axes):
        where = ax.get_title() or ax.get_ylabel() or f"axes {index}"
        legend = ax.get_legend()
        if legend is not None and legend.get_visible():
            out.append(_overlap(legend, ax, where))
        for legend in fig.legends:
            if legend.get_visible():
                out.append(_overlap(legend, ax, f"figure legend over {where}"))
    return out
