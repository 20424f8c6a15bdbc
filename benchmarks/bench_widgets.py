"""How fast each assignment's slider widget redraws, against a floor measured in the same run.

    .venv/bin/python benchmarks/bench_widgets.py

Each widget in ipympl's canvas as JupyterLab shows it (the front-end's first drawing done, no data-URL copy
of every frame), and what one release of a slider costs the kernel in CPU time (other processes on the
machine do not count): the update (`compute`, the simulation, and the new data), the redraw, and the PNG
of the changed pixels that ipympl sends. A LivePlot redraws a move whose limits stay from its saved
background (the curves alone); a move that changes them is drawn in full at once (the legends beside the
panels put back from their last drawing where they stayed the same).

For each widget, moves of the first slider (a step of 5 % of its range at three places, and the jump
between them), each the least of three tries:
  - per move: the median, and how many of the moves needed a full drawing,
  - the floor: the same move with the result it already has (no simulation): what any slider of this
    figure costs at least,
  - a full drawing: one Agg drawing of the whole figure (the cost of every move before the saved
    background), for comparison.
The target is 0.1 s per move; the browser adds its own round trip (tests/test_browser.py measures the drag
there). Not a test: nothing is asserted.
"""

from __future__ import annotations

import statistics
import time

import matplotlib

matplotlib.use("module://ipympl.backend_nbagg")   # the figure is ipympl's canvas, as in JupyterLab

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


#: the moves, as fractions of the first slider's range: a step of 5 % at three places, and a jump
STEPS = ((0.30, 0.35), (0.60, 0.65), (0.45, 0.50), (0.35, 0.60))


def _moves(live):
    """The STEPS of the first slider, as ({slider: from}, {slider: to})."""
    name, slider = next(iter(live.sliders.items()))
    low, high = slider.min, slider.max
    at = (lambda f: 10 ** (low + (high - low) * f)) if type(slider).__name__ == "FloatLogSlider" else (
        lambda f: low + (high - low) * f)
    return [({name: at(a)}, {name: at(b)}) for a, b in STEPS]


def _cpu(fn):
    started = time.process_time()
    fn()
    return time.process_time() - started


def shown(live):
    """The widget as JupyterLab shows it; returns the list that grows by one at every full drawing of it."""
    live.widget
    canvas = live.figure.canvas
    canvas.syncing_data_url = False     # ipympl stops copying every frame into a data URL once the page is there
    drawn = []
    canvas.mpl_connect("draw_event", lambda event: drawn.append(True))
    canvas.draw()                        # the page's first drawing
    return drawn


def measure(live, asked, tries=3):
    """Per move: (CPU s of the move, a full drawing needed, floor CPU s, CPU s of one full Agg drawing),
    each the least of `tries`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    compute = live.compute
    rows = []
    for start, values in _moves(live):
        move, full, floor, drawing = [], False, [], []
        for _ in range(tries):
            live.set(**start)
            asked.clear()
            move.append(_cpu(lambda: live.set(**values)))
            full = full or bool(asked)
            drawing.append(_cpu(lambda: FigureCanvasAgg.draw(live.figure.canvas)))
            live.set(**start)
            result = compute(**{**live.values, **values})
            live.compute = lambda **_: result                       # the floor: nothing to simulate
            try:
                floor.append(_cpu(lambda: live.set(**values)))
            finally:
                live.compute = compute
        rows.append((min(move), full, min(floor), min(drawing)))
    live.figure.canvas.draw()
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
    print(f"kernel CPU per slider release under ipympl (median of {len(STEPS)} moves, least of 3 tries each); "
          f"target {1000 * TARGET:.0f} ms per move")
    print(f"{'widget':<24}{'per move':>10}{'full redraws':>14}{'floor':>8}{'ratio':>7}{'one full drawing':>18}")
    for label, make in widgets.items():
        try:
            live = make()
        except (AttributeError, TypeError) as error:      # a widget this build does not have
            print(f"{label:<24} not measured: {error}")
            continue
        asked = shown(live)
        rows = measure(live, asked)
        move, floor, drawing = (statistics.median(column) for column in (
            [r[0] for r in rows], [r[2] for r in rows], [r[3] for r in rows]))
        fulls = sum(r[1] for r in rows)
        flag = " " if move <= TARGET else "!"
        print(f"{label:<24}{1000 * move:7.0f} ms{flag}{fulls:>8d} of {len(rows)}{1000 * floor:5.0f} ms"
              f"{move / floor:6.1f}x{1000 * drawing:14.0f} ms", flush=True)


if __name__ == "__main__":
    main()
