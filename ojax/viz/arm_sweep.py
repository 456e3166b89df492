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


#: Most bins of the binned-median trend line, and the fewest designs a bin needs to be
#: drawn; the line has one bin per ten designs (at most N_BINS) and three bins at least.
N_BINS = 10
MIN_PER_BIN = 5


def binned_median(x, y, n_bins: int = N_BINS, min_count: int = MIN_PER_BIN):
    """Median of ``y`` in ``n_bins`` equal bins of ``x``; NaN where a bin has < ``min_count``.

    Returns:
        (centres, medians), each (n_bins,); both empty when ``x`` has no spread.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0 or n_bins < 1 or not np.ptp(x) > 0:
        return np.empty(0), np.empty(0)
    edges = np.linspace(x.min(), x.max(), n_bins + 1)
    k = np.clip(np.digitize(x, edges) - 1, 0, n_bins - 1)
    med = np.array(
        [np.median(y[k == j]) if np.sum(k == j) >= min_count else np.nan for j in range(n_bins)]
    )
    return 0.5 * (edges[1:] + edges[:-1]), med


def plot_thrust_vs_parameters(values: dict, rows, path: Path) -> Path:
    """Scatter of the planned gait's net thrust strength (mm^3) against each parameter.

    Dots are coloured by the net strength (colour bar); the black line is the
    median net strength per bin of the parameter (one bin per ten designs, at most
    :data:`N_BINS`), drawn only through bins that hold at least :data:`MIN_PER_BIN`
    designs and only where three bins do.
    """
    found = np.asarray(rows.found)
    net = np.asarray(rows.net)[found] * MM**3
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), layout="constrained")
    sc, drew = None, False
    for ax, (name, (label, unit, scale)) in zip(axes.flat, _LABELS.items(), strict=True):
        x = np.asarray(values[name])[found] * scale
        sc = ax.scatter(x, net, s=4, alpha=0.6, c=net, cmap="viridis")
        centres, med = binned_median(x, net, n_bins=min(N_BINS, len(x) // 10))
        if np.sum(np.isfinite(med)) >= 3:  # a trend needs three bins at least
            ax.plot(centres, med, "k-", lw=2, label=f"median per bin (>= {MIN_PER_BIN} designs)")
            drew = True
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel("net thrust strength (mm$^3$)")
    if drew:
        axes.flat[0].legend(fontsize=8)
    if sc is not None and len(net):
        fig.colorbar(sc, ax=axes, shrink=0.8, label="net thrust strength (mm$^3$)")
    n_all, n_found = len(found), int(found.sum())
    fig.suptitle(f"arm sweep: {n_found} of {n_all} designs with a gait")
    return save_figure(fig, path)


def plot_best_designs(
    plans: list, workspaces: list, titles: list[str], path: Path, contact_free=None
) -> Path:
    """The best designs drawn: each one's workspace with its thrust and drag strokes.

    ``contact_free``: per design, the MJX contact check of its planned cycle (True: no
    contact, False: the arm collides, None: not checked), shown in its title; a design
    that collides gets a red title.
    """
    k = len(plans)
    contact_free = [None] * k if contact_free is None else list(contact_free)
    fig = plt.figure(figsize=(6 * k, 5.5), layout="constrained")
    for i, (ws, plan, title) in enumerate(zip(workspaces, plans, titles, strict=True)):
        ax = fig.add_subplot(1, k, i + 1, projection="3d")
        plot_gait_workspace(ws, plan, ax=ax, max_points=6000)
        status = {
            None: ("MJX contacts not checked", "0.3"),
            True: ("MJX: contact-free", "black"),
            False: ("MJX: COLLIDES (arm contact)", "tab:red"),
        }[contact_free[i]]
        ax.set_title(f"{title}\n{status[0]}", fontsize=9, color=status[1])
    return save_figure(fig, path)
