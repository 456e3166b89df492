"""Path following by the self-propelled swimmer: per-cycle strokes optimized through the rollout.

The swimmer of :mod:`ojax.swim.selfprop_dyn` runs a *sequence* of strokes, one pair
(left, right) per stroke period: :func:`rollout_cycles` carries the pose and the momentum
from one period to the next (``lax.scan`` over the periods, each one the Runge-Kutta period
of :func:`~ojax.swim.selfprop_dyn.run_period` with that period's kinematics), so the whole
multi-cycle trajectory is differentiable in every period's stroke. With the same stroke
in every period it is :func:`ojax.swim_simulate`'s start-up run.

The steering parametrization (:func:`blend_strokes`): each arm runs, in period k, the
blend ``c + beta (reverse(c) - c)`` of a base stroke c (e.g. the speed optimum) and its
time reversal (:func:`reverse_stroke`, the sine rows negated), with beta in (0, 1) the
sigmoid of a free parameter. beta = 0 is the base stroke (full thrust), 1/2 a stroke
symmetric in time (no net thrust with the body held fixed), 1 the reversed stroke (thrust
backwards); a difference between the arms turns the body (the left arm reversed turns it
to the left, psi increasing). The blend leaves the cosine rows alone, so every blend starts
and ends a period at the base stroke's q(0): the joints are continuous from one period to
the next (their velocity jumps; the momentum formulation carries the jump).

The course (:func:`square_course`, :func:`figure_eight_course`) is a closed polyline of
waypoints, traversed at a constant reference speed from the start; the loss
(:func:`path_loss`) is the mean squared distance, at the end of every period, between the
body's centre and the reference point of that time, over the course's size squared, plus a
small penalty on the change of beta from one period to the next.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim._checks import check_int, check_real
from ojax.swim.body import SwimBody
from ojax.swim.selfprop import check_fourier, validate_if_concrete
from ojax.swim.selfprop_dyn import run_period, velocity_from_momentum
from ojax.swim.selfprop_kin import cycle_kinematics
from ojax.swim.trajectory import DEFAULT_PERIOD

#: Weight of the mean squared change of beta between consecutive periods in the loss.
SMOOTH_WEIGHT = 1e-3
#: beta of the initial sequence (every period nearly the base stroke).
BETA_INIT = 0.1


class CycleRollout(NamedTuple):
    """Result of :func:`rollout_cycles` (SI; N periods of ``steps`` steps each).

    Attributes:
        t: (N steps + 1,) times from 0 (s).
        pose: (N steps + 1, 3) x, y (m), psi (rad) in the world frame, from 0.
        velocity: (N steps + 1, 3) u, v (m/s), r (rad/s) in the body frame (as
            :attr:`ojax.SwimResult.velocity`).
        cycle_pose: (N + 1, 3) the pose at the start of every period and at the end.
        work: (N,) hydrodynamic work of every period (J).
        ok: () every state finite.
    """

    t: Array
    pose: Array
    velocity: Array
    cycle_pose: Array
    work: Array
    ok: Array


def reverse_stroke(coef: Array) -> Array:
    """The time reversal q(-t) of a (..., 2K+1, 3) Fourier stroke: the sine rows negated.

    Example:
        >>> import jax.numpy as jnp
        >>> reverse_stroke(jnp.ones((3, 3)))[:, 0].tolist()
        [1.0, 1.0, -1.0]
    """
    coef = jnp.asarray(coef)
    K = (coef.shape[-2] - 1) // 2
    sign = jnp.concatenate([jnp.ones(K + 1), -jnp.ones(K)]).astype(coef.dtype)
    return coef * sign[:, None]


def blend_strokes(base: Array, beta: Array):
    """Per-period strokes of both arms from a base stroke and blends beta (N, 2).

    Arguments:
        base: (2K+1, 3) Fourier coefficients of the base stroke.
        beta: (N, 2) blends of the left and right arm in every period, in [0, 1].

    Returns:
        (lefts, rights), each (N, 2K+1, 3): ``base + beta (reverse(base) - base)``.

    Example:
        >>> import jax.numpy as jnp
        >>> L, R = blend_strokes(jnp.ones((3, 3)), jnp.array([[0.0, 1.0]]))
        >>> L[0, 2, 0].item(), R[0, 2, 0].item()
        (1.0, -1.0)
    """
    base = jnp.asarray(base)
    d = reverse_stroke(base) - base
    b = jnp.asarray(beta, base.dtype)
    return base + b[:, 0, None, None] * d, base + b[:, 1, None, None] * d


def rollout_cycles(lefts, rights, arm, body, fluid, period: float, steps: int) -> CycleRollout:
    """Run the swimmer from rest through N periods, each with its own pair of strokes.

    Arguments:
        lefts, rights: (N, 2K+1, 3) Fourier coefficients of the left and right arm in
            every period (K may differ between the arms).
        arm, body, fluid: :class:`~ojax.ArmDesign` (scalar leaves), :class:`~ojax.SwimBody`,
            :class:`~ojax.Fluid`.
        period: T (s) (static); steps: Runge-Kutta steps per period (static).

    Returns:
        :class:`CycleRollout`. Pure, jit/vmap/grad-able (forward and reverse mode); no
        validation (see :func:`follow_path`).

    Example:
        >>> import jax.numpy as jnp
        >>> import ojax
        >>> from ojax.swim.selfprop_path import rollout_cycles
        >>> c = jnp.zeros((2, 3, 3)).at[:, 1].set(1.0).at[:, 2, 2].set(1.0)
        >>> r = rollout_cycles(c, c, ojax.ArmDesign(), ojax.SwimBody(), ojax.Fluid(), 1.0, 16)
        >>> r.pose.shape, r.cycle_pose.shape
        ((33, 3), (3, 3))
    """
    dt = jnp.result_type(lefts, rights, arm.q_min, body.mass, fluid.rho, float)
    lefts, rights = jnp.asarray(lefts, dt), jnp.asarray(rights, dt)
    arm, body, fluid = (
        jax.tree_util.tree_map(lambda x: jnp.asarray(x, dt), o) for o in (arm, body, fluid)
    )
    kind = ("fourier", "fourier")
    kins = jax.vmap(lambda cl, cr: cycle_kinematics((cl, cr), kind, arm, period, steps))(
        lefts, rights
    )

    def one(y, kin):
        y1, (poses, nus) = run_period(y.at[6:].set(0.0), kin, arm, body, fluid, period)
        return y1, (poses, nus, y1[8], y1[:3])

    yN, (poses, nus, work, ends) = jax.lax.scan(one, jnp.zeros(11, dt), kins)
    m_end = jax.tree_util.tree_map(lambda x: x[-1, -1, -1], kins.mass)
    nu_end = velocity_from_momentum(yN[3:6], m_end, body)
    n = lefts.shape[0]
    zero = jnp.zeros((1, 3), dt)
    pose = jnp.concatenate([zero, poses.reshape(-1, 3)])
    velocity = jnp.concatenate([nus.reshape(-1, 3), nu_end[None]])
    return CycleRollout(
        t=jnp.arange(n * steps + 1, dtype=dt) * (period / steps),
        pose=pose,
        velocity=velocity,
        cycle_pose=jnp.concatenate([zero, ends]),
        work=work,
        ok=jnp.all(jnp.isfinite(pose)) & jnp.all(jnp.isfinite(velocity)),
    )


# ------------------------------------------------------------------------------ courses
def square_course(side: float = 0.3) -> np.ndarray:
    """Waypoints (5, 2) (m) of a square of side ``side`` swum counter-clockwise from 0.

    The robot starts at the origin heading +x, so the course turns left at every corner.

    Example:
        >>> square_course(0.3)[2].tolist()
        [0.3, 0.3]
    """
    s = check_real("side", side, 0, strict=True)
    return np.array([[0, 0], [s, 0], [s, s], [0, s], [0, 0]], np.float64)


def figure_eight_course(size: float = 0.3, n: int = 16) -> np.ndarray:
    """Waypoints (n + 1, 2) (m) of a figure eight (a lemniscate of Gerono) from 0, closed.

    x = size sin(s), y = size / 2 sin(2 s), s in [0, 2 pi]: it leaves the origin heading
    (1, 1) / sqrt(2) and ends where it starts.

    Example:
        >>> figure_eight_course(0.3, 8).shape
        (9, 2)
    """
    size = check_real("size", size, 0, strict=True)
    n = check_int("n (waypoints)", n, 4)
    s = np.linspace(0.0, 2.0 * np.pi, n + 1)
    return np.stack([size * np.sin(s), 0.5 * size * np.sin(2.0 * s)], -1)


def course_length(waypoints) -> float:
    """Length (m) of the polyline through the waypoints (W, 2)."""
    w = np.asarray(waypoints, np.float64)
    return float(np.sum(np.linalg.norm(np.diff(w, axis=0), axis=-1)))


def reference_points(waypoints, speed: float, period: float, n: int) -> np.ndarray:
    """(n, 2) points of the course at arc length speed k period, k = 1..n (m).

    The course is traversed from its first waypoint at ``speed`` (m/s); past its end the
    reference stays at the last waypoint.
    """
    w = np.asarray(waypoints, np.float64)
    seg = np.linalg.norm(np.diff(w, axis=0), axis=-1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.minimum(speed * period * np.arange(1, n + 1), cum[-1])
    return np.stack([np.interp(s, cum, w[:, i]) for i in range(2)], -1)


# ------------------------------------------------------------------------------ the loss
class PathConfig(NamedTuple):
    """Static settings of :func:`follow_path` (hashable; a ``jit`` static argument)."""

    period: float = DEFAULT_PERIOD
    steps: int = 16
    adam_steps: int = 200
    lr: float = 0.3
    stages: int = 4


def path_loss(params, base, reference, scale, arm, body, fluid, cfg: PathConfig, weights=None):
    """Loss of the per-period parameters ``params`` (N, 2) (beta = sigmoid(params)).

    sum_k w_k |p_k - ref_k|^2 / (scale^2 sum_k w_k) + SMOOTH_WEIGHT mean_k
    |beta_k+1 - beta_k|^2, p_k the body's centre at the end of period k, ``reference``
    (N, 2) (m), ``scale`` the course's size (m), ``weights`` w (N,) (default all 1; the
    optimizer's growing horizon sets the later periods' to 0).

    Returns:
        (loss, :class:`CycleRollout`).
    """
    beta = jax.nn.sigmoid(params)
    lefts, rights = blend_strokes(base, beta)
    roll = rollout_cycles(lefts, rights, arm, body, fluid, cfg.period, cfg.steps)
    err = roll.cycle_pose[1:, :2] - reference
    w = jnp.ones(err.shape[0], err.dtype) if weights is None else weights
    track = jnp.sum(w * jnp.sum(err**2, -1)) / (jnp.sum(w) * scale**2)
    smooth = jnp.mean(jnp.sum(jnp.diff(beta, axis=0) ** 2, -1)) if beta.shape[0] > 1 else 0.0
    return track + SMOOTH_WEIGHT * smooth, roll


class PathResult(NamedTuple):
    """Result of :func:`follow_path` (SI).

    Attributes:
        beta: (N, 2) the best sequence of left and right blends (:func:`blend_strokes`).
        rollout: :class:`CycleRollout` of it.
        waypoints: (W, 2) the course (m); reference: (N, 2) the reference points (m).
        loss: () its loss; init_loss: () the initial sequence's; history: (stages
            (adam_steps // stages),) the loss of every iterate over its stage's horizon.
        rms_error: () RMS distance between the body's centre and the reference at the
            period ends (m); max_error: () the largest of them (m).
        waypoint_error: (W,) the closest approach of the trajectory to every waypoint (m).
        converged: () the loss finite and below ``init_loss``, the rollout finite.
    """

    beta: Array
    rollout: CycleRollout
    waypoints: Array
    reference: Array
    loss: Array
    init_loss: Array
    history: Array
    rms_error: Array
    max_error: Array
    waypoint_error: Array
    converged: Array


def _follow(params0, base, reference, waypoints, scale, arm, body, fluid, cfg: PathConfig):
    """The jit-able optimizer: Adam over a growing horizon, the best full-course iterate kept.

    ``cfg.stages`` stages of ``adam_steps / stages`` steps each; stage s weighs the
    first ceil(N (s + 1) / stages) periods (the course's start first, then more of it:
    shooting over the whole course from the start stalls in loops). Only the last stage
    (the full course) competes for the best iterate.
    """
    n = reference.shape[0]
    per = max(1, cfg.adam_steps // cfg.stages)
    k = jnp.arange(n)
    stage = jnp.repeat(jnp.arange(cfg.stages), per)
    horizon = jnp.ceil(n * (stage + 1) / cfg.stages)

    def loss(p, w):
        return path_loss(p, base, reference, scale, arm, body, fluid, cfg, w)[0]

    vg = jax.value_and_grad(loss)
    adam = optax.adam(cfg.lr)

    def step(carry, h):
        p, st, best_p, best_v = carry
        w = (k < h).astype(p.dtype)
        v, g = vg(p, w)
        better = (h >= n) & (v < best_v)  # NaN never wins
        best_p = jnp.where(better, p, best_p)
        best_v = jnp.where(better, v, best_v)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        u, st = adam.update(g, st, p)
        return (optax.apply_updates(p, u), st, best_p, best_v), v

    init_loss = loss(params0, jnp.ones(n, params0.dtype))
    (_, _, p, _), hist = jax.lax.scan(
        step, (params0, adam.init(params0), params0, init_loss), horizon
    )
    loss_, roll = path_loss(p, base, reference, scale, arm, body, fluid, cfg)
    err = jnp.linalg.norm(roll.cycle_pose[1:, :2] - reference, axis=-1)
    d = jnp.linalg.norm(roll.pose[None, :, :2] - waypoints[:, None, :], axis=-1)
    return PathResult(
        beta=jax.nn.sigmoid(p),
        rollout=roll,
        waypoints=waypoints,
        reference=reference,
        loss=loss_,
        init_loss=init_loss,
        history=hist,
        rms_error=jnp.sqrt(jnp.mean(err**2)),
        max_error=jnp.max(err),
        waypoint_error=jnp.min(d, axis=1),
        converged=jnp.isfinite(loss_) & (loss_ <= init_loss) & roll.ok,
    )


_follow_jit = jax.jit(_follow, static_argnames=("cfg",))


def follow_path(
    base,
    waypoints=None,
    arm: ArmDesign | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    *,
    speed: float = 0.05,
    n_cycles: int | None = None,
    period: float = DEFAULT_PERIOD,
    steps: int = 16,
    adam_steps: int = 200,
    lr: float = 0.3,
    stages: int = 4,
) -> PathResult:
    """Optimize per-period strokes by gradient through the whole rollout to follow a course.

    Arguments:
        base: (2K+1, 3) Fourier coefficients of the base stroke (e.g. the speed optimum of
            :func:`ojax.optimize_swim_stroke`); every period blends it with its reversal.
        waypoints: (W >= 2, 2) course from the start (m), its first point the origin (the
            robot starts there at rest, heading +x); default :func:`square_course` (0.3 m).
        arm, body, fluid: designs (defaults ``ArmDesign()``, ``SwimBody()``, ``Fluid()``).
        speed: the reference speed along the course (m/s), finite and > 0.
        n_cycles: periods of the rollout, an integer >= 1; default the course length at
            ``speed`` plus two periods.
        period: T (s), > 0; steps: Runge-Kutta steps per period, an integer >= 4.
        adam_steps: Adam iterations, an integer >= ``stages``; lr: its learning rate, > 0.
        stages: stages of the growing horizon (the start of the course first, then more of it), an integer >= 1.

    Returns:
        :class:`PathResult`.

    Raises:
        ValueError: naming the argument out of range (``base``, ``waypoints``, ``speed``,
            ``n_cycles``, ``period``, ``steps``, ``adam_steps``, ``lr``) or an ``arm``,
            ``body`` or ``fluid`` that fails its ``validate()``.

    Example:
        >>> import jax.numpy as jnp
        >>> from ojax.swim.selfprop_path import follow_path
        >>> c = jnp.zeros((3, 3)).at[1].set(1.0).at[2, 2].set(1.0)
        >>> r = follow_path(c, [[0, 0], [0.01, 0]], n_cycles=2, steps=8, adam_steps=2, stages=1)
        >>> r.beta.shape, bool(r.loss <= r.init_loss)
        ((2, 2), True)
    """
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    check_fourier("base", base)
    w = square_course() if waypoints is None else np.asarray(waypoints, np.float64)
    if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
        raise ValueError(f"waypoints must have shape (W >= 2, 2), got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("waypoints must be finite (no NaN or inf)")
    if not np.allclose(w[0], 0.0):
        raise ValueError(f"waypoints[0] must be the start, the origin (0, 0), got {w[0]}")
    length = course_length(w)
    if length <= 0:
        raise ValueError("waypoints must span a course of positive length")
    speed = check_real("speed", speed, 0, strict=True)
    period = check_real("period", period, 0, strict=True)
    lr = check_real("lr", lr, 0, strict=True)
    if speed is None or period is None or lr is None:
        raise ValueError("speed, period and lr must be concrete numbers (static), not traced")
    steps = check_int("steps (per period)", steps, 4)
    stages = check_int("stages", stages, 1)
    adam_steps = check_int("adam_steps", adam_steps, stages)
    if n_cycles is None:
        n_cycles = math.ceil(length / (speed * period) - 1e-9) + 2
    n_cycles = check_int("n_cycles", n_cycles, 1)
    for name, obj in (("arm", arm), ("body", body), ("fluid", fluid)):
        validate_if_concrete(name, obj)
    if jnp.ndim(arm.a) != 0:
        raise ValueError(f"arm: scalar leaves expected (a has shape {jnp.shape(arm.a)})")
    dt = jnp.result_type(base, arm.q_min, float)
    base = jnp.asarray(base, dt)
    ref = jnp.asarray(reference_points(w, speed, period, n_cycles), dt)
    scale = float(max(np.max(np.ptp(w, axis=0)), 1e-3))
    p0 = jnp.full((n_cycles, 2), math.log(BETA_INIT / (1 - BETA_INIT)), dt)
    cfg = PathConfig(period, steps, adam_steps, lr, stages)
    return _follow_jit(p0, base, ref, jnp.asarray(w, dt), scale, arm, body, fluid, cfg)


__all__ = [
    "BETA_INIT",
    "SMOOTH_WEIGHT",
    "CycleRollout",
    "PathConfig",
    "PathResult",
    "blend_strokes",
    "course_length",
    "figure_eight_course",
    "follow_path",
    "path_loss",
    "reference_points",
    "reverse_stroke",
    "rollout_cycles",
    "square_course",
]
