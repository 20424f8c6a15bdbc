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


#: crossovers closer than this ratio are drawn and named as one (5 % is a hair's breadth on the log axis)
COINCIDE = 1.05
CROSSOVERS = ("ω = k_d/b_d", "ω = b_d/m_d")
BOTH = "ω = k_d/b_d = b_d/m_d"


def crossover_legend(m_d, b_d, k_d):
    """The legend's names of the two crossover lines at these values: their own, or, where they
    coincide (within COINCIDE), one name for the first line and none for the second (not drawn)."""
    w1, w2 = k_d / b_d, b_d / m_d
    return (BOTH, None) if max(w1, w2) <= COINCIDE * min(w1, w2) else CROSSOVERS


def impedance_explorer():
    """Sliders for `m_d`, `b_d`, `k_d` (one axis) redrawing the Bode magnitude of `Z(s)`
    with its three regimes, and the time responses of `impedance_curves`. Returns the `LivePlot`.

    The legends sit beside the panels (the curves fill the axes), and two crossovers that coincide
    (at the defaults both are 20 rad/s) are one line with one name."""
    from ..widgets import LivePlot

    class ImpedancePlot(LivePlot):
        def _draw_lines(self, result):
            super()._draw_lines(result)
            names = crossover_legend(**self.values)
            for key, name in zip(CROSSOVERS, names):
                line = self._lines[("bode", key)]
                line.set_label(name if name is not None else f"_{key}")   # "_...": not in the legend
                if name is None:
                    line.set_data([], [])
            before = getattr(self, "_legend_names", None)
            if names != before:   # a legend again only when its names change: the Bode panel's (both at first)
                self._legend_names = names
                for ax in self.axes.values() if before is None else [self.axes["bode"]]:
                    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small")

    def compute(m_d, b_d, k_d):
        bode, time = impedance_curves(m_d, b_d, k_d)
        return {"bode": bode, "time": time}

    live = ImpedancePlot(
        compute,
        sliders={"m_d": (0.05, 20.0, 0.02, 1.0, "log"), "b_d": (0.5, 500.0, 0.02, 20.0, "log"),
                 "k_d": (5.0, 10000.0, 0.02, 400.0, "log")},
        panels={"bode": dict(xlabel="frequency ω (rad/s)", ylabel="|Z(jω)| (N/m)",
                             xscale="log", yscale="log"),
                "time": dict(xlabel="time (s)", ylabel="deflection x − x_r (mm)")},
        title="Impedance Z(s) = m_d s² + b_d s + k_d (one axis)", figsize=(8.8, 5.6))
    style_bode_lines(live.axes["bode"])
    for ax in live.axes.values():   # minor ticks of log axes and re-layouts cost most of a redraw
        ax.minorticks_off()
    live.figure.set_layout_engine("none")   # fixed positions: no re-layout at every redraw
    live.axes["bode"].set_position([0.09, 0.57, 0.6, 0.36])    # the legends in the right third
    live.axes["time"].set_position([0.09, 0.08, 0.6, 0.38])
    live.update()
    return live
