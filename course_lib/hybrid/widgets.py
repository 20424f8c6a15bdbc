"""Assignment 06's figures and widget: the contact-frame sketch, the stroke plot and the stroke sliders.

    sketch_contact_frames()                 the three tasks of exercise 1, each with its contact frame
    plot_stroke({label: traj})              x tracking and the normal force against time
    stroke_widget(StrokeController)         sliders: tilt and gains -> x tracking and normal force
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..sim import SimulationError
from .scenes import DEMO_TILT, F_D, F_PRESS, K_F, K_I, K_P, MAX_TILT, desired_x, motion_only_controller, \
    normal_force, run_stroke, stroke_controller


# -- figures --------------------------------------------------------------------------------------
def _frame(ax, origin, axes, labels, color="tab:red", length=0.35):
    """Draw a contact frame: arrows from `origin` along the 2-D directions `axes`, with labels
    (a direction of None is drawn as 'out of the page')."""
    for direction, label in zip(axes, labels):
        if direction is None:
            ax.plot(*origin, marker="o", ms=11, mfc="white", mec=color, mew=2)
            ax.plot(*origin, marker=".", ms=5, color=color)
            ax.annotate(label + " (out of page)", origin, xytext=(8, -16), textcoords="offset points",
                        color=color, fontsize=9)
            continue
        tip = np.asarray(origin) + length * np.asarray(direction, dtype=float)
        ax.annotate("", tip, origin, arrowprops=dict(arrowstyle="-|>", color=color, lw=2))
        ax.annotate(label, tip, xytext=(4, 4), textcoords="offset points", color=color, fontsize=10,
                    fontweight="bold")


def sketch_contact_frames():
    """The three tasks of exercise 1, side by side, each with the contact frame of the answer key."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyArrowPatch, Rectangle

    fig, axes = plt.subplots(1, 3, figsize=(9.0, 3.3), layout="constrained")
    ax = axes[0]   # sliding: a block on a flat surface, z along the normal
    ax.add_patch(Rectangle((-1.2, -0.3), 2.4, 0.3, color="0.75"))
    ax.add_patch(Rectangle((-0.35, 0.0), 0.7, 0.35, color="tab:blue", alpha=0.7))
    _frame(ax, (0.0, 0.0), [(1, 0), (0, 1), None], ["x", "z", "y"])
    ax.annotate("", (1.0, 0.55), (0.45, 0.55), arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.text(0.45, 0.62, "slides in x, y", fontsize=8, color="0.3")
    ax.set_title("sliding on a flat surface")
    ax = axes[1]   # peg in a hole: z along the hole's axis
    ax.add_patch(Rectangle((-1.2, -1.0), 0.95, 1.0, color="0.75"))
    ax.add_patch(Rectangle((0.25, -1.0), 0.95, 1.0, color="0.75"))
    ax.add_patch(Rectangle((-0.22, -0.55), 0.44, 1.4, color="tab:blue", alpha=0.7))
    _frame(ax, (0.0, -0.55), [(1, 0), (0, 1), None], ["x", "z", "y"])
    ax.set_title("peg in a hole")
    ax = axes[2]   # crank: seen along its axis; the knob's frame: x radial, y tangent, z along the knob
    centre, radius, angle = np.array([-0.4, -0.3]), 0.9, np.radians(35)
    knob = centre + radius * np.array([math.cos(angle), math.sin(angle)])
    ax.add_patch(Circle(centre, 0.08, color="0.3"))
    ax.plot([centre[0], knob[0]], [centre[1], knob[1]], lw=6, color="0.6", solid_capstyle="round")
    ax.add_patch(Circle(knob, 0.1, color="tab:blue", alpha=0.7))
    ax.add_patch(FancyArrowPatch(centre + radius * np.array([math.cos(angle - 0.6), math.sin(angle - 0.6)]),
                                 centre + radius * np.array([math.cos(angle - 0.15), math.sin(angle - 0.15)]),
                                 connectionstyle="arc3,rad=0.25", arrowstyle="->", color="0.3"))
    radial = -np.array([math.cos(angle), math.sin(angle)])
    tangent = np.array([-math.sin(angle), math.cos(angle)])
    _frame(ax, knob, [radial, tangent, None], ["", "y", "z"])
    ax.annotate("x", knob + 0.35 * radial, xytext=(6, -14), textcoords="offset points", color="tab:red",
                fontsize=10, fontweight="bold")
    ax.text(centre[0] - 0.1, centre[1] - 0.3, "crank axis\n(parallel to z)", fontsize=8, color="0.3")
    ax.set_title("crank rotation (seen along its axis)")
    for ax in axes:
        ax.set_xlim(-1.2, 1.2)
        ax.set_ylim(-1.0, 1.1)
        ax.set_aspect("equal")
        ax.set_xlabel("(sketch, not to scale)")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Contact frames c of the three tasks (red); the robot holds the blue part")
    return fig


def plot_stroke(runs, F_d=F_D, title="The table stroke"):
    """Two panels: x tracking (x and x_d, mm) and the normal force (N) against time, one line per
    labelled run in `runs` ({label: traj})."""
    import matplotlib.pyplot as plt

    fig, (ax_x, ax_f) = plt.subplots(1, 2, figsize=(9.0, 3.5), layout="constrained")
    first = next(iter(runs.values()))
    ax_x.plot(first.t, 1000 * desired_x(first.t), "k--", lw=1, label="$x_d$")
    for label, traj in runs.items():
        ax_x.plot(traj.t, 1000 * traj.x[:, 0], label=f"x ({label})")
        ax_f.plot(traj.t, normal_force(traj), label=label)
    ax_f.axhline(-float(np.asarray(F_d, float)[1]), color="k", ls="--", lw=1, label="desired")
    ax_x.set_xlabel("time (s)")
    ax_x.set_ylabel("tip x (mm)")
    ax_x.set_title("Motion along the stroke (x)")
    ax_f.set_xlabel("time (s)")
    ax_f.set_ylabel("normal force on the table (N)")
    ax_f.set_title("Force along the normal (z)")
    for ax in (ax_x, ax_f):
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title)
    return fig


