"""Strokes optimized for the self-propelled swimmer: cruising speed, or cost of transport.

Both arms run the same smooth periodic stroke ``coef`` (:mod:`ojax.swim.trajectory`), so
the robot swims straight, and the objective (maximized) is evaluated through the whole
self-propelled model (:func:`ojax.swim_simulate`, its periodic orbit):

* ``objective="speed"``: Phi = u / SPEED_SCALE - reg R, u the cruising speed;
* ``objective="efficiency"``: Phi = -COT / COT_SCALE - SPEED_PENALTY (u / u_t - 1)^2
  - reg R, the cost of transport at the target speed u_t (a quadratic penalty holds the
  speed: without it the cost of transport falls to 0 as the stroke slows to rest).

R is the trajectory optimizer's smoothness (the normalized mean squared joint
acceleration, :func:`ojax.cycle_metrics`): as for the impulse, a stroke repeated k times
per period swims faster (u grows like k) while R grows like k^4, so it bounds the
problem. The optimizer is :func:`ojax.optimize_gait`'s: optax Adam, then L-BFGS with a
zoom line search, a fixed number of steps each in ``lax.scan`` (bounded), the best
iterate returned (never worse than the initialization). The objective's weights are
array leaves, so both objectives share one compiled program.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim._checks import (
    check_int,
    check_real,
    check_static_reals,
    check_steps_per_period,
)
from ojax.swim.body import G, SwimBody
from ojax.swim.selfprop import (
    SwimConfig,
    SwimResult,
    check_scalar_designs,
    periodic_orbit,
    simulate_core,
    startup_momentum,
)
from ojax.swim.selfprop_kin import cycle_kinematics
from ojax.swim.trajectory import (
    DEFAULT_PERIOD,
    JointTrajectory,
    evaluate,
    joint_center_radius,
    time_grid,
)
from ojax.swim.trajopt import DEFAULT_REG, initial_coef

OBJECTIVES = ("speed", "efficiency")
#: Divisor of the cruising speed in Phi (m/s).
SPEED_SCALE = 0.01
#: Divisor of the cost of transport in Phi (dimensionless).
COT_SCALE = 1e-3
#: Weight of the relative speed error (u / u_t - 1)^2 in the efficiency objective: the
#: optimum's speed then misses u_t by about 0.1 %.
SPEED_PENALTY = 1e4


class SwimOptConfig(NamedTuple):
    """Static settings of one self-propelled stroke optimization (a ``jit`` static)."""

    K: int = 3
    period: float = DEFAULT_PERIOD
    steps: int = 64
    n_cycles: int = 2
    newton_steps: int = 6
    adam_steps: int = 60
    lbfgs_steps: int = 20
    lr: float = 0.05
    reg: float = DEFAULT_REG
    m: int = 64
    gtol: float = 1e-3
    linesearch_steps: int = 8


class SwimOptResult(NamedTuple):
    """Result of :func:`optimize_swim_stroke`.

    Attributes:
        coef: (2K+1, 3) Fourier coefficients of the best stroke (both arms).
        trajectory: :class:`~ojax.JointTrajectory` of it on the m-point cycle grid.
        swim: :class:`~ojax.SwimResult` of it (the optimizer's step and cycles).
        objective: Phi at ``coef``; init_objective: Phi at the initialization.
        history: (adam_steps + lbfgs_steps,) Phi of each iterate, in order.
        grad_norm: |dPhi/dcoef| at ``coef``.
        converged: grad_norm <= gtol, ``coef`` and Phi finite, the swim converged.
    """

    coef: Array
    trajectory: JointTrajectory
    swim: SwimResult
    objective: Array
    init_objective: Array
    history: Array
    grad_norm: Array
    converged: Array


def smoothness(coef: Array, arm: ArmDesign, period: float, m: int) -> Array:
    """(T / 2 pi)^4 mean over m samples and the joints of (q_ddot / qr)^2 (dimensionless).

    The ``smoothness`` of :func:`ojax.cycle_metrics`, from the joint accelerations alone.
    """
    tr = evaluate(coef, time_grid(m, period, coef.dtype), arm, period)
    _, qr = joint_center_radius(arm)
    return jnp.mean((tr.qdd / qr) ** 2) * (period / (2 * jnp.pi)) ** 4


def _swim_config(cfg: SwimOptConfig) -> SwimConfig:
    return SwimConfig(cfg.period, cfg.steps, cfg.n_cycles, cfg.newton_steps, False)


def swim_objective(coef, arm, body, fluid, weights, guess, cfg: SwimOptConfig):
    """Phi of ``coef`` on both arms (see the module docstring), and its orbit.

    ``weights`` = (w_speed, w_cot, w_penalty, u_t): (1, 0, 0, 1) is the speed objective,
    (0, 1, SPEED_PENALTY, u_t) the efficiency one. The cruising state is the periodic
    orbit (:func:`~ojax.swim.selfprop.periodic_orbit`) from ``guess`` (3,), a nearby
    orbit's momentum; an orbit that is not reached (residual above the swimmer's ``tol``)
    scores -inf.

    Returns:
        (Phi, (pi*, cruising speed (m/s), cost of transport, residual)).
    """
    kin = cycle_kinematics((coef, coef), ("fourier", "fourier"), arm, cfg.period, cfg.steps)
    scfg = _swim_config(cfg)
    pi, y1, _, res = periodic_orbit(guess, kin, arm, body, fluid, scfg)
    u = y1[6] / cfg.period
    dist = jnp.maximum(y1[6], 1e-9)  # finite where the robot does not advance
    cot = y1[8] / (body.mass * G * dist)
    w_u, w_c, w_p, u_t = weights[0], weights[1], weights[2], weights[3]
    phi = (
        w_u * u / SPEED_SCALE
        - w_c * cot / COT_SCALE
        - w_p * (u / u_t - 1.0) ** 2
        - cfg.reg * smoothness(coef, arm, cfg.period, cfg.m)
    )
    phi = jnp.where(res <= scfg.tol, phi, -jnp.inf)
    return phi, (pi, u, cot, res)


def _optimize(coef0, arm, body, fluid, weights, cfg: SwimOptConfig) -> SwimOptResult:
    """The jit/vmap-able optimizer (no validation).

    Each iterate's orbit starts Newton from the previous iterate's (the first from a
    start-up run of ``cfg.n_cycles`` periods), and the best iterate's value and gradient
    are kept, so the compiled program holds one gradient per optimizer phase.
    """
    scfg = _swim_config(cfg)
    kin0 = cycle_kinematics((coef0, coef0), ("fourier",) * 2, arm, cfg.period, cfg.steps)
    guess0 = jax.lax.stop_gradient(startup_momentum(kin0, arm, body, fluid, scfg))

    def loss(c, guess):
        phi, aux = swim_objective(c, arm, body, fluid, weights, guess, cfg)
        return -phi, aux

    vg = jax.value_and_grad(loss, has_aux=True)

    def next_guess(guess, aux):
        pi = jax.lax.stop_gradient(aux[0])
        return jnp.where(jnp.all(jnp.isfinite(pi)) & (aux[3] <= scfg.tol), pi, guess)

    def keep_best(best, c, v, g):
        better = v < best[1]  # NaN never wins
        return jax.tree_util.tree_map(lambda a, b: jnp.where(better, a, b), (c, v, g), best)

    inf = jnp.asarray(jnp.inf, coef0.dtype)
    best = (coef0, inf, jnp.zeros_like(coef0))  # the first iteration evaluates coef0
    guess = guess0
    history = []
    c = coef0
    if cfg.adam_steps > 0:
        adam = optax.adam(cfg.lr)

        def adam_step(carry, _):
            c, st, best, guess = carry
            (v, aux), g = vg(c, guess)
            best = keep_best(best, c, v, g)
            u, st = adam.update(g, st, c)
            return (optax.apply_updates(c, u), st, best, next_guess(guess, aux)), -v

        (c, _, best, guess), h = jax.lax.scan(
            adam_step, (c, adam.init(c), best, guess), None, length=cfg.adam_steps
        )
        history.append(h)
    if cfg.lbfgs_steps > 0:
        lbfgs = optax.lbfgs(
            linesearch=optax.scale_by_zoom_linesearch(max_linesearch_steps=cfg.linesearch_steps)
        )

        def lbfgs_step(carry, _):
            c, st, best, guess = carry

            def value(cc):
                return loss(cc, guess)[0]

            v, g = optax.value_and_grad_from_state(value)(c, state=st)
            best = keep_best(best, c, v, g)
            u, st = lbfgs.update(g, st, c, value=v, grad=g, value_fn=value)
            return (optax.apply_updates(c, u), st, best, guess), -v

        (c, _, best, guess), h = jax.lax.scan(
            lbfgs_step, (c, lbfgs.init(c), best, guess), None, length=cfg.lbfgs_steps
        )
        history.append(h)
    coef, v, g = best
    gn = jnp.sqrt(jnp.sum(g**2))
    r = simulate_core(coef, coef, arm, body, fluid, scfg)
    phi = -v
    hist = jnp.concatenate(history)
    return SwimOptResult(
        coef=coef,
        trajectory=evaluate(coef, time_grid(cfg.m, cfg.period, coef.dtype), arm, cfg.period),
        swim=r,
        objective=phi,
        init_objective=hist[0],
        history=hist,
        grad_norm=gn,
        converged=(gn <= cfg.gtol) & jnp.isfinite(phi) & jnp.all(jnp.isfinite(coef)) & r.converged,
    )


_optimize_jit = jax.jit(_optimize, static_argnames=("cfg",))


def _steps(steps) -> tuple[int, int]:
    if isinstance(steps, tuple | list):
        if len(steps) != 2:
            raise ValueError(f"steps must be a pair (adam, lbfgs) or a total, got {steps!r}")
        a, b = check_int("steps[0]", steps[0], 0), check_int("steps[1]", steps[1], 0)
    else:
        total = check_int("steps", steps, 1)
        a, b = total - total // 3, total // 3
    if a + b < 1:
        raise ValueError(f"steps must be >= 0 with a positive sum, got {(a, b)}")
    return a, b


def optimize_swim_stroke(
    arm: ArmDesign | None = None,
    init=None,
    steps=(60, 20),
    *,
    objective: str = "speed",
    target_speed: float | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    K: int = 3,
    period: float = DEFAULT_PERIOD,
    reg: float = DEFAULT_REG,
    lr: float = 0.05,
    dt: float | None = None,
    n_cycles: int = 2,
    newton_steps: int = 6,
    m: int = 64,
    key=None,
    gtol: float = 1e-3,
) -> SwimOptResult:
    """Optimize a stroke (both arms) for the self-propelled swimmer; see the module docstring.

    Arguments:
        arm: :class:`~ojax.ArmDesign` (scalar leaves); default ``ArmDesign()``.
        init: as :func:`ojax.optimize_gait`'s: ``None`` (its deterministic seed loop, or a
            random seed with ``key``), (2K+1, 3) coefficients, a closed (N, 3) joint path
            or an A* ``GaitPlan``.
        steps: (adam_steps, lbfgs_steps), integers >= 0 with a positive sum, or a total.
        objective: ``"speed"`` (cruising speed) or ``"efficiency"`` (cost of transport at
            ``target_speed``).
        target_speed: u_t (m/s), finite and > 0; needed by ``"efficiency"`` only.
        body, fluid: :class:`~ojax.SwimBody`, :class:`~ojax.Fluid` (defaults).
        K: harmonics, an integer >= 1; period: T (s), > 0.
        reg: smoothness weight, finite and >= 0; lr: Adam's learning rate, > 0.
        dt: Runge-Kutta step bound (s), default ``period / 64``.
        n_cycles, newton_steps: of each simulation (:func:`ojax.swim_simulate`).
        m: samples of the smoothness and of the returned trajectory, an integer >= 4K+4.
        key: ``jax.random`` key of a random seed (with ``init=None``).
        gtol: gradient-norm tolerance of ``converged``, finite and >= 0.

    Returns:
        :class:`SwimOptResult`.

    Raises:
        ValueError: naming the argument that is out of range (``objective``,
            ``target_speed``, ``steps``, ``K``, ``m``, ``period``, ``reg``, ``lr``, ``dt``,
            ``n_cycles``, ``newton_steps``, ``gtol``, ``init``), or an ``arm``, ``body`` or
            ``fluid`` that fails its ``validate()``.

    Example:
        >>> import ojax
        >>> r = ojax.optimize_swim_stroke(steps=(2, 1), K=1, m=8, dt=1 / 16, newton_steps=3)
        >>> bool(r.objective >= r.init_objective)
        True
    """
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if objective == "efficiency":
        if target_speed is None:
            raise ValueError("target_speed (m/s) is needed by objective='efficiency'")
        target = check_real("target_speed", target_speed, 0, strict=True)
        if target is None:
            raise ValueError("target_speed must be a concrete number")
        weights = (0.0, 1.0, SPEED_PENALTY, target)
    else:
        weights = (1.0, 0.0, 0.0, 1.0)
    K = check_int("K (harmonics)", K, 1)
    m = check_int("m (samples per cycle)", m, 4 * K + 4)
    n_cycles = check_int("n_cycles", n_cycles, 1)
    newton_steps = check_int("newton_steps", newton_steps, 1)
    adam, lbfgs = _steps(steps)
    vals = check_static_reals(("period", period, True), ("reg", reg, False), ("lr", lr, True),
                              ("gtol", gtol, False))  # fmt: skip
    n_steps = check_steps_per_period(vals["period"], dt, 64)
    check_scalar_designs(arm, body, fluid)
    cfg = SwimOptConfig(
        K, vals["period"], n_steps, n_cycles, newton_steps, adam, lbfgs, vals["lr"],
        vals["reg"], m, vals["gtol"],
    )  # fmt: skip
    coef0 = initial_coef(init, arm, K, vals["period"], key)
    if coef0.shape != (2 * K + 1, 3):
        raise ValueError(f"init coefficients must have shape {(2 * K + 1, 3)}, got {coef0.shape}")
    dtype = jnp.result_type(coef0, arm.q_min, float)
    return _optimize_jit(coef0, arm, body, fluid, jnp.asarray(weights, dtype), cfg)


__all__ = [
    "COT_SCALE",
    "OBJECTIVES",
    "SPEED_PENALTY",
    "SPEED_SCALE",
    "SwimOptConfig",
    "SwimOptResult",
    "optimize_swim_stroke",
    "smoothness",
    "swim_objective",
]
