"""How fast each assignment's slider widget redraws: wall-clock time of one update (compute and
redraw, the figure not rebuilt), median of a few slider moves, static Agg back end.

    .venv/bin/python benchmarks/bench_widgets.py

The aim is a tenth of a second. The unit tests only guard against gross regressions (they
measure CPU time, so a loaded machine cannot fail them); this script reports the speed.
"""

from __future__ import annotations

import statistics

import matplotlib

matplotlib.use("Agg")

from course_lib import admittance, direct_force, hybrid, impedance  # noqa: E402
from course_lib.keys import hybrid as keys_hybrid  # noqa: E402
from course_lib.keys import laws as keys_laws  # noqa: E402


class _ReferencePI:
    """02's widget runs the student's controller; here the lesson's PI law from the keys."""

    def __init__(self, F_d, K_p=0.5, K_i=20.0, dt=0.001):
        self.F_d, self.K_p, self.K_i, self.dt = F_d, K_p, K_i, dt
        self.reset()

    def reset(self):
        self.integral = 0.0 * self.F_d

    def __call__(self, state, model):
        command, self.integral = keys_laws.pi_force_step(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)
        return keys_laws.jacobian_transpose_torques(model.jacobian(state.q), command, model.gravity_torques(state.q))


def _moves(live):
    """Three moves of the first slider, across its range."""
    name, slider = next(iter(live.sliders.items()))
    low, high = slider.min, slider.max
    return [{name: low + (high - low) * f} for f in (0.3, 0.6, 0.45)]


def main():
    from course_lib import force_feedback

    widgets = {
        "02 force_widget": lambda: force_feedback.force_widget(_ReferencePI),
        "03 impedance_explorer": impedance.impedance_explorer,
        "04 admittance_explorer": admittance.admittance_explorer,
        "05 force_widget": direct_force.force_widget,
        "06 stroke_widget": lambda: hybrid.stroke_widget(keys_hybrid.stroke_controller),
    }
    print(f"{'widget':<26}{'median update':>15}{'slowest':>10}")
    for label, make in widgets.items():
        live = make()
        times = []
        for values in _moves(live):
            live.set(**values)
            times.append(live.last_update_seconds)
        print(f"{label:<26}{1000 * statistics.median(times):>12.0f} ms{1000 * max(times):>7.0f} ms")


if __name__ == "__main__":
    main()
