"""The joint-space grid of the arm, evaluated in one jit-compiled batch.

The grid is a tensor product: joint i takes ``n`` values, so cos/sin/H of each joint are
computed on n points only and Eq. 21 is evaluated as a broadcast of three (n,)-vectors
to (n, n, n); XLA fuses this into one pass that writes each output once.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ojax.design import ArmDesign, Array
from ojax.hydro import NORMAL_AXIS, SWIM_AXIS
from ojax.kinematics import arm_joints
from ojax.kresling import tower_feasible


class Workspace(NamedTuple):
    """Joint grid of n^3 configurations, flattened in C order (joint 0 slowest).

    Attributes:
        q: (n^3, 3) joint angles relative to theta_int (rad).
        position: (n^3, 3) paddle-frame origin in the base frame (m).
        normal: (n^3, 3) paddle-plate normal (x axis of the end frame).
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
    if n < 2:
        raise ValueError(f"n (points per joint) must be >= 2, got {n}")
    axes = joint_axes(design, n)  # (3, n)
    j = arm_joints(axes.T, design)  # (n, 3) per joint, each column one joint
    c, s = jnp.cos(j.theta_t), jnp.sin(j.theta_t)
    feas = tower_feasible(j.theta_t, design)  # (n, 3)

    def ax(v, i):  # put a per-joint (n,) vector on broadcast axis i of (n, n, n)
        shape = [1, 1, 1]
        shape[i] = n
        return v[:, i].reshape(shape)

    c0, c1, c2 = ax(c, 0), ax(c, 1), ax(c, 2)
    s0, s1, s2 = ax(s, 0), ax(s, 1), ax(s, 2)
    d0, d1, d2 = ax(j.d, 0), ax(j.d, 1), ax(j.d, 2)
    half_a = 0.5 * design.a
    # Eq. 21, translation column
    d2s1 = d2 * s1
    px = -c0 * d2s1 + s0 * (d1 - half_a)
    py = -s0 * d2s1 - c0 * (d1 - half_a)
    pz = d2 * c1 + (d0 - half_a)
    # Eq. 21, first column = paddle normal x_end
    c1c2 = c1 * c2
    nx = c0 * c1c2 - s0 * s2
    ny = s0 * c1c2 + c0 * s2
    nz = s1 * c2
    assert NORMAL_AXIS == 0 and SWIM_AXIS == 1
    shape = (n, n, n)
    position = jnp.stack([jnp.broadcast_to(v, shape) for v in (px, py, pz)], -1)
    normal = jnp.stack([jnp.broadcast_to(v, shape) for v in (nx, ny, nz)], -1)
    area = design.plate_area * jnp.abs(jnp.broadcast_to(ny, shape))
    q = jnp.stack([jnp.broadcast_to(ax(axes.T, i), shape) for i in range(3)], -1)
    feasible = ax(feas, 0) & ax(feas, 1) & ax(feas, 2)
    return Workspace(
        q=q.reshape(-1, 3),
        position=position.reshape(-1, 3),
        normal=normal.reshape(-1, 3),
        area=area.reshape(-1),
        feasible=jnp.broadcast_to(feasible, shape).reshape(-1),
        axes=axes,
    )
