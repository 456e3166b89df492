"""Co-design: gradients of the *optimal* stroke's value with respect to the arm design.

Let Phi(z, p) be the objective of :mod:`ojax.trajopt` (coefficients z, design p) and
z*(p) a local maximizer. z is unconstrained (the joint limits are built into the sin
reparametrization), so z* is a stationary point, grad_z Phi(z*, p) = 0, and:

* **Envelope theorem** (exact, one gradient): dPhi*/dp = dPhi/dp (z*, p). No Hessian and no
  unrolling; it only needs z* to be stationary, which L-BFGS delivers to ~1e-8 in float64.
* **Implicit function theorem** for any other quantity at the optimum, here the net
  impulse J(z*(p), p) itself (the regularizer makes J differ from Phi):
  dJ/dp = dJ/dp - (H^+ grad_z J)^T d(grad_z Phi)/dp, H = Hessian of Phi in z. The stroke's
  time-shift invariance makes H singular along one direction (grad_z J is orthogonal to
  it), so H^+ is the pseudo-inverse over the eigenvalues above a relative cutoff.

Differentiating the unrolled optimizer instead would cost memory proportional to the
number of steps and gives the derivative of the *truncated* iterate, not of the optimum.
Both gradients are checked against central finite differences of re-optimized results.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from ojax.design import ArmDesign, Array, Fluid
from ojax.swim.trajopt import (
    DEFAULT_REG,
    Pin,
    TrajOptConfig,
    _optimize_jit,
    make_config,
    metric_value,
    objective,
)

#: Design parameters of the co-design study: the tower geometry, the links and the plate.
DESIGN_FIELDS = ("a", "b", "L_s", "L_p", "plate_area")


class DesignGradient(NamedTuple):
    """Value and design gradients at an optimal stroke.

    Attributes:
        objective: Phi* (dimensionless, see :mod:`ojax.trajopt`).
        value: M(z*) (the metric itself, e.g. net impulse in N s).
        d_objective: dPhi*/dp as an :class:`~ojax.ArmDesign` of gradients (envelope theorem),
            per unit of each field (1/m, 1/m^2, 1/rad).
        d_value: dM(z*(p))/dp as an :class:`~ojax.ArmDesign` (implicit function theorem).
        hessian_rank: rank of the z-Hessian used by the pseudo-inverse.
    """

    objective: Array
    value: Array
    d_objective: ArmDesign
    d_value: ArmDesign
    hessian_rank: Array


@functools.partial(jax.jit, static_argnames=("cfg", "rcond"))
def design_gradient(
    coef: Array,
    design: ArmDesign,
    fluid: Fluid,
    cfg: TrajOptConfig,
    pin: Pin | None = None,
    rcond: float = 1e-6,
) -> DesignGradient:
    """Envelope and implicit-function gradients at an optimum ``coef`` of :func:`optimize_gait`.

    Arguments:
        coef: (2K+1, 3) a stationary point of Phi (e.g. ``optimize_gait(...).coef``).
        design: the :class:`~ojax.ArmDesign` it was optimized for.
        fluid: :class:`~ojax.Fluid`.
        cfg: the :class:`~ojax.trajopt.TrajOptConfig` of that optimization (``make_config``).
        pin: the same :class:`~ojax.trajopt.Pin`, if any.
        rcond: eigenvalues of H below ``rcond * max|eig|`` are treated as zero.

    Returns:
        :class:`DesignGradient`; gradients with respect to every leaf of the design (the
        co-design uses :data:`DESIGN_FIELDS`).

    Example:
        >>> import ojax
        >>> d = ojax.ArmDesign()
        >>> cfg = ojax.trajopt_config(K=2, m=16, steps=(20, 5))
        >>> r = ojax.optimize_gait(d, steps=(20, 5), K=2, m=16)
        >>> g = ojax.design_gradient(r.coef, d, ojax.Fluid(), cfg)
        >>> g.d_objective.plate_area.shape
        ()
    """

    def phi(c, d):
        return objective(c, d, fluid, pin, cfg)[0]

    def val(c, d):
        return metric_value(objective(c, d, fluid, pin, cfg)[1], cfg.metric)

    shape = coef.shape
    flat = coef.reshape(-1)

    def phi_flat(cf, d):
        return phi(cf.reshape(shape), d)

    H = jax.hessian(phi_flat)(flat, design)
    H = 0.5 * (H + H.T)
    gJ = jax.grad(lambda cf: val(cf.reshape(shape), design))(flat)
    lam, V = jnp.linalg.eigh(H)
    keep = jnp.abs(lam) > rcond * jnp.max(jnp.abs(lam))
    inv = jnp.where(keep, 1.0 / jnp.where(keep, lam, 1.0), 0.0)
    w = jax.lax.stop_gradient(V @ (inv * (V.T @ gJ)))

    def adj(d):  # J - w . grad_z Phi, differentiated in d with z fixed
        g = jax.grad(phi_flat)(flat, d)
        return val(coef, d) - jnp.dot(w, g)

    return DesignGradient(
        objective=phi(coef, design),
        value=val(coef, design),
        d_objective=jax.grad(lambda d: phi(coef, d))(design),
        d_value=jax.grad(adj)(design),
        hessian_rank=jnp.sum(keep),
    )


def reoptimize(coef, design, fluid, cfg: TrajOptConfig, pin=None, lbfgs_steps: int = 60):
    """Warm-started L-BFGS re-optimization (used by finite differences and the design loop)."""
    c2 = cfg._replace(adam_steps=0, lbfgs_steps=int(lbfgs_steps))
    return _optimize_jit(coef, design, fluid, pin, c2)


def finite_difference_check(
    coef, design, fluid, cfg: TrajOptConfig, fields=DESIGN_FIELDS, rel_step=1e-4, pin=None,
    lbfgs_steps: int = 60,
) -> dict:  # fmt: skip
    """Central differences of re-optimized Phi* and M* for each field.

    Returns ``{field: (dPhi*/dp, dM*/dp)}`` from (f(p + h) - f(p - h)) / 2h with
    h = rel_step * |p|, each side re-optimized from ``coef``. Run in float64.
    """
    out = {}
    for f in fields:
        p0 = getattr(design, f)
        h = rel_step * float(np.abs(p0))
        vals = []
        for s in (+1, -1):
            d = dataclasses.replace(design, **{f: p0 + s * h})
            r = reoptimize(coef, d, fluid, cfg, pin, lbfgs_steps)
            vals.append((float(r.objective), float(metric_value(r.metrics, cfg.metric))))
        out[f] = ((vals[0][0] - vals[1][0]) / (2 * h), (vals[0][1] - vals[1][1]) / (2 * h))
    return out


class DesignLoopResult(NamedTuple):
    """Result of :func:`improve_design`.

    Attributes:
        design: the improved :class:`~ojax.ArmDesign`.
        coef: its optimal stroke coefficients.
        history: (steps + 1,) Phi* along the loop (first = the starting design).
        value_history: (steps + 1,) metric M* (e.g. net impulse, N s) along the loop.
        designs: list of dicts of the optimized fields along the loop (SI).
    """

    design: ArmDesign
    coef: Array
    history: np.ndarray
    value_history: np.ndarray
    designs: list


def improve_design(
    design: ArmDesign,
    coef: Array,
    fluid: Fluid | None = None,
    cfg: TrajOptConfig | None = None,
    fields=("a", "b", "L_s", "L_p"),
    steps: int = 10,
    lr: float = 0.05,
    bounds: float = 0.5,
    lbfgs_steps: int = 40,
    progress: bool = False,
    budget: dict | None = None,
) -> DesignLoopResult:
    """Projected gradient ascent of the optimal Phi* over design fields (envelope gradients).

    Each step moves log p by ``lr * p dPhi*/dp / max|p dPhi*/dp|`` (a relative step of at
    most ``lr``), clips every field into ``[(1 - bounds) p0, (1 + bounds) p0]``, keeps the
    design feasible (``ArmDesign.validate``; an infeasible step is halved, at most 8 times) and
    re-optimizes the stroke warm-started. A step that does not improve Phi* is halved too.

    Arguments:
        design: the starting :class:`~ojax.ArmDesign` (scalar leaves).
        coef: an optimal stroke for it.
        fluid, cfg: as :func:`design_gradient` (default: :func:`make_config` ()).
        fields: the design fields to change (the plate area is excluded by default:
            the impulse is proportional to it, so it would simply run to its bound).
        steps: outer iterations.
        lr: largest relative change per step.
        bounds: relative box half-width around the starting design.
        lbfgs_steps: inner re-optimization steps.
        progress: show a tqdm bar.
        budget: optional linear budget ``{field: weight}`` kept at its starting value,
            sum_f w_f p_f = const (e.g. ``{"b": 3, "L_s": 2, "L_p": 1}``, a fixed nominal arm
            length): the step is projected onto the budget plane and, after clipping to the
            box, the budget is restored along the unclipped fields (a step that cannot be
            restored is halved).

    Returns:
        :class:`DesignLoopResult`.
    """
    fluid = Fluid() if fluid is None else fluid
    cfg = cfg or make_config(reg=DEFAULT_REG)
    p0 = {f: float(getattr(design, f)) for f in fields}
    r = reoptimize(coef, design, fluid, cfg, None, lbfgs_steps)
    coef, phi = r.coef, float(r.objective)
    hist, vhist = [phi], [float(metric_value(r.metrics, cfg.metric))]
    designs = [dict(p0)]
    it = range(steps)
    if progress:
        it = tqdm(it, desc="design loop")
    for _ in it:
        g = design_gradient(coef, design, fluid, cfg).d_objective
        rel = np.array([float(getattr(g, f)) * float(getattr(design, f)) for f in fields])
        if not np.all(np.isfinite(rel)) or np.max(np.abs(rel)) == 0:
            break
        direction = rel / np.max(np.abs(rel))
        cur = np.array([float(getattr(design, f)) for f in fields])
        lo = np.array([(1 - bounds) * p0[f] for f in fields])
        hi = np.array([(1 + bounds) * p0[f] for f in fields])
        if budget is not None:
            w = np.array([float(budget.get(f, 0.0)) for f in fields])
            target = float(w @ np.array([p0[f] for f in fields]))
            u = cur * direction  # p-space direction of the log step
            u = u - (u @ w) / (w @ w) * w
            if np.max(np.abs(u / cur)) == 0:
                break
            direction = (u / cur) / np.max(np.abs(u / cur))
        step = lr
        for _ in range(8):  # bounded backtracking
            if budget is None:
                vals = np.clip(cur * np.exp(step * direction), lo, hi)
            else:
                vals = _on_budget(np.clip(cur * (1 + step * direction), lo, hi), w, target, lo, hi)
                if vals is None:
                    step *= 0.5
                    continue
            new = {f: float(v) for f, v in zip(fields, vals, strict=True)}
            cand = dataclasses.replace(
                design, **{f: jnp.asarray(v, jnp.result_type(design.a)) for f, v in new.items()}
            )
            try:
                cand.validate()
            except ValueError:
                step *= 0.5
                continue
            rc = reoptimize(coef, cand, fluid, cfg, None, lbfgs_steps)
            if float(rc.objective) > phi:
                break
            step *= 0.5
        else:
            break
        if not float(rc.objective) > phi:
            break
        design, coef, phi = cand, rc.coef, float(rc.objective)
        hist.append(phi)
        vhist.append(float(metric_value(rc.metrics, cfg.metric)))
        designs.append(new)
    return DesignLoopResult(design, coef, np.array(hist), np.array(vhist), designs)


def _on_budget(p, w, target, lo, hi, rounds: int = 8):
    """Shift ``p`` along ``w`` (free coordinates only) until w . p = target within the box."""
    for _ in range(rounds):
        r = target - w @ p
        if abs(r) <= 1e-12 * max(1.0, abs(target)):
            return p
        free = ((r > 0) & (p < hi)) | ((r < 0) & (p > lo))
        wf = np.where(free, w, 0.0)
        if wf @ wf == 0:
            return None
        p = np.clip(p + r * wf / (wf @ wf), lo, hi)
    return p if abs(target - w @ p) <= 1e-9 * max(1.0, abs(target)) else None
