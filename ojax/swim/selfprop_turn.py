"""Turning by asymmetric strokes: a target yaw rate at the least loss of speed, by gradient.

The two arms run different smooth strokes (cL, cR), each (2K+1, 3) Fourier coefficients,
and the self-propelled swimmer (:func:`ojax.swim_simulate`, its periodic orbit) gives the
cruising state: mean surge u, sway v and yaw rate r per period. :func:`optimize_turn`
maximizes the merit

    Phi = u / SPEED_SCALE - RATE_PENALTY ((r - r_t) / RATE_SCALE)^2
          - reg (R(cL) + R(cR)) / 2,

R the smoothness of :func:`ojax.swim.selfprop_opt.smoothness` (it bounds the stroke's
speed, as in :func:`ojax.optimize_swim_stroke`); with ``target_yaw_rate=None`` it
maximizes the yaw rate instead, Phi = r / RATE_SCALE - reg (R(cL) + R(cR)) / 2 (the
largest reachable yaw rate; the speed then is whatever that turn leaves).

A target is reached by continuation from straight swimming: both arms start at the base
stroke c (the straight speed optimum, r = 0), and Adam over both arms' full coefficients
maximizes, at iteration k of N,

    Phi_k = u / SPEED_SCALE - w_k ((r - r_k) / RATE_SCALE)^2 - reg (R(cL) + R(cR)) / 2,

the target r_k moving linearly from the seed's yaw rate to r_t over the first ``ramp`` N
iterations, then the weight w_k growing geometrically from ``penalty_start`` to
RATE_PENALTY over the rest; the learning rate decays geometrically to ``lr_decay`` lr.
The iterate so follows the speed / yaw-rate trade-off from its fastest end (each
iterate's target close to the last one's) instead of jumping to a slow stroke that
happens to turn at r_t. The best iterate by the merit Phi is kept.

Seed of the largest yaw rate: every arm blends the base stroke c with its time reversal
(:func:`~ojax.swim.selfprop_path.blend_strokes`), on a grid of (beta_L, beta_R) in
[0, 1]^2; the grid point with the best Phi seeds Adam (a fixed number of steps in
``lax.scan``, bounded; the best iterate kept). The grid's (0, 0) point, the base stroke on
both arms, gives the straight speed. Several targets run as one batch (``vmap``), one
compiled program.

Positive r turns the robot to the left (psi grows, counter-clockwise seen from above);
swapping the arms' strokes flips the sign (the arms are mirror images).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim._checks import (
    check_int,
    check_real,
    check_static_reals,
    check_steps_per_period,
    is_concrete,
)
from ojax.swim.body import SwimBody
from ojax.swim.selfprop import (
    SwimConfig,
    check_fourier,
    check_scalar_designs,
    periodic_orbit,
    startup_momentum,
)
from ojax.swim.selfprop_kin import cycle_kinematics
from ojax.swim.selfprop_opt import SPEED_SCALE, smoothness
from ojax.swim.selfprop_path import blend_strokes
from ojax.swim.trajectory import DEFAULT_PERIOD
from ojax.swim.trajopt import DEFAULT_REG, initial_coef

#: Divisor of the yaw rate in Phi (rad/s): 1 deg/s.
RATE_SCALE = math.radians(1.0)
#: Weight of the squared yaw-rate error (in RATE_SCALE units) in Phi.
RATE_PENALTY = 10.0
#: Default tolerance of ``converged`` on |r - r_t| (rad/s): 0.5 deg/s.
RATE_TOL = math.radians(0.5)
#: Default target of :func:`optimize_turn` (rad/s): 20 deg/s, to the left.
DEFAULT_TARGET = math.radians(20.0)
#: Default fraction of the Adam iterations over which the target moves from the seed's
#: yaw rate to r_t.
RAMP = 0.4
#: Default weight of the squared yaw-rate error while the target moves (it grows to
#: RATE_PENALTY afterwards).
PENALTY_START = 0.3
#: Default ratio of the last to the first learning rate (geometric decay).
LR_DECAY = 0.1


class TurnConfig(NamedTuple):
    """Static settings of :func:`optimize_turn` (hashable; a ``jit`` static argument)."""

    period: float = DEFAULT_PERIOD
    steps: int = 32
    n_cycles: int = 2
    newton_steps: int = 6
    adam_steps: int = 60
    lr: float = 0.02
    reg: float = DEFAULT_REG
    m: int = 32
    grid: int = 5
    ramp: float = RAMP
    penalty_start: float = PENALTY_START
    lr_decay: float = LR_DECAY


class TurnResult(NamedTuple):
    """Result of :func:`optimize_turn` (SI); every field has a leading batch axis when
    several targets were given.

    Attributes:
        left, right: (2K+1, 3) Fourier coefficients of the left and right arm's stroke.
        cruise_speed: () mean surge u of the turn's periodic state (m/s).
        sway_speed: () mean sway v (m/s).
        yaw_rate: () mean yaw rate r (rad/s).
        target_yaw_rate: () r_t (rad/s); the reached r where the yaw rate was maximized.
        maximized: () whether the yaw rate was maximized (``target_yaw_rate=None``).
        turning_radius: () |(u, v)| / |r| (m), inf where r = 0.
        straight_speed: () cruising speed of the base stroke on both arms (m/s).
        speed_loss: () 1 - u / straight_speed.
        seed: (2,) the (beta_L, beta_R) blend of the seed: (0, 0), the base stroke on
            both arms, for a target; the best blend grid point for the largest yaw rate.
        objective: () the merit Phi at the result; init_objective: () Phi at the seed.
        residual: () the periodic orbit's relative residual.
        converged: () the orbit converged, everything finite and, for a target,
            |r - r_t| <= ``rate_tol``.
    """

    left: Array
    right: Array
    cruise_speed: Array
    sway_speed: Array
    yaw_rate: Array
    target_yaw_rate: Array
    maximized: Array
    turning_radius: Array
    straight_speed: Array
    speed_loss: Array
    seed: Array
    objective: Array
    init_objective: Array
    residual: Array
    converged: Array


def _swim_cfg(cfg: TurnConfig) -> SwimConfig:
    return SwimConfig(cfg.period, cfg.steps, cfg.n_cycles, cfg.newton_steps, False)


def turn_state(left, right, arm, body, fluid, guess, cfg: TurnConfig):
    """The periodic state of the stroke pair: (pi* (3,), u, v, r, residual).

    ``guess``: a start for Newton (3,) (a start-up run's momentum, or a nearby orbit's).
    """
    kin = cycle_kinematics((left, right), ("fourier", "fourier"), arm, cfg.period, cfg.steps)
    pi, y1, _, res = periodic_orbit(guess, kin, arm, body, fluid, _swim_cfg(cfg))
    T = cfg.period
    return pi, y1[6] / T, y1[7] / T, y1[2] / T, res


def turn_score(u, r, weights, reg_term):
    """Phi from the cruising u (m/s), yaw rate r (rad/s), weights and the smoothness term.

    ``weights`` = (w_speed, w_penalty, w_rate, r_t): (1, RATE_PENALTY, 0, r_t) holds the
    target r_t, (0, 0, 1, 0) maximizes r.
    """
    w_u, w_p, w_r, r_t = weights[0], weights[1], weights[2], weights[3]
    return (
        w_u * u / SPEED_SCALE
        - w_p * ((r - r_t) / RATE_SCALE) ** 2
        + w_r * r / RATE_SCALE
        - reg_term
    )


def _reg_term(left, right, arm, cfg: TurnConfig):
    R = 0.5 * (smoothness(left, arm, cfg.period, cfg.m) + smoothness(right, arm, cfg.period, cfg.m))
    return cfg.reg * R


def turn_objective(left, right, arm, body, fluid, weights, guess, cfg: TurnConfig):
    """Phi of the stroke pair (module docstring) and (pi*, u, v, r, residual).

    An orbit that is not reached (residual above the swimmer's tolerance) scores -inf.
    """
    pi, u, v, r, res = turn_state(left, right, arm, body, fluid, guess, cfg)
    phi = turn_score(u, r, weights, _reg_term(left, right, arm, cfg))
    phi = jnp.where(res <= _swim_cfg(cfg).tol, phi, -jnp.inf)
    return phi, (pi, u, v, r, res)


def _startup(left, right, arm, body, fluid, cfg):
    kin = cycle_kinematics((left, right), ("fourier", "fourier"), arm, cfg.period, cfg.steps)
    return startup_momentum(kin, arm, body, fluid, _swim_cfg(cfg))


def _grid_states(base, arm, body, fluid, cfg: TurnConfig):
    """(betas (G^2, 2), pi, u, v, r, residual, smoothness term) over the blend grid."""
    b = jnp.linspace(0.0, 1.0, cfg.grid, dtype=base.dtype)
    betas = jnp.stack(jnp.meshgrid(b, b, indexing="ij"), -1).reshape(-1, 2)
    lefts, rights = blend_strokes(base, betas)

    def one(cl, cr):
        g = jax.lax.stop_gradient(_startup(cl, cr, arm, body, fluid, cfg))
        st = turn_state(cl, cr, arm, body, fluid, g, cfg)
        return st + (_reg_term(cl, cr, arm, cfg),)

    return (betas,) + jax.vmap(one)(lefts, rights)


def _optimize_one(base, weights, grid, arm, body, fluid, cfg: TurnConfig, rate_tol):
    betas, pis, us, vs, rs, ress, regs = grid
    tol = _swim_cfg(cfg).tol
    maximized = weights[2] > 0
    scores = jnp.where(ress <= tol, turn_score(us, rs, weights, regs), -jnp.inf)
    scores = jnp.where(jnp.isfinite(scores), scores, -jnp.inf)
    # a target starts from straight swimming (the grid's (0, 0) point); the largest yaw
    # rate from the best blend
    i = jnp.where(maximized, jnp.argmax(scores), 0)
    seed = betas[i]
    cl0, cr0 = blend_strokes(base, seed[None])
    x0 = jnp.stack([cl0[0], cr0[0]])
    guess0 = pis[i]
    r0 = rs[i]
    n = cfg.adam_steps
    n_ramp = max(1, min(n, round(cfg.ramp * n)))
    w0 = jnp.asarray(cfg.penalty_start, base.dtype)

    def loss(x, guess, w):
        pi, u, vv, r, res = turn_state(x[0], x[1], arm, body, fluid, guess, cfg)
        reg = _reg_term(x[0], x[1], arm, cfg)
        ok = res <= tol
        phi = jnp.where(ok, turn_score(u, r, w, reg), -jnp.inf)
        merit = jnp.where(ok, turn_score(u, r, weights, reg), -jnp.inf)
        return -phi, (pi, u, vv, r, res, merit)

    vg = jax.value_and_grad(loss, has_aux=True)
    adam = optax.adam(cfg.lr)
    # the learning rate of a target decays geometrically to lr_decay lr; a maximized yaw
    # rate keeps lr
    decay = jnp.where(maximized, 1.0, cfg.lr_decay).astype(base.dtype)

    def step(carry, k):
        x, st, guess, best = carry
        # the continuation: the target moves from r0 to r_t, then the penalty stiffens
        a = jnp.minimum(1.0, (k + 1) / n_ramp).astype(base.dtype)
        b = jnp.clip((k + 1 - n_ramp) / max(1, n - n_ramp), 0.0, 1.0).astype(base.dtype)
        w_p = jnp.where(weights[1] > 0, w0 * (weights[1] / w0) ** b, 0.0)
        w = jnp.stack([weights[0], w_p, weights[2], r0 + a * (weights[3] - r0)])
        (_, aux), g = vg(x, guess, w)
        v = -aux[5]
        better = v < best[1]  # NaN never wins
        cand = (x, v, aux[1:5])  # (u, v, r, residual) of the iterate
        best = jax.tree_util.tree_map(lambda p, q: jnp.where(better, p, q), cand, best)
        ok = jnp.all(jnp.isfinite(aux[0])) & (aux[4] <= tol)
        guess = jnp.where(ok, jax.lax.stop_gradient(aux[0]), guess)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        u, st = adam.update(g, st, x)
        u = u * decay ** (k / max(1, n - 1)).astype(base.dtype)
        return (optax.apply_updates(x, u), st, guess, best), -v

    inf = jnp.asarray(jnp.inf, base.dtype)
    zero = jnp.zeros((), base.dtype)
    init = (x0, adam.init(x0), guess0, (x0, inf, (zero, zero, zero, inf)))
    (_, _, _, (x, v, (u, vv, r, res))), hist = jax.lax.scan(step, init, jnp.arange(n))
    phi = -v
    target = jnp.where(maximized, r, weights[3])
    ok = jnp.isfinite(phi) & jnp.all(jnp.isfinite(x)) & (res <= tol)
    hit = maximized | (jnp.abs(r - target) <= rate_tol)
    # straight swimming: the (0, 0) grid point is the base stroke on both arms
    u0 = us[0]
    absr = jnp.abs(r)
    radius = jnp.where(absr > 0, jnp.hypot(u, vv) / jnp.where(absr > 0, absr, 1.0), jnp.inf)
    return TurnResult(
        left=x[0],
        right=x[1],
        cruise_speed=u,
        sway_speed=vv,
        yaw_rate=r,
        target_yaw_rate=target,
        maximized=maximized,
        turning_radius=radius,
        straight_speed=u0,
        speed_loss=1.0 - u / u0,
        seed=seed,
        objective=phi,
        init_objective=hist[0],
        residual=res,
        converged=ok & hit,
    )


def _optimize_turns(base, weights, arm, body, fluid, cfg: TurnConfig, rate_tol):
    grid = _grid_states(base, arm, body, fluid, cfg)
    return jax.vmap(lambda w: _optimize_one(base, w, grid, arm, body, fluid, cfg, rate_tol))(
        weights
    )


_optimize_turns_jit = jax.jit(_optimize_turns, static_argnames=("cfg",))


def optimize_turn(
    arm: ArmDesign | None = None,
    target_yaw_rate=DEFAULT_TARGET,
    *,
    base=None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    K: int = 2,
    period: float = DEFAULT_PERIOD,
    steps: int = 60,
    lr: float = 0.02,
    reg: float = DEFAULT_REG,
    dt: float | None = None,
    n_cycles: int = 2,
    newton_steps: int = 6,
    grid: int = 5,
    m: int = 32,
    rate_tol: float = RATE_TOL,
    ramp: float = RAMP,
    penalty_start: float = PENALTY_START,
    lr_decay: float = LR_DECAY,
) -> TurnResult:
    """A pair of strokes that turns at a target yaw rate with the least loss of speed.

    Arguments:
        arm: :class:`~ojax.ArmDesign` (scalar leaves); default ``ArmDesign()``.
        target_yaw_rate: r_t (rad/s; > 0 turns left), a finite real number, or ``None``
            for the largest reachable yaw rate; or a sequence of them (a batch, one
            compiled program).
        base: (2K+1, 3) coefficients of the straight-swimming base stroke (e.g. the speed
            optimum of :func:`ojax.optimize_swim_stroke`); default the trajectory
            optimizer's deterministic seed with ``K`` harmonics.
        body, fluid: :class:`~ojax.SwimBody`, :class:`~ojax.Fluid` (defaults).
        K: harmonics of the default base, an integer >= 1 (unused with ``base``).
        period: T (s), > 0.
        steps: Adam iterations, an integer >= 1; lr: its first learning rate, > 0.
        reg: smoothness weight, finite and >= 0.
        dt: Runge-Kutta step bound (s), default ``period / 32``.
        n_cycles, newton_steps: of each periodic orbit (:func:`ojax.swim_simulate`).
        grid: blend grid points per arm of the seed, an integer >= 2.
        m: samples of the smoothness, an integer >= 4K+4.
        rate_tol: ``converged`` bound on |r - r_t| (rad/s), finite and > 0.
        ramp: fraction of the iterations over which a target moves from the seed's yaw
            rate to r_t, in (0, 1].
        penalty_start: weight of the squared yaw-rate error (in RATE_SCALE units) while
            the target moves, in (0, RATE_PENALTY]; it grows to RATE_PENALTY afterwards.
        lr_decay: ratio of the last to the first learning rate, in (0, 1].

    Returns:
        :class:`TurnResult` (a leading batch axis for a sequence of targets). An
        unreachable target gives ``converged = False`` and the closest turn found.

    Raises:
        ValueError: naming the argument out of range (``target_yaw_rate``, ``base``,
            ``K``, ``period``, ``steps``, ``lr``, ``reg``, ``dt``, ``n_cycles``,
            ``newton_steps``, ``grid``, ``m``, ``rate_tol``, ``ramp``, ``penalty_start``,
            ``lr_decay``) or an ``arm``, ``body`` or ``fluid`` that fails its
            ``validate()``.

    Example:
        >>> import math, ojax
        >>> from ojax.swim.selfprop_turn import optimize_turn
        >>> r = optimize_turn(target_yaw_rate=-0.2, K=1, steps=2, grid=2, dt=1 / 16, m=8)
        >>> bool(r.objective >= r.init_objective), bool(r.yaw_rate < 0)
        (True, True)
    """
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    batch = isinstance(target_yaw_rate, list | tuple | np.ndarray)
    targets = list(target_yaw_rate) if batch else [target_yaw_rate]
    if not targets:
        raise ValueError("target_yaw_rate must hold at least one target")
    weights = []
    for i, t in enumerate(targets):
        name = f"target_yaw_rate[{i}]" if batch else "target_yaw_rate"
        if t is None:
            weights.append((0.0, 0.0, 1.0, 0.0))
            continue
        if not is_concrete(t):
            raise ValueError(f"{name} must be a concrete number (rad/s), not traced")
        v = check_real(name + " (rad/s)", t)
        weights.append((1.0, RATE_PENALTY, 0.0, v))
    vals = check_static_reals(("period", period, True), ("lr", lr, True), ("reg", reg, False),
                              ("rate_tol", rate_tol, True))  # fmt: skip
    for name, v, hi in (("ramp", ramp, 1.0), ("penalty_start", penalty_start, RATE_PENALTY),
                        ("lr_decay", lr_decay, 1.0)):  # fmt: skip
        if not is_concrete(v):
            raise ValueError(f"{name} must be a concrete number (static), not traced")
        vals[name] = check_real(name, v, 0, strict=True)
        if vals[name] > hi:
            raise ValueError(f"{name} must lie in (0, {hi}], got {v}")
    n_steps = check_steps_per_period(vals["period"], dt, 32)
    steps = check_int("steps", steps, 1)
    n_cycles = check_int("n_cycles", n_cycles, 1)
    newton_steps = check_int("newton_steps", newton_steps, 1)
    grid = check_int("grid (blend points per arm)", grid, 2)
    check_scalar_designs(arm, body, fluid)
    if base is None:
        K = check_int("K (harmonics)", K, 1)
        base = initial_coef(None, arm, K, vals["period"])
    else:
        K = check_fourier("base", base)
    m = check_int("m (samples per cycle)", m, 4 * K + 4)
    cfg = TurnConfig(
        vals["period"], n_steps, n_cycles, newton_steps,
        steps, vals["lr"], vals["reg"], m, grid, vals["ramp"], vals["penalty_start"],
        vals["lr_decay"],
    )  # fmt: skip
    dtype = jnp.result_type(base, arm.q_min, float)
    w = jnp.asarray(weights, dtype)
    out = _optimize_turns_jit(jnp.asarray(base, dtype), w, arm, body, fluid, cfg, vals["rate_tol"])
    return out if batch else jax.tree_util.tree_map(lambda x: x[0], out)


def max_yaw_rate(arm: ArmDesign | None = None, **kwargs) -> TurnResult:
    """The largest reachable yaw rate: :func:`optimize_turn` with ``target_yaw_rate=None``.

    Example:
        >>> from ojax.swim.selfprop_turn import max_yaw_rate
        >>> r = max_yaw_rate(K=1, steps=2, grid=2, dt=1 / 16, m=8)
        >>> bool(r.maximized), bool(r.yaw_rate > 0)
        (True, True)
    """
    return optimize_turn(arm, None, **kwargs)


__all__ = [
    "DEFAULT_TARGET",
    "LR_DECAY",
    "PENALTY_START",
    "RAMP",
    "RATE_PENALTY",
    "RATE_SCALE",
    "RATE_TOL",
    "TurnConfig",
    "TurnResult",
    "max_yaw_rate",
    "optimize_turn",
    "turn_objective",
    "turn_score",
    "turn_state",
]
