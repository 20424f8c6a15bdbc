"""Plots of a `Trajectory`, every axis labelled with its unit.

Each function draws on the `ax` (or axes) you pass, or makes a new figure, and
returns what it drew on, so notebooks can combine and restyle them.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

AXIS_NAMES = {"planar arm": ("x", "z"), "boom leg": ("z",)}


def _axes(ax, rows=1, height=2.6, sharex=True):
    if ax is not None:
        return ax
    fig, axes = plt.subplots(rows, 1, figsize=(7, height * rows), sharex=sharex, squeeze=False,
                             layout="constrained")
    return axes[:, 0] if rows > 1 else axes[0, 0]


def plot_contact_force(traj, F_d=None, ax=None, label=None):
    """Measured contact force (on the environment) vs time, with `F_d` dashed if given."""
    ax = _axes(ax)
    names = AXIS_NAMES.get(traj.plant.name, [str(i) for i in range(traj.F.shape[1])])
    desired = None if F_d is None else np.broadcast_to(np.asarray(F_d, float), (traj.F.shape[1],))
    for i, name in enumerate(names):
        line, = ax.plot(traj.t, traj.F[:, i], label=f"$F_{name}$" + (f" ({label})" if label else ""))
        if desired is not None:
            ax.axhline(desired[i], ls="--", color=line.get_color(), lw=1, label=f"desired $F_{name}$")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force (N)")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_trajectory(traj, F_d=None, axes=None):
    """Four panels: joint angles, tip position, contact force, commanded torques."""
    axes = _axes(axes, rows=4, height=2.0)
    names = AXIS_NAMES.get(traj.plant.name, [str(i) for i in range(traj.x.shape[1])])
    for i, joint in enumerate(traj.plant.joint_names):
        axes[0].plot(traj.t, traj.q[:, i], label=joint)
    axes[0].set_ylabel("joints (rad or m)")
    for i, name in enumerate(names):
        axes[1].plot(traj.t, traj.x[:, i], label=name)
    axes[1].set_ylabel("tip position (m)")
    plot_contact_force(traj, F_d=F_d, ax=axes[2])
    axes[2].set_xlabel("")
    for i in range(traj.tau.shape[1]):
        axes[3].plot(traj.t, traj.tau[:, i], label=f"actuator {i + 1}")
    axes[3].set_ylabel("command (N·m or N)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    return axes


def plot_hopping(traj, phase=None, axes=None):
    """The monopod's hop: hip height, leg length, ground force and (if logged) phase vs time.

    `phase` is the name of a logged signal (e.g. "phase") or an array, shown as a step plot.
    """
    rows = 4 if phase is not None else 3
    axes = _axes(axes, rows=rows, height=1.8)
    hip = traj.q[:, 0] if traj.q.shape[1] == 2 else np.full(len(traj.t), traj.plant.params.hip_height)
    axes[0].plot(traj.t, hip)
    axes[0].set_ylabel("hip height (m)")
    axes[1].plot(traj.t, traj.q[:, -1])
    axes[1].set_ylabel("leg length (m)")
    axes[2].plot(traj.t, -traj.F[:, 0])
    axes[2].set_ylabel("ground force (N)")
    if phase is not None:
        values = traj.log[phase] if isinstance(phase, str) else np.asarray(phase)
        axes[3].step(traj.t, values, where="post")
        axes[3].set_ylabel("phase")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def style_bode_lines(ax) -> None:
    """The course's look of a magnitude plot drawn as: the exact curve, three asymptotes, two
    corner frequencies (in that order): a thick curve, dashed asymptotes, dotted grey corners."""
    lines = ax.get_lines()
    lines[0].set_linewidth(2.5)
    for line in lines[1:4]:
        line.set_linestyle("--")
    for line, grey in zip(lines[4:6], ("0.2", "0.55")):
        line.set_linestyle(":")
        line.set_color(grey)
