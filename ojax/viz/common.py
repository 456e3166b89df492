"""Figures of the swimming arm (matplotlib, Agg). Lengths in mm, angles in degrees."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ojax.arm.joint_space import Workspace  # noqa: E402
from ojax.sweep.store import atomic_write  # noqa: E402

MM = 1e3


def save_figure(fig, path: Path, dpi: int = 130) -> Path:
    """Save ``fig`` to ``path`` atomically (:func:`ojax.sweep.store.atomic_write`), close it.

    The format follows the suffix (``.png``, ``.pdf``, ``.svg``, ...).
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    try:
        return atomic_write(
            path, lambda f: fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight")
        )
    finally:
        plt.close(fig)


def plot_workspace(ws: Workspace, path: Path | None = None, max_points: int = 40_000, title=None):
    """Fig. "Swimming"-A without the gait: point cloud coloured by projected area.

    A 3-D view plus the x-y, x-z and y-z projections, in mm; colour = A_p in mm^2.
    Returns the figure (saved to ``path`` if given).
    """
    feas = np.asarray(ws.feasible)
    p = np.asarray(ws.position)[feas] * MM
    A = np.asarray(ws.area)[feas] * MM**2
    if len(p) > max_points:  # a deterministic thinning keeps the picture readable
        idx = np.linspace(0, len(p) - 1, max_points).astype(int)
        p, A = p[idx], A[idx]
    fig = plt.figure(figsize=(13, 9), layout="constrained")
    fig.get_layout_engine().set(w_pad=0.1, wspace=0.08)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    sc = ax3.scatter(p[:, 0], p[:, 1], p[:, 2], c=A, s=2, cmap="viridis")
    ax3.set_box_aspect(None, zoom=0.82)  # the z label inside the panel, clear of the next one
    ax3.set_xlabel("x (mm)")
    ax3.set_ylabel("y (mm)")
    ax3.set_zlabel("z (mm)")
    ax3.set_title(title or "Arm workspace coloured by projected area")
    for k, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)], start=2):
        ax = fig.add_subplot(2, 2, k)
        order = np.argsort(A)  # draw large areas on top
        ax.scatter(p[order, i], p[order, j], c=A[order], s=2, cmap="viridis")
        ax.set_xlabel(f"{'xyz'[i]} (mm)")
        ax.set_ylabel(f"{'xyz'[j]} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{'xyz'[i]}-{'xyz'[j]} projection")
    fig.colorbar(sc, ax=fig.axes, shrink=0.6, label="projected area $A_p$ (mm$^2$)")
    if path is not None:
        save_figure(fig, path)
    return fig
