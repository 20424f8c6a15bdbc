"""Assignment 04's widget and figures: |Y(jω)| with its asymptotes and corners, the explorer (sliders
M_d, B_d, K_d: a 5 N push and its release, beside the Bode magnitude of Y(s)), and a push run drawn
with the force on the hand."""

from __future__ import annotations

import control
import numpy as np

from ..plotting import style_bode_lines
from ..sim import Trajectory
from .scenes import X_R, M_D, B_D, K_D, AdmittanceArm, Hand, push_and_release
from .target import exact_response

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no figure.
_tf, _frequency_response = control.tf, control.frequency_response

FREQUENCIES = np.logspace(-1, 3, 300)   # rad/s


def _near(values, low, high):
    return np.where((values >= low) & (values <= high), values, np.nan)


def admittance_curves(M_d, B_d, K_d):
    """|Y(jω)| and |Z(jω)| (one axis) of the target, the three asymptotes of Y and its corners,
    as labelled (x, y) lines in mm/N and N/m."""
    w = FREQUENCIES
    Y = _tf([1.0], [M_d, B_d, K_d])
    magnitude = _frequency_response(Y, w).magnitude.ravel()
    low, high = magnitude.min() / 10, magnitude.max() * 3
    return {
        "|Y(jω)|": (w, 1000 * magnitude),
        "spring: 1/K_d": (w, 1000 * _near(np.full_like(w, 1.0 / K_d), low, high)),
        "damper: 1/(B_d ω)": (w, 1000 * _near(1.0 / (B_d * w), low, high)),
        "mass: 1/(M_d ω²)": (w, 1000 * _near(1.0 / (M_d * w * w), low, high)),
        "ω = K_d/B_d": ([K_d / B_d] * 2, [1000 * low, 1000 * high]),
        "ω = B_d/M_d": ([B_d / M_d] * 2, [1000 * low, 1000 * high]),
    }


_EXPLORER_HAND = Hand((5.0, 0.0), 0.1, 0.7)
_EXPLORER_DURATION, _EXPLORER_RATE = 1.3, 500.0


def explorer_run(M_d, B_d, K_d):
    """The widget's run: the hand pushes 5 N along x from 0.1 to 0.7 s; the arm at 500 Hz, and the
    target's own response (python-control) for comparison. Returns (traj, predicted x - x_r)."""
    controller = AdmittanceArm(M_d=M_d, B_d=B_d, K_d=K_d, dt=1.0 / _EXPLORER_RATE)
    traj = push_and_release(controller, hand=_EXPLORER_HAND, duration=_EXPLORER_DURATION,
                            control_rate=_EXPLORER_RATE)
    predicted = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, traj.t, traj.hand[:, 0])[:, 0]
    return traj, predicted


def admittance_explorer():
    """Sliders M_d, B_d, K_d: the arm's yield under a 5 N push and its return (MuJoCo, with the
    target's own response dashed), and the Bode magnitude of Y(s) with its asymptotes and corners."""
    from ..widgets import LivePlot

    def compute(M_d, B_d, K_d):
        traj, predicted = explorer_run(M_d, B_d, K_d)
        x_r = np.asarray(X_R)
        return {"response": {"arm (MuJoCo)": (traj.t, 1000 * (traj.x[:, 0] - x_r[0])),
                             "target model": (traj.t, 1000 * predicted),
                             "F / K_d": ([0.1, 0.7], [5000.0 / K_d] * 2)},
                "bode": admittance_curves(M_d, B_d, K_d)}

    live = LivePlot(compute,
                    sliders={"M_d": (0.1, 10.0, 0.02, M_D, "log"), "B_d": (4.0, 400.0, 0.02, B_D, "log"),
                             "K_d": (100.0, 4000.0, 0.02, K_D, "log")},
                    panels={"response": dict(xlabel="time (s)", ylabel="yield x − x_r along the push (mm)"),
                            "bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Y(jω)| (mm/N)",
                                         xscale="log", yscale="log")},
                    title="Admittance Y(s) = 1/(M_d s² + B_d s + K_d): a 5 N push, then release",
                    figsize=(9.0, 5.0))
    response = live.axes["response"].get_lines()
    response[1].set_linestyle("--")
    response[1].set_color("k")
    response[2].set_linestyle(":")
    response[2].set_color("0.4")
    style_bode_lines(live.axes["bode"])
    for ax in live.axes.values():                 # the legends beside the axes: the curves fill them
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", borderaxespad=0.0)
        ax.minorticks_off()
    live.figure.set_layout_engine("none")
    live.axes["response"].set_position([0.09, 0.60, 0.62, 0.31])
    live.axes["bode"].set_position([0.09, 0.11, 0.62, 0.36])
    live.redraw()       # the styles and positions above (the data is that of the first update)
    return live


def for_animation(traj):
    """A copy of a push run whose drawn force is the tip's force on the hand (animate draws traj.F, the
    course's F: what the tip applies on the outside world, here the hand), with that caption."""
    fields = dict(vars(traj))
    fields["F"] = -traj.hand
    out = Trajectory(**fields)
    out.force_label = "the tip's force on the hand"
    return out
