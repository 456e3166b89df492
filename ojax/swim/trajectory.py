"""Smooth periodic joint trajectories: a truncated Fourier series in an unconstrained space.

A stroke cycle of period ``T`` is parametrized per joint by an unconstrained Fourier series

    z_i(t) = c_i0 + sum_{k=1..K} (a_ik cos(k w t) + b_ik sin(k w t)),   w = 2 pi / T,

and mapped into the joint range by the smooth, surjective reparametrization

    q_i(t) = qc_i + qr_i sin(z_i(t)),   qc = (q_min + q_max) / 2,   qr = (q_max - q_min) / 2.

So q is C-infinity and T-periodic with all derivatives, always inside [q_min, q_max] (no
clipping or projection), and a joint limit is *reached* at a finite z (z = +-pi/2) where the
map is stationary, so an optimum on a joint limit is an ordinary unconstrained stationary
point in z (a sigmoid would only approach it as z -> inf; see MODEL.md).

Coefficients are stored as an array ``coef`` of shape (2K+1, 3): row 0 the constants c,
rows 1..K the cosine and rows K+1..2K the sine amplitudes (rad), one column per joint.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.design import ArmDesign, Array
from ojax.swim._checks import check_finite, check_int, check_real, is_concrete

#: Default stroke period (s): a 1 Hz stroke, the order of magnitude of the robot's
#: paddling (the paper gives no period; MODEL.md).
DEFAULT_PERIOD = 1.0


class JointTrajectory(NamedTuple):
    """Joint angles and their time derivatives sampled at times ``t``.

    Attributes:
        t: (M,) sample times (s).
        q: (M, 3) joint angles relative to theta_int (rad).
        qd: (M, 3) joint velocities (rad/s).
        qdd: (M, 3) joint accelerations (rad/s^2).
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array


def n_harmonics(coef: Array) -> int:
    """K, the number of harmonics of a (2K+1, 3) coefficient array."""
    shape = jnp.shape(coef)
    if len(shape) < 2 or shape[-2] % 2 != 1 or shape[-1] != 3:
        raise ValueError(f"coef must have shape (2K+1, 3) (odd rows), got shape {shape}")
    return (shape[-2] - 1) // 2


def check_period(period) -> None:
    """``period`` (T, s): a finite real number > 0 when concrete (a traced one passes)."""
    check_real("period", period, 0, strict=True)


def time_grid(m: int, period: float = DEFAULT_PERIOD, dtype=None) -> Array:
    """(m,) equispaced sample times t_j = j T / m, j = 0..m-1, of one cycle (s).

    The periodic rectangle rule on this grid is spectrally accurate for smooth periodic
    integrands, so cycle integrals are ``sum(f(t_j)) * T / m``.

    Arguments:
        m: samples per cycle, an integer >= 4.
        period: T (s), finite and > 0.
        dtype: of the times (default the default float dtype).

    Raises:
        ValueError: naming ``m`` or ``period`` outside their valid range.
    """
    m = check_int("m (samples per cycle)", m, 4)
    check_period(period)
    return jnp.arange(m, dtype=dtype or jnp.result_type(float)) * (period / m)


def fourier_basis(t: Array, K: int, period: float = DEFAULT_PERIOD):
    """Fourier basis and its first two time derivatives at times ``t``.

    Arguments:
        t: (...,) times (s), finite (checked when concrete).
        K: number of harmonics (static): an integer >= 0 (Python or NumPy int; bools and
            floats, even integral ones, are rejected); K = 0 is the constant basis.
        period: T (s), finite and > 0 (checked when concrete).

    Returns:
        (B, dB, ddB), each (..., 2K+1): [1, cos(k w t), sin(k w t)] for k = 1..K and their
        first and second derivatives in t (1/s, 1/s^2).

    Raises:
        ValueError: naming ``t``, ``K`` or ``period`` outside their valid range.
    """
    K = check_int("K", K, 0)
    check_period(period)
    check_finite("t", t)
    t = jnp.asarray(t)
    w = 2.0 * jnp.pi / period
    k = jnp.arange(1, K + 1, dtype=t.dtype)
    ph = w * t[..., None] * k
    c, s = jnp.cos(ph), jnp.sin(ph)
    wk = w * k
    one = jnp.ones_like(t)[..., None]
    zero = jnp.zeros_like(one)
    B = jnp.concatenate([one, c, s], axis=-1)
    dB = jnp.concatenate([zero, -wk * s, wk * c], axis=-1)
    ddB = jnp.concatenate([zero, -(wk**2) * c, -(wk**2) * s], axis=-1)
    return B, dB, ddB


def joint_center_radius(design: ArmDesign):
    """(qc, qr): centre and half-width of the joint range, each (..., 3) (rad)."""
    q_min, q_max = jnp.asarray(design.q_min), jnp.asarray(design.q_max)
    return 0.5 * (q_max + q_min), 0.5 * (q_max - q_min)


