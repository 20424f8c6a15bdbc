"""Assignment 03 (impedance control): the notebook's widget, `impedance_explorer` (one axis: the
scalars m_d, b_d, k_d), and what it draws (`impedance_curves`)."""

from __future__ import annotations

import control
import numpy as np

from ..plotting import style_bode_lines

FREQUENCIES = np.logspace(-2, 4, 400)   # rad/s
TIMES = np.linspace(0.0, 3.0, 600)      # s
TAP_FORCE, TAP_LENGTH = 10.0, 0.02      # N, s: the "sharp perturbation" of the widget


def _near(values, low, high):
    """The part of an asymptote inside the plotted range (NaN elsewhere, so autoscaling ignores it)."""
    return np.where((values >= low) & (values <= high), values, np.nan)


def impedance_curves(m_d, b_d, k_d):
    """What the widget draws: `(bode, time)` dicts of labelled `(x, y)` lines for one axis.

    bode: |Z(jω)| of `Z(s) = m_d s² + b_d s + k_d` (python-control; the one-axis, scalar
    version of M_d, B_d, K_d), its three asymptotes and the crossovers `k_d/b_d` and
    `b_d/m_d`; time: deflection (mm) after a 1 N step and after a sharp tap (`TAP_FORCE`
    for `TAP_LENGTH` s), responses of `1/Z(s)`.
    """
    Z = control.tf([m_d, b_d, k_d], [1.0])
    magnitude = control.frequency_response(Z, FREQUENCIES).magnitude.ravel()
    w = FREQUENCIES
    low, high = magnitude.min() / 10, magnitude.max() * 2
    bode = {
        "|Z(jω)|": (w, magnitude),
        "spring: k_d": (w, _near(np.full_like(w, k_d), low, high)),
        "damper: b_d ω": (w, _near(b_d * w, low, high)),
        "mass: m_d ω²": (w, _near(m_d * w ** 2, low, high)),
        "ω = k_d/b_d": ([k_d / b_d] * 2, [low, high]),
        "ω = b_d/m_d": ([b_d / m_d] * 2, [low, high]),
    }
    Y = control.tf([1.0], [m_d, b_d, k_d])            # deflection per newton, m/N
    step = control.step_response(Y, TIMES).outputs
    tap = control.forced_response(Y, TIMES, np.where(TIMES < TAP_LENGTH, TAP_FORCE, 0.0)).outputs
    time = {"1 N step": (TIMES, 1000 * step),
            f"{TAP_FORCE:g} N tap for {1000 * TAP_LENGTH:g} ms": (TIMES, 1000 * tap)}
    return bode, time


def impedance_explorer():
    """Sliders for `m_d`, `b_d`, `k_d` (one axis) redrawing the Bode magnitude of `Z(s)`
    with its three regimes, and the time responses of `impedance_curves`. Returns the `LivePlot`."""
    from ..widgets import LivePlot

    def compute(m_d, b_d, k_d):
        bode, time = impedance_curves(m_d, b_d, k_d)
        return {"bode": bode, "time": time}

    live = LivePlot(
        compute,
        sliders={"m_d": (0.05, 20.0, 0.02, 1.0, "log"), "b_d": (0.5, 500.0, 0.02, 20.0, "log"),
                 "k_d": (5.0, 10000.0, 0.02, 400.0, "log")},
        panels={"bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Z(jω)| (N/m)",
                             xscale="log", yscale="log"),
                "time": dict(xlabel="time (s)", ylabel="deflection x − x_r (mm)")},
        title="Impedance Z(s) = m_d s² + b_d s + k_d (one axis)", figsize=(7.0, 5.6))
    style_bode_lines(live.axes["bode"])
    live.axes["bode"].legend(loc="upper left", fontsize="small")
    for ax in live.axes.values():   # minor ticks of log axes and re-layouts cost most of a redraw
        ax.minorticks_off()
    live.figure.set_layout_engine("none")   # fixed positions: no re-layout at every redraw
    live.axes["bode"].set_position([0.13, 0.57, 0.84, 0.36])
    live.axes["time"].set_position([0.13, 0.08, 0.84, 0.38])
    live.update()
    return live
