"""Watch a `Trajectory`: matplotlib animations that need no GPU, and MuJoCo renders where OpenGL exists.

`animate(traj)` draws the arm (with its wall or table) or the monopod from the
recorded joint positions and returns an HTML player that plays inline in
JupyterLab. `render(traj)` does the same with MuJoCo's own renderer, which needs
an OpenGL back-end (e.g. `MUJOCO_GL=egl`); it raises a clear error where none works.
"""

from __future__ import annotations

import re
import warnings

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle


def _frames(traj, fps, speed):
    """Indices of the recorded rows to show, `fps` frames per second of playback."""
    step = max(1, int(round(traj.control_rate * speed / fps)))
    return np.arange(0, len(traj.t), step)


#: matplotlib's player draws its buttons with Font Awesome, fetched from a CDN: the course draws
#: them with plain characters instead, so a page with an animation asks no host at all (offline too)
_FONT_AWESOME = re.compile(r'<link rel="stylesheet"\s+href="https?://[^"]*font-awesome[^"]*">')
_ICONS = {"fa fa-minus": "\u2212", "fa fa-fast-backward": "\u23ee", "fa fa-step-backward": "\u23ea",
          "fa fa-play fa-flip-horizontal": "\u25c0", "fa fa-pause": "\u23f8", "fa fa-play": "\u25b6",
          "fa fa-step-forward": "\u23e9", "fa fa-fast-forward": "\u23ed", "fa fa-plus": "+"}


def offline_player(html):
    """matplotlib's HTML player without its one request to a CDN: the Font Awesome style sheet
    is left out and each button's icon becomes a character."""
    html = _FONT_AWESOME.sub("", html)
    return re.sub(r'<i class="(fa [^"]*)"></i>', lambda m: _ICONS.get(m.group(1), ""), html)