def q_from_z(z: Array, design: ArmDesign) -> Array:
    """The reparametrization q = qc + qr sin(z): (..., 3) unconstrained → joint angles (rad)."""
    qc, qr = joint_center_radius(design)
    return qc + qr * jnp.sin(z)


def z_from_q(q: Array, design: ArmDesign) -> Array:
    """Inverse of :func:`q_from_z` on the principal branch: z = arcsin((q - qc) / qr).

    ``q`` must lie in [q_min, q_max]; values are clamped into [-1, 1] only against
    rounding (this is used to fit data, never inside the optimized map).
    """
    qc, qr = joint_center_radius(design)
    return jnp.arcsin(jnp.clip((jnp.asarray(q) - qc) / qr, -1.0, 1.0))


def evaluate(coef: Array, t: Array, design: ArmDesign, period: float = DEFAULT_PERIOD):
    """Sample the trajectory of ``coef`` and its derivatives at times ``t``.

    Arguments:
        coef: (2K+1, 3) Fourier coefficients of z (rad), finite (checked when concrete;
            traced non-finite coefficients give non-finite samples).
        t: (M,) times (s), finite (checked when concrete).
        design: an :class:`~ojax.ArmDesign` (uses ``q_min``, ``q_max``).
        period: T (s), finite and > 0 (checked when concrete).

    Returns:
        :class:`JointTrajectory` with (M, 3) arrays q (rad), qd (rad/s), qdd (rad/s^2).

    Raises:
        ValueError: naming ``coef``, ``t`` or ``period`` outside their valid range.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> d = ojax.ArmDesign()
        >>> coef = jnp.zeros((5, 3)).at[1].set(1.0)   # K = 2, z = cos(w t)
        >>> tr = ojax.evaluate_trajectory(coef, ojax.time_grid(16), d)
        >>> tr.q.shape
        (16, 3)
    """
    n_harmonics(coef)
    check_finite("coef", coef)
    check_period(period)
    check_finite("t", t)
    return _evaluate(coef, t, design, period)


@jax.jit
def _evaluate(coef: Array, t: Array, design: ArmDesign, period) -> JointTrajectory:
    """:func:`evaluate` after its checks, compiled once per shape."""
    K = n_harmonics(coef)
    B, dB, ddB = fourier_basis(t, K, period)
    z, zd, zdd = B @ coef, dB @ coef, ddB @ coef
    _, qr = joint_center_radius(design)
    s, c = jnp.sin(z), jnp.cos(z)
    q = q_from_z(z, design)
    qd = qr * c * zd
    qdd = qr * (c * zdd - s * zd**2)
    return JointTrajectory(jnp.asarray(t), q, qd, qdd)


def fit(q: Array, t: Array, design: ArmDesign, K: int, period: float = DEFAULT_PERIOD) -> Array:
    """Least-squares Fourier fit of samples: z(t_j) ~ arcsin((q_j - qc) / qr).

    Used to put a planned (A*) joint path onto the smooth basis.

    Arguments:
        q: (M, 3) joint angles (rad) in [q_min, q_max], M >= 2K+1, finite (checked
            when concrete).
        t: (M,) their times in [0, T) (s), finite (checked when concrete).
        design: an :class:`~ojax.ArmDesign`.
        K: harmonics, an integer >= 0 (as in :func:`fourier_basis`).
        period: T (s), finite and > 0.

    Returns:
        (2K+1, 3) coefficients.

    Raises:
        ValueError: naming ``q``, ``t``, ``K`` or ``period`` outside their valid range.
    """
    K = check_int("K", K, 0)
    check_finite("q", q, " of shape (M, 3)")
    q, t = jnp.asarray(q), jnp.asarray(t)
    if q.ndim != 2 or q.shape[-1] != 3:
        raise ValueError(f"q must have shape (M, 3), got {q.shape}")
    if t.shape != q.shape[:1]:
        raise ValueError(f"t must have shape (M,) = {q.shape[:1]} (one time per q), got {t.shape}")
    if q.shape[0] < 2 * K + 1:
        raise ValueError(f"q needs at least 2K+1 = {2 * K + 1} samples, got {q.shape[0]}")
    check_period(period)
    check_finite("t", t)
    return _fit(q, t, design, period, K=K)


@partial(jax.jit, static_argnames=("K",))
def _fit(q: Array, t: Array, design: ArmDesign, period, K: int) -> Array:
    """:func:`fit` after its checks, compiled once per shape and ``K``."""
    B, _, _ = fourier_basis(t, K, period)
    coef, *_ = jnp.linalg.lstsq(B, z_from_q(q, design))
    return coef


