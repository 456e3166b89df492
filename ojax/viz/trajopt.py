"""Figures of the trajectory optimization (matplotlib, Agg): mm, degrees, mN in plots only.

The samples they draw (a gait's t, q, position, A_p, F_y; the arm frames of a stroke) are
computed by the ``ojax trajopt`` command (:mod:`ojax.cli.trajopt`).

* :func:`plot_gaits_workspace`: gaits drawn over the workspace point cloud (coloured by A_p).
* :func:`plot_joint_angles`: joint angles against time over one cycle.
* :func:`plot_cycle_force`: forward force F_y(t) over the cycle and A_p against y.
* :func:`animate_stroke`: an animated GIF of one stroke cycle, frames from the real FK.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ojax.arm.joint_space import Workspace
from ojax.sweep.store import atomic_write
from ojax.viz.common import MM, plt, save_figure

STYLES = {"A* (grid)": ("k", "--"), "A* fitted (init)": ("0.5", ":")}


def _style(name, i):
    if name in STYLES:
        return STYLES[name]
    return (f"C{i}", "-")


def plot_gaits_workspace(ws: Workspace, gaits: dict, path: Path | None = None, max_points=20_000):
    """Gaits (name -> samples dict) over the workspace cloud: x-y and y-z projections (mm)."""
    feas = np.asarray(ws.feasible)
    p = np.asarray(ws.position)[feas] * MM
    A = np.asarray(ws.area)[feas] * MM**2
    if len(p) > max_points:
        idx = np.linspace(0, len(p) - 1, max_points).astype(int)
        p, A = p[idx], A[idx]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    order = np.argsort(A)
    for ax, (i, j) in zip(axes, [(0, 1), (1, 2)], strict=True):
        sc = ax.scatter(p[order, i], p[order, j], c=A[order], s=2, cmap="viridis", alpha=0.35)
        for k, (name, g) in enumerate(gaits.items()):
            col, ls = _style(name, k)
            pp = np.concatenate([g["position"], g["position"][:1]]) * MM
            ax.plot(pp[:, i], pp[:, j], color=col, ls=ls, lw=2, label=name)
            ax.plot(pp[0, i], pp[0, j], "o", color=col, ms=6)
        ax.set_xlabel(f"{'xyz'[i]} (mm)")
        ax.set_ylabel(f"{'xyz'[j]} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].set_title("paddle path over the workspace (x-y); o = t = 0")
    axes[1].set_title("y-z projection (swim direction +y)")
    axes[0].legend(loc="best", fontsize=8)
    fig.colorbar(sc, ax=axes, shrink=0.8, label="projected area $A_p$ (mm$^2$)")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_joint_angles(gaits: dict, path: Path | None = None):
    """Joint angles q_1..q_3 (deg) against time (s) over one cycle, one panel per joint."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, layout="constrained")
    for k, (name, g) in enumerate(gaits.items()):
        col, ls = _style(name, k)
        for i in range(3):
            axes[i].plot(g["t"], np.degrees(g["q"][:, i]), color=col, ls=ls, label=name)
    for i in range(3):
        axes[i].set_ylabel(f"$\\theta_{i + 1}$ (deg)")
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=8)
    axes[0].set_title("joint angles over one stroke cycle")
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_cycle_force(gaits: dict, path: Path | None = None):
    """Forward force F_y (mN) against time, and A_p (mm^2) against paddle y (mm)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    for k, (name, g) in enumerate(gaits.items()):
        col, ls = _style(name, k)
        dt = g["t"][1] - g["t"][0]
        J = np.sum(g["Fy"]) * dt
        a1.plot(g["t"], g["Fy"] * 1e3, color=col, ls=ls, label=f"{name}: J = {J * 1e3:.2f} mN s")
        y = np.concatenate([g["position"][:, 1], g["position"][:1, 1]]) * MM
        A = np.concatenate([g["area"], g["area"][:1]]) * MM**2
        a2.plot(y, A, color=col, ls=ls, label=name)
    a1.axhline(0, color="0.7", lw=0.8)
    a1.set_xlabel("t (s)")
    a1.set_ylabel("forward force $F_y$ (mN)")
    a1.set_title("velocity-dependent force over the cycle (+ = thrust)")
    a1.legend(fontsize=8)
    a2.set_xlabel("paddle y (mm)")
    a2.set_ylabel("$A_p$ (mm$^2$)")
    a2.set_title("projected area against y (enclosed area = paper's net volume)")
    if path is not None:
        save_figure(fig, path)
    return fig


def animate_stroke(frames, path: Path, fps: int = 15, dpi: int = 70) -> Path:
    """An animated GIF of one stroke cycle (Pillow), written atomically; returns ``path``.

    Arguments:
        frames: the frames to draw, e.g. :func:`ojax.cli.trajopt.stroke_frames`; any object
            with ``t`` (F,) time (s), ``chain`` (F, 7, 3) arm frame origins (m),
            ``pose`` (F, 4, 4) paddle poses (x_end = plate normal) and ``plate_side``
            (m): the arm chain, its base, the paddle plate (a square normal to x_end)
            and the paddle path traced so far are drawn and named in a legend, in a view
            that holds the whole stroke at equal scales.
        path: the ``.gif`` to write.
        fps: frames per second; dpi: resolution.
    """
    from PIL import Image

    chains = np.asarray(frames.chain) * MM
    T = np.asarray(frames.pose)
    t = np.asarray(frames.t)
    side = float(frames.plate_side)

    def plate(k):  # the square plate of frame k, normal x_end (mm), closed
        R, o = T[k, :3, :3], T[k, :3, 3]
        u, v = R[:, 1] * side / 2, R[:, 2] * side / 2
        return np.array([o + u + v, o - u + v, o - u - v, o + u - v, o + u + v]) * MM

    # the view: every arm frame and plate corner, equal scales, a small margin
    pts = np.concatenate([chains.reshape(-1, 3)] + [plate(k) for k in range(len(T))])
    lo, hi = pts.min(0), pts.max(0)
    pad = 0.05 * float(np.max(hi - lo)) + 1e-3
    lo, hi = lo - pad, hi + pad
    fig = plt.figure(figsize=(5.5, 5.5))
    fig.subplots_adjust(left=0.0, right=0.94, bottom=0.02, top=0.93)
    ax = fig.add_subplot(projection="3d")
    images = []
    try:
        for k in range(chains.shape[0]):
            ax.cla()
            c = chains[k]
            ax.plot(c[:, 0], c[:, 1], c[:, 2], "-o", color="C0", lw=3, ms=3,
                    label="arm: DH frame origins (Eqs. 19-21)")  # fmt: skip
            ax.plot(*c[0], "ks", ms=5, label="base (on the body)")
            sq = plate(k)
            ax.plot(sq[:, 0], sq[:, 1], sq[:, 2], color="C3", lw=2, label="paddle plate")
            tip = T[: k + 1, :3, 3] * MM
            ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="0.5", lw=1, label="paddle path so far")
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_box_aspect(hi - lo, zoom=0.95)
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_zlabel("z (mm)")
            ax.set_title(f"t = {t[k]:.2f} s (swim +y)", fontsize=10)
            ax.legend(loc="upper left", fontsize=7, frameon=False)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi)
            buf.seek(0)
            with Image.open(buf) as im:
                images.append(im.convert("RGBA"))
    finally:
        plt.close(fig)
    if not images:
        raise ValueError("frames must hold at least one frame")

    def write(f):
        images[0].save(
            f, format="GIF", save_all=True, append_images=images[1:],
            duration=int(1000 / fps), loop=0,
        )  # fmt: skip

    return atomic_write(path, write)
