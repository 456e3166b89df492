"""Gradient trajectory optimization of smooth periodic strokes (optax Adam, then L-BFGS).

Objective (maximized), for Fourier coefficients ``coef`` of :mod:`ojax.trajectory`:

    Phi(coef) = M(coef) / scale - reg * smoothness(coef),

with M the net forward impulse per cycle (``metric="impulse"``, N s, velocity-dependent
drag of :mod:`ojax.swim_dynamics`), the paper's constant-V net volume of water pushed
(``metric="paper"``, m^3), or, per unit of actuation effort, the impulse minus
``WORK_PRICE`` times the hydrodynamic work (``metric="effort"``, N s; the plain ratio
impulse / work is ill-posed: it grows without bound as the stroke slows down).
``smoothness`` is the normalized mean squared joint acceleration; it keeps the problem
bounded (the impulse grows with the square of the stroke frequency content, so without it
the optimum would run to the highest harmonic) and, through ``reg``, sets how many power
strokes the optimum makes per period (MODEL.md).

Optimizer: Adam first (robust far from the optimum, insensitive to the scale of the
coefficients), then L-BFGS with a zoom line search (optax.lbfgs) for fast local convergence
to a stationary point, which the co-design gradients (:mod:`ojax.codesign`) rely on. Both
phases run a fixed number of steps in ``lax.scan`` (bounded; jit- and vmap-able); the best
iterate seen (the initialization included) is returned, so the result is never worse than
its initialization.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim._checks import check_finite, check_int, check_real, is_concrete
from ojax.swim.paddle import CycleMetrics, cycle_metrics
from ojax.swim.seeds import gait_cycle_path, seed_path
from ojax.swim.trajectory import (
    DEFAULT_PERIOD,
    JointTrajectory,
    evaluate,
    fourier_basis,
    from_path,
    random_coef,
    time_grid,
    z_from_q,
)

METRICS = ("impulse", "paper", "effort")
#: Default objective scales: 1 mN s of impulse, 10 cm^3 of water, 1 N s / J.
DEFAULT_SCALE = {"impulse": 1e-3, "paper": 1e-5, "effort": 1e-3}
#: Price of hydrodynamic work in the "effort" metric (N s per J = s/m): 1 J of work costs
#: as much as 1 N s of impulse, i.e. work is valued at a 1 m/s stroke speed.
WORK_PRICE = 1.0
#: Default smoothness weight (Phi units): the smallest round value at which the optimum of
#: the default design makes one power stroke per period, like the A* cycle (at 1 it makes
#: two); MODEL.md gives the choice and its effect.
DEFAULT_REG = 5.0


class TrajOptConfig(NamedTuple):
    """Static settings of one optimization (hashable; a ``jit`` static argument)."""

    K: int = 3
    period: float = DEFAULT_PERIOD
    m: int = 64
    adam_steps: int = 200
    lbfgs_steps: int = 100
    lr: float = 0.05
    reg: float = DEFAULT_REG
    metric: str = "impulse"
    scale: float = 1e-3
    pinned: bool = False
    gtol: float = 1e-3
    linesearch_steps: int = 8


class Pin(NamedTuple):
    """Points the stroke must pass through exactly: q(0) = q_start and q(t_end) = q_end.

    Attributes:
        z_start: (3,) start point in the unconstrained space z (rad).
        z_end: (3,) end point in z (rad).
        t_end: time of the end point (s), in (0, T).
    """

    z_start: Array
    z_end: Array
    t_end: Array


class TrajOptResult(NamedTuple):
    """Result of :func:`optimize_gait`.

    Attributes:
        coef: (2K+1, 3) Fourier coefficients of the best stroke.
        trajectory: :class:`~ojax.JointTrajectory` of it on the m-point cycle grid.
        objective: Phi at ``coef``.
        init_objective: Phi at the (projected) initialization.
        history: (adam_steps + lbfgs_steps,) Phi of each iterate, in order.
        grad_norm: |dPhi/dcoef| at ``coef``.
        converged: grad_norm <= gtol and ``coef`` and ``objective`` finite; False for a
            non-finite initialization (possible only when it is traced, e.g. under
            ``jit``: a concrete one is rejected), whose fields are then NaN.
        metrics: :class:`~ojax.CycleMetrics` of ``coef``.
        init_metrics: :class:`~ojax.CycleMetrics` of the initialization.
    """

    coef: Array
    trajectory: JointTrajectory
    objective: Array
    init_objective: Array
    history: Array
    grad_norm: Array
    converged: Array
    metrics: CycleMetrics
    init_metrics: CycleMetrics


def make_pin(q_start: Array, q_end: Array, t_end: float, design: ArmDesign) -> Pin:
    """A :class:`Pin` from joint-space points (rad) in [q_min, q_max] and a time (s)."""
    return Pin(z_from_q(q_start, design), z_from_q(q_end, design), jnp.asarray(t_end))


def project(coef: Array, pin: Pin | None, period: float) -> Array:
    """Orthogonal projection of ``coef`` onto the affine set that satisfies ``pin``.

    Linear in ``coef`` (so gradients pass through it): coef - B^T (B B^T)^-1 (B coef - Z)
    with B the (2, 2K+1) basis at t = 0 and t = t_end. ``None`` is the identity.
    """
    if pin is None:
        return coef
    K = (coef.shape[-2] - 1) // 2
    t = jnp.stack([jnp.zeros_like(pin.t_end), pin.t_end]).astype(coef.dtype)
    B, _, _ = fourier_basis(t, K, period)  # (2, 2K+1)
    r = B @ coef - jnp.stack([pin.z_start, pin.z_end]).astype(coef.dtype)
    return coef - B.T @ jnp.linalg.solve(B @ B.T, r)


def metric_value(met: CycleMetrics, metric: str) -> Array:
    """The optimized quantity M of a :class:`CycleMetrics` (N s, m^3 or N s / J)."""
    if metric == "impulse":
        return met.impulse
    if metric == "paper":
        return met.paper_net
    if metric == "effort":  # J - price W: J ~ v^2, W ~ v^3, a finite optimal speed
        return met.impulse - WORK_PRICE * met.work
    raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")


def objective(coef, design, fluid, pin, cfg: TrajOptConfig):
    """Phi = M / scale - reg * smoothness, and the metrics (see module docstring)."""
    c = project(coef, pin, cfg.period)
    met = cycle_metrics(c, design, fluid, cfg.period, cfg.m)
    return metric_value(met, cfg.metric) / cfg.scale - cfg.reg * met.smoothness, met


def _phi(coef, design, fluid, pin, cfg):
    return objective(coef, design, fluid, pin, cfg)[0]


def _tree_norm(g):
    return jnp.sqrt(sum(jnp.sum(x**2) for x in jax.tree_util.tree_leaves(g)))


def optimize_core(coef0, design, fluid, pin, cfg: TrajOptConfig) -> TrajOptResult:
    """The jit/vmap-able optimizer (no validation); see :func:`optimize_gait`."""

    def loss(c):
        return -_phi(c, design, fluid, pin, cfg)

    vg = jax.value_and_grad(loss)
    coef0 = project(coef0, pin, cfg.period)
    best0 = (coef0, loss(coef0))

    def keep_best(best, c, v):
        better = v < best[1]  # NaN never wins
        return (jnp.where(better, c, best[0]), jnp.where(better, v, best[1]))

    adam = optax.adam(cfg.lr)

    def adam_step(carry, _):
        c, st, best = carry
        v, g = vg(c)
        best = keep_best(best, c, v)
        u, st = adam.update(g, st, c)
        return (optax.apply_updates(c, u), st, best), -v

    (c, _, best), h_adam = jax.lax.scan(
        adam_step, (coef0, adam.init(coef0), best0), None, length=cfg.adam_steps
    )
    lbfgs = optax.lbfgs(
        linesearch=optax.scale_by_zoom_linesearch(max_linesearch_steps=cfg.linesearch_steps)
    )
    vg_state = optax.value_and_grad_from_state(loss)

    def lbfgs_step(carry, _):
        c, st, best = carry
        v, g = vg_state(c, state=st)
        best = keep_best(best, c, v)
        u, st = lbfgs.update(g, st, c, value=v, grad=g, value_fn=loss)
        return (optax.apply_updates(c, u), st, best), -v

    (c, _, best), h_lbfgs = jax.lax.scan(
        lbfgs_step, (c, lbfgs.init(c), best), None, length=cfg.lbfgs_steps
    )
    best = keep_best(best, c, loss(c))
    coef = project(best[0], pin, cfg.period)
    (phi, met), g = jax.value_and_grad(
        lambda cc: objective(cc, design, fluid, pin, cfg), has_aux=True
    )(coef)
    gn = _tree_norm(g)
    t = time_grid(cfg.m, cfg.period, coef.dtype)
    _, met0 = objective(coef0, design, fluid, pin, cfg)
    return TrajOptResult(
        coef=coef,
        trajectory=evaluate(coef, t, design, cfg.period),
        objective=phi,
        init_objective=-best0[1],
        history=jnp.concatenate([h_adam, h_lbfgs]),
        grad_norm=gn,
        converged=(gn <= cfg.gtol) & jnp.isfinite(phi) & jnp.all(jnp.isfinite(coef)),
        metrics=met,
        init_metrics=met0,
    )


_optimize_jit = jax.jit(optimize_core, static_argnames=("cfg",))


@functools.partial(jax.jit, static_argnames=("cfg",))
def _optimize_batch(coef0, designs, fluid, pin, cfg):
    return jax.vmap(optimize_core, in_axes=(0, 0, None, None, None))(
        coef0, designs, fluid, pin, cfg
    )


def initial_coef(init, design: ArmDesign, K: int, period: float, key=None) -> Array:
    """Coefficients from an ``init`` of :func:`optimize_gait` (see there)."""
    dt = jnp.result_type(design.q_min, float)
    if init is None and key is not None:
        return random_coef(key, K, dtype=dt)
    if init is None:  # deterministic breaststroke seed through the paper's start/end points
        return from_path(seed_path(design), design, K, period)
    if hasattr(init, "cycle") and hasattr(init, "thrust"):  # an A* GaitPlan
        if is_concrete(init.found) and not bool(np.all(init.found)):
            raise ValueError("init: the GaitPlan has no cycle (its found is False)")
        return from_path(gait_cycle_path(init), design, K, period)
    try:
        arr = jnp.asarray(init, dtype=dt)
    except (TypeError, ValueError) as e:
        raise ValueError(f"init must be (2K+1, 3) coefficients or an (N, 3) path: {e}") from None
    if arr.ndim != 2 or arr.shape[-1] != 3:
        raise ValueError(f"init must be (2K+1, 3) coefficients or an (N, 3) path, got {arr.shape}")
    check_finite("init", init, " (coefficients or path)")
    if arr.shape[0] == 2 * K + 1:
        return arr
    if not is_concrete(arr):
        raise ValueError(f"init: a traced init must be {(2 * K + 1, 3)} coefficients, got a path")
    try:
        return from_path(np.asarray(arr), design, K, period)
    except ValueError as e:  # the path is bad: name the argument it came from
        raise ValueError(f"init (an (N, 3) path): {e}") from None


def _steps(steps) -> tuple[int, int]:
    """(adam, lbfgs) from ``steps``: a pair of integers >= 0 or a total >= 1 (2/3 Adam)."""
    if not isinstance(steps, tuple | list) and np.ndim(steps) != 1:
        total = check_int("steps", steps, 1)
        return total - total // 3, total // 3
    if len(steps) != 2:
        raise ValueError(f"steps must be a total or a pair (adam, lbfgs), got {steps!r}")
    adam, lbfgs = check_int("steps[0]", steps[0], 0), check_int("steps[1]", steps[1], 0)
    if adam + lbfgs < 1:
        raise ValueError(f"steps must be >= 0 with a positive sum, got {(adam, lbfgs)}")
    return adam, lbfgs


def make_config(
    K=3, period=DEFAULT_PERIOD, m=64, steps=(200, 100), lr=0.05, reg=DEFAULT_REG,
    metric="impulse", scale=None, pinned=False, gtol=1e-3,
) -> TrajOptConfig:  # fmt: skip
    """A validated :class:`TrajOptConfig`; ``steps`` is (adam, lbfgs) or a total (2/3 Adam).

    Valid ranges (a ValueError naming the argument otherwise): ``K`` an integer >= 1,
    ``m`` an integer >= 4K+4, ``steps`` integers >= 0 with a positive sum (Python or
    NumPy ints; bools and floats, even integral ones, are rejected), ``period``, ``lr``
    and ``scale`` finite and > 0, ``reg`` and ``gtol`` finite and >= 0, ``metric`` one
    of :data:`METRICS`. These are static (concrete Python or NumPy values).
    """
    if not isinstance(metric, str) or metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    K = check_int("K (harmonics)", K, 1)
    m = check_int("m (samples per cycle)", m, 4 * K + 4)
    adam, lbfgs = _steps(steps)
    reals = {}
    for name, v, low, strict in (
        ("period", period, 0, True), ("lr", lr, 0, True), ("reg", reg, 0, False),
        ("scale", DEFAULT_SCALE[metric] if scale is None else scale, 0, True),
        ("gtol", gtol, 0, False),
    ):  # fmt: skip
        if not is_concrete(v):
            raise ValueError(f"{name} must be a concrete number (static), not traced")
        reals[name] = check_real(name, v, low, strict=strict)
    return TrajOptConfig(
        K, reals["period"], m, adam, lbfgs, reals["lr"], reals["reg"], metric,
        reals["scale"], bool(pinned), reals["gtol"],
    )  # fmt: skip


def optimize_gait(
    design: ArmDesign,
    init=None,
    steps=(200, 100),
    *,
    fluid: Fluid | None = None,
    K: int = 3,
    period: float = DEFAULT_PERIOD,
    m: int = 64,
    lr: float = 0.05,
    reg: float = DEFAULT_REG,
    metric: str = "impulse",
    scale: float | None = None,
    pin: Pin | None = None,
    key=None,
    gtol: float = 1e-3,
) -> TrajOptResult:
    """Optimize a smooth periodic stroke of one arm (Adam, then L-BFGS).

    Arguments:
        design: an :class:`~ojax.ArmDesign` with scalar leaves (validated here).
        init: ``None`` (a random seed if ``key`` is given, else the deterministic seed loop
            :func:`ojax.trajopt_seed_path` through the paper's start and end
            points), finite (2K+1, 3) coefficients, a finite (N, 3) closed joint path
            (rad; fitted onto the basis at constant joint speed), or an A* ``GaitPlan``
            of :func:`ojax.plan_gait` whose ``found`` is True (its cycle, fitted the same
            way). Only coefficients may be traced (e.g. ``jit`` over ``init``); traced
            non-finite ones give ``converged=False`` (and NaN fields) instead of an error.
        steps: (adam_steps, lbfgs_steps), integers >= 0 with a positive sum, or a total
            (an integer >= 1).
        fluid: :class:`~ojax.Fluid`.
        K: Fourier harmonics per joint, an integer >= 1 (bools and floats, even
            integral ones, are rejected).
        period: stroke period T (s), finite and > 0.
        m: samples per cycle for the integrals, an integer >= 4K+4.
        lr: Adam learning rate (rad of z per step), finite and > 0.
        reg: weight of the smoothness regularizer, finite and >= 0.
        metric: "impulse" (velocity-dependent net impulse), "paper" (constant-V volume of
            water pushed) or "effort" (impulse minus :data:`WORK_PRICE` x hydrodynamic work).
        scale: divisor of the metric in Phi, finite and > 0 (default
            :data:`DEFAULT_SCALE`).
        pin: a :class:`Pin` (see :func:`make_pin`) to pass through fixed start/end points
            (finite points, ``t_end`` in (0, period); checked when concrete).
        key: ``jax.random`` key of a random seed (used only when ``init`` is None).
        gtol: gradient-norm tolerance of ``converged``, finite and >= 0.

    Returns:
        :class:`TrajOptResult`.

    Raises:
        ValueError: naming the argument, for any argument outside its valid range above
            (``K``, ``m``, ``steps``, ``period``, ``lr``, ``reg``, ``scale``, ``gtol`` are
            static and always checked; ``init`` and ``pin`` when concrete), or a design
            or fluid that fails its ``validate()``.

    Example:
        >>> import ojax
        >>> r = ojax.optimize_gait(ojax.ArmDesign(), steps=(20, 5), K=2, m=16)
        >>> bool(r.objective >= r.init_objective)
        True
    """
    fluid = Fluid() if fluid is None else fluid
    if jnp.ndim(design.a) != 0:
        raise ValueError(
            f"design: scalar leaves expected (a has shape {jnp.shape(design.a)}); "
            "use optimize_gait_batch for a batch of designs"
        )
    design.validate()
    fluid.validate()
    cfg = make_config(K, period, m, steps, lr, reg, metric, scale, pin is not None, gtol)
    _check_pin(pin, cfg.period)
    coef0 = initial_coef(init, design, cfg.K, cfg.period, key)
    if coef0.shape != (2 * cfg.K + 1, 3):
        raise ValueError(
            f"init coefficients must have shape {(2 * cfg.K + 1, 3)}, got {coef0.shape}"
        )
    return _optimize_jit(coef0, design, fluid, pin, cfg)


def _check_pin(pin: Pin | None, period: float) -> None:
    """Concrete pin fields: finite points and ``t_end`` in (0, period)."""
    if pin is None:
        return
    check_finite("pin.z_start", pin.z_start)
    check_finite("pin.z_end", pin.z_end)
    if not is_concrete(pin.t_end):
        return
    t = np.asarray(pin.t_end)
    if t.shape != () or not 0 < float(t) < period:
        raise ValueError(f"pin.t_end must lie in (0, period={period}), got {t}")


def optimize_gait_batch(
    designs: ArmDesign, init: Array, steps=(200, 100), *, fluid: Fluid | None = None, **kw
) -> TrajOptResult:
    """:func:`optimize_gait` for a batch of designs in one ``jax.vmap``-ed, jit-compiled call.

    Arguments:
        designs: an :class:`~ojax.ArmDesign` whose leaves have a leading batch axis B.
        init: (2K+1, 3) coefficients shared by all designs, or (B, 2K+1, 3).
        steps, fluid, **kw: as :func:`optimize_gait` (``pin`` is shared by all designs).

    Returns:
        :class:`TrajOptResult` with a leading axis B on every field.
    """
    fluid = Fluid() if fluid is None else fluid
    designs.validate()
    fluid.validate()
    pin = kw.pop("pin", None)
    cfg = make_config(steps=steps, pinned=pin is not None, **kw)
    if jnp.ndim(designs.a) != 1:
        raise ValueError(
            f"designs: leaves need one leading batch axis, a has shape {jnp.shape(designs.a)}"
        )
    B = jnp.shape(designs.a)[0]
    dt = jnp.result_type(designs.q_min, float)
    _check_pin(pin, cfg.period)
    check_finite("init", init, " (coefficients)")
    coef0 = jnp.asarray(init, dt)
    if coef0.shape == (2 * cfg.K + 1, 3):
        coef0 = jnp.broadcast_to(coef0, (B, *coef0.shape))
    if coef0.shape != (B, 2 * cfg.K + 1, 3):
        raise ValueError(
            f"init must be {(2 * cfg.K + 1, 3)} or {(B, 2 * cfg.K + 1, 3)}, got {coef0.shape}"
        )
    return _optimize_batch(coef0, designs, fluid, pin, cfg)