# -- the widget -------------------------------------------------------------------------------------
WIDGET_RATE = 500.0        # Hz: the widget simulates at 500 Hz on 2 ms physics steps, to redraw fast
WIDGET_TIMESTEP = 0.002    # s


@functools.lru_cache(maxsize=64)
def _motion_only_run(tilt, K_p):
    """The widget's motion-only stroke: it depends on the tilt and K_p alone, so a drag of K_f or K_i (or
    back to a tilt seen before) reuses the run instead of simulating it again (the last 64 are kept)."""
    return run_stroke(motion_only_controller(K_p=K_p), tilt=tilt, control_rate=WIDGET_RATE, timestep=WIDGET_TIMESTEP)


def stroke_curves(controller_class, tilt=DEMO_TILT, K_p=K_P, K_f=K_F, K_i=K_I):
    """What the widget draws: x tracking error (mm) and normal force (N) of `controller_class` (your
    StrokeController) and of the motion-only controller on a table tilted by `tilt`, K_p applying to both."""
    dt = 1.0 / WIDGET_RATE
    try:
        hybrid = run_stroke(stroke_controller(controller_class, K_p=K_p, K_f=K_f, K_i=K_i, dt=dt), tilt=tilt,
                            control_rate=WIDGET_RATE, timestep=WIDGET_TIMESTEP)
    except (NotImplementedError, SimulationError) as error:
        if isinstance(error, NotImplementedError) or isinstance(error.__cause__, NotImplementedError):
            raise RuntimeError(f"{getattr(controller_class, '__name__', 'StrokeController')} is not finished yet (it "
                               f"still raises NotImplementedError): complete Exercise 3 to see it here.") from None
        raise
    motion = _motion_only_run(float(tilt), float(K_p))
    t = hybrid.t
    return {"tracking": {"your hybrid": (t, 1000 * (hybrid.x[:, 0] - desired_x(t))),
                         "motion only": (t, 1000 * (motion.x[:, 0] - desired_x(t)))},
            "force": {"your hybrid": (t, normal_force(hybrid)), "motion only": (t, normal_force(motion)),
                      "hlines": {"desired 10 N": F_PRESS}}}


def stroke_widget(controller_class):
    """Sliders for the tilt (rad) and the gains K_p, K_f, K_i, redrawing the x tracking error and the
    normal force of `controller_class` (your StrokeController) and of the motion-only controller.
    Returns the `LivePlot`."""
    from ..widgets import LivePlot

    live = LivePlot(lambda tilt, K_p, K_f, K_i: stroke_curves(controller_class, tilt, K_p, K_f, K_i),
                    sliders={"tilt": (-MAX_TILT, MAX_TILT, 0.005, DEMO_TILT), "K_p": (500.0, 5000.0, 100.0, K_P),
                             "K_f": (0.0, 1.5, 0.05, K_F), "K_i": (0.0, 60.0, 1.0, K_I)},
                    panels={"tracking": dict(xlabel="time (s)", ylabel="x - x_d (mm)"),
                            "force": dict(xlabel="time (s)", ylabel="normal force (N)")},
                    title="Table stroke: drag the tilt (rad) and the gains", figsize=(7.5, 4.2))
    live.freeze_layout()
    return live

