"""Velocity-dependent paddle hydrodynamics over a stroke cycle, beside the paper's metric.

The paper assumes a constant relative speed V, so a stroke's value is geometric: the
"volume of water pushed", sum over the path of |dy| times the projected area A_p (its
"thrust strength" is that volume times 1/2 rho C_d V^2). Here the paddle's actual velocity
comes from the trajectory timing: v = d/dt p(q(t)) = J_p(q) q_dot, computed exactly by a
forward-mode ``jax.jvp`` of the forward kinematics (Eq. 21). Quasi-steady flat-plate drag
acts along the plate normal n (the x axis of the end frame):

    F = -1/2 rho C_d S |v_n| v_n n,    v_n = v . n,

with S the full plate area (the normal velocity already carries the orientation; a plate
moving along y with n along y recovers the paper's F = 1/2 C_d rho A V^2). The forward
(+y) component, integrated over one period, is the net impulse per cycle J = thrust - drag:
positive when the paddle pushes water toward -y. Assumptions (body held fixed, still water,
no added mass or wake memory): MODEL.md, section "Trajectory optimization".
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ojax.arm.hydro import NORMAL_AXIS, SWIM_AXIS, projected_area_from_normal
from ojax.arm.kinematics import arm_fk
from ojax.design import ArmDesign, Array, Fluid
from ojax.swim.trajectory import DEFAULT_PERIOD, evaluate, joint_center_radius, time_grid


class PaddleState(NamedTuple):
    """Paddle kinematics, each (..., 3) in the arm base frame.

    Attributes:
        position: plate centre (end-frame origin) (m).
        velocity: its velocity (m/s).
        normal: plate unit normal x_end.
    """

    position: Array
    velocity: Array
    normal: Array


class CycleMetrics(NamedTuple):
    """Metrics of one stroke cycle (all scalars; SI).

    Attributes:
        impulse: net forward impulse per cycle, integral of F_y dt (N s); thrust - drag.
        thrust_impulse: integral of max(F_y, 0) dt (N s).
        drag_impulse: integral of max(-F_y, 0) dt (N s).
        work: hydrodynamic work done on the water, integral of -F . v dt >= 0 (J).
        paper_net: the paper's metric, volume of water pushed forward minus backward,
            -closed-integral A_p dy (m^3); times 1/2 rho C_d V^2 it is the net thrust
            strength (N m).
        paper_thrust: integral of A_p |dy| where the paddle moves toward -y (m^3).
        paper_drag: integral of A_p |dy| where it moves toward +y (m^3).
        smoothness: normalized mean squared joint acceleration (dimensionless),
            (T / 2 pi)^4 mean_t mean_i (q_ddot_i / qr_i)^2.
        y_reversals: number of sign changes of dy/dt over the cycle (2 for one simple
            stroke: one thrust and one recovery phase).
    """

    impulse: Array
    thrust_impulse: Array
    drag_impulse: Array
    work: Array
    paper_net: Array
    paper_thrust: Array
    paper_drag: Array
    smoothness: Array
    y_reversals: Array


def paddle_state(q: Array, qd: Array, design: ArmDesign) -> PaddleState:
    """Plate position, velocity and normal from joint angles and joint velocities.

    The velocity is the exact time derivative of the Eq. 21 translation, v = J_p(q) q_dot,
    by one forward-mode ``jax.jvp`` (no Jacobian is formed).

    Arguments:
        q: (..., 3) joint angles (rad).
        qd: (..., 3) joint velocities (rad/s).
        design: an :class:`~ojax.ArmDesign` with scalar leaves.

    Returns:
        :class:`PaddleState`.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> s = ojax.paddle_state(jnp.zeros(3), jnp.array([1.0, 0, 0]), ojax.ArmDesign())
        >>> s.velocity.shape
        (3,)
    """

    def pos(qq):
        T = arm_fk(qq, design)
        return T[..., :3, 3], T[..., :3, NORMAL_AXIS]

    (p, n), (v, _) = jax.jvp(pos, (jnp.asarray(q),), (jnp.asarray(qd),))
    return PaddleState(p, v, n)


def paddle_force(velocity: Array, normal: Array, design: ArmDesign, fluid: Fluid) -> Array:
    """Quasi-steady drag on the plate: F = -1/2 rho C_d S |v_n| v_n n (N), (..., 3).

    Arguments:
        velocity: (..., 3) plate velocity relative to still water (m/s).
        normal: (..., 3) plate unit normal.
        design: uses ``plate_area`` S (m^2).
        fluid: uses ``rho`` and ``C_d``.

    Returns:
        (..., 3) force of the water on the plate (N); its y component is forward thrust.
    """
    vn = jnp.sum(velocity * normal, axis=-1, keepdims=True)
    return -0.5 * fluid.rho * fluid.C_d * design.plate_area * jnp.abs(vn) * vn * normal


def _integrals(q, qd, qdd, dt, design, fluid, period):
    """Cycle integrals of sampled (M, 3) states on a periodic grid of spacing dt."""
    st = paddle_state(q, qd, design)
    F = paddle_force(st.velocity, st.normal, design, fluid)
    Fy = F[..., SWIM_AXIS]
    ydot = st.velocity[..., SWIM_AXIS]
    Ap = projected_area_from_normal(st.normal, design.plate_area)
    push = Ap * ydot  # A_p dy/dt: < 0 pushes water backward (thrust)
    _, qr = joint_center_radius(design)
    acc = (qdd / qr) ** 2 * (period / (2 * jnp.pi)) ** 4
    sgn = jnp.sign(ydot)
    reversals = jnp.sum(sgn != jnp.roll(sgn, 1))
    return CycleMetrics(
        impulse=jnp.sum(Fy) * dt,
        thrust_impulse=jnp.sum(jnp.maximum(Fy, 0.0)) * dt,
        drag_impulse=jnp.sum(jnp.maximum(-Fy, 0.0)) * dt,
        work=-jnp.sum(jnp.sum(F * st.velocity, axis=-1)) * dt,
        paper_net=-jnp.sum(push) * dt,
        paper_thrust=jnp.sum(jnp.maximum(-push, 0.0)) * dt,
        paper_drag=jnp.sum(jnp.maximum(push, 0.0)) * dt,
        smoothness=jnp.mean(acc),
        y_reversals=reversals,
    )


def cycle_metrics(
    coef: Array,
    design: ArmDesign,
    fluid: Fluid | None = None,
    period: float = DEFAULT_PERIOD,
    m: int = 128,
) -> CycleMetrics:
    """All metrics of the smooth periodic stroke ``coef`` (see :mod:`ojax.trajectory`).

    Integrals use the periodic rectangle rule on ``m`` equispaced samples (spectrally
    accurate for these smooth periodic integrands; |v_n| v_n is C^1).

    Arguments:
        coef: (2K+1, 3) Fourier coefficients.
        design: an :class:`~ojax.ArmDesign` with scalar leaves.
        fluid: :class:`~ojax.Fluid`.
        period: T (s).
        m: samples per cycle (static).

    Returns:
        :class:`CycleMetrics`.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> coef = jnp.zeros((5, 3)).at[1].set(1.0)
        >>> float(ojax.cycle_metrics(coef, ojax.ArmDesign()).smoothness) > 0
        True
    """
    fluid = Fluid() if fluid is None else fluid
    return _cycle_metrics_jit(coef, design, fluid, float(period), int(m))


@functools.partial(jax.jit, static_argnames=("period", "m"))
def _cycle_metrics_jit(coef, design, fluid, period, m):
    t = time_grid(m, period, jnp.result_type(coef, design.q_min))
    tr = evaluate(coef, t, design, period)
    return _integrals(tr.q, tr.qd, tr.qdd, period / m, design, fluid, period)


def polyline_metrics(
    q_path: Array,
    design: ArmDesign,
    fluid: Fluid | None = None,
    period: float = DEFAULT_PERIOD,
    sub: int = 8,
) -> CycleMetrics:
    """Metrics of a closed joint-space polyline (an A* gait) run at constant joint speed.

    The loop ``q_path`` (N, 3) (last vertex may repeat the first) is traversed in one period
    at constant Euclidean joint speed; each segment is sampled at ``sub`` midpoints where the
    paddle velocity is J_p(q) dq/dt with the segment's constant dq/dt. ``paper_*`` use the
    paper's node rule on the vertices (|dy| times the mean of the two nodes' A_p), i.e.
    exactly the A* edge weights. ``smoothness`` is reported as inf (the corners of a polyline
    have unbounded acceleration).

    Arguments:
        q_path: (N, 3) joint angles (rad).
        design: an :class:`~ojax.ArmDesign` with scalar leaves.
        fluid: :class:`~ojax.Fluid`.
        period: T (s).
        sub: samples per segment (static).

    Returns:
        :class:`CycleMetrics`.
    """
    fluid = Fluid() if fluid is None else fluid
    q_path = jnp.asarray(q_path)
    if q_path.shape[0] > 1 and bool(jnp.all(q_path[0] == q_path[-1])):
        q_path = q_path[:-1]  # an explicitly closed loop
    return _polyline_jit(q_path, design, fluid, float(period), int(sub))


@functools.partial(jax.jit, static_argnames=("period", "sub"))
def _polyline_jit(q_path, design, fluid, period, sub):
    loop = jnp.concatenate([q_path, q_path[:1]], axis=0)
    dq = jnp.diff(loop, axis=0)  # (N, 3), last segment closes the loop (zero if repeated)
    seg = jnp.linalg.norm(dq, axis=-1)
    dur = seg / jnp.sum(seg) * period  # (N,) segment durations
    keep = seg > 0
    qdot = jnp.where(keep[:, None], dq / jnp.where(keep, dur, 1.0)[:, None], 0.0)
    u = (jnp.arange(sub, dtype=loop.dtype) + 0.5) / sub
    qs = loop[:-1, None, :] + u[None, :, None] * dq[:, None, :]  # (N, sub, 3)
    qds = jnp.broadcast_to(qdot[:, None, :], qs.shape)
    st = paddle_state(qs, qds, design)
    F = paddle_force(st.velocity, st.normal, design, fluid)
    w = (dur / sub)[:, None]
    Fy = F[..., SWIM_AXIS]
    # paper's node rule
    Tn = arm_fk(loop, design)
    y = Tn[:, SWIM_AXIS, 3]
    A = projected_area_from_normal(Tn[:, :3, NORMAL_AXIS], design.plate_area)
    push = jnp.diff(y) * 0.5 * (A[1:] + A[:-1])
    ydot = st.velocity[..., SWIM_AXIS].reshape(-1)
    sgn = jnp.sign(ydot)
    return CycleMetrics(
        impulse=jnp.sum(Fy * w),
        thrust_impulse=jnp.sum(jnp.maximum(Fy, 0.0) * w),
        drag_impulse=jnp.sum(jnp.maximum(-Fy, 0.0) * w),
        work=-jnp.sum(jnp.sum(F * st.velocity, axis=-1) * w),
        paper_net=-jnp.sum(push),
        paper_thrust=jnp.sum(jnp.maximum(-push, 0.0)),
        paper_drag=jnp.sum(jnp.maximum(push, 0.0)),
        smoothness=jnp.asarray(jnp.inf, loop.dtype),
        y_reversals=jnp.sum(sgn != jnp.roll(sgn, 1)),
    )
