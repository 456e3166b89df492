"""Figures of the crawling model: Fig. 6 (ground reaction and friction forces, computed by
:func:`ojax.crawl.fig6_forces`), the sweep's Pareto front and the refinement history.
Lengths in mm, angles in degrees (plots only); matplotlib with the Agg backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.crawl.forces import Fig6Forces
from ojax.viz.common import plt, save_figure


def plot_fig6(data: Fig6Forces, path, title: str | None = None) -> Path:
    """Fig. 6: A-1..A-4 normal forces per foot and half cycle vs theta; B friction forces.

    Arguments:
        data: :func:`ojax.crawl.fig6_forces`'s forces.
        path: output file (format from the suffix).
        title: figure title (e.g. the reading and anchoring of the cycle), or None.

    Returns:
        the path written.
    """
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    if title:
        fig.suptitle(title)
    th = np.degrees(data.theta)
    ph = data.phase
    panels = [
        ("A-1  $F^f_{R,t-1}$", "F_R_front", 0),
        ("A-2  $F^r_{R,t-1}$", "F_R_rear", 0),
        ("A-3  $F^f_{R,t}$", "F_R_front", 1),
        ("A-4  $F^r_{R,t}$", "F_R_rear", 1),
    ]
    cmap = plt.get_cmap("viridis")
    pos = [(0, 0), (0, 1), (1, 0), (1, 1)]
    for (title, key, p), (i, j) in zip(panels, pos, strict=True):
        ax = axes[i, j]
        sel = ph == p
        for m, mu in enumerate(data.mus):
            order = np.argsort(th[sel])
            ax.plot(
                th[sel][order],
                getattr(data, key)[m][sel][order],
                "o-",
                ms=3,
                color=cmap(m / max(1, len(data.mus) - 1)),
                label=f"$\\mu$={mu:.1f}",
            )
        ax.set_title(title)
        ax.set_xlabel(r"$\theta$ (deg)")
        ax.set_ylabel("normal force (N)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for j, (p, name) in enumerate([(0, "B-1  $t-1$"), (1, "B-2  $t$")]):
        ax = axes[j, 2]
        sel = ph == p
        order = np.argsort(th[sel])
        for m, mu in enumerate(data.mus):
            c = cmap(m / max(1, len(data.mus) - 1))
            ax.plot(
                th[sel][order],
                data.F_F_front[m][sel][order],
                "-",
                color=c,
                label=f"front, $\\mu$={mu:.1f}",
            )
            ax.plot(th[sel][order], data.F_F_rear[m][sel][order], "--", color=c)
        ax.set_title(f"{name}  friction (solid: front, dashed: rear)", fontsize=10)
        ax.set_xlabel(r"$\theta$ (deg)")
        ax.set_ylabel("friction force (N)")
        ax.grid(alpha=0.3)

    return save_figure(fig, path, dpi=120)


def plot_pareto(
    stride, sway, feasible, pareto, path, max_points: int = 50000, title: str | None = None
) -> Path:
    """Stride vs sway of (a subsample of) the feasible designs, Pareto front highlighted.

    ``stride``, ``sway`` (m), ``feasible``, ``pareto``: (N,) arrays of the sweep; ``title``:
    axes title (e.g. the reading of Eqs. 15-16), or None.
    """
    stride, sway = np.asarray(stride), np.asarray(sway)
    feas = np.flatnonzero(feasible)
    rng = np.random.default_rng(0)
    sub = feas if feas.size <= max_points else rng.choice(feas, max_points, replace=False)
    fig, ax = plt.subplots(figsize=(6.5, 5), constrained_layout=True)
    ax.scatter(
        sway[sub] * 1e3,
        stride[sub] * 1e3,
        s=1,
        alpha=0.3,
        color="0.6",
        label=f"feasible ({feas.size} of {stride.size})",
    )
    pf = np.flatnonzero(pareto)
    pf = pf[np.argsort(sway[pf])]
    ax.plot(sway[pf] * 1e3, stride[pf] * 1e3, "o-", color="C3", ms=3, label="Pareto front")
    ax.set_xlabel("vertical sway (mm)")
    ax.set_ylabel("stride per cycle (mm)")
    if title:
        ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)

    return save_figure(fig, path, dpi=120)


def plot_refinement(history, path, labels=None) -> Path:
    """Stride of each refined design vs optimizer step (infeasible iterates not drawn).

    Arguments:
        history: (steps + 1, k) stride (m) of each of the k designs per step (0: infeasible).
        path: output file (format from the suffix).
        labels: k names of the designs for the legend (default: their rank 1..k); each
            legend entry adds the design's start and best feasible stride.

    Returns:
        the path written.
    """
    h = np.asarray(history, dtype=np.float64) * 1e3
    h = np.where(h == 0, np.nan, h)  # infeasible iterates (objective masked to 0): gaps
    k_all = h.shape[1]
    labels = [f"design {k + 1}" for k in range(k_all)] if labels is None else list(labels)
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    for k in range(k_all):
        (line,) = ax.plot(h[:, k], lw=1.2)
        if np.any(np.isfinite(h[:, k])):
            j = int(np.nanargmax(h[:, k]))
            ax.plot(j, h[j, k], "*", color=line.get_color(), ms=9)
            ax.plot(0, h[0, k], "o", color=line.get_color(), ms=4)  # the sweep's design
            start = "infeasible" if not np.isfinite(h[0, k]) else f"{h[0, k]:.1f}"
            line.set_label(f"{labels[k]}: {start} -> {h[j, k]:.1f} mm")
        else:
            line.set_label(f"{labels[k]}: no feasible iterate")
    ax.set_xlabel("Adam step")
    ax.set_ylabel("stride per cycle (mm)")
    ax.set_title("gradient refinement of the best sweep designs")
    ax.grid(alpha=0.3)
    ax.legend(
        title="start (o) -> best feasible stride (*, kept); gaps: infeasible iterates",
        title_fontsize=7, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
        ncol=2, frameon=False,
    )  # fmt: skip

    return save_figure(fig, path, dpi=120)
