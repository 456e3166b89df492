"""The relaxation engines behind :func:`ojax.shortest_path`, behind one fixed point: dense
steps on growing boxes (:mod:`ojax.search._dense`), block-sparse steps
(:mod:`ojax.search._blocks`) and tiled GPU rounds (:mod:`ojax.search._tiled`), with the
batching rule that runs a ``vmap`` of searches as one batched relaxation (shared costs
loaded once) instead of a vmap of loops."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from ojax.search._blocks import pad_grid, relax_blocks
from ojax.search._dense import INNER, incoming, relax_dense
from ojax.search._tiled import relax_tiled

__all__ = ["fixed_point"]

DENSE = ("dense",)


def fixed_point(edge_cost, h, d0, goal, offsets, start=None, engine=DENSE):
    """Relax until no label that can still improve the goal changes (<= N + 1 rounds).

    One problem: edge_cost (K, *grid), h () or (*grid), d0 (*grid), goal (ndim,).
    ``engine``: static ``("blocks", block, chunk)`` (:func:`ojax.search._blocks.relax_blocks`),
    ``("tiled", options)`` (:class:`ojax.search._tiled.TiledOptions`,
    :func:`ojax.search._tiled.relax_tiled`) or ``("dense",)`` (dense steps,
    :func:`ojax.search._dense.relax_dense`, on growing boxes around ``start``).
    Batches: on the CPU with the block-sparse engine the members run one after the
    other (``lax.map``). With the tiled engine every batch (pairs, cost arrays, both)
    runs in one kernel per round. Otherwise, under ``vmap`` over start/goal pairs with
    shared costs the members are one trailing batch axis of the dense relaxation (each
    cost read once per step for all of them); other batchings use the ordinary ``vmap``
    of the one-problem solve.

    Returns the labels (upper bounds everywhere, exact at the goal), the steps run and
    the tight predecessors.
    """
    shape = d0.shape
    goal_flat = jnp.ravel_multi_index(tuple(goal), shape, mode="clip").astype(jnp.int32)
    blocks = engine[0] == "blocks"
    tiled = engine[0] == "tiled"

    def one(c, h, d0, gf, s):
        if tiled:
            g = jnp.stack(jnp.unravel_index(gf, shape)).astype(jnp.int32)
            valid = d0[tuple(s)] == 0
            return relax_tiled(c, h, s, g, shape, offsets, valid, engine[1])
        if blocks:
            _, block, chunk = engine
            g = jnp.stack(jnp.unravel_index(gf, shape)).astype(jnp.int32)
            cp = pad_grid(c, shape, offsets, block, jnp.inf)
            hp = h if h.ndim == 0 else pad_grid(h, shape, offsets, block, 0)
            valid = d0[tuple(s)] == 0
            return relax_blocks(cp, hp, s, g, shape, offsets, block, chunk, valid)
        return relax_dense(incoming(c, offsets), h, d0, gf, offsets, INNER, False, s)

    @jax.custom_batching.custom_vmap
    def solve(c, h, d0, gf, s):
        return one(c, h, d0, gf, s)

    @solve.def_vmap
    def _rule(axis_size, in_batched, c, h, d0, gf, s):
        c_b, h_b, d_b, g_b, _ = in_batched
        if blocks and jax.default_backend() == "cpu":
            # On the CPU one block-sparse search already fills the vector units; a vmapped
            # one would gather for all members and run to the slowest: one member after
            # the other instead, same results.
            args = (c, h, d0, gf, s)
            xs = tuple(a for a, b in zip(args, in_batched, strict=True) if b)

            def member(x):
                it = iter(x)
                return one(*(next(it) if b else a for a, b in zip(args, in_batched, strict=True)))

            return lax.map(member, xs), (True, True, True)
        if tiled:  # all members in one kernel per round (shared costs loaded once per tile)
            B = axis_size
            if h_b and h.ndim == 1:  # a scalar heuristic per member: use zero (admissible)
                h = jnp.zeros((), h.dtype)
            S = s if in_batched[4] else jnp.broadcast_to(s, (B, len(shape)))
            gfb = gf if g_b else jnp.broadcast_to(gf, (B,))
            G = jnp.stack(jnp.unravel_index(gfb, shape), -1).astype(jnp.int32)
            d0b = d0 if d_b else jnp.broadcast_to(d0, (B,) + d0.shape)
            valid = d0b[(jnp.arange(B),) + tuple(S.T)] == 0
            # pairs: a member loop in each tile's program; cost arrays: a work list of the
            # active (tile, member) items (the layouts of relax_tiled)
            out = relax_tiled(c, h, S, G, shape, offsets, valid, engine[1])
            return out, (True, True, True)
        if c_b:  # different costs per member: nothing to share
            axes = tuple(0 if b else None for b in in_batched)
            return jax.vmap(one, in_axes=axes)(c, h, d0, gf, s), (True, True, True)
        B = axis_size
        dT = jnp.moveaxis(d0 if d_b else jnp.broadcast_to(d0, (B,) + d0.shape), 0, -1)
        if h_b:
            hT = jnp.moveaxis(h, 0, -1)
        else:
            hT = h if h.ndim == 0 else h[..., None]
        gf = gf if g_b else jnp.broadcast_to(gf, (B,))
        d, r, p = relax_dense(incoming(c, offsets), hT, dT, gf, offsets, INNER, True)
        return (jnp.moveaxis(d, -1, 0), r, jnp.moveaxis(p, -1, 0)), (True, True, True)

    if start is None:  # the argmin of d0 (one start)
        start = jnp.stack(jnp.unravel_index(jnp.argmin(d0.reshape(-1)), shape))
    return solve(edge_cost, h, d0, goal_flat, jnp.asarray(start).astype(jnp.int32))
