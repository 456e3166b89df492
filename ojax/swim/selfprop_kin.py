"""Stroke kinematics of the self-propelled swimmer in the body frame, one cycle ahead.

The two arms are mounted where the MJCF puts them (:func:`ojax.robot_mjcf`): arm side
``s`` has its base frame at ``arm_base_origin(arm, s)`` with axes ``arm_base_axes(s)``
in the torso frame (x forward, y left, z up); the left arm is the mirror image of the
right one through the x-z plane, so the same joint angles give the mirrored pose. A point
``p`` of Eq. 21's base frame sits at ``origin + axes @ p`` on the body.

Everything here depends on the stroke only, not on the body's motion, so it is computed
once per cycle, at the three stage times of every Runge-Kutta step (its start, middle and
end), and the body dynamics (:mod:`ojax.swim.selfprop`) only read it:

* the paddle: plate centre, its velocity relative to the body (``jax.jvp`` of Eq. 21,
  :func:`ojax.paddle_state`) and the plate normal, in the body frame;
* the arm's mass: the centres of its seven MJCF geoms (towers, links, plate;
  :func:`arm_mass_points`), each carrying ``arm_mass / 7``, and their velocities, summed
  into the first moment, the yaw inertia and the internal momentum of :class:`ArmMass`.

Strokes: (2K+1, 3) Fourier coefficients (:func:`ojax.evaluate_trajectory`, exact
derivatives at any time) or joint samples (M, 3) at the times ``t_j = j T / M`` of one
period, read as MJX reads them (:func:`ojax.mjx.gait_reference`): linear in time between
samples and periodic, so the joint velocity is the constant slope of each interval.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign, Array
from ojax.mjx.arm_mjcf import arm_base_axes
from ojax.mjx.mjcf import ARM_JOINT_HEIGHT, BODY_RADIUS
from ojax.swim.paddle import paddle_state
from ojax.swim.trajectory import fourier_basis, joint_center_radius

#: Arm sides in the order of every (2, ...) array here: left, then right.
SIDES = ("L", "R")
#: Stage offsets of a Runge-Kutta 4 step, in units of the step: start, middle, end.
STAGES = (0.0, 0.5, 1.0)
#: Geoms per arm in the MJCF (t0, l0, t1, l1, t2, l2, plate), each 1/7 of the arm's mass.
N_MASS_POINTS = 7


class PaddleKin(NamedTuple):
    """Paddle kinematics in the body frame, each (..., 2, 3): left and right arm.

    Attributes:
        position: plate centre (m).
        velocity: its velocity relative to the body, from the stroke alone (m/s).
        normal: plate unit normal.
    """

    position: Array
    velocity: Array
    normal: Array


class ArmMass(NamedTuple):
    """The arms' point masses per unit point mass, summed over both arms.

    Multiply by ``arm_mass / 7`` for SI. Each is (...,).

    Attributes:
        sx, sy: first moment sum_j r_j (m) in the body frame.
        inertia: sum_j (x_j^2 + y_j^2) (m^2) about the torso centre.
        hx, hy: internal momentum sum_j r_dot_j (m/s), r_dot relative to the body.
        hr: internal angular momentum sum_j (x_j y_dot_j - y_j x_dot_j) (m^2/s).
    """

    sx: Array
    sy: Array
    inertia: Array
    hx: Array
    hy: Array
    hr: Array


class CycleKin(NamedTuple):
    """One cycle of stroke kinematics at the stages of every step: leading axes (n, 3)."""

    paddle: PaddleKin
    mass: ArmMass


def mount_frames(arm: ArmDesign):
    """Arm base frames on the body: origins (2, 3) (m) and axes (2, 3, 3), left then right.

    The origins are :func:`ojax.mjx.mjcf.arm_base_origin`, ``(0, +-(BODY_RADIUS + a/2),
    ARM_JOINT_HEIGHT - BODY_RADIUS)``, written in JAX so that they follow ``arm.a``
    under ``jax.grad``; the axes are :func:`ojax.mjx.arm_mjcf.arm_base_axes`.
    """
    a = jnp.asarray(arm.a)
    y = BODY_RADIUS + 0.5 * a
    z = jnp.full_like(y, ARM_JOINT_HEIGHT - BODY_RADIUS)
    zero = jnp.zeros_like(y)
    origin = jnp.stack([jnp.stack([zero, y, z]), jnp.stack([zero, -y, z])])
    axes = jnp.asarray(np.stack([arm_base_axes(s) for s in SIDES]), a.dtype)
    return origin, axes


def _rz(t):
    c, s = jnp.cos(t), jnp.sin(t)
    o, i = jnp.zeros_like(t), jnp.ones_like(t)
    return jnp.stack(
        [jnp.stack([c, -s, o], -1), jnp.stack([s, c, o], -1), jnp.stack([o, o, i], -1)], -2
    )


def _rx_quarter(sign: float, dtype):
    s = float(sign)
    return jnp.asarray([[1.0, 0.0, 0.0], [0.0, 0.0, -s], [0.0, s, 0.0]], dtype)


def _then(frame, R_local, p_local):
    """Compose a frame (R, p) with a local one: (R R_l, p + R p_l)."""
    R, p = frame
    return R @ R_local, p + jnp.einsum("...ij,...j->...i", R, p_local)


def _point(frame, x):
    R, p = frame
    return p + jnp.einsum("...ij,...j->...i", R, x)


def arm_mass_points(q: Array, arm: ArmDesign) -> Array:
    """Centres of the arm's seven MJCF geoms in Eq. 21's base frame, (..., 7, 3) (m).

    The MJCF chain of :mod:`ojax.mjx.arm_mjcf` (towers of fixed length H0 = H(theta_int)
    moved by slides s_i = H(theta_int + q_i) - H0, Eq. 18 exactly): tower 0 at
    Tz(s_0) Rz(theta_int + q_0) with capsule t0 centred at H0 / 2 and link l0 at
    H0 + L_s / 2 on its axis; then Tz(H0 + L_s) Rx(90 deg), tower 1 Tz(s_1) Rz(-90 deg)
    with t1 at (a/2, 0, H0/2); the twist T(a/2, 0, H0) Rz(theta_int + 90 deg + q_1) with
    l1 at (0, 0, (L_s - a/2) / 2); Tz(L_s - a/2) Rx(-90 deg), tower 2
    Tz(s_2) Rz(theta_int + q_2) with t2 at H0 / 2 and l2 at H0 + L_p / 2; the plate at
    H0 + L_p, which is Eq. 21's paddle position (:func:`ojax.arm_fk`).

    Arguments:
        q: (..., 3) joint angles relative to theta_int (rad).
        arm: an :class:`~ojax.ArmDesign` with scalar leaves.

    Returns:
        (..., 7, 3): t0, l0, t1, l1, t2, l2, plate.
    """
    q = jnp.asarray(q)
    dt = jnp.result_type(q, arm.a)
    q = q.astype(dt)
    th0 = jnp.asarray(arm.theta_int, dt)
    H0 = tower_height(th0, arm).astype(dt)
    s = tower_height(th0 + q, arm).astype(dt) - H0
    a, L_s, L_p = (jnp.asarray(x, dt) for x in (arm.a, arm.L_s, arm.L_p))
    zero = jnp.zeros_like(q[..., 0])

    def vec(x, y, z):
        return jnp.stack(jnp.broadcast_arrays(x, y, z), axis=-1)

    eye = jnp.broadcast_to(jnp.eye(3, dtype=dt), q.shape[:-1] + (3, 3))
    base = (eye, vec(zero, zero, zero))
    F0 = _then(base, _rz(th0 + q[..., 0]), vec(zero, zero, s[..., 0]))
    B1 = _then(F0, _rx_quarter(1.0, dt), vec(zero, zero, H0 + L_s))
    F1 = _then(B1, _rz(jnp.full_like(zero, -0.5 * np.pi)), vec(zero, zero, s[..., 1]))
    W1 = _then(F1, _rz(th0 + 0.5 * np.pi + q[..., 1]), vec(0.5 * a, zero, H0))
    B2 = _then(W1, _rx_quarter(-1.0, dt), vec(zero, zero, L_s - 0.5 * a))
    F2 = _then(B2, _rz(th0 + q[..., 2]), vec(zero, zero, s[..., 2]))
    pts = [
        _point(F0, vec(zero, zero, 0.5 * H0)),
        _point(F0, vec(zero, zero, H0 + 0.5 * L_s)),
        _point(F1, vec(0.5 * a, zero, 0.5 * H0)),
        _point(W1, vec(zero, zero, 0.5 * (L_s - 0.5 * a))),
        _point(F2, vec(zero, zero, 0.5 * H0)),
        _point(F2, vec(zero, zero, H0 + 0.5 * L_p)),
        _point(F2, vec(zero, zero, H0 + L_p)),
    ]
    return jnp.stack(pts, axis=-2)


def _fourier_stroke(coef, t, arm: ArmDesign, period: float):
    """q, qd (..., 3) of (2K+1, 3) coefficients at times t (...,)."""
    K = (coef.shape[-2] - 1) // 2
    B, dB, _ = fourier_basis(t, K, period)
    z, zd = B @ coef, dB @ coef
    qc, qr = joint_center_radius(arm)
    return qc + qr * jnp.sin(z), qr * jnp.cos(z) * zd


def _sampled_stroke(q_samples, n: int, period: float):
    """q, qd (n, 3 stages, 3) of periodic samples (M, 3), linear in time, n a multiple of M."""
    M = q_samples.shape[0]
    sub = n // M
    k = np.arange(n)
    seg = k // sub
    u = ((k % sub)[:, None] + np.asarray(STAGES)[None, :]) / sub  # (n, 3) in [0, 1]
    q0 = q_samples[seg]  # (n, 3)
    dq = q_samples[(seg + 1) % M] - q0
    q = q0[:, None, :] + jnp.asarray(u, q_samples.dtype)[..., None] * dq[:, None, :]
    qd = jnp.broadcast_to((dq * (M / period))[:, None, :], q.shape)
    return q, qd


def stroke_stages(stroke, kind: str, arm: ArmDesign, period: float, n: int):
    """Joint angles and velocities (n, 3 stages, 3) at the stage times of n steps per cycle.

    ``kind`` is ``"fourier"`` ((2K+1, 3) coefficients) or ``"samples"`` ((M, 3) joint
    samples, n a multiple of M; at a step's end the interval's own slope is used, the
    left limit).
    """
    if kind == "samples":
        return _sampled_stroke(stroke, n, period)
    h = period / n
    t = (np.arange(n)[:, None] + np.asarray(STAGES)[None, :]) * h
    return _fourier_stroke(stroke, jnp.asarray(t, stroke.dtype), arm, period)


def _arm_terms(q, qd, arm, origin, axes):
    """Paddle and mass terms of both arms in the body frame.

    ``q``, ``qd`` are (2, ...) (left, right), ``origin`` (2, 3), ``axes`` (2, 3, 3); both
    arms go through one forward-kinematics call.
    """
    st = paddle_state(q, qd, arm)
    lead = (slice(None),) + (None,) * (q.ndim - 2)
    o, R = origin[lead], axes[lead]  # (2, 1.., 3), (2, 1.., 3, 3)
    pos = o + jnp.einsum("...ij,...j->...i", R, st.position)
    vel = jnp.einsum("...ij,...j->...i", R, st.velocity)
    nrm = jnp.einsum("...ij,...j->...i", R, st.normal)
    pts, dpts = jax.jvp(lambda qq: arm_mass_points(qq, arm), (q,), (qd,))
    r = o[..., None, :] + jnp.einsum("...ij,...kj->...ki", R, pts)  # (2, ..., 7, 3)
    rd = jnp.einsum("...ij,...kj->...ki", R, dpts)
    x, y, xd, yd = r[..., 0], r[..., 1], rd[..., 0], rd[..., 1]
    mass = ArmMass(
        sx=jnp.sum(x, -1),
        sy=jnp.sum(y, -1),
        inertia=jnp.sum(x**2 + y**2, -1),
        hx=jnp.sum(xd, -1),
        hy=jnp.sum(yd, -1),
        hr=jnp.sum(x * yd - y * xd, -1),
    )
    return PaddleKin(pos, vel, nrm), mass


def cycle_kinematics(strokes, kinds, arm: ArmDesign, period: float, n: int) -> CycleKin:
    """:class:`CycleKin` of the (left, right) strokes of kinds ``kinds`` at n steps/cycle.

    Each arm's terms are summed over its own points first and the two arms added last,
    so that mirrored strokes cancel exactly in the sums (y moments, internal yaw
    momentum) and a symmetric stroke swims straight to the bit.
    """
    origin, axes = mount_frames(arm)
    qs = [stroke_stages(strokes[i], kinds[i], arm, period, n) for i in range(2)]
    q = jnp.stack([qs[0][0], qs[1][0]])
    qd = jnp.stack([qs[0][1], qs[1][1]])
    pad, mass = _arm_terms(q, qd, arm, origin.astype(q.dtype), axes.astype(q.dtype))
    paddle = PaddleKin(*(jnp.moveaxis(x, 0, -2) for x in pad))  # (n, 3, 2, 3)
    # the two arms' sums are rounded on their own before they are added (see loads)
    mass = jax.lax.optimization_barrier(mass)
    mass = ArmMass(*(x[0] + x[1] for x in mass))
    return CycleKin(paddle, mass)


__all__ = [
    "N_MASS_POINTS",
    "SIDES",
    "STAGES",
    "ArmMass",
    "CycleKin",
    "PaddleKin",
    "arm_mass_points",
    "cycle_kinematics",
    "mount_frames",
    "stroke_stages",
]
