"""How fast each assignment's slider widget redraws, against a floor measured in the same run.

    .venv/bin/python benchmarks/bench_widgets.py

For each widget, three slider moves across the first slider's range, and for each move the kernel's
CPU time (other processes on the machine do not count) of
  - the update: what a drag costs in the kernel, `compute` (the simulation) and LivePlot's new data,
  - the draw: one Agg draw of the whole figure, as ipympl does after every update before it sends the
    picture to the browser,
  - the floor: the same figure updated with the result it already has (no simulation) and drawn,
    what any slider of this figure costs at least.
Each is the least of three tries (the moves take turns), the median over the moves is printed, with
the ratio (update + draw) / floor. The target is 0.1 s for update + draw; the browser adds its own
round trip (tests/test_browser.py measures the drag there). Not a test: nothing is asserted.
"""

from __future__ import annotations

import statistics
import time

import matplotlib

matplotlib.use("Agg")

from course_lib import admittance, direct_force, hybrid, impedance  # noqa: E402
from course_lib.keys import hybrid as keys_hybrid  # noqa: E402
from course_lib.keys import laws as keys_laws  # noqa: E402

TARGET = 0.1   # s, update and draw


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
    if type(slider).__name__ == "FloatLogSlider":
        return [{name: 10 ** (low + (high - low) * f)} for f in (0.3, 0.6, 0.45)]
    return [{name: low + (high - low) * f} for f in (0.3, 0.6, 0.45)]


def _cpu(fn):
    started = time.process_time()
    fn()
    return time.process_time() - started


def measure(live, tries=3):
    """Per move: (update, draw, floor) CPU seconds, each the least of `tries`."""
    canvas = live.figure.canvas
    compute = live.compute
    rows = []
    for values in _moves(live):
        update, draw, floor = [], [], []
        for _ in range(tries):
            live.set(**{k: v * 1.01 for k, v in values.items()})   # from elsewhere, so the move is a change
            live.set(**values)
            update.append(live.last_update_cpu_seconds)
            draw.append(_cpu(canvas.draw))
            result = compute(**live.values)
            live.compute = lambda **_: result                       # the floor: nothing to simulate
            try:
                floor.append(_cpu(lambda: (live.update(), canvas.draw())))
            finally:
                live.compute = compute
        rows.append((min(update), min(draw), min(floor)))
    return rows


def main():
    from course_lib import force_feedback

    widgets = {
        "02 force_widget": lambda: force_feedback.force_widget(_ReferencePI),
        "03 impedance_explorer": impedance.impedance_explorer,
        "04 admittance_explorer": admittance.admittance_explorer,
        "05 force_widget": direct_force.force_widget,
        "06 stroke_widget": lambda: hybrid.stroke_widget(keys_hybrid.stroke_controller),
    }
    print(f"kernel CPU per slider move (median of 3 moves, least of 3 tries each); target {1000 * TARGET:.0f} ms "
          "for update + draw")
    print(f"{'widget':<24}{'update':>9}{'draw':>8}{'total':>8}{'floor':>8}{'ratio':>7}")
    for label, make in widgets.items():
        try:
            live = make()
        except (AttributeError, TypeError) as error:      # a widget this build does not have
            print(f"{label:<24} not measured: {error}")
            continue
        rows = measure(live)
        update, draw, floor = (statistics.median(column) for column in zip(*rows))
        total = update + draw
        flag = " " if total <= TARGET else "!"
        print(f"{label:<24}{1000 * update:6.0f} ms{1000 * draw:5.0f} ms{1000 * total:5.0f} ms{flag}"
              f"{1000 * floor:4.0f} ms{total / floor:6.1f}x", flush=True)


if __name__ == "__main__":
    main()
