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

from ojax.arm.kinematics import arm_fk
from ojax.design import ArmDesign, Fluid
from ojax.swim.paddle import CycleMetrics, cycle_metrics, polyline_metrics
from ojax.swim.seeds import gait_cycle_path, gait_end_point, seed_path, stroke_endpoints
from ojax.swim.trajectory import DEFAULT_PERIOD, from_path, path_times
from ojax.swim.trajopt import DEFAULT_REG, TrajOptResult, make_pin, optimize_gait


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


__all__ = [
    "Comparison",
    "compare_with_astar",
    "comparison_table",
    "gait_cycle_path",
    "gait_end_point",
    "seed_path",
    "stroke_endpoints",
]
