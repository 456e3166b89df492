"""Co-design for the self-propelled swimmer: arm design and stroke jointly, for cruising speed.

The design fields (a, b, L_s, L_p, plate_area) live in a box (:data:`CODESIGN_BOX`, the
arm sweep's box of :data:`ojax.swim.arm_sweep.ARM_SWEEP_SCHEMA` with a narrowed to
[12, 16] mm and b to [15, 20] mm so that every design of it is feasible: Eq. 18 stays real
over the default joint range, b > sqrt(2) a sin((theta_int + q_max) / 2) = 0.87 a for
n = 4) and under the length envelope

    arm_length = 3 b + 2 L_s + L_p <= MAX_ARM_LENGTH = 110 mm,

the arm's nominal length (three towers of panel side b, two supporting links and the
paddle link; 97 mm by default) held to the paper's 110 mm robot length (its crawling
envelope, Fig. 5; MODEL.md: an assumption, the paper gives no swimming envelope).
theta_int and the joint range stay the default's.

:func:`codesign` maximizes the stroke objective of :func:`ojax.optimize_swim_stroke`
(speed: Phi = u / SPEED_SCALE - reg R, u the self-propelled cruising speed on the periodic
orbit, the same stroke on both arms) over the stroke's coefficients and the design,
by ``jax.grad`` through the periodic orbit: Adam on (coefficients, design in box units),
every design iterate projected back onto box and envelope (:func:`project_unit`).
:func:`codesign_sweep` evaluates a batch of random designs of the same box (``vmap``),
the designs outside the envelope masked, for a fixed stroke.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim._checks import (
    check_int,
    check_static_reals,
    check_steps_per_period,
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
from ojax.swim.selfprop_opt import SwimOptConfig, swim_objective
from ojax.swim.trajectory import DEFAULT_PERIOD, n_harmonics
from ojax.swim.trajopt import DEFAULT_REG

#: Design fields of the co-design, in the order of every (5,) array here.
CODESIGN_FIELDS = ("a", "b", "L_s", "L_p", "plate_area")
#: The design box (SI): (low, high) per field.
CODESIGN_BOX = {
    "a": (0.012, 0.016),
    "b": (0.015, 0.020),
    "L_s": (0.012, 0.020),
    "L_p": (0.010, 0.030),
    "plate_area": (4e-4, 1.6e-3),
}
#: The arm's nominal length 3 b + 2 L_s + L_p: weights of the fields.
LENGTH_WEIGHTS = (0.0, 3.0, 2.0, 1.0, 0.0)
#: The length envelope (m).
MAX_ARM_LENGTH = 0.110
#: Bisection steps of the projection onto the envelope.
PROJECTION_STEPS = 60
#: Speed objective weights of :func:`ojax.swim.selfprop_opt.swim_objective`.
_SPEED = (1.0, 0.0, 0.0, 1.0)


def _swim_config(cfg: SwimOptConfig) -> SwimConfig:
    return SwimConfig(cfg.period, cfg.steps, cfg.n_cycles, cfg.newton_steps, False)


def _box(dtype):
    lo = jnp.asarray([CODESIGN_BOX[f][0] for f in CODESIGN_FIELDS], dtype)
    hi = jnp.asarray([CODESIGN_BOX[f][1] for f in CODESIGN_FIELDS], dtype)
    return lo, hi


def arm_length(arm: ArmDesign) -> Array:
    """The arm's nominal length 3 b + 2 L_s + L_p (m).

    Example:
        >>> import ojax
        >>> round(float(arm_length(ojax.ArmDesign())), 4)
        0.097
    """
    return 3.0 * arm.b + 2.0 * arm.L_s + arm.L_p


def design_params(x: Array) -> Array:
    """SI design values (5,) (:data:`CODESIGN_FIELDS`) of box coordinates x in [0, 1]^5."""
    lo, hi = _box(jnp.result_type(x))
    return lo + (hi - lo) * x


def unit_params(p: Array) -> Array:
    """Box coordinates (5,) of SI design values p (the inverse of :func:`design_params`)."""
    lo, hi = _box(jnp.result_type(p, float))
    return (jnp.asarray(p) - lo) / (hi - lo)


def with_params(arm: ArmDesign, p: Array) -> ArmDesign:
    """``arm`` with the fields of :data:`CODESIGN_FIELDS` set to the values p (5,) (SI)."""
    return arm.replace(**{f: p[i] for i, f in enumerate(CODESIGN_FIELDS)})


def project_unit(x: Array) -> Array:
    """The Euclidean projection of box coordinates x (5,) onto box and length envelope.

    min |y - x| over y in [0, 1]^5 with c . y <= d (the envelope in box coordinates,
    c = w (hi - lo), d = MAX_ARM_LENGTH - w . lo): y = clip(x - lambda c, 0, 1), the
    multiplier lambda >= 0 by bisection (:data:`PROJECTION_STEPS` steps, bounded).
    """
    lo, hi = _box(x.dtype)
    w = jnp.asarray(LENGTH_WEIGHTS, x.dtype)
    c = w * (hi - lo)
    d = MAX_ARM_LENGTH - jnp.dot(w, lo)

    def g(lam):
        return jnp.dot(c, jnp.clip(x - lam * c, 0.0, 1.0)) - d

    lam_hi = (jnp.max(jnp.abs(x)) + 1.0) / jnp.min(jnp.where(c > 0, c, jnp.inf))

    def body(_, lh):
        lo_, hi_ = lh
        mid = 0.5 * (lo_ + hi_)
        over = g(mid) > 0
        return jnp.where(over, mid, lo_), jnp.where(over, hi_, mid)

    _, lam = jax.lax.fori_loop(0, PROJECTION_STEPS, body, (jnp.zeros_like(d), lam_hi))
    lam = jnp.where(g(0.0) <= 0, 0.0, lam)
    return jnp.clip(x - lam * c, 0.0, 1.0)


class CodesignResult(NamedTuple):
    """Result of :func:`codesign` (SI).

    Attributes:
        params: (5,) the best design's a, b, L_s, L_p (m), plate_area (m^2).
        coef: (2K+1, 3) its stroke (both arms).
        cruise_speed: () its cruising speed (m/s); init_speed: () the start's.
        arm_length: () 3 b + 2 L_s + L_p of the best design (m).
        objective: () Phi at the best iterate; init_objective: () at the start.
        history: (steps,) Phi of every iterate.
        converged: () everything finite, Phi >= the start's, the orbit converged and the
            design inside box and envelope.
    """

    params: Array
    coef: Array
    cruise_speed: Array
    init_speed: Array
    arm_length: Array
    objective: Array
    init_objective: Array
    history: Array
    converged: Array


def _codesign(coef0, x0, design_rate, arm, body, fluid, cfg: SwimOptConfig):
    """The jit-able optimizer; ``design_rate`` 0 freezes the design (a stroke-only run)."""
    weights = jnp.asarray(_SPEED, coef0.dtype)
    scfg = _swim_config(cfg)

    def arm_of(x):
        return with_params(arm, design_params(x))

    kin0 = cycle_kinematics((coef0, coef0), ("fourier",) * 2, arm_of(x0), cfg.period, cfg.steps)
    guess0 = jax.lax.stop_gradient(startup_momentum(kin0, arm_of(x0), body, fluid, scfg))

    def loss(z, guess):
        phi, aux = swim_objective(z[0], arm_of(z[1]), body, fluid, weights, guess, cfg)
        return -phi, aux

    vg = jax.value_and_grad(loss, has_aux=True)
    adam = optax.adam(cfg.lr)

    def step(carry, _):
        z, st, guess, best = carry
        (v, aux), g = vg(z, guess)
        better = v < best[1]  # NaN never wins
        best = jax.tree_util.tree_map(lambda a, b: jnp.where(better, a, b), (z, v, aux[1]), best)
        ok = jnp.all(jnp.isfinite(aux[0])) & (aux[3] <= scfg.tol)
        guess = jnp.where(ok, jax.lax.stop_gradient(aux[0]), guess)
        g = jax.tree_util.tree_map(lambda a: jnp.where(jnp.isfinite(a), a, 0.0), g)
        g = (g[0], design_rate * g[1])
        u, st = adam.update(g, st, z)
        z = optax.apply_updates(z, u)
        return ((z[0], project_unit(z[1])), st, guess, best), (-v, aux[1])

    z0 = (coef0, x0)
    inf = jnp.asarray(jnp.inf, coef0.dtype)
    init = (z0, adam.init(z0), guess0, (z0, inf, jnp.zeros((), coef0.dtype)))
    (_, _, _, (z, v, u)), (hist, speeds) = jax.lax.scan(step, init, None, length=cfg.adam_steps)
    p = design_params(z[1])
    length = arm_length(with_params(arm, p))
    inside = jnp.all((z[1] >= -1e-6) & (z[1] <= 1 + 1e-6)) & (length <= MAX_ARM_LENGTH * (1 + 1e-6))
    phi = -v
    return CodesignResult(
        params=p,
        coef=z[0],
        cruise_speed=u,
        init_speed=speeds[0],
        arm_length=length,
        objective=phi,
        init_objective=hist[0],
        history=hist,
        converged=jnp.isfinite(phi) & (phi >= hist[0]) & jnp.all(jnp.isfinite(z[0])) & inside,
    )


_codesign_jit = jax.jit(_codesign, static_argnames=("cfg",))


def _config(base, period, dt, steps, lr, reg, n_cycles, newton_steps, m):
    K = check_fourier("base", base)
    vals = check_static_reals(("period", period, True), ("lr", lr, True), ("reg", reg, False))
    return SwimOptConfig(
        K=K, period=vals["period"], steps=check_steps_per_period(vals["period"], dt, 32),
        n_cycles=check_int("n_cycles", n_cycles, 1),
        newton_steps=check_int("newton_steps", newton_steps, 1),
        adam_steps=check_int("steps", steps, 1), lbfgs_steps=0, lr=vals["lr"], reg=vals["reg"],
        m=check_int("m (samples per cycle)", m, 4 * K + 4),
    )  # fmt: skip


def _designs(arm, body, fluid):
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    check_scalar_designs(arm, body, fluid)
    return arm, body, fluid


def codesign(
    base,
    arm: ArmDesign | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    *,
    start=None,
    freeze_design: bool = False,
    steps: int = 60,
    lr: float = 0.02,
    reg: float = DEFAULT_REG,
    period: float = DEFAULT_PERIOD,
    dt: float | None = None,
    n_cycles: int = 2,
    newton_steps: int = 6,
    m: int = 32,
) -> CodesignResult:
    """Optimize arm design and stroke jointly for the self-propelled cruising speed.

    Arguments:
        base: (2K+1, 3) the starting stroke (both arms), e.g. the speed optimum of
            :func:`ojax.optimize_swim_stroke` for the default design.
        arm: the :class:`~ojax.ArmDesign` whose other fields (theta_int, joint range, n)
            every design keeps; default ``ArmDesign()``.
        body, fluid: :class:`~ojax.SwimBody`, :class:`~ojax.Fluid` (defaults).
        start: (5,) SI values of :data:`CODESIGN_FIELDS` to start from, inside the box and
            the envelope; default those of ``arm``.
        freeze_design: optimize the stroke only (the same compiled program).
        steps: Adam iterations, an integer >= 1; lr: its learning rate (coefficients and
            box coordinates), > 0; reg: the smoothness weight, >= 0.
        period: T (s), > 0; dt: Runge-Kutta step bound (s), default ``period / 32``.
        n_cycles, newton_steps: of each periodic orbit; m: smoothness samples, >= 4K+4.

    Returns:
        :class:`CodesignResult`.

    Raises:
        ValueError: naming the argument out of range (``base``, ``start``, ``steps``,
            ``lr``, ``reg``, ``period``, ``dt``, ``n_cycles``, ``newton_steps``, ``m``) or
            an ``arm``, ``body`` or ``fluid`` that fails its ``validate()``.

    Example:
        >>> import jax.numpy as jnp
        >>> from ojax.swim.selfprop_codesign import codesign, MAX_ARM_LENGTH
        >>> c = jnp.zeros((3, 3)).at[1].set(1.0).at[2, 2].set(1.0)
        >>> r = codesign(c, steps=2, dt=1 / 16, m=8, newton_steps=3)
        >>> bool(r.arm_length <= MAX_ARM_LENGTH), bool(r.objective >= r.init_objective)
        (True, True)
    """
    arm, body, fluid = _designs(arm, body, fluid)
    cfg = _config(base, period, dt, steps, lr, reg, n_cycles, newton_steps, m)
    dtype = jnp.result_type(base, arm.q_min, float)
    if start is None:
        start = [getattr(arm, f) for f in CODESIGN_FIELDS]
    p0 = np.asarray(start, np.float64)
    if p0.shape != (5,) or not np.all(np.isfinite(p0)):
        raise ValueError(f"start must be 5 finite SI values of {CODESIGN_FIELDS}, got {p0}")
    lo = np.array([CODESIGN_BOX[f][0] for f in CODESIGN_FIELDS])
    hi = np.array([CODESIGN_BOX[f][1] for f in CODESIGN_FIELDS])
    if np.any(p0 < lo * (1 - 1e-6)) or np.any(p0 > hi * (1 + 1e-6)):
        raise ValueError(f"start must lie in the box {CODESIGN_BOX}, got {p0.tolist()}")
    if float(np.dot(LENGTH_WEIGHTS, p0)) > MAX_ARM_LENGTH * (1 + 1e-6):
        raise ValueError(
            f"start: arm length 3 b + 2 L_s + L_p = {np.dot(LENGTH_WEIGHTS, p0):.4f} m exceeds "
            f"the envelope {MAX_ARM_LENGTH} m"
        )
    x0 = jnp.asarray(np.clip((p0 - lo) / (hi - lo), 0.0, 1.0), dtype)
    rate = jnp.asarray(0.0 if freeze_design else 1.0, dtype)
    return _codesign_jit(jnp.asarray(base, dtype), x0, rate, arm, body, fluid, cfg)


class CodesignSweep(NamedTuple):
    """Result of :func:`codesign_sweep` (SI).

    Attributes:
        params: (n, 5) the sampled designs (:data:`CODESIGN_FIELDS`).
        feasible: (n,) inside the length envelope (and the orbit converged).
        cruise_speed: (n,) cruising speed with the given stroke (m/s); 0 where infeasible.
        best: () index of the fastest feasible design.
    """

    params: Array
    feasible: Array
    cruise_speed: Array
    best: Array


def _sweep(coef, params, arm, body, fluid, cfg: SwimOptConfig):
    scfg = _swim_config(cfg)

    def one(p):
        a = with_params(arm, p)
        kin = cycle_kinematics((coef, coef), ("fourier",) * 2, a, cfg.period, cfg.steps)
        g = startup_momentum(kin, a, body, fluid, scfg)
        _, y1, _, res = periodic_orbit(g, kin, a, body, fluid, scfg)
        return y1[6] / cfg.period, res

    u, res = jax.vmap(one)(params)
    inside = jax.vmap(lambda p: arm_length(with_params(arm, p)))(params) <= MAX_ARM_LENGTH
    ok = inside & (res <= scfg.tol) & jnp.isfinite(u)
    u = jnp.where(ok, u, 0.0)
    return CodesignSweep(params, ok, u, jnp.argmax(jnp.where(ok, u, -jnp.inf)))


_sweep_jit = jax.jit(_sweep, static_argnames=("cfg",))


def codesign_sweep(
    base,
    n: int = 64,
    seed: int = 0,
    arm: ArmDesign | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    *,
    period: float = DEFAULT_PERIOD,
    dt: float | None = None,
    n_cycles: int = 2,
    newton_steps: int = 6,
) -> CodesignSweep:
    """Cruising speeds of n random designs of :data:`CODESIGN_BOX`, batched (``vmap``).

    Arguments:
        base: (2K+1, 3) the stroke every design runs (both arms).
        n: designs, an integer >= 1, drawn uniformly in the box (NumPy, ``seed``);
            those outside the length envelope are masked (``feasible`` False).
        arm, body, fluid, period, dt, n_cycles, newton_steps: as :func:`codesign`.

    Returns:
        :class:`CodesignSweep`.

    Example:
        >>> import jax.numpy as jnp
        >>> from ojax.swim.selfprop_codesign import codesign_sweep
        >>> c = jnp.zeros((3, 3)).at[1].set(1.0).at[2, 2].set(1.0)
        >>> codesign_sweep(c, n=2, dt=1 / 16, newton_steps=3).cruise_speed.shape
        (2,)
    """
    arm, body, fluid = _designs(arm, body, fluid)
    cfg = _config(base, period, dt, 1, 1.0, 0.0, n_cycles, newton_steps, 4 * n_harmonics(base) + 4)
    n = check_int("n (designs)", n, 1)
    seed = check_int("seed", seed, 0)
    lo = np.array([CODESIGN_BOX[f][0] for f in CODESIGN_FIELDS])
    hi = np.array([CODESIGN_BOX[f][1] for f in CODESIGN_FIELDS])
    p = lo + (hi - lo) * np.random.default_rng(seed).random((n, 5))
    dtype = jnp.result_type(base, arm.q_min, float)
    return _sweep_jit(jnp.asarray(base, dtype), jnp.asarray(p, dtype), arm, body, fluid, cfg)


__all__ = [
    "CODESIGN_BOX",
    "CODESIGN_FIELDS",
    "LENGTH_WEIGHTS",
    "MAX_ARM_LENGTH",
    "CodesignResult",
    "CodesignSweep",
    "arm_length",
    "codesign",
    "codesign_sweep",
    "design_params",
    "project_unit",
    "unit_params",
    "with_params",
]
