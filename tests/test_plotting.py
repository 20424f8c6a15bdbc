"""Plots carry units; animations play without OpenGL; MuJoCo renders where OpenGL exists."""

import os
import subprocess
import sys
import warnings

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import course_lib as cl  # noqa: E402


@pytest.fixture(scope="module")
def wall_run():
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    push = lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ np.array([10.0, 0.0])  # noqa: E731
    return cl.simulate(plant, push, 0.4, q0=plant.inverse_kinematics([0.55, 0.1]))


@pytest.fixture(scope="module")
def hop_run():
    return cl.simulate(cl.boom_leg(), lambda s, m: [-120 * s.leg_length], 0.6, q0=[0.45, 0.0])


def labels(ax):
    return ax.get_xlabel(), ax.get_ylabel()


def test_plots_label_their_axes_with_units(wall_run, hop_run):
    ax = cl.plot_contact_force(wall_run, F_d=[10.0, 0.0])
    assert labels(ax) == ("time (s)", "contact force (N)")
    assert len(ax.get_lines()) == 4, "two measured components and two desired lines"
    for ax in list(cl.plot_trajectory(wall_run)) + list(cl.plot_hopping(hop_run)):
        assert "(" in ax.get_ylabel() and ")" in ax.get_ylabel(), f"no unit on {ax.get_ylabel()!r}"
    plt.close("all")


@pytest.mark.parametrize("run", ["wall_run", "hop_run"])
def test_animation_is_an_html_player_and_warns_nothing(run, request):
    traj = request.getfixturevalue(run)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would reach a graded cell's stderr
        html = cl.animate(traj, fps=10).data
    assert "<img" in html or "data:image/png" in html
    assert html.count("data:image/png") == 4 or html.count("frames[") >= 4
    assert "http" not in html and "fa fa-" not in html, "the player asks no host (offline too)"
    assert html.count("<button") == 9 and "\u25b6" in html and "\u23f8" in html   # play, pause, ...: plain characters


def test_the_arm_animation_reads_out_time_and_force_above_its_caption(wall_run):
    """Each frame's readout (time, |F|) is one line above the caption that says what the red arrow is, both
    inside the frame and apart; only the readout is drawn again per frame, the caption is background."""
    from course_lib import animation

    fig, update = animation._draw_arm(wall_run, 0.01)
    ax = fig.axes[0]
    k = len(wall_run.t) // 2
    *_, readout = update(k)
    assert readout in update.artists and ax.title not in update.artists
    assert readout.get_text() == f"t = {wall_run.t[k]:.2f} s   |F| = {np.linalg.norm(wall_run.F[k]):.1f} N"
    assert ax.get_title() == "red: force on the surface, 1 cm per N"
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)           # as the animation draws it
    canvas.draw()
    renderer = canvas.get_renderer()
    top, below = readout.get_window_extent(renderer), ax.title.get_window_extent(renderer)
    assert fig.bbox.x0 <= top.x0 and top.x1 <= fig.bbox.x1 and top.y1 <= fig.bbox.y1, (top, fig.bbox)
    assert top.y0 >= below.y1 - 1, (top, below)                       # above the caption, not over it
    assert top.y0 - below.y1 < 0.8 * ax.title.get_fontsize() * fig.dpi / 72     # one line above, no gap
    assert abs((top.x0 + top.x1) / 2 - (below.x0 + below.x1) / 2) < 1        # both centred alike
@pytest.mark.parametrize("mode", ["autograde", "validate"])
def test_while_nbgrader_grades_the_animation_is_a_note_and_draws_nothing(wall_run, monkeypatch, mode):
    import matplotlib.pyplot as plt

    from course_lib import animation

    monkeypatch.setenv("NBGRADER_EXECUTION", mode)
    monkeypatch.setattr(animation, "_draw_arm", lambda *args: pytest.fail("drew the arm while grading"))
    figures = plt.get_fignums()
    html = cl.animate(wall_run, fps=10).data
    assert "nbgrader skips it while it grades" in html and "data:image/png" not in html
    assert plt.get_fignums() == figures
    with pytest.raises(ValueError, match="fps"):
        cl.animate(wall_run, fps=0)          # a wrong argument is still named


def test_render_uses_opengl_or_says_how_to_get_it():
    """With an OpenGL back-end MuJoCo draws the frames; without one, the error points to animate()."""
    code = ("import numpy as np, course_lib as cl\n"
            "p = cl.planar_arm()\n"
            "t = cl.simulate(p, lambda s, m: m.gravity_torques(s.q), 0.2)\n"
            "try:\n"
            "    print('frames' if 'data:image/png' in cl.render(t, fps=10).data else 'empty')\n"
            "except RuntimeError as e:\n"
            "    print('refused:', e)\n")
    for gl in ("egl", "none-such"):
        env = dict(os.environ, MUJOCO_GL=gl, MPLBACKEND="Agg")
        if gl == "none-such":
            env.pop("MUJOCO_GL")
            env.pop("DISPLAY", None)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
        if gl == "egl" and "frames" in out.stdout:
            continue
        assert "course_lib.animate(traj)" in out.stdout, (gl, out.stdout, out.stderr[-2000:])
