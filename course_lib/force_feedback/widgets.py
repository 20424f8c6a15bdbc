"""Assignment 02's widget: sliders K_p, K_i and the model's mass error, F_x against time."""

from __future__ import annotations

import numpy as np

from ..sim import SimulationError
from ..widgets import LivePlot
from .scenes import open_loop_controller, press


def force_widget(controller_class, F_d=(10.0, 0.0), duration=1.0):
    """Sliders K_p, K_i and the model's mass error; the plot shows F_x vs time, open loop and PI."""
    F_d = np.asarray(F_d, dtype=float)
    open_loop_runs = {}  # by mass_scale: moving a gain slider re-runs only the PI controller

    def compute(K_p, K_i, mass_scale):
        try:
            closed = press(controller_class(F_d, K_p=K_p, K_i=K_i), mass_scale, duration)
        except (NotImplementedError, SimulationError) as error:
            if isinstance(error, NotImplementedError) or isinstance(error.__cause__, NotImplementedError):
                raise RuntimeError(f"{controller_class.__name__} is not finished yet (it still raises "
                                   f"NotImplementedError): complete Exercise 3 to see it here.") from None
            raise
        if mass_scale not in open_loop_runs:
            open_loop_runs[mass_scale] = press(open_loop_controller(F_d), mass_scale, duration)
        opened = open_loop_runs[mass_scale]
        return {"force": {"open loop": (opened.t, opened.F[:, 0]), "PI feedback": (closed.t, closed.F[:, 0]),
                          "hlines": {"desired $F_x$": F_d[0]}}}
    return LivePlot(compute, sliders={"K_p": (0.0, 3.0, 0.05, 0.5), "K_i": (0.0, 2000.0, 5.0, 20.0),
                                      "mass_scale": (0.6, 1.4, 0.05, 1.2)},
                    panels={"force": dict(xlabel="time (s)", ylabel="force on the wall $F_x$ (N)")},
                    title="Pressing on the wall with a model whose masses are off by mass_scale")