def _html(fig, update, frames, fps):
    """matplotlib's HTML player (the template of `to_jshtml`) of the frames `update(k)` draws.

    The figure is drawn once; each frame restores that background and draws only the artists
    that move (`update.artists`, or what `update` returns), in their z-order, then is encoded as a
    PNG straight from Agg's buffer: a frame costs a few milliseconds instead of two full draws."""
    import base64
    import io
    import uuid

    from IPython.display import HTML
    from matplotlib._animation_data import DISPLAY_TEMPLATE, JS_INCLUDE, STYLE_INCLUDE
    from matplotlib.animation import _embedded_frames
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(fig)      # off-screen, whatever the notebook's back end
    frames = list(frames)
    moving = list(getattr(update, "artists", None) or update(frames[0]))
    for artist in moving:
        artist.set_animated(True)
    moving.sort(key=lambda a: a.get_zorder())
    update(frames[0])
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    size = canvas.get_width_height()
    encoded = []
    for k in frames:
        canvas.restore_region(background)
        update(k)
        for artist in moving:
            fig.draw_artist(artist)
        png = io.BytesIO()
        Image.frombuffer("RGBA", size, canvas.buffer_rgba(), "raw", "RGBA", 0, 1).convert("RGB").save(
            png, format="png", compress_level=1)
        encoded.append(base64.encodebytes(png.getvalue()).decode("ascii"))
    plt.close(fig)
    html = JS_INCLUDE + STYLE_INCLUDE + DISPLAY_TEMPLATE.format(
        id=uuid.uuid4().hex, Nframes=len(encoded), fill_frames=_embedded_frames(encoded, "png"),
        interval=int(1000 // fps), once_checked="checked", loop_checked="", reflect_checked="")
    return HTML(offline_player(html))


def _canvas(figsize, xlim, ylim):
    """Axes without ticks (drawing tick labels would triple the cost of every frame),
    with a 10 cm scale bar instead."""
    fig = Figure(figsize=figsize, dpi=80)   # not pyplot's: no interactive canvas is built for it
    ax = fig.add_subplot()
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.88)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    x0, y0 = xlim[0] + 0.04, ylim[0] + 0.04
    ax.plot([x0, x0 + 0.1], [y0, y0], color="k", lw=2)
    ax.text(x0 + 0.05, y0 + 0.015, "10 cm", ha="center", fontsize=8)
    return fig, ax


def _joint(traj, name):
    m = traj.plant.mj_model
    return traj.qpos[:, m.joint(name).qposadr[0]]


def _per_newton(force_scale):
    """How the caption states an arrow scale of `force_scale` metres per newton: "1 cm", "5 mm"."""
    cm = 100 * force_scale
    return f"{cm:g} cm" if cm >= 1 and abs(cm - round(cm)) < 1e-9 else f"{1000 * force_scale:g} mm"


def _draw_arm(traj, force_scale=0.01):
    p = traj.plant.params
    q1, q2 = _joint(traj, "q1"), _joint(traj, "q2")
    elbow = np.stack([p.l1 * np.cos(q1), p.l1 * np.sin(q1)], axis=1)
    tip = elbow + np.stack([p.l2 * np.cos(q1 + q2), p.l2 * np.sin(q1 + q2)], axis=1)
    reach = p.l1 + p.l2
    fig, ax = _canvas((5, 4.2), (-0.3 * reach, 1.2 * reach), (-0.8 * reach, 0.8 * reach))
    ax.plot([0], [0], "ks", markersize=9)  # the base
    surface = None
    if p.environment == "wall":
        deflection = _joint(traj, "wall_spring")
        surface = Rectangle((p.wall_x, -reach), 0.04, 2 * reach, color="0.6")
    elif p.environment == "table":
        deflection = _joint(traj, "table_spring")
        surface = Rectangle((-reach, p.table_z - 0.04), 3 * reach, 0.04, color="0.6",
                            angle=np.degrees(p.table_tilt), rotation_point=(0, p.table_z))
    if surface is not None:
        ax.add_patch(surface)
        rest = surface.get_xy()
    arm_line, = ax.plot([], [], "o-", lw=4, color="tab:blue", markersize=7)
    force_line, = ax.plot([], [], color="tab:red", lw=2.5)  # force_scale metres per newton
    # the caption stays the same in every frame (drawn once, with the background); only the readout above it
    # is drawn again in each frame: its text is most of a frame's cost
    ax.set_title(f"red: {getattr(traj, 'force_label', 'force on the surface')}, {_per_newton(force_scale)} per N")
    readout = _readout_above_title(ax)

    def update(k):
        arm_line.set_data([0, elbow[k, 0], tip[k, 0]], [0, elbow[k, 1], tip[k, 1]])
        end = tip[k] + force_scale * traj.F[k]
        force_line.set_data([tip[k, 0], end[0]], [tip[k, 1], end[1]])
        if surface is not None:
            x0, z0 = rest
            surface.set_xy((x0 + deflection[k], z0) if p.environment == "wall" else (x0, z0 + deflection[k]))
        readout.set_text(f"t = {traj.t[k]:.2f} s   |F| = {np.linalg.norm(traj.F[k]):.1f} N")
        return arm_line, force_line, readout
    update.artists = (arm_line, force_line, readout) + ((surface,) if surface is not None else ())
    return fig, update


def _readout_above_title(ax):
    """An empty text one line above the axes' one-line title, centred, in the title's size (the title sits
    `axes.titlepad` points above the axes, on its baseline)."""
    size = ax.title.get_fontsize()
    return ax.annotate("", (0.5, 1.0), xycoords="axes fraction", textcoords="offset points",
                       xytext=(0, plt.rcParams["axes.titlepad"] + 1.2 * size), ha="center", va="baseline",
                       fontsize=size)


def _draw_leg(traj):
    p = traj.plant.params
    leg = _joint(traj, "leg")
    hip = _joint(traj, "boom") if p.hip == "free" else np.full(len(traj.t), p.hip_height)
    foot = hip - p.rest_length - leg
    ground = _joint(traj, "ground_spring")
    top = max(float(hip.max()) + 0.1, 0.6)
    fig, ax = _canvas((3.6, 4.2), (-0.3, 0.3), (-0.12, top))
    ground_patch = ax.add_patch(Rectangle((-0.3, -0.08), 0.6, 0.08, color="0.55"))
    body = ax.add_patch(Rectangle((-0.06, 0), 0.12, 0.08, color="tab:blue"))
    shin, = ax.plot([], [], lw=3, color="tab:orange")
    toe = plt.Circle((0, 0), p.foot_radius, color="0.15")
    ax.add_patch(toe)
    title = ax.set_title("")

    def update(k):
        body.set_xy((-0.06, hip[k] - 0.04))
        shin.set_data([0, 0], [hip[k], foot[k]])
        toe.center = (0, foot[k])
        ground_patch.set_xy((-0.3, -0.08 + ground[k]))
        title.set_text(f"t = {traj.t[k]:.2f} s\nground force {abs(traj.F[k, 0]):.1f} N")
        return body, shin, toe, ground_patch, title
    return fig, update


def animate(traj, fps=25, speed=1.0, force_scale=0.01):
    """An inline HTML player of the run (`speed` < 1 plays in slow motion). No GPU needed.

    For the arm, a red arrow from the tip shows the force on the surface, `force_scale` metres per
    newton (1 cm per N unless told; the title says which): choose it so the largest force stays in the
    frame. While nbgrader runs the notebook (autograde, Validate) it draws nothing and returns a note
    saying so: nobody watches it there, and its frames would cost every grading a second or more."""
    if not (fps > 0 and speed > 0 and force_scale > 0):
        raise ValueError(f"fps, speed and force_scale must be positive, got fps={fps!r}, speed={speed!r}, "
                         f"force_scale={force_scale!r}")
    from .checks import is_grading

    if is_grading():
        from IPython.display import HTML

        return HTML("<p class='course-animation-skipped'><em>The animation of this run plays here when you "
                    "run the notebook; nbgrader skips it while it grades.</em></p>")
    if traj.plant.name == "planar arm":
        fig, update = _draw_arm(traj, force_scale)
    else:
        fig, update = _draw_leg(traj)
    return _html(fig, update, _frames(traj, fps, speed), fps)


def render(traj, fps=25, speed=1.0, width=480, height=360, camera=None):
    """Frames of the run drawn by MuJoCo's renderer, as an HTML player.

    Needs an OpenGL back-end (set `MUJOCO_GL=egl` or `osmesa` before importing
    mujoco); where none works, raises RuntimeError pointing to `animate`.
    """
    import mujoco
    m = traj.plant.mj_model
    try:
        with warnings.catch_warnings():  # GLFW warns on stderr before it fails
            warnings.simplefilter("ignore")
            renderer = mujoco.Renderer(m, height=height, width=width)
    except Exception as error:
        raise RuntimeError(f"MuJoCo cannot render here ({type(error).__name__}: {error}). It needs "
                           f"an OpenGL back-end: set MUJOCO_GL=egl (or osmesa) before Python starts. "
                           f"course_lib.animate(traj) shows the same run without OpenGL.") from None
    data = mujoco.MjData(m)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [0.4, 0, 0.0] if traj.plant.name == "planar arm" else [0, 0, 0.3]
    cam.distance, cam.azimuth, cam.elevation = 2.2, 90.0, -5.0
    images = []
    for k in _frames(traj, fps, speed):
        data.qpos[:] = traj.qpos[k]
        mujoco.mj_forward(m, data)
        renderer.update_scene(data, camera=cam if camera is None else camera)
        images.append(renderer.render().copy())
    renderer.close()
    fig = Figure(figsize=(width / 100, height / 100))
    ax = fig.add_subplot()
    fig.subplots_adjust(left=0, right=1, bottom=0, top=1)
    ax.axis("off")
    shown = ax.imshow(images[0])

    def update(i):
        shown.set_data(images[i])
        return (shown,)
    return _html(fig, update, range(len(images)), fps)
