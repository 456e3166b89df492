"""Forward kinematics of the three-tower arm: closed form (Eq. 21) and DH chain (Eq. 19).

Joint variables ``q`` of shape (..., 3) are the rotation angles theta_i of Eq. 20,
relative to the initial twist: theta_i^t = theta_int + q_i. Each tower is a coupled
revolute + prismatic joint whose length follows its twist by Eq. 18:
d_0 = H(theta_0^t) + L_s, d_1 = H(theta_1^t) + L_s, d_2 = H(theta_2^t) + L_p.

The end frame is the *paddle frame*: Eq. 21's translation exactly, and Eq. 21's rotation
turned about z_end by :data:`PADDLE_TWIST` = 180 deg - 80 deg, the net effect of Table 2's
joint offsets (MODEL.md, "The DH table"); its x axis is the plate normal.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign, Array

#: Table 2's offset column (rad) of the revolute rows 1', 2', 3': 180, 90, -80 deg.
TABLE2_OFFSETS = (math.pi, 0.5 * math.pi, math.radians(-80.0))
#: Rotation of the paddle frame about z_end relative to the printed Eq. 21 (rad): the
#: offsets of rows 1' (180 deg, carried down the chain) and 3' (-80 deg) add up to 100 deg.
PADDLE_TWIST = TABLE2_OFFSETS[0] + TABLE2_OFFSETS[2]


class ArmJoints(NamedTuple):
    """Total twists (rad) and total link lengths (m) of Eq. 20, each of shape (..., 3)."""

    theta_t: Array
    d: Array


def arm_joints(q: Array, design: ArmDesign) -> ArmJoints:
    """Eq. 20: theta_i^t = theta_int + q_i and d = (H_0 + L_s, H_1 + L_s, H_2 + L_p)."""
    q = jnp.asarray(q)
    theta_t = design.theta_int + q
    H = tower_height(theta_t, design)
    offs = jnp.stack(jnp.broadcast_arrays(design.L_s, design.L_s, design.L_p), axis=-1)
    return ArmJoints(theta_t, H + offs.astype(H.dtype))


def arm_fk_from_joints(
    theta_t: Array, d: Array, a: Array, paddle_twist: float = PADDLE_TWIST
) -> Array:
    """Eq. 21 in closed form from total twists and link lengths, turned by Table 2's offsets.

    Eq. 21 as printed with ``theta_2^t + paddle_twist`` in place of ``theta_2^t`` in its
    rotation columns (theta_2^t enters the translation only through d_2), i.e. the printed
    end frame times Rz(paddle_twist); ``paddle_twist = 0`` gives the printed Eq. 21.

    Arguments:
        theta_t: (..., 3) total twists (rad).
        d: (..., 3) total link lengths d_0, d_1, d_2 (m).
        a: polygon side (m), broadcasting with the leading axes.
        paddle_twist: rotation of the paddle frame about z_end (rad); default
            :data:`PADDLE_TWIST`.

    Returns:
        (..., 4, 4) homogeneous transform of the paddle frame in the base frame.
    """
    c = jnp.cos(theta_t)
    s = jnp.sin(theta_t)
    c0, c1 = c[..., 0], c[..., 1]
    s0, s1 = s[..., 0], s[..., 1]
    c2 = jnp.cos(theta_t[..., 2] + paddle_twist)
    s2 = jnp.sin(theta_t[..., 2] + paddle_twist)
    d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
    half_a = 0.5 * a
    zero = jnp.zeros_like(c0)
    one = jnp.ones_like(c0)
    rows = [
        [c0 * c1 * c2 - s0 * s2, -c0 * c1 * s2 - s0 * c2, -c0 * s1,
         -d2 * c0 * s1 - half_a * s0 + d1 * s0],
        [s0 * c1 * c2 + c0 * s2, -s0 * c1 * s2 + c0 * c2, -s0 * s1,
         -d2 * s0 * s1 + half_a * c0 - d1 * c0],
        [s1 * c2, -s1 * s2, c1, d2 * c1 - half_a + d0],
        [zero, zero, zero, one],
    ]  # fmt: skip
    rows = [jnp.stack(jnp.broadcast_arrays(*r), axis=-1) for r in rows]
    return jnp.stack(rows, axis=-2)


@jax.jit
def arm_fk(q: Array, design: ArmDesign) -> Array:
    """Paddle-frame transform of the arm by the closed form of Eq. 21 (and Table 2's offsets).

    The translation is Eq. 21's; the rotation is Eq. 21's times Rz(:data:`PADDLE_TWIST`),
    so that column 0 (x_end) is the plate normal (:func:`ojax.paddle_normal`).

    Arguments:
        q: (..., 3) joint angles theta_i of Eq. 20, relative to theta_int (rad).
        design: an :class:`~ojax.ArmDesign` with scalar leaves (``vmap`` for batches).

    Returns:
        (..., 4, 4) transform of the paddle frame in the arm base frame (m). Base frame:
        origin at the first joint (foot of tower 1), z along tower 1, +y the swimming
        direction; see :func:`ojax.workspace` for where it sits on the robot.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> T = ojax.arm_fk(jnp.zeros(3), ojax.ArmDesign())
        >>> T.shape
        (4, 4)
    """
    if jnp.ndim(q) < 1 or jnp.shape(q)[-1] != 3:
        raise ValueError(f"q must hold 3 joint angles on its last axis, got shape {jnp.shape(q)}")
    j = arm_joints(q, design)
    return arm_fk_from_joints(j.theta_t, j.d, design.a)


def dh_transform(alpha: Array, a: Array, d: Array, theta: Array) -> Array:
    """One standard Denavit-Hartenberg link transform, Eq. 19.

    T = Rz(theta) Tz(d) Tx(a) Rx(alpha); all arguments broadcast; returns (..., 4, 4).
    """
    ca, sa = jnp.cos(alpha), jnp.sin(alpha)
    ct, st = jnp.cos(theta), jnp.sin(theta)
    zero = jnp.zeros_like(ct * ca * a * d)
    one = jnp.ones_like(zero)
    rows = [
        [ct, -ca * st, sa * st, a * ct],
        [st, ca * ct, -sa * ct, a * st],
        [zero, sa, ca, d],
        [zero, zero, zero, one],
    ]
    rows = [jnp.stack(jnp.broadcast_arrays(*r), axis=-1) for r in rows]
    return jnp.stack(rows, axis=-2)


def arm_dh_table(q: Array, design: ArmDesign) -> Array:
    """Table 2 with its offsets, corrected so that the chain reproduces Eq. 21's translation.

    Six rows (P, R per tower), i = 1, 1', 2, 2', 3, 3', columns (alpha_i, a_i, d_i, theta_i),
    theta_i holding the joint angle plus Table 2's offset (:data:`TABLE2_OFFSETS`):

    ====  ========  ======  ===============  =====================
    i     alpha_i   a_i     d_i              theta_i
    ====  ========  ======  ===============  =====================
    1     0         0       H(theta_0^t)     0
    1'    -90 deg   0       L_s              theta_0^t + 180 deg
    2     0         -a/2    H(theta_1^t)     -90 deg
    2'    +90 deg   0       L_s - a/2        theta_1^t + 90 deg
    3     0         0       H(theta_2^t)     0
    3'    0         0       L_p              theta_2^t - 80 deg
    ====  ========  ======  ===============  =====================

    Against the printed table: alpha_1' is -90 deg (printed +90), the "-90 deg" printed in
    row 2's a column is its theta, a_2 = -a/2, and d_2 = H_2 (printed H_2/2). The chain's
    end frame is the printed Eq. 21's turned by :data:`PADDLE_TWIST` about z_end, i.e.
    :func:`arm_fk`; see MODEL.md.

    Arguments:
        q: (..., 3) joint angles relative to theta_int (rad).
        design: an :class:`~ojax.ArmDesign`.

    Returns:
        (..., 6, 4) array of rows (alpha, a, d, theta) in rad and m.
    """
    j = arm_joints(q, design)
    th, H = (
        j.theta_t,
        j.d
        - jnp.stack(jnp.broadcast_arrays(design.L_s, design.L_s, design.L_p), axis=-1).astype(
            j.d.dtype
        ),
    )
    zero = jnp.zeros_like(th[..., 0])
    half_pi = jnp.pi / 2 + zero
    a = design.a + zero
    L_s = design.L_s + zero
    L_p = design.L_p + zero
    o0, o1, o2 = TABLE2_OFFSETS
    rows = [
        (zero, zero, H[..., 0], zero),
        (-half_pi, zero, L_s, th[..., 0] + o0),
        (zero, -0.5 * a, H[..., 1], -half_pi),
        (half_pi, zero, L_s - 0.5 * a, th[..., 1] + o1),
        (zero, zero, H[..., 2], zero),
        (zero, zero, L_p, th[..., 2] + o2),
    ]
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def fk_from_dh_table(table: Array) -> Array:
    """Chain the rows (alpha, a, d, theta) of a DH table (..., K, 4) by Eq. 19 → (..., 4, 4)."""
    links = dh_transform(table[..., 0], table[..., 1], table[..., 2], table[..., 3])
    T = links[..., 0, :, :]
    for k in range(1, table.shape[-2]):  # K is static and small (6)
        T = T @ links[..., k, :, :]
    return T


def arm_fk_dh(q: Array, design: ArmDesign) -> Array:
    """Paddle-frame transform through the generic DH chain (Eq. 19) of :func:`arm_dh_table`.

    Equal to :func:`arm_fk` up to rounding; (..., 3) → (..., 4, 4).
    """
    return fk_from_dh_table(arm_dh_table(q, design))
