"""Figures of the arm sweep: thrust against each design parameter, the best designs drawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.viz.common import MM, plt, save_figure
from ojax.viz.gait import plot_gait_workspace

_LABELS = {
    "a": ("polygon side a", "mm", MM),
    "b": ("panel side b", "mm", MM),
    "L_s": ("support link $L_s$", "mm", MM),
    "L_p": ("paddle link $L_p$", "mm", MM),
    "plate_area": ("paddle area", "mm$^2$", MM**2),
    "q_span": ("joint span", "deg", np.degrees(1.0)),
}


def plot_thrust_vs_parameters(values: dict, rows, path: Path) -> Path:
    """Scatter of the planned gait's net thrust strength (mm^3) against each parameter."""
    found = np.asarray(rows.found)
    net = np.asarray(rows.net)[found] * MM**3
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), layout="constrained")
    for ax, (name, (label, unit, scale)) in zip(axes.flat, _LABELS.items(), strict=True):
        x = np.asarray(values[name])[found] * scale
        ax.scatter(x, net, s=3, alpha=0.4, c=net, cmap="viridis")
        if len(x) > 1:  # binned median, to read the trend through the scatter
            bins = np.linspace(x.min(), x.max(), 11)
            k = np.clip(np.digitize(x, bins) - 1, 0, 9)
            med = [np.median(net[k == j]) if np.any(k == j) else np.nan for j in range(10)]
            ax.plot(0.5 * (bins[1:] + bins[:-1]), med, "k-", lw=2, label="binned median")
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel("net thrust strength (mm$^3$)")
    axes.flat[0].legend(fontsize=8)
    n_all, n_found = len(found), int(found.sum())
    fig.suptitle(f"arm sweep: {n_found} of {n_all} designs with a gait")
    return save_figure(fig, path)


def plot_best_designs(plans: list, workspaces: list, titles: list[str], path: Path) -> Path:
    """The best designs drawn: each one's workspace with its thrust and drag strokes."""

    k = len(plans)
    fig = plt.figure(figsize=(6 * k, 5.5), layout="constrained")
    for i, (ws, plan, title) in enumerate(zip(workspaces, plans, titles, strict=True)):
        ax = fig.add_subplot(1, k, i + 1, projection="3d")
        plot_gait_workspace(ws, plan, ax=ax, max_points=6000)
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path)
