"""Assignment 05's widget: the worked example's law on the clamped leg, with sliders."""

from __future__ import annotations

from ..widgets import LivePlot
from .scenes import F_D, GROUND_STIFFNESS, K_P, K_V, demo_law, force, gap, run


def force_widget(f_d=F_D, duration=0.5):
    """Sliders K_p (m/N), K_v (m·s/N) and the wall stiffness (N/m): force, x and x_com against time."""
    def compute(K_p, K_v, ground_stiffness):
        traj = run(demo_law(f_d, K_p, K_v), ground_stiffness, duration)
        return {"force": {"ground force f": (traj.t, force(traj)), "hlines": {"f_d": f_d}},
                "position": {"x (leg_length)": (traj.t, 1000 * traj.q[:, 0]),
                             "x_com": (traj.t, 1000 * traj.log["x_com"]),
                             "hlines": {"wall surface (unloaded)": 1000 * gap()}}}
    return LivePlot(compute, sliders={"K_p": (0.0, 4e-4, 5e-6, K_P), "K_v": (0.0, 1e-6, 2e-8, K_V),
                                      "ground_stiffness": (1000.0, 20000.0, 500.0, GROUND_STIFFNESS)},
                    panels={"force": dict(xlabel="time (s)", ylabel="ground force (N)"),
                            "position": dict(xlabel="time (s)", ylabel="leg position (mm)")},
                    title="Direct force control: drag K_p (m/N), K_v (m·s/N), wall stiffness (N/m)")

