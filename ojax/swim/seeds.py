"""Joint paths that start a stroke optimization: the paper's endpoints and A* cycles.

The in-sweep start (the workspace point of largest x) and end (least y) on the joint grid,
the closed joint path of an A* gait plan, and a deterministic seed loop through the
endpoints. Below both :mod:`ojax.swim.trajopt` and :mod:`ojax.swim.compare`.

x and y are those of the arm base frame of Eq. 21 (:func:`ojax.workspace`): +y is the
swimming direction; on the robot (:func:`ojax.robot_mjcf`) z points up along tower 1 and x
sideways out of the body, so the largest x is the paddle position that spreads out
furthest, as the paper puts it (MODEL.md, "The workspace grid").
"""

from __future__ import annotations

import numpy as np

from ojax.arm.joint_space import workspace
from ojax.design import ArmDesign


def stroke_endpoints(design: ArmDesign, n: int = 21):
    """The paper's in-sweep start (largest x) and end (smallest y) on the n^3 joint grid.

    The same nodes as ``plan_gait(design, n).start`` and ``.goal`` (feasible nodes only);
    x, y in the arm base frame (module docstring).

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


def seed_path(design: ArmDesign, n: int = 21) -> np.ndarray:
    """A simple closed joint path through the paper's start and end points (no A*).

    Start -> end in a straight joint-space line, back through the joint-range centre; a
    deterministic fallback initialization when no A* plan is at hand.
    """
    qs, qe = stroke_endpoints(design, n)
    qc = 0.5 * (np.asarray(design.q_min, np.float64) + np.asarray(design.q_max, np.float64))
    u = np.linspace(0, 1, 8, endpoint=False)[:, None]
    return np.concatenate([qs + u * (qe - qs), qe + u * (qc - qe), qc + u * (qs - qc)])


__all__ = ["gait_cycle_path", "gait_end_point", "seed_path", "stroke_endpoints"]
