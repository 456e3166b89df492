"""Fig. "Swimming" of the paper from a :class:`~ojax.GaitPlan` (mm, mm^2, degrees)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.arm.joint_space import Workspace
from ojax.swim.gait import GaitPlan
from ojax.viz.common import MM, plt, save_figure

THRUST_COLOR = "tab:red"
DRAG_COLOR = "tab:blue"


def _valid(stroke, field):
    return np.asarray(getattr(stroke, field))[: int(stroke.length)]


def plot_gait_workspace(ws: Workspace, plan: GaitPlan, ax=None, max_points: int = 20_000):
    """Fig. "Swimming"-A: workspace point cloud coloured by area, both strokes drawn (3-D)."""
    if ax is None:
        ax = plt.figure(figsize=(7, 6), layout="constrained").add_subplot(projection="3d")
    feas = np.asarray(ws.feasible)
    p = np.asarray(ws.position)[feas] * MM
    A = np.asarray(ws.area)[feas] * MM**2
    if len(p) > max_points:  # deterministic thinning
        idx = np.linspace(0, len(p) - 1, max_points).astype(int)
        p, A = p[idx], A[idx]
    sc = ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=A, s=1, alpha=0.25, cmap="viridis")
    for stroke, color, label in (
        (plan.thrust, THRUST_COLOR, "thrust stroke (in-sweep)"),
        (plan.drag, DRAG_COLOR, "drag stroke (out-sweep + recovery)"),
    ):
        q = _valid(stroke, "position") * MM
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color=color, lw=2.5, label=label)
    s = np.asarray(plan.thrust.position)[0] * MM
    g = _valid(plan.thrust, "position")[-1] * MM
    ax.scatter(*s, color="k", marker="o", s=40, label="start (max x)")
    ax.scatter(*g, color="k", marker="s", s=40, label="end of in-sweep (min y)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    # below the axes, so that it covers no stroke
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=7, frameon=False)
    ax.figure.colorbar(sc, ax=ax, shrink=0.6, pad=0.12, label="projected area $A_p$ (mm$^2$)")
    return ax


def plot_joint_angles(plan: GaitPlan, ax=None):
    """Fig. "Swimming"-B: the three joint angles along the cycle (degrees)."""
    if ax is None:
        ax = plt.figure(figsize=(7, 4), layout="constrained").add_subplot()
    L = int(plan.cycle.length)
    q = np.degrees(np.asarray(plan.cycle.q)[:L])
    Lt = int(plan.thrust.length)
    ax.axvspan(0, Lt - 1, color=THRUST_COLOR, alpha=0.08, label="thrust stroke")
    ax.axvspan(Lt - 1, L - 1, color=DRAG_COLOR, alpha=0.08, label="drag stroke")
    for i in range(3):
        ax.plot(np.arange(L), q[:, i], lw=2, label=rf"$\theta_{i + 1}$")
    ax.set_xlabel("node along the cycle")
    ax.set_ylabel("joint angle (deg, relative to $\\theta_{int}$)")
    _legend_below(ax, ncol=5)
    return ax


def _legend_below(ax, ncol: int) -> None:
    """The legend under the x label, outside the data (it covers no curve)."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=ncol, fontsize=8, frameon=False)


def plot_area_vs_y(plan: GaitPlan, ax=None):
    """Fig. "Swimming"-C: projected area against y along each stroke; enclosed area = value."""
    if ax is None:
        ax = plt.figure(figsize=(7, 4), layout="constrained").add_subplot()
    for stroke, color, name in (
        (plan.thrust, THRUST_COLOR, "thrust"),
        (plan.drag, DRAG_COLOR, "drag"),
    ):
        y = _valid(stroke, "position")[:, 1] * MM
        A = _valid(stroke, "area") * MM**2
        value = float(stroke.strength) * MM**3
        ax.plot(y, A, color=color, lw=2, marker=".", label=f"{name}: {value:.0f} mm$^3$")
        ax.fill_between(y, 0, A, color=color, alpha=0.15)
    ax.set_xlabel("paddle y (mm)")
    ax.set_ylabel("projected area $A_p$ (mm$^2$)")
    _legend_below(ax, ncol=2)
    return ax


def plot_swimming_figure(ws: Workspace, plan: GaitPlan, path: Path | None = None):
    """The three panels A, B, C side by side; saved atomically to ``path`` if given."""
    fig = plt.figure(figsize=(18, 5.5), layout="constrained")
    a = plot_gait_workspace(ws, plan, fig.add_subplot(1, 3, 1, projection="3d"))
    b = plot_joint_angles(plan, fig.add_subplot(1, 3, 2))
    c = plot_area_vs_y(plan, fig.add_subplot(1, 3, 3))
    a.set_title("A  workspace and planned strokes")
    b.set_title("B  joint angles along the cycle")
    c.set_title("C  projected area along y (area under a curve = its value)")
    if path is not None:
        save_figure(fig, path)
    return fig
