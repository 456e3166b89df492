"""Equations of motion of the self-propelled swimmer (Kirchhoff form) and their RK4 period.

A planar rigid body, pose (x, y, psi) in the world frame and velocity nu = (u, v, r)
(surge, sway, yaw rate) in the body frame (x forward, y left), with the arms' point
masses moving on it (:mod:`ojax.swim.selfprop_kin`) and its added masses
(:class:`~ojax.SwimBody`). Its momentum in the body frame (linear, and angular about the
torso centre),

    pi = A(t) nu + h(t),
    A = [[M + m_u, 0, -S_y], [0, M + m_v, S_x], [-S_y, S_x, I_b + I_arm + I_r]],

(M the whole mass, (S_x, S_y) and I_arm the arms' first moment and yaw inertia, h their
momentum relative to the body, m_u, m_v, I_r the added masses) obeys Kirchhoff's
equations in the rotating frame,

    dpi/dt = Q - (-r pi_y, r pi_x, u pi_y - v pi_x),

Q = (X, Y, N) the external force and yaw moment about the torso centre: the paddles'
quasi-steady plate drag F = -1/2 rho C_d S |v_n| v_n n (:func:`ojax.paddle_force`) at
the plate centres, v the plate's velocity relative to the still water,
(u, v, 0) + (0, 0, r) x r_p + the arm's own velocity, plus the body's quadratic drag
(:func:`ojax.swim.body.body_drag`). The pose follows dx/dt = u cos psi - v sin psi,
dy/dt = u sin psi + v cos psi, dpsi/dt = r. Integrating pi, not nu, needs no joint
accelerations, and a joint velocity that jumps (an A* polyline) makes nu jump, as the
impulse of an abrupt arm motion does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim.body import SwimBody, body_drag
from ojax.swim.paddle import paddle_force
from ojax.swim.selfprop_kin import N_MASS_POINTS, CycleKin


def mass_matrix(kin_mass, body: SwimBody) -> Array:
    """A(t) (..., 3, 3) of pi = A nu + h (kg, kg m, kg m^2); see the module docstring."""
    mp = body.arm_mass / N_MASS_POINTS
    sx, sy = mp * kin_mass.sx, mp * kin_mass.sy
    Mx = body.mass + body.added_mass_surge
    My = body.mass + body.added_mass_sway
    Iz = body.yaw_inertia + mp * kin_mass.inertia + body.added_inertia_yaw
    Mx, My, Iz, sx, sy = jnp.broadcast_arrays(Mx, My, Iz, sx, sy)
    zero = jnp.zeros_like(Mx)
    return jnp.stack(
        [
            jnp.stack([Mx, zero, -sy], -1),
            jnp.stack([zero, My, sx], -1),
            jnp.stack([-sy, sx, Iz], -1),
        ],
        -2,
    )


def internal_momentum(kin_mass, body: SwimBody) -> Array:
    """h(t) (..., 3): the arms' momentum relative to the body (kg m/s, kg m^2/s)."""
    mp = body.arm_mass / N_MASS_POINTS
    return mp * jnp.stack([kin_mass.hx, kin_mass.hy, kin_mass.hr], -1)


def solve3(A, b):
    """x = A^-1 b for (..., 3, 3) A and (..., 3) b, by the adjugate (Cramer's rule).

    Closed form: no pivoting loop to compile, exact zeros where a block structure makes
    them (a symmetric stroke's sway and yaw).
    """
    a00, a01, a02 = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    a10, a11, a12 = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    a20, a21, a22 = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    adj = jnp.stack(
        [
            jnp.stack([c00, a02 * a21 - a01 * a22, a01 * a12 - a02 * a11], -1),
            jnp.stack([c01, a00 * a22 - a02 * a20, a02 * a10 - a00 * a12], -1),
            jnp.stack([c02, a01 * a20 - a00 * a21, a00 * a11 - a01 * a10], -1),
        ],
        -2,
    )
    return jnp.einsum("...ij,...j->...i", adj, b) / det[..., None]


def velocity_from_momentum(pi, kin_mass, body):
    """nu = A^-1 (pi - h) (..., 3)."""
    A = mass_matrix(kin_mass, body)
    return solve3(A, pi - internal_momentum(kin_mass, body))


def loads(nu, pad, arm: ArmDesign, body: SwimBody, fluid: Fluid):
    """External loads on the body and the rates of the cycle integrals.

    Arguments:
        nu: (3,) u, v, r.
        pad: :class:`~ojax.swim.selfprop_kin.PaddleKin` of one instant, fields (2, 3).

    Returns:
        (Q (3,) = X, Y, N; power (,) dissipated in the water; (2,) paddle x forces).
    """
    u, v, r = nu[0], nu[1], nu[2]
    p = pad.position
    w = jnp.stack([-r * p[:, 1], r * p[:, 0], jnp.zeros_like(p[:, 0])], -1)  # omega x r_p
    vel = jnp.stack([u, v, jnp.zeros_like(u)]) + w + pad.velocity  # relative to the water
    F = paddle_force(vel, pad.normal, arm, fluid)  # (2, 3)
    per_arm = jnp.stack([F[:, 0], F[:, 1], p[:, 0] * F[:, 1] - p[:, 1] * F[:, 0]], -1)
    # each arm's load is rounded on its own before the two are added: a mirrored pair
    # then cancels exactly (a multiply-add fused across the arms would not)
    per_arm = jax.lax.optimization_barrier(per_arm)
    Qb = body_drag(nu, body, fluid.rho)
    Q = per_arm[0] + per_arm[1] + Qb
    power = -jnp.sum(F * vel) - jnp.sum(Qb * nu)
    return Q, power, F[:, 0]


