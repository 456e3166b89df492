"""Gradient refinement (optax) of crawl designs, e.g. the best designs of a sweep.

Each design is reparametrized smoothly inside the sweep box, ``x = lo + (hi - lo)
sigmoid(u)``, so the box bounds always hold; the envelope (height, length), foot contact
and the beta bracket are soft constraints (quadratic penalties on the violation, with a
small safety margin). The stride gradient flows through the implicit-diff beta root of
:func:`ojax.body_state`. Every step is evaluated with the exact (unpenalized) feasibility
of :func:`ojax.crawl_objectives`, and the best feasible iterate of each design is kept.
"""

from __future__ import annotations

from functools import lru_cache, partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation, crawl_cycle, crawl_objectives
from ojax.crawl.geometry import MAX_HEIGHT, MAX_LENGTH, check_rear
from ojax.design import CrawlDesign


class Refinement(NamedTuple):
    """Result of :func:`refine_designs` (leading axis k = designs refined).

    Attributes:
        designs: best feasible iterate of each design (:class:`ojax.CrawlDesign`).
        stride0: stride of the starting designs (m), (k,).
        stride: stride of the refined designs (m), (k,).
        feasible: refined designs are feasible, (k,).
        history: (steps + 1, k) stride of each iterate (0 where infeasible).
    """

    designs: CrawlDesign
    stride0: np.ndarray
    stride: np.ndarray
    feasible: np.ndarray
    history: np.ndarray


def _to_u(x, lo, hi):
    span = hi - lo
    t = jnp.clip((x - lo) / jnp.where(span > 0, span, 1.0), 1e-4, 1 - 1e-4)
    return jnp.log(t) - jnp.log1p(-t)


def _from_u(u, lo, hi):
    return lo + (hi - lo) * jax.nn.sigmoid(u)


@lru_cache(maxsize=8)
def _functions(actuation: Actuation, margin, weight, lr, rear):
    """Jitted step / evaluation for one configuration (cached: compiled once per config)."""
    theta = actuation.profile()
    dT = actuation.dt
    opt = optax.adam(lr)

    def design_of(u, lo, hi):
        return jax.tree_util.tree_map(_from_u, u, lo, hi)

    def loss(u, lo, hi):
        d = design_of(u, lo, hi)
        c = crawl_cycle(theta, dT, d, rear=rear)
        mg = d.mass * 9.8
        f_min = jnp.minimum(c.F_R_front, c.F_R_rear).min()
        pen = (
            jax.nn.relu(c.height - (1 - margin) * MAX_HEIGHT) ** 2
            + jax.nn.relu(c.length - (1 - margin) * MAX_LENGTH) ** 2
            + (0.01 * jax.nn.relu(margin * mg - f_min)) ** 2
            # stay inside the model's own feasibility: body ends >= 1 mm above the ground,
            # beta 0.05 rad inside its bracket (legs within 90 deg of vertical)
            + jax.nn.relu(1e-3 - jnp.minimum(c.h_front, c.h_rear).min()) ** 2
            + (0.01 * jax.nn.relu(jnp.abs(c.beta) - (0.5 * jnp.pi - theta - 0.05)).max()) ** 2
        )
        not_conv = 1.0 - c.converged.astype(c.stride.dtype)
        return -c.stride + weight * pen + 0.01 * not_conv

    def evaluate1(u, lo, hi):
        return crawl_objectives(design_of(u, lo, hi), actuation, rear=rear)

    evaluate = jax.jit(jax.vmap(evaluate1, in_axes=(0, None, None)))

    @jax.jit
    def step(u, state, lo, hi):
        free = jax.tree_util.tree_map(lambda a, b: (b > a).astype(a.dtype), lo, hi)
        g = jax.vmap(jax.grad(loss), in_axes=(0, None, None))(u, lo, hi)
        g = jax.tree_util.tree_map(lambda gi, f: jnp.nan_to_num(gi) * f, g, free)
        upd, state = opt.update(g, state, u)
        u = optax.apply_updates(u, upd)
        return u, state, jax.vmap(evaluate1, in_axes=(0, None, None))(u, lo, hi)

    return opt, step, evaluate, jax.jit(design_of)


def refine_designs(
    designs: CrawlDesign,
    lo: CrawlDesign,
    hi: CrawlDesign,
    *,
    steps: int = 150,
    lr: float = 0.05,
    actuation: Actuation = DEFAULT_ACTUATION,
    margin: float = 0.005,
    weight: float = 1e5,
    rear: str = "mirror",
) -> Refinement:
    """Maximize the stride of each design by Adam, inside the box and the envelope.

    Arguments:
        designs: :class:`ojax.CrawlDesign` with leaves of shape (k,).
        lo, hi: box of the reparametrization (scalar leaves); fields with ``lo == hi``
            stay fixed.
        steps: optimizer steps (bounded loop).
        lr: Adam learning rate (in the unconstrained ``u`` space).
        actuation: :class:`ojax.crawl.Actuation`, as in :func:`ojax.crawl_objectives`.
        margin: relative safety margin on the envelope and contact penalties.
        weight: penalty weight (the penalties are squared violations in m, or N/100 for
            the contact force; stride is in m).
        rear: reading of Eqs. 15-16, ``"mirror"`` (default) or ``"printed"`` (see
            :func:`ojax.crawl.cog_offsets`).

    Returns:
        :class:`Refinement`.
    """
    if steps < 0:
        raise ValueError(f"steps must be >= 0 (valid range [0, inf)), got {steps}")
    a = actuation.validate()
    check_rear(rear)
    key = Actuation(float(a.theta0), float(a.theta1), int(a.n_half), float(a.period))
    opt, step, evaluate, design_of = _functions(key, float(margin), float(weight), float(lr), rear)
    lo_b = jax.tree_util.tree_map(jnp.asarray, lo)
    hi_b = jax.tree_util.tree_map(jnp.asarray, hi)
    u = jax.tree_util.tree_map(lambda x, a, b: _to_u(jnp.asarray(x), a, b), designs, lo_b, hi_b)
    state = opt.init(u)
    ev0 = evaluate(u, lo_b, hi_b)
    best_u, best_s = u, jnp.where(ev0.feasible, ev0.stride, -jnp.inf)
    hist = [np.asarray(ev0.stride)]
    for _ in range(int(steps)):
        u, state, ev = step(u, state, lo_b, hi_b)
        s = jnp.where(ev.feasible, ev.stride, -jnp.inf)
        better = s > best_s
        best_u = jax.tree_util.tree_map(partial(jnp.where, better), u, best_u)
        best_s = jnp.where(better, s, best_s)
        hist.append(np.asarray(ev.stride))
    best = design_of(best_u, lo_b, hi_b)
    ev = evaluate(best_u, lo_b, hi_b)
    return Refinement(
        designs=jax.tree_util.tree_map(np.asarray, best),
        stride0=np.asarray(ev0.stride),
        stride=np.asarray(ev.stride),
        feasible=np.asarray(ev.feasible),
        history=np.stack(hist),
    )
