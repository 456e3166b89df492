"""Figures of the trajectory optimization (matplotlib, Agg): mm, degrees, mN in plots only.

* :func:`plot_gaits_workspace`: gaits drawn over the workspace point cloud (coloured by A_p).
* :func:`plot_joint_angles`: joint angles against time over one cycle.
* :func:`plot_cycle_force`: forward force F_y(t) over the cycle and A_p against y.
* :func:`animate_stroke`: an animated GIF of one stroke cycle, frames from the real FK.
"""

from __future__ import annotations

from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ojax.design import ArmDesign, Fluid
from ojax.hydro import projected_area_from_normal
from ojax.kinematics import arm_dh_table, arm_fk, dh_transform
from ojax.plots import MM, plt, save_figure
from ojax.swim_dynamics import paddle_force, paddle_state
from ojax.trajectory import DEFAULT_PERIOD, evaluate, path_times, time_grid
from ojax.workspace import Workspace

STYLES = {"A* (grid)": ("k", "--"), "A* fitted (init)": ("0.5", ":")}


def stroke_samples(coef, design, fluid=None, period=DEFAULT_PERIOD, m: int = 200) -> dict:
    """Per-sample t (s), q (rad), position (m), A_p (m^2), F_y (N) of a smooth stroke
    (exact jvp velocities)."""
    fluid = Fluid() if fluid is None else fluid
    tr = evaluate(coef, time_grid(m, period, jnp.result_type(coef)), design, period)
    st = paddle_state(tr.q, tr.qd, design)
    F = np.asarray(paddle_force(st.velocity, st.normal, design, fluid))
    return {
        "t": np.asarray(tr.t),
        "q": np.asarray(tr.q),
        "position": np.asarray(st.position),
        "area": np.asarray(projected_area_from_normal(st.normal, design.plate_area)),
        "Fy": F[:, 1],
    }


def polyline_samples(q_path, design, fluid=None, period=DEFAULT_PERIOD, m: int = 400) -> dict:
    """Samples of a closed grid polyline run at constant joint speed (as
    :func:`ojax.polyline_metrics`): q interpolated at m even times, q_dot the segment's
    constant joint velocity (corners are not smoothed)."""
    fluid = Fluid() if fluid is None else fluid
    q_path = np.asarray(q_path, dtype=np.float64)
    if np.allclose(q_path[0], q_path[-1]):
        q_path = q_path[:-1]
    loop = np.concatenate([q_path, q_path[:1]])
    tp = np.concatenate([path_times(q_path, period), [period]])
    t = (np.arange(m) + 0.5) * (period / m)
    seg = np.clip(np.searchsorted(tp, t, side="right") - 1, 0, len(q_path) - 1)
    u = ((t - tp[seg]) / (tp[seg + 1] - tp[seg]))[:, None]
    q = loop[seg] + u * (loop[seg + 1] - loop[seg])
    qd = (loop[seg + 1] - loop[seg]) / (tp[seg + 1] - tp[seg])[:, None]
    st = paddle_state(jnp.asarray(q), jnp.asarray(qd), design)
    F = np.asarray(paddle_force(st.velocity, st.normal, design, fluid))
    return {
        "t": t,
        "q": q,
        "position": np.asarray(st.position),
        "area": np.asarray(projected_area_from_normal(st.normal, design.plate_area)),
        "Fy": F[:, 1],
    }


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


def arm_points(q, design: ArmDesign) -> np.ndarray:
    """(7, 3) frame origins of the arm (base, then after each DH row of Table 2) (m)."""
    table = np.asarray(arm_dh_table(jnp.asarray(q), design))
    links = np.asarray(dh_transform(table[:, 0], table[:, 1], table[:, 2], table[:, 3]))
    T = np.eye(4)
    pts = [T[:3, 3].copy()]
    for L in links:
        T = T @ L
        pts.append(T[:3, 3].copy())
    return np.array(pts)


def animate_stroke(
    coef, design: ArmDesign, path: Path, period: float = DEFAULT_PERIOD, frames: int = 30,
    fps: int = 15, dpi: int = 70,
) -> Path:  # fmt: skip
    """An animated GIF (PillowWriter) of one stroke cycle: the arm chain from the DH frames
    of Eq. 19-21 and the paddle plate (a square of area S normal to x_end), with the paddle
    path traced. Returns ``path``."""
    from matplotlib.animation import PillowWriter

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tr = evaluate(coef, time_grid(frames, period, jnp.result_type(coef)), design, period)
    q = np.asarray(tr.q)
    T = np.asarray(arm_fk(jnp.asarray(q), design))
    side = float(np.sqrt(float(design.plate_area)))
    chains = [arm_points(qi, design) * MM for qi in q]
    allp = np.concatenate(chains)
    lo, hi = allp.min(0) - side * MM, allp.max(0) + side * MM
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d")
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(tmp), dpi):
        for k in range(frames):
            ax.cla()
            c = chains[k]
            ax.plot(c[:, 0], c[:, 1], c[:, 2], "-o", color="C0", lw=3, ms=3)
            R, o = T[k, :3, :3], T[k, :3, 3]
            u, v = R[:, 1] * side / 2, R[:, 2] * side / 2
            sq = np.array([o + u + v, o - u + v, o - u - v, o + u - v, o + u + v]) * MM
            ax.plot(sq[:, 0], sq[:, 1], sq[:, 2], color="C3", lw=2)
            tip = T[: k + 1, :3, 3] * MM
            ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="0.5", lw=1)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_zlabel("z (mm)")
            ax.set_title(f"t = {k * period / frames:.2f} s (swim +y)")
            writer.grab_frame()
    plt.close(fig)
    tmp.replace(path)
    return path
