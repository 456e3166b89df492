"""The relaxation engines behind :func:`ojax.shortest_path`, behind one fixed point: dense
steps on growing boxes (:mod:`ojax._dense`), block-sparse steps (:mod:`ojax._blocks`) and
tiled GPU rounds (:mod:`ojax._tiled`), with the batching rule that runs a ``vmap`` of
searches as one batched relaxation (shared costs loaded once) instead of a vmap of loops."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from ojax._blocks import pad_grid, relax_blocks
from ojax._dense import _incoming, _relax
from ojax._tiled import _OPTION_DEFAULTS, _OPTIONS, relax_tiled, tiled_options

__all__ = ["_fixed_point"]

_TILED_DEFAULT = dict(zip(_OPTIONS, _OPTION_DEFAULTS, strict=True))  # the batch_* entries


def _fixed_point(edge_cost, h, d0, goal, offsets, inner, boxes=True, start=None, engine=None):
    """Relax until no label that can still improve the goal changes (<= N + 1 rounds).

    One problem: edge_cost (K, *grid), h () or (*grid), d0 (*grid), goal (ndim,).
    ``engine``: static ``("blocks", block, chunk, unroll, local)`` (:func:`ojax._blocks.relax_blocks`),
    ``("tiled", tile, local, unroll, num_warps, ...)`` (the options of
    :func:`ojax._tiled.tiled_options`, :func:`ojax._tiled.relax_tiled`) or None /
    ``("dense",)`` (dense steps, :func:`ojax._dense._relax`, growing boxes if ``boxes``).
    Batches: on the CPU with the block-sparse engine the members run one after the
    other (``lax.map``). With the tiled engine every batch (pairs, cost arrays, both)
    runs in one kernel per round, unfused unless ``batch_fused``. Otherwise, under
    ``vmap`` over start/goal pairs with shared costs the members are one trailing batch
    axis of the dense :func:`_relax` (each cost read once per step for all of them);
    other batchings use the ordinary ``vmap`` of the one-problem solve.

    Returns the labels (upper bounds everywhere, exact at the goal), the steps run and
    the tight predecessors.
    """
    shape = d0.shape
    goal_flat = jnp.ravel_multi_index(tuple(goal), shape, mode="clip").astype(jnp.int32)

    blocks = engine is not None and engine[0] == "blocks"
    tiled = engine is not None and engine[0] == "tiled"
    tiled_kw = tiled_options(engine) if tiled else {}
    batch_fused = tiled_kw.pop("batch_fused", _TILED_DEFAULT["batch_fused"])  # off: unfused batches
    batch_worklist = tiled_kw.pop("batch_worklist", _TILED_DEFAULT["batch_worklist"])  # None: costs
    batch_programs = tiled_kw.pop("batch_programs", _TILED_DEFAULT["batch_programs"])
    # rounds per host sync of unfused batches: each while-loop trip copies its predicate to
    # the host (about 42 us on an H100: a loop of 14 trivial trips took 0.74 ms against
    # 0.15 ms for one trivial executable); their rounds also have an XLA spread each
    batch_unroll = tiled_kw.pop("batch_unroll", _TILED_DEFAULT["batch_unroll"])

    def one(c, h, d0, gf, s):
        if tiled:
            g = jnp.stack(jnp.unravel_index(gf, shape)).astype(jnp.int32)
            valid = d0[tuple(s)] == 0
            return relax_tiled(c, h, s, g, shape, offsets, valid, **tiled_kw)
        if blocks:
            _, block, chunk, unroll, local = engine
            g = jnp.stack(jnp.unravel_index(gf, shape)).astype(jnp.int32)
            cp = pad_grid(c, shape, offsets, block, jnp.inf)
            hp = h if h.ndim == 0 else pad_grid(h, shape, offsets, block, 0)
            valid = d0[tuple(s)] == 0
            return relax_blocks(cp, hp, s, g, shape, offsets, block, chunk, valid, unroll, local)
        return _relax(_incoming(c, offsets), h, d0, gf, offsets, inner, False, boxes, s)

    @jax.custom_batching.custom_vmap
    def solve(c, h, d0, gf, s):
        return one(c, h, d0, gf, s)

    @solve.def_vmap
    def _rule(axis_size, in_batched, c, h, d0, gf, s):
        c_b, h_b, d_b, g_b, _ = in_batched
        if blocks and jax.default_backend() == "cpu":
            # On the CPU one block-sparse search already fills the vector units; a vmapped
            # one gathers for all members and runs to the slowest (0.27x the one-at-a-time
            # rate on the 2-core CPU for cost batches; the dense trailing-axis batch of
            # pairs 0.5-1.0x): one member after the other instead, same results.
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
            # Batches run unfused (XLA spreads the flags between rounds): on an H100, 64
            # pairs took 33.5 ms with a member loop in each tile's program against 51.5 ms
            # fused (one program per tile and member; its idle programs still read 27 flag
            # words each), and 64 cost arrays 49.9 against 56.9 ms (BENCHMARKS.md, 2 rounds
            # per host sync, as here). Cost arrays go on a work list of the active (tile,
            # member) items: 42.8 against 47.2 ms with one program per tile and member on
            # another H100; pairs keep the member loop there (30.9 against 33.1 ms).
            kw = tiled_kw if batch_fused else {**tiled_kw, "fused": False, "unroll": batch_unroll}
            worklist = c_b if batch_worklist is None else batch_worklist
            if worklist and not batch_fused:
                kw.update(worklist=True, programs=batch_programs)
            out = relax_tiled(c, h, S, G, shape, offsets, valid, **kw)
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
        d, r, p = _relax(_incoming(c, offsets), hT, dT, gf, offsets, inner, True)
        return (jnp.moveaxis(d, -1, 0), r, jnp.moveaxis(p, -1, 0)), (True, True, True)

    if start is None:  # the argmin of d0 (one start); unused without boxes
        start = (
            jnp.stack(jnp.unravel_index(jnp.argmin(d0.reshape(-1)), shape))
            if boxes or blocks or tiled
            else jnp.zeros(len(shape), jnp.int32)
        )
    return solve(edge_cost, h, d0, goal_flat, jnp.asarray(start).astype(jnp.int32))