def path_times(q_path: Array, period: float = DEFAULT_PERIOD) -> Array:
    """Times at constant joint-space speed along a closed polyline of joint angles.

    Arguments:
        q_path: (N, 3) vertices of a closed path (the last may repeat the first).
        period: T (s) for the whole loop.

    Returns:
        (N,) times in [0, T): cumulative Euclidean joint-space arc length scaled to T.
    """
    q_path = np.asarray(q_path, dtype=np.float64)
    seg = np.linalg.norm(np.diff(np.concatenate([q_path, q_path[:1]]), axis=0), axis=1)
    total = seg.sum()
    if not total > 0:
        raise ValueError("q_path must contain at least two distinct points")
    return np.concatenate([[0.0], np.cumsum(seg[:-1])]) * (period / total)


def resample_closed_path(q_path: Array, m: int, period: float = DEFAULT_PERIOD) -> Array:
    """(m, 3) points of a closed polyline at the times of :func:`time_grid` (constant speed)."""
    q_path = np.asarray(q_path, dtype=np.float64)
    if np.allclose(q_path[0], q_path[-1]):
        q_path = q_path[:-1]
    tp = path_times(q_path, period)
    tt = np.arange(m) * (period / m)
    tp_ext = np.concatenate([tp, [period]])
    q_ext = np.concatenate([q_path, q_path[:1]])
    return np.stack([np.interp(tt, tp_ext, q_ext[:, i]) for i in range(3)], axis=-1)


def from_path(
    q_path: Array, design: ArmDesign, K: int, period: float = DEFAULT_PERIOD, m: int = 256
) -> Array:
    """Coefficients of the smooth periodic trajectory closest to a closed joint path.

    The path is timed at constant joint-space speed over one period (:func:`path_times`),
    resampled at ``m`` times and fitted by :func:`fit`. Sharp corners of a grid path are
    rounded by the truncation at K harmonics.

    Arguments:
        q_path: (N, 3) finite joint angles (rad) of a closed loop (e.g. thrust + drag
            stroke), concrete, with at least two distinct points.
        design: an :class:`~ojax.ArmDesign`.
        K: harmonics, an integer >= 0 (as in :func:`fourier_basis`).
        period: T (s), finite and > 0.
        m: resampling points, an integer >= 2K+1.

    Returns:
        (2K+1, 3) coefficients, dtype of ``design.q_min``.

    Raises:
        ValueError: naming ``q_path``, ``K``, ``period`` or ``m`` outside their valid
            range.
    """
    K = check_int("K", K, 0)
    m = check_int("m (resampling points)", m, 2 * K + 1)
    check_period(period)
    if not is_concrete(q_path):
        raise ValueError("q_path must be concrete (a NumPy or device array), not traced")
    shape = np.shape(q_path)
    if len(shape) != 2 or shape[1] != 3 or shape[0] < 2:
        raise ValueError(f"q_path must have shape (N, 3) with N >= 2, got {shape}")
    check_finite("q_path", q_path, " of shape (N, 3)")
    qs = resample_closed_path(q_path, m, period)
    tt = np.arange(m) * (period / m)
    w = 2 * np.pi / period
    k = np.arange(1, K + 1)
    B = np.concatenate(
        [np.ones((m, 1)), np.cos(w * np.outer(tt, k)), np.sin(w * np.outer(tt, k))], 1
    )
    lo = np.asarray(design.q_min, np.float64)
    hi = np.asarray(design.q_max, np.float64)
    z = np.arcsin(np.clip((qs - 0.5 * (lo + hi)) / (0.5 * (hi - lo)), -1.0, 1.0))
    coef, *_ = np.linalg.lstsq(B, z, rcond=None)
    return jnp.asarray(coef, dtype=jnp.result_type(design.q_min, float))


def random_coef(key: Array, K: int, scale: float = 1.0, dtype=None) -> Array:
    """A random seed trajectory: coefficients ~ N(0, (scale / k)^2) for harmonic k.

    Arguments:
        key: a ``jax.random`` key (fixes the seed, hence determinism).
        K: harmonics, an integer >= 0 (as in :func:`fourier_basis`).
        scale: amplitude of the first harmonic (rad of z), finite and >= 0 (checked when
            concrete).
        dtype: of the coefficients (default the default float dtype).

    Returns:
        (2K+1, 3) coefficients.

    Raises:
        ValueError: naming ``K`` or ``scale`` outside their valid range.
    """
    K = check_int("K", K, 0)
    check_real("scale", scale, 0)
    dtype = dtype or jnp.result_type(float)
    k = jnp.concatenate([jnp.ones(1), jnp.arange(1, K + 1), jnp.arange(1, K + 1)])
    return jax.random.normal(key, (2 * K + 1, 3), dtype) * (scale / k.astype(dtype))[:, None]