def state_rate(state, pad, mass, arm, body, fluid, fixed: bool):
    """(d(state)/dt, nu) of the state (x, y, psi, pi_x, pi_y, pi_r, s_u, s_v, W, J_L, J_R).

    pose (world frame), momentum pi (body frame), and the cycle integrals: surge and sway
    distance, work on the water, each paddle's impulse along x. ``pad`` and ``mass`` are
    one instant of :class:`~ojax.swim.selfprop_kin.CycleKin`; ``fixed`` holds nu = 0.
    """
    psi, pi = state[2], state[3:6]
    if fixed:
        nu = jnp.zeros_like(pi)
    else:
        nu = velocity_from_momentum(pi, mass, body)
    Q, power, Fx = loads(nu, pad, arm, body, fluid)
    u, v, r = nu[0], nu[1], nu[2]
    c, s = jnp.cos(psi), jnp.sin(psi)
    if fixed:
        dpi = jnp.zeros_like(pi)
    else:
        dpi = Q - jnp.stack([-r * pi[1], r * pi[0], u * pi[1] - v * pi[0]])
    pose = jnp.stack([u * c - v * s, u * s + v * c, r])
    return jnp.concatenate([pose, dpi, jnp.stack([u, v, power]), Fx]), nu


#: Classical Runge-Kutta 4, one stage per scan iteration: the kinematics stage each
#: stage reads (start, middle, middle, end), its offset c_s and its weight b_s.
_RK4_KIN = (0, 1, 1, 2)
_RK4_C = (0.0, 0.5, 0.5, 1.0)
_RK4_B = (1.0, 2.0, 2.0, 1.0)

#: Runge-Kutta stages per loop iteration of :func:`run_period`, per backend (default
#: :data:`SCAN_UNROLL_DEFAULT`). On an accelerator each iteration of a compiled loop costs
#: kernel launches and a predicate read by the host whatever the batch, so one Runge-Kutta
#: step (4 stages) runs per iteration; on the CPU one stage, which keeps the compiled
#: program small. BENCHMARKS.md has the measured trade-off against compile time.
SCAN_UNROLL = {"cpu": 1}
SCAN_UNROLL_DEFAULT = 4


def scan_unroll() -> int:
    """The ``unroll`` of :func:`run_period`'s scan on the default backend (:data:`SCAN_UNROLL`)."""
    return SCAN_UNROLL.get(jax.default_backend(), SCAN_UNROLL_DEFAULT)


def run_period(state0, kin: CycleKin, arm, body, fluid, period: float, fixed: bool = False):
    """One stroke period of classical Runge-Kutta 4 steps from ``state0`` (11,).

    ``kin`` (:func:`~ojax.swim.selfprop_kin.cycle_kinematics`) has leading axes (steps,
    3 stages); the step is ``period / steps``. The scan runs over the 4 ``steps``
    Runge-Kutta stages, one right-hand side in its body (a small compiled program),
    unrolled by :func:`scan_unroll` (the same arithmetic).
    ``fixed`` holds the body still (nu = 0).

    Returns:
        (final state (11,), ((steps, 3) poses at the step ends, (steps, 3) nu at the step
        starts)).
    """
    steps = jax.tree_util.tree_leaves(kin)[0].shape[0]
    h = period / steps
    dtype = state0.dtype
    stages = jax.tree_util.tree_map(
        lambda x: x[:, np.asarray(_RK4_KIN)].reshape((-1,) + x.shape[2:]), kin
    )
    n4 = 4 * steps
    c = jnp.asarray(np.tile(_RK4_C, steps), dtype)
    b = jnp.asarray(np.tile(_RK4_B, steps) / 6.0, dtype)
    last = jnp.asarray(np.arange(n4) % 4 == 3)

    def stage(carry, x):
        y, acc, k = carry
        kin_s, c_s, b_s, end = x
        y_s = jnp.where(c_s == 0, y, y + (c_s * h) * k)
        k, nu = state_rate(y_s, kin_s.paddle, kin_s.mass, arm, body, fluid, fixed)
        acc = acc + b_s * k
        y = jnp.where(end, y + h * acc, y)
        acc = jnp.where(end, jnp.zeros_like(acc), acc)
        return (y, acc, k), (y[:3], nu)

    zero = jnp.zeros_like(state0)
    (y, _, _), (poses, nus) = jax.lax.scan(
        stage, (state0, zero, zero), (stages, c, b, last), unroll=min(scan_unroll(), n4)
    )
    return y, (poses[3::4], nus[0::4])


__all__ = [
    "internal_momentum",
    "loads",
    "mass_matrix",
    "run_period",
    "scan_unroll",
    "solve3",
    "state_rate",
    "velocity_from_momentum",
]
