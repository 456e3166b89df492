"""The optimized smooth stroke side by side with the A* grid gait, on the same metrics.

* Under the paper's constant-V metric (net volume of water pushed, m^3) the smooth stroke is
  optimized with the A* start and end points pinned (q(0) = start, q(t_end) = end), from the
  A* cycle fitted onto the basis.
* Under the velocity-dependent metric (net impulse per cycle, N s) it is optimized freely,
  from the same initialization.

The A* gait itself is scored on a constant-joint-speed timing of its polyline
(:func:`ojax.polyline_metrics`), with the paper's node rule for the constant-V metric.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ojax.design import ArmDesign, Fluid
from ojax.swim_dynamics import CycleMetrics, polyline_metrics
from ojax.trajectory import DEFAULT_PERIOD, from_path, path_times
from ojax.trajopt import DEFAULT_REG, TrajOptResult, make_pin, optimize_gait
from ojax.workspace import workspace


def stroke_endpoints(design: ArmDesign, n: int = 21):
    """The paper's in-sweep start (largest x) and end (smallest y) on the n^3 joint grid.

    Returns:
        (q_start, q_end), each (3,) joint angles (rad), NumPy float64.
    """
    ws = workspace(design, n)
    p, q = np.asarray(ws.position), np.asarray(ws.q, dtype=np.float64)
    ok = np.asarray(ws.feasible)
    x = np.where(ok, p[:, 0], -np.inf)
    y = np.where(ok, p[:, 1], np.inf)
    return q[int(np.argmax(x))], q[int(np.argmin(y))]


def gait_cycle_path(plan) -> np.ndarray:
    """The closed joint path (N, 3) (rad) of an A* :class:`~ojax.GaitPlan` (scalar design).

    The plan's ``cycle`` (thrust stroke, then the drag stroke back to the start), its valid
    rows only, without repeated vertices and without the closing copy of the start.
    """
    n = int(plan.cycle.length)
    if n < 2:
        raise ValueError("plan has no cycle (plan.found is False): nothing to fit")
    q = np.asarray(plan.cycle.q, dtype=np.float64)[:n]
    keep = np.concatenate([[True], np.any(np.diff(q, axis=0) != 0, axis=1)])
    q = q[keep]
    if np.allclose(q[0], q[-1]):
        q = q[:-1]
    return q


def gait_end_point(plan) -> np.ndarray:
    """The in-sweep end point (3,) (rad) of a :class:`~ojax.GaitPlan`: last thrust-stroke row."""
    return np.asarray(plan.thrust.q, dtype=np.float64)[int(plan.thrust.length) - 1]


class Comparison(NamedTuple):
    """A* gait and optimized strokes on the same metrics (:class:`~ojax.CycleMetrics`).

    Attributes:
        astar: the A* polyline at constant joint speed over one period.
        astar_smooth: the A* cycle fitted onto the smooth basis (the initialization).
        paper_opt: :class:`~ojax.TrajOptResult`, paper metric, start/end pinned.
        impulse_opt: :class:`~ojax.TrajOptResult`, net impulse, free.
        t_end: time (s) of the in-sweep end point in the A* timing (the pin).
        q_path: (N, 3) the A* cycle (rad).
    """

    astar: CycleMetrics
    astar_smooth: CycleMetrics
    paper_opt: TrajOptResult
    impulse_opt: TrajOptResult
    t_end: float
    q_path: np.ndarray


def compare_with_astar(
    design: ArmDesign,
    q_path,
    fluid: Fluid | None = None,
    q_end=None,
    K: int = 3,
    period: float = DEFAULT_PERIOD,
    steps=(200, 100),
    m: int = 64,
    reg: float = DEFAULT_REG,
    paper_reg: float = 1e-3,
    paper_K: int = 10,
) -> Comparison:
    """Run both optimizations from the A* cycle ``q_path`` and score everything.

    Arguments:
        design: an :class:`~ojax.ArmDesign`.
        q_path: (N, 3) closed A* cycle (rad), starting at the in-sweep start point
            (e.g. :func:`gait_cycle_path`).
        fluid: :class:`~ojax.Fluid`.
        q_end: the in-sweep end point (3,) (default: the path vertex of smallest paddle y).
        K, period, steps, m: as :func:`~ojax.optimize_gait`.
        reg: smoothness weight of the impulse optimization.
        paper_reg: smoothness weight of the pinned paper-metric optimization (small: the
            paper's metric does not depend on timing, the weight only keeps it bounded).
        paper_K: harmonics of the paper-metric stroke (more: the A* polyline has corners).

    Returns:
        :class:`Comparison`.
    """
    from ojax.kinematics import arm_fk

    fluid = Fluid() if fluid is None else fluid
    q_path = np.asarray(q_path, dtype=np.float64)
    if q_end is None:
        y = np.asarray(arm_fk(q_path, design))[:, 1, 3]
        i_end = int(np.argmin(y))
    else:
        i_end = int(np.argmin(np.linalg.norm(q_path - np.asarray(q_end), axis=1)))
    t = path_times(q_path, period)
    t_end = float(t[i_end])
    init = from_path(q_path, design, K, period)
    pin = make_pin(q_path[0], q_path[i_end], t_end, design)
    paper = optimize_gait(
        design, from_path(q_path, design, paper_K, period), steps, fluid=fluid, K=paper_K,
        period=period, m=max(m, 8 * paper_K), reg=paper_reg, metric="paper", pin=pin,
    )  # fmt: skip
    imp = optimize_gait(design, init, steps, fluid=fluid, K=K, period=period, m=m, reg=reg)
    from ojax.swim_dynamics import cycle_metrics

    return Comparison(
        astar=polyline_metrics(q_path, design, fluid, period),
        astar_smooth=cycle_metrics(init, design, fluid, period, 256),
        paper_opt=paper,
        impulse_opt=imp,
        t_end=t_end,
        q_path=q_path,
    )


def comparison_table(c: Comparison, fluid: Fluid | None = None) -> dict:
    """JSON-able metrics of a :class:`Comparison` (SI; impulse N s, volumes m^3)."""
    fluid = Fluid() if fluid is None else fluid
    k = 0.5 * float(fluid.rho) * float(fluid.C_d) * float(fluid.V) ** 2

    def row(met: CycleMetrics):
        d = {f: float(getattr(met, f)) for f in met._fields}
        d["paper_thrust_strength_Nm"] = k * d["paper_net"]
        return d

    return {
        "astar": row(c.astar),
        "astar_smooth_init": row(c.astar_smooth),
        "paper_metric_pinned_init": row(c.paper_opt.init_metrics),
        "paper_metric_pinned": row(c.paper_opt.metrics),
        "impulse_optimized": row(c.impulse_opt.metrics),
        "t_end_s": c.t_end,
        "paper_ratio_opt_over_astar": row(c.paper_opt.metrics)["paper_net"]
        / row(c.astar)["paper_net"],
        "impulse_ratio_opt_over_astar": float(c.impulse_opt.metrics.impulse)
        / float(c.astar.impulse),
    }


def seed_path(design: ArmDesign, n: int = 21) -> np.ndarray:
    """A simple closed joint path through the paper's start and end points (no A*).

    Start -> end in a straight joint-space line, back through the joint-range centre; a
    deterministic fallback initialization when no A* plan is at hand.
    """
    qs, qe = stroke_endpoints(design, n)
    qc = 0.5 * (np.asarray(design.q_min, np.float64) + np.asarray(design.q_max, np.float64))
    u = np.linspace(0, 1, 8, endpoint=False)[:, None]
    return np.concatenate([qs + u * (qe - qs), qe + u * (qc - qe), qc + u * (qs - qc)])


__all__ = [
    "Comparison",
    "compare_with_astar",
    "comparison_table",
    "gait_cycle_path",
    "gait_end_point",
    "seed_path",
    "stroke_endpoints",
]
