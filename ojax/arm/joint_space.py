"""The joint-space grid of the arm, evaluated in one jit-compiled batch.

The grid is a tensor product: joint i takes ``n`` values, so cos/sin/H of each joint are
computed on n points only (3n transcendental evaluations instead of 9n^3). Every output of
Eq. 21 is then *bilinear* in a per-(joint 0, joint 1) coefficient and a per-joint-2 basis,
e.g. ``x = (-c0 s1) d2 + s0 (d1 - a/2) * 1``, so each n^3 output is one small matrix
product (n^2, 2K) @ (2K, Kn) with K output components, written straight into the
(n^3, K) layout. A matmul is also a fusion boundary: XLA cannot re-inline the
trigonometry into the n^3 loops, which an elementwise broadcast formulation suffers from
(it re-evaluated cos/sin per output element, 10x slower on CPU).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kinematics import PADDLE_TWIST
from ojax.arm.kresling import tower_feasible, tower_height
from ojax.design import ArmDesign, Array

#: Matmuls of the grid expansion run in full float32/float64 (no TF32/bf16 passes on GPU).
_PRECISION = jax.lax.Precision.HIGHEST


class Workspace(NamedTuple):
    """Joint grid of n^3 configurations, flattened in C order (joint 0 slowest).

    Attributes:
        q: (n^3, 3) joint angles relative to theta_int (rad).
        position: (n^3, 3) paddle-frame origin in the base frame (m).
        normal: (n^3, 3) paddle-plate normal (x axis of the paddle frame of
            :func:`ojax.arm_fk`).
        area: (n^3,) projected area onto the swimming direction (m^2).
        feasible: (n^3,) Eq. 18 gives a positive height on all three towers.
        axes: (3, n) the grid values of each joint (rad).
    """

    q: Array
    position: Array
    normal: Array
    area: Array
    feasible: Array
    axes: Array


def joint_axes(design: ArmDesign, n: int) -> Array:
    """(3, n) grid values: n evenly spaced angles per joint over [q_min, q_max] (rad)."""
    t = jnp.linspace(0.0, 1.0, n, dtype=jnp.result_type(design.q_min, float))
    return design.q_min[:, None] + (design.q_max - design.q_min)[:, None] * t[None, :]


@functools.partial(jax.jit, static_argnames=("n",))
def workspace(design: ArmDesign, n: int) -> Workspace:
    """Evaluate the whole n x n x n joint grid of ``design`` (Eq. 18, 20, 21, area).

    Positions and normals are in the arm base frame of Eq. 21: origin at the first joint
    (the foot of tower 1), z along tower 1, +y forward (the swimming direction), x = y × z.
    On the robot (:func:`ojax.robot_mjcf`) tower 1 stands upright against the torso's
    side, so z points up and x laterally outward (right arm; the left arm is its mirror
    image, x to the left); the first joint sits ``ojax.mjx.mjcf.ARM_JOINT_HEIGHT`` = 10 mm
    above the body's baseline, its underside (paper: "a 10 mm distance from the
    baseline"). The planner's in-sweep start, the grid point of largest x, is thus the
    paddle position that spreads out furthest sideways (MODEL.md, "The workspace grid").

    Arguments:
        design: an :class:`~ojax.ArmDesign` with scalar leaves (``vmap`` for batches).
        n: points per joint (static), n >= 2.

    Returns:
        :class:`Workspace` with ``q``, ``position``, ``normal``, ``area`` of n^3 rows.

    Example:
        >>> import ojax
        >>> ws = ojax.workspace(ojax.ArmDesign(), 8)
        >>> ws.position.shape
        (512, 3)
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n (points per joint) must be an integer >= 2, got {n!r}")
    axes = joint_axes(design, n)  # (3, n): one row per joint
    theta_t = design.theta_int + axes  # Eq. 20
    offs = jnp.stack(jnp.broadcast_arrays(design.L_s, design.L_s, design.L_p))
    d = tower_height(theta_t, design) + offs.astype(theta_t.dtype)[:, None]  # Eq. 18, 20
    feas = tower_feasible(theta_t, design).astype(theta_t.dtype)  # (3, n) in {0, 1}
    c, s = jnp.cos(theta_t), jnp.sin(theta_t)
    # the paddle frame turns theta_2^t by Table 2's offsets (rotation columns only)
    c2, s2 = jnp.cos(theta_t[2] + PADDLE_TWIST), jnp.sin(theta_t[2] + PADDLE_TWIST)
    half_a = 0.5 * design.a
    one = jnp.ones_like(axes[2])

    def plane(*terms):  # per-(i, j) coefficients -> (n^2, len(terms))
        return jnp.stack([jnp.broadcast_to(t, (n, n)) for t in terms], -1).reshape(n * n, -1)

    def expand(coef, basis):
        """out[(i, j, k), m] = sum_r coef[(i, j), m*R + r] * basis[k, r]  ->  (n^3, M)."""
        R = basis.shape[-1]
        M = coef.shape[-1] // R
        eye = jnp.eye(M, dtype=basis.dtype)
        block = jnp.einsum("kr,md->mrkd", basis, eye).reshape(M * R, n * M)
        return jnp.dot(coef, block, precision=_PRECISION).reshape(n**3, M)

    c0, s0, d0, f0, a0 = (
        c[0][:, None],
        s[0][:, None],
        d[0][:, None],
        feas[0][:, None],
        axes[0][:, None],
    )
    c1, s1, d1, f1, a1 = (
        c[1][None, :],
        s[1][None, :],
        d[1][None, :],
        feas[1][None, :],
        axes[1][None, :],
    )
    zero = jnp.zeros_like(c0 * c1)
    # Eq. 21, translation column: basis (d_2, 1)
    position = expand(
        plane(-c0 * s1, s0 * (d1 - half_a), -s0 * s1, -c0 * (d1 - half_a), c1, d0 - half_a),
        jnp.stack([d[2], one], -1),
    )
    # Eq. 21, first column = paddle normal x_end: basis (cos, sin)(theta_2^t + PADDLE_TWIST)
    cs2 = jnp.stack([c2, s2], -1)
    normal = expand(plane(c0 * c1, -s0, s0 * c1, c0, s1, zero), cs2)
    # A_p = plate_area |n_y| (its own product, so no strided read of ``normal``)
    area = design.plate_area * jnp.abs(expand(plane(s0 * c1, c0), cs2)[:, 0])
    # K = 2 on purpose: XLA rewrites K = 1 products as broadcasts and re-fuses Eq. 18.
    feasible = expand(plane(f0 * f1, zero), jnp.stack([feas[2], one], -1))[:, 0] > 0.5
    q = expand(plane(a0, zero, a1, zero, zero, one[0] + zero), jnp.stack([one, axes[2]], -1))
    return Workspace(
        q=q,
        position=position,
        normal=normal,
        area=area,
        feasible=feasible,
        axes=axes,
    )
