"""Self-propelled planar swimming: the robot moves under its paddles' drag (MODEL.md).

:func:`swim_simulate` runs the swimmer of :mod:`ojax.swim.selfprop_dyn` (a planar rigid
body, pose x, y, psi and body-frame velocity u, v, r, with two mirrored arms mounted as
in the MJCF, each running its own stroke): a start-up run from rest, then the cruising
state, the periodic orbit of the body-frame momentum over one stroke period. The orbit
is found by Newton's method on the one-period map (its 3 x 3 Jacobian by ``jax.jacfwd``),
from the state the start-up run ends in, and differentiated implicitly (a
``jax.custom_vjp``: one reverse pass through one period). Why not integrate until the
transient dies: the map contracts by a factor 0.4-0.5 per period for the default body
and the usual strokes, but 0.85-0.95 for slow strokes or heavier bodies (hundreds of
periods to 1e-5); Newton converges quadratically whatever the time constant.

Integration: classical Runge-Kutta 4 at a fixed step inside ``lax.scan``
(:func:`~ojax.swim.selfprop_dyn.run_period`); 128 steps per period by default
(MODEL.md gives the convergence table against a 4 times smaller step).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.design import ArmDesign, Array, Fluid
from ojax.mjx.rollout import gait_reference
from ojax.swim._checks import check_finite, check_int, check_real, is_concrete
from ojax.swim.body import G, SwimBody
from ojax.swim.selfprop_dyn import (
    internal_momentum,
    mass_matrix,
    run_period,
    solve3,
    velocity_from_momentum,
)
from ojax.swim.selfprop_kin import cycle_kinematics
from ojax.swim.trajectory import DEFAULT_PERIOD, JointTrajectory, n_harmonics

#: Default Runge-Kutta steps per stroke period (MODEL.md: the step-convergence table).
DEFAULT_STEPS = 128
#: Length (m) that turns a yaw rate into a speed in the periodicity residual.
RESIDUAL_LENGTH = 0.1


class SwimResult(NamedTuple):
    """Result of :func:`swim_simulate` (SI).

    The trajectory fields are the start-up run from rest; the cruise fields are the
    periodic steady state (one period, from the periodic orbit).

    Attributes:
        t: (T,) times of the start-up run, T = n_cycles * steps + 1 (s).
        pose: (T, 3) x, y (m), psi (rad) in the world frame, from 0.
        velocity: (T, 3) u, v (m/s), r (rad/s) in the body frame at the times ``t``
            (a sampled stroke's velocity jumps at its samples: the value after the jump,
            the last one before it). The robot starts at rest with no momentum: as the
            arms start moving at t = 0 the body recoils, so ``velocity[0]`` is that
            recoil (0 when the body is held fixed).
        cruise_speed: () mean surge u over the periodic cycle (m/s).
        sway_speed: () mean sway v over it (m/s).
        yaw_rate: () mean yaw rate over it (rad/s).
        cost_of_transport: () work per cycle / (M g x one cycle's surge distance);
            inf when the robot does not advance.
        work: () hydrodynamic work per cycle on the water, paddles and body (J).
        impulse: (2,) per-cycle impulse of the left and right paddle forces along the
            body's x axis (N s).
        cycle_velocity: (steps + 1, 3) u, v, r at the periodic cycle's step times, from
            its start to its end.
        residual: () |one-cycle change of (u, v, 0.1 m r)| on the orbit, relative to
            max(|(u, v, 0.1 m r)|, 1 mm/s).
        ok: () every state finite.
        converged: () ``ok`` and ``residual <= tol``: the steady state is reached.
    """

    t: Array
    pose: Array
    velocity: Array
    cruise_speed: Array
    sway_speed: Array
    yaw_rate: Array
    cost_of_transport: Array
    work: Array
    impulse: Array
    cycle_velocity: Array
    residual: Array
    ok: Array
    converged: Array


class SwimConfig(NamedTuple):
    """Static settings of one simulation (hashable; a ``jit`` static argument)."""

    period: float = DEFAULT_PERIOD
    steps: int = DEFAULT_STEPS
    n_cycles: int = 4
    newton_steps: int = 8
    fixed: bool = False
    kinds: tuple = ("fourier", "fourier")
    tol: float = 1e-4


def _residual(dnu, nu):
    """max |(du, dv, L dr)| / max(|(u, v, L r)|, 1 mm/s), L = :data:`RESIDUAL_LENGTH`."""
    sc = jnp.asarray([1.0, 1.0, RESIDUAL_LENGTH], nu.dtype)
    return jnp.max(jnp.abs(dnu * sc)) / jnp.maximum(jnp.max(jnp.abs(nu * sc)), 1e-3)


def _period_from(pi, kin, arm, body, fluid, cfg):
    """One period from momentum ``pi`` (pose and integrals from 0): (state (11,), nu (steps, 3))."""
    y0 = jnp.zeros(11, pi.dtype).at[3:6].set(pi)
    y1, (_, nus) = run_period(y0, kin, arm, body, fluid, cfg.period, cfg.fixed)
    return y1, nus


def _newton(guess, kin, arm, body, fluid, cfg):
    """Newton on Phi(pi) - pi = 0 from ``guess``, Phi the momentum after one period.

    Every iteration runs one period with ``jax.jacfwd`` in pi (3 tangents), so it has the
    period's outputs and their Jacobians at its iterate; ``cfg.newton_steps`` iterations
    (bounded), and the iterate with the smallest velocity residual wins (NaN never does).

    Returns:
        (pi, (state (11,), nu (steps, 3)) of the period from pi, their Jacobians in pi).
    """
    m0 = jax.tree_util.tree_map(lambda x: x[0, 0], kin.mass)
    A0 = mass_matrix(m0, body)
    eye = jnp.eye(3, dtype=guess.dtype)

    def period(z):
        out = _period_from(z, kin, arm, body, fluid, cfg)
        return out, out

    def step(carry, _):
        x, best, best_r = carry
        jac, out = jax.jacfwd(period, has_aux=True)(x)
        fx = out[0][3:6] - x
        r = _residual(solve3(A0, fx), solve3(A0, x - internal_momentum(m0, body)))
        better = r < best_r
        cand = (x, out, jac)
        best = jax.tree_util.tree_map(lambda a, b: jnp.where(better, a, b), cand, best)
        best_r = jnp.where(better, r, best_r)
        return (x - solve3(jac[0][3:6] - eye, fx), best, best_r), None

    shapes = jax.eval_shape(lambda z: jax.jacfwd(period, has_aux=True)(z), guess)
    nan = jax.tree_util.tree_map(lambda a: jnp.full(a.shape, jnp.nan, a.dtype), shapes)
    init = (guess, (guess, nan[1], nan[0]), jnp.asarray(jnp.inf, guess.dtype))
    (_, best, _), _ = jax.lax.scan(step, init, None, length=cfg.newton_steps)
    return best


@functools.partial(jax.custom_vjp, nondiff_argnums=(0,))
def _orbit(cfg, guess, kin, arm, body, fluid):
    """The periodic orbit: pi* = Phi(pi*) (3,) and the period run from it.

    Returns (pi*, state (11,) after the period, nu (steps, 3) at its step ends).
    Differentiated implicitly (backward pass): with cotangents (g_pi, g_state, g_nu),
    v = g_pi + (d state/d pi)^T g_state + (d nu/d pi)^T g_nu (the Jacobians come from the
    last Newton iteration), w = (I - J)^-T v with J = dPhi/dpi, and the parameters get the
    cotangents of one reverse pass through the period with g_state + w on its momentum.
    ``guess`` gets none (the orbit does not depend on it).
    """
    pi, out, _ = _newton(jax.lax.stop_gradient(guess), kin, arm, body, fluid, cfg)
    return (pi, *out)


def _orbit_fwd(cfg, guess, kin, arm, body, fluid):
    pi, out, jac = _newton(jax.lax.stop_gradient(guess), kin, arm, body, fluid, cfg)
    return (pi, *out), (pi, jac, guess, kin, arm, body, fluid)


def _orbit_bwd(cfg, res, g):
    pi, (J_state, J_nu), guess, kin, arm, body, fluid = res
    g_pi, g_state, g_nu = g
    v = g_pi + g_state @ J_state + jnp.einsum("sk,skj->j", g_nu, J_nu)
    eye = jnp.eye(3, dtype=pi.dtype)
    w = solve3(jnp.swapaxes(eye - J_state[3:6], -1, -2), v)
    _, vjp = jax.vjp(lambda k, a, b, f: _period_from(pi, k, a, b, f, cfg), kin, arm, body, fluid)
    return (jnp.zeros_like(guess), *vjp((g_state.at[3:6].add(w), g_nu)))


_orbit.defvjp(_orbit_fwd, _orbit_bwd)


def periodic_orbit(guess, kin, arm, body, fluid, cfg: SwimConfig):
    """The cruising state: the periodic orbit from a ``guess`` of its momentum (3,).

    Arguments:
        guess: a start for Newton (the momentum after a start-up run, or a nearby orbit's).
        kin: :func:`~ojax.swim.selfprop_kin.cycle_kinematics` of the strokes.
        cfg: uses ``period`` and ``newton_steps``.

    Returns:
        (pi* (3,), state (11,) after one period from it, nu (steps, 3) at the step starts,
        the relative periodicity residual); differentiable (implicitly) in everything
        but ``guess``.
    """
    pi, y1, nus = _orbit(cfg, guess, kin, arm, body, fluid)
    m0 = jax.tree_util.tree_map(lambda x: x[0, 0], kin.mass)
    A0 = mass_matrix(m0, body)
    nu_star = solve3(A0, pi - internal_momentum(m0, body))
    return pi, y1, nus, _residual(solve3(A0, y1[3:6] - pi), nu_star)


def startup_momentum(kin, arm, body, fluid, cfg: SwimConfig) -> Array:
    """The momentum (3,) after ``cfg.n_cycles`` periods from rest (a start for Newton)."""
    dt = jnp.result_type(kin.mass.sx)
    y = jnp.zeros(11, dt)

    def period(y, _):
        y0 = y.at[6:].set(0.0)
        return run_period(y0, kin, arm, body, fluid, cfg.period, cfg.fixed)[0], None

    return jax.lax.scan(period, y, None, length=cfg.n_cycles)[0][3:6]


def simulate_core(left, right, arm, body, fluid, cfg: SwimConfig) -> SwimResult:
    """The jit/vmap-able simulation (no validation); see :func:`swim_simulate`."""
    dt = jnp.result_type(left, right, arm.q_min, body.mass, fluid.rho, float)
    left, right = jnp.asarray(left, dt), jnp.asarray(right, dt)
    arm, body, fluid = (
        jax.tree_util.tree_map(lambda x: jnp.asarray(x, dt), o) for o in (arm, body, fluid)
    )
    kin = cycle_kinematics((left, right), cfg.kinds, arm, cfg.period, cfg.steps)
    zeros = jnp.zeros(11, dt)
    # from rest: the whole robot has no momentum, pi = 0, so the body recoils as the arms
    # start, nu(0+) = -A^-1 h(0) (held fixed: nu = 0 throughout)
    pi0 = jnp.zeros(3, dt)
    m_end = jax.tree_util.tree_map(lambda x: x[-1, -1], kin.mass)  # t = T, left limit

    def nu_end(y):
        if cfg.fixed:
            return jnp.zeros(3, dt)
        return velocity_from_momentum(y[3:6], m_end, body)

    def run(pi, y0=zeros):
        return run_period(
            y0.at[3:6].set(pi).at[6:].set(0.0), kin, arm, body, fluid, cfg.period, cfg.fixed
        )

    # the start-up run from rest: n_cycles periods, pose and momentum carried over
    yN, (poses, nus) = jax.lax.scan(
        lambda y, _: run(y[3:6], y), zeros.at[3:6].set(pi0), None, length=cfg.n_cycles
    )
    n = cfg.steps
    t = jnp.arange(cfg.n_cycles * n + 1, dtype=dt) * (cfg.period / n)
    pose = jnp.concatenate([jnp.zeros((1, 3), dt), poses.reshape(-1, 3)])
    velocity = jnp.concatenate([nus.reshape(-1, 3), nu_end(yN)[None]])

    if cfg.fixed:
        y1, cyc_nu = _period_from(pi0, kin, arm, body, fluid, cfg)
        res = jnp.zeros((), dt)
    else:
        _, y1, cyc_nu, res = periodic_orbit(yN[3:6], kin, arm, body, fluid, cfg)
    su, sv, W = y1[6], y1[7], y1[8]
    adv = su > 0
    cot = jnp.where(adv, W / (body.mass * G * jnp.where(adv, su, 1.0)), jnp.inf)
    ok = (
        jnp.all(jnp.isfinite(pose))
        & jnp.all(jnp.isfinite(velocity))
        & jnp.all(jnp.isfinite(y1))
        & jnp.all(jnp.isfinite(cyc_nu))
    )
    T = cfg.period
    return SwimResult(
        t=t,
        pose=pose,
        velocity=velocity,
        cruise_speed=su / T,
        sway_speed=sv / T,
        yaw_rate=y1[2] / T,
        cost_of_transport=cot,
        work=W,
        impulse=y1[9:11],
        cycle_velocity=jnp.concatenate([cyc_nu, nu_end(y1)[None]]),
        residual=res,
        ok=ok,
        converged=ok & (res <= cfg.tol),
    )


_simulate_jit = jax.jit(simulate_core, static_argnames=("cfg",))


def _stroke(name: str, stroke, arm: ArmDesign, period: float):
    """(array, kind, samples per period or None) of a stroke argument; checks it."""
    if isinstance(stroke, JointTrajectory) or (hasattr(stroke, "t") and hasattr(stroke, "q")):
        q = stroke.q
        shape = jnp.shape(q)
        if len(shape) != 2 or shape[1] != 3 or shape[0] < 2:
            raise ValueError(f"{name}.q must have shape (M >= 2, 3), got {shape}")
        check_finite(f"{name}.q", q, " of shape (M, 3)")
        if is_concrete(stroke.t) and jnp.shape(stroke.t) == shape[:1]:
            t = np.asarray(stroke.t, np.float64)
            step = period / shape[0]
            if not np.allclose(t, np.arange(shape[0]) * step, rtol=0, atol=1e-6 * period):
                raise ValueError(
                    f"{name}.t must be the periodic sample times j T / M of period T = "
                    f"{period} (as ojax.time_grid), got t[:3] = {t[:3]}"
                )
        elif jnp.shape(stroke.t) != shape[:1]:
            raise ValueError(f"{name}.t must have shape {shape[:1]}, got {jnp.shape(stroke.t)}")
        if is_concrete(q) and is_concrete(arm.q_min):
            qq = np.asarray(q, np.float64)
            lo, hi = np.asarray(arm.q_min, np.float64), np.asarray(arm.q_max, np.float64)
            if np.any(qq < lo - 1e-9) or np.any(qq > hi + 1e-9):
                raise ValueError(f"{name}.q must lie within [q_min, q_max] of the arm")
        return q, "samples", shape[0]
    check_fourier(name, stroke, "(2K+1, 3) Fourier coefficients or a JointTrajectory")
    return stroke, "fourier", None


def check_fourier(name: str, coef, what: str = "(2K+1, 3) Fourier coefficients") -> int:
    """The harmonics K of a stroke ``coef`` of (2K+1, 3) Fourier coefficients, finite where
    concrete; else a ValueError naming ``name`` (as ``what``)."""
    try:
        K = n_harmonics(coef)
    except ValueError:
        raise ValueError(f"{name} must be {what}, got shape {jnp.shape(coef)}") from None
    check_finite(name, coef, " (Fourier coefficients of shape (2K+1, 3))")
    return K


def validate_if_concrete(name, obj):
    leaves = jax.tree_util.tree_leaves(obj)
    if all(is_concrete(x) for x in leaves):
        try:
            obj.validate()
        except ValueError as e:
            raise ValueError(f"{name}: {e}") from None


def check_scalar_designs(arm: ArmDesign, body: SwimBody, fluid: Fluid) -> None:
    """One design each (scalar leaves), valid where concrete; ValueError naming the object."""
    if jnp.ndim(arm.a) != 0:
        raise ValueError(f"arm: scalar leaves expected (a has shape {jnp.shape(arm.a)})")
    for name, obj in (("arm", arm), ("body", body), ("fluid", fluid)):
        validate_if_concrete(name, obj)


def swim_simulate(
    left,
    right,
    arm: ArmDesign | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    *,
    period: float = DEFAULT_PERIOD,
    n_cycles: int = 4,
    dt: float | None = None,
    fixed: bool = False,
    newton_steps: int = 8,
    tol: float = 1e-4,
) -> SwimResult:
    """Simulate the self-propelled swimmer with a stroke per arm; cruise on the periodic orbit.

    Arguments:
        left, right: the strokes of the left and right arm: (2K+1, 3) Fourier coefficients
            as in :func:`ojax.evaluate_trajectory` (any K per arm), or a
            :class:`~ojax.JointTrajectory` whose ``q`` (M, 3) samples one period at
            ``t = j period / M`` (only ``q`` is read: linear in time between samples,
            as MJX plays a gait; :func:`gait_trajectory` makes one from an A* plan).
        arm: :class:`~ojax.ArmDesign` of both arms (scalar leaves); default ``ArmDesign()``.
        body: :class:`~ojax.SwimBody`; default ``SwimBody()``.
        fluid: :class:`~ojax.Fluid` (``rho``, ``C_d``); default ``Fluid()``.
        period: stroke period T (s), finite and > 0 (static).
        n_cycles: periods of the start-up run from rest (the returned trajectory, and the
            Newton start), an integer >= 1.
        dt: largest Runge-Kutta step (s), default ``period / 128``; the step used is
            ``period / steps``, ``steps`` the least multiple of every sampled stroke's M
            with ``period / steps <= dt``.
        fixed: hold the body fixed (nu = 0): ``impulse`` and ``work`` are then the
            fixed-body cycle integrals of :func:`ojax.cycle_metrics` of each arm.
        newton_steps: Newton iterations on the periodic orbit, an integer >= 1.
        tol: ``converged`` bound on the relative periodicity residual, finite and > 0.

    Returns:
        :class:`SwimResult`. Differentiable in reverse mode (``jax.grad``, ``jax.vjp``)
        with respect to the strokes, ``arm``, ``body`` and ``fluid``; the periodic orbit
        is differentiated implicitly (a ``jax.custom_vjp``), so forward mode
        (``jax.jvp``, ``jax.jacfwd``) is not defined. ``jit`` and ``vmap`` over any of
        the array arguments work.

    Raises:
        ValueError: naming the argument: a stroke of the wrong shape or with NaN / inf
            (when concrete), samples outside the joint range or not on the period's grid,
            ``period``, ``n_cycles``, ``dt``, ``newton_steps`` or ``tol`` out of range, or
            an ``arm``, ``body`` or ``fluid`` that fails its ``validate()`` (when concrete).

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> coef = jnp.zeros((3, 3)).at[1].set(1.0).at[2, 2].set(1.0)
        >>> r = ojax.swim_simulate(coef, coef, n_cycles=1, dt=1 / 32)
        >>> bool(r.converged), float(r.yaw_rate) == 0.0
        (True, True)
    """
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    period = check_real("period", period, 0, strict=True)
    if period is None:
        raise ValueError("period must be a concrete number (static), not traced")
    n_cycles = check_int("n_cycles", n_cycles, 1)
    newton_steps = check_int("newton_steps", newton_steps, 1)
    tol = check_real("tol", tol, 0, strict=True)
    if tol is None:
        raise ValueError("tol must be a concrete number (static), not traced")
    if dt is None:
        dt = period / DEFAULT_STEPS
    dt = check_real("dt", dt, 0, strict=True)
    if dt is None or dt > period:
        raise ValueError(f"dt must be a concrete number in (0, period = {period}] s, got {dt}")
    for name, obj in (("arm", arm), ("body", body), ("fluid", fluid)):
        validate_if_concrete(name, obj)
    (qL, kL, mL), (qR, kR, mR) = (
        _stroke(nm, s, arm, period) for nm, s in (("left", left), ("right", right))
    )
    unit = math.lcm(*(m for m in (mL, mR) if m is not None)) if (mL or mR) else 1
    steps = unit * max(1, math.ceil(period / (dt * unit) - 1e-9))
    cfg = SwimConfig(period, steps, n_cycles, newton_steps, bool(fixed), (kL, kR), tol)
    return _simulate_jit(qL, qR, arm, body, fluid, cfg)


def gait_trajectory(gait, m: int = 100, period: float = DEFAULT_PERIOD) -> JointTrajectory:
    """A gait as a :class:`~ojax.JointTrajectory` of ``m`` samples, timed as MJX plays it.

    The samples are :func:`ojax.mjx.gait_reference` (an A* ``GaitPlan`` or a closed joint
    path at constant joint-space speed; a ``JointTrajectory`` resampled in time), at
    ``t_j = j period / m``; ``qd`` is each interval's slope (the path is linear in time
    between samples), ``qdd`` zero.

    Arguments:
        gait: a ``GaitPlan`` of :func:`ojax.plan_gait` (``found``), a closed path (K, 3)
            (rad) or a ``JointTrajectory``.
        m: samples per period, an integer >= 2.
        period: T (s), finite and > 0.

    Returns:
        :class:`~ojax.JointTrajectory` with (m, 3) fields (float64 NumPy arrays).

    Example:
        >>> import ojax, numpy as np
        >>> path = np.array([[0.1, 0.1, 0.1], [0.9, 0.5, 0.2], [0.4, 1.0, 0.8]])
        >>> ojax.gait_trajectory(path, m=10).q.shape
        (10, 3)
    """
    m = check_int("m (samples per period)", m, 2)
    check_real("period", period, 0, strict=True)
    q = np.asarray(gait_reference(gait, m), np.float64)
    t = np.arange(m) * (period / m)
    qd = (np.roll(q, -1, axis=0) - q) * (m / period)
    return JointTrajectory(t, q, qd, np.zeros_like(q))


__all__ = [
    "DEFAULT_STEPS",
    "SwimConfig",
    "SwimResult",
    "gait_trajectory",
    "periodic_orbit",
    "simulate_core",
    "startup_momentum",
    "swim_simulate",
    "validate_if_concrete",
]
