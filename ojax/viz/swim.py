"""Figures of the self-propelled swimmer (matplotlib, Agg): top views in mm, time in s.

* :func:`body_outline`: the robot's top-view outline (hull capsule and the two paddles'
  mounts) at a pose, in the world frame (m).
* :func:`plot_path`: the path-following result, the body outline every period.
* :func:`animate_path`: the same as an animated GIF.
* :func:`plot_turns`: the turning trajectories of several stroke pairs.

The samples they draw come from the models (:mod:`ojax.swim.selfprop_path`,
:func:`ojax.swim_simulate`); none computes a model.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ojax.sweep.store import atomic_write
from ojax.viz.common import MM, plt, save_figure

#: Hull of the top view (m): the swimmer's capsule of length 80 mm and diameter 20 mm.
HULL_LENGTH = 0.080
HULL_DIAMETER = 0.020
#: Lateral position of the arm mounts (m): the body radius plus half a tower (a = 15 mm).
MOUNT_Y = 0.0175


def body_outline(pose, length: float = HULL_LENGTH, diameter: float = HULL_DIAMETER):
    """(M, 2) closed outline (m) of the hull capsule at pose (x, y, psi), nose at +x."""
    x, y, psi = (float(v) for v in pose)
    r = 0.5 * diameter
    h = 0.5 * length - r
    a1 = np.linspace(-np.pi / 2, np.pi / 2, 12)
    a2 = a1 + np.pi
    pts = np.concatenate(
        [np.stack([h + r * np.cos(a1), r * np.sin(a1)], -1),
         np.stack([-h + r * np.cos(a2), r * np.sin(a2)], -1)]
    )  # fmt: skip
    pts = np.concatenate([pts, pts[:1]])
    c, s = np.cos(psi), np.sin(psi)
    R = np.array([[c, -s], [s, c]])
    return pts @ R.T + np.array([x, y])


def _mounts(pose):
    x, y, psi = (float(v) for v in pose)
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[x - s * MOUNT_Y, y + c * MOUNT_Y], [x + s * MOUNT_Y, y - c * MOUNT_Y]])


def _draw_course(ax, waypoints, reference=None):
    w = np.asarray(waypoints) * MM
    ax.plot(w[:, 0], w[:, 1], "k--", lw=1, label="course")
    ax.plot(w[:, 0], w[:, 1], "ks", ms=5)
    if reference is not None:
        r = np.asarray(reference) * MM
        ax.plot(r[:, 0], r[:, 1], "o", color="0.6", ms=3, label="reference, every period")


def plot_path(pose, cycle_pose, waypoints, reference=None, path: Path | None = None, title=None):
    """Top view of a path-following run: trajectory, the body outline every period.

    Arguments:
        pose: (T, 3) x, y (m), psi (rad) of the body's centre at every step.
        cycle_pose: (N + 1, 3) the pose at every period's start and at the end.
        waypoints: (W, 2) the course (m); reference: (N, 2) its points per period (m).
        path: the figure file to write (its suffix names the format), or None.
        title: the axes' title.

    Returns:
        The figure (closed once saved).
    """
    pose, cyc = np.asarray(pose), np.asarray(cycle_pose)
    fig, ax = plt.subplots(figsize=(7, 6.5), layout="constrained")
    _draw_course(ax, waypoints, reference)
    ax.plot(pose[:, 0] * MM, pose[:, 1] * MM, color="C0", lw=1.5, label="body centre")
    cmap = plt.get_cmap("viridis")
    for k, p in enumerate(cyc):
        o = body_outline(p) * MM
        col = cmap(k / max(1, len(cyc) - 1))
        ax.plot(o[:, 0], o[:, 1], color=col, lw=1)
        m = _mounts(p) * MM
        ax.plot(m[:, 0], m[:, 1], ".", color=col, ms=4)
    ax.plot([], [], color=cmap(0.5), lw=1, label="body outline, every period")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title or "path following: per-period strokes optimized through the rollout")
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        save_figure(fig, path)
    return fig


def animate_path(t, pose, waypoints, path: Path, frames: int = 60, fps: int = 12, dpi: int = 60):
    """An animated GIF (Pillow) of the body swimming the course; returns ``path``.

    Arguments:
        t: (T,) times (s); pose: (T, 3) poses at them (m, rad).
        waypoints: (W, 2) the course (m).
        path: the ``.gif`` to write (atomically).
        frames: frames, evenly spaced in time; fps, dpi: playback rate and resolution.
    """
    from PIL import Image

    t, pose = np.asarray(t), np.asarray(pose)
    idx = np.unique(np.linspace(0, len(t) - 1, max(2, frames)).astype(int))
    w = np.asarray(waypoints)
    allp = np.concatenate([pose[:, :2], w]) * MM
    lo, hi = allp.min(0) - 60.0, allp.max(0) + 60.0
    fig, ax = plt.subplots(figsize=(5, 5))
    images = []
    try:
        for i in idx:
            ax.cla()
            _draw_course(ax, w)
            ax.plot(pose[: i + 1, 0] * MM, pose[: i + 1, 1] * MM, color="C0", lw=1.5)
            o = body_outline(pose[i]) * MM
            ax.fill(o[:, 0], o[:, 1], color="C1", alpha=0.8)
            m = _mounts(pose[i]) * MM
            ax.plot(m[:, 0], m[:, 1], "k.", ms=5)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_title(f"t = {t[i]:.1f} s", fontsize=10)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi)
            buf.seek(0)
            with Image.open(buf) as im:
                images.append(im.convert("RGBA"))
    finally:
        plt.close(fig)

    def write(f):
        images[0].save(
            f, format="GIF", save_all=True, append_images=images[1:],
            duration=int(1000 / fps), loop=0,
        )  # fmt: skip

    return atomic_write(path, write)


def plot_turns(runs: dict, path: Path | None = None):
    """Top view of turning runs: name -> (T, 3) poses (m, rad) from rest; outline at the end."""
    fig, ax = plt.subplots(figsize=(7, 6), layout="constrained")
    for k, (name, pose) in enumerate(runs.items()):
        p = np.asarray(pose)
        ax.plot(p[:, 0] * MM, p[:, 1] * MM, color=f"C{k}", lw=1.5, label=name)
        o = body_outline(p[-1]) * MM
        ax.plot(o[:, 0], o[:, 1], color=f"C{k}", lw=1)
    ax.plot(0, 0, "k+", ms=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("turning strokes from rest (body outline at the end)")
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        save_figure(fig, path)
    return fig
