"""Block-sparse label correcting: the CPU engine of :func:`ojax.shortest_path`.

The grid is cut into blocks of ``block`` cells per axis (the last block of an axis is
padded with cells that have no edges). The labels and the outgoing costs live in
inf-padded arrays of the same layout (:func:`pad_grid`), so a block's incoming costs
``cin[k][v] = cost_k[v - o_k]`` are one window of move k's costs (no per-search
re-layout of the costs). A step relaxes only the *active* blocks, ``chunk`` blocks at a
time and the rest of the list ``chunk // 8`` at a time (gather the blocks' labels with a
halo of ``pad`` cells and one cost window per move, one fused min over the K moves,
scatter the new labels back):

    d[v] <- min(d[v], min_k d[v - o_k] + cin_k[v])        for v in an active block.

Activity is tracked per block and per side: a block is active at step t + 1 iff during
step t a label changed (and still matters, see below) in the block itself, or in the
layer of width ``pad`` of a neighbouring block that faces it, i.e. iff some edge into the
block starts at a changed label. All other blocks would recompute exactly the labels they
hold (their inputs are those they last used), so skipping them changes nothing: the
step count is that of the dense Jacobi iteration (the hop depth of the shortest-path
tree), the work is that of the cells near the wave front (about 13 full-grid passes for
a corner-to-corner search on a random 64^3 or 100^3 grid with 8^3 blocks, against the
hop depth, 78 and 121, for dense steps).

Exactness with pruning (``h`` an admissible heuristic, ``UB = d[goal]``): a change at
``u`` counts as activity only if ``d[u] + h[u] < UB``. When no block is active,
``d[goal]`` is the optimum: let v be the first node of an optimal path with a wrong label
and u its predecessor (exact, ``d[u] + h[u] <= opt``). If ``opt < UB`` then u's last
change counted (UB only decreases), so v's block was relaxed with u's final label in the
next step and ``d[v] <= d[u] + c(u, v)``, a contradiction. Chunks of one step run in
sequence and each reads the labels the previous ones wrote (a Gauss-Seidel order):
labels stay path costs (upper bounds), and a change's activity is always for the next
step, so the argument holds.

Everything is bounded: a step runs at most NB / chunk + 8 chunks and the search at
most N + 1 steps (after r steps every node whose shortest path has <= r hops is exact).
"""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ojax.search._grid import first_argmin, windows

__all__ = ["block_geometry", "pad_grid", "relax_blocks"]


def block_geometry(shape, offsets, block):
    """(pad, block shape, blocks per axis): static layout of :func:`relax_blocks`.

    A block is ``min(block, n)`` cells along an axis of n cells, and never thinner than
    the longest move along that axis (so an edge only reaches the adjacent block).
    """
    ndim = len(shape)
    pad = tuple(max(abs(int(o[a])) for o in offsets) for a in range(ndim))
    block = (block,) * ndim if np.ndim(block) == 0 else tuple(block)
    bs = tuple(max(p, min(int(w), n), 1) for n, p, w in zip(shape, pad, block, strict=True))
    nb = tuple(-(-n // b) for n, b in zip(shape, bs, strict=True))
    return pad, bs, nb


def from_blocks(xb: jax.Array, bs, nb, shape) -> jax.Array:
    """(NB, *bs) block-major values -> the (*shape) grid (block j at its coordinates
    ``unravel(j, nb) * bs``; the padding cells past ``shape`` are dropped)."""
    ndim = len(bs)
    x = xb.reshape(tuple(nb) + tuple(bs))
    perm = sum(([a, ndim + a] for a in range(ndim)), [])
    x = x.transpose(perm).reshape(tuple(m * b for m, b in zip(nb, bs, strict=True)))
    return x[tuple(slice(0, n) for n in shape)]


def pad_grid(x: jax.Array, shape, offsets, block: int, fill) -> jax.Array:
    """(*lead, *shape) -> (*lead, *padded): ``pad`` cells of ``fill`` before each axis
    and ``pad`` plus the block remainder after it (the layout of the labels)."""
    pad, bs, nb = block_geometry(shape, offsets, block)
    lead = x.ndim - len(shape)
    widths = [(0, 0)] * lead + [
        (p, m * b - n + p) for p, b, m, n in zip(pad, bs, nb, shape, strict=True)
    ]
    return jnp.pad(x, widths, constant_values=fill)


def _neighbour_table(nb) -> np.ndarray:
    """(NB, 3^ndim) flat index of the block at each displacement in {-1, 0, 1}^ndim
    (C order), NB where it leaves the grid of blocks."""
    ndim = len(nb)
    coords = np.stack(np.unravel_index(np.arange(math.prod(nb)), nb), -1)
    deltas = np.asarray(list(itertools.product((-1, 0, 1), repeat=ndim)))
    tgt = coords[:, None, :] + deltas[None]
    ok = np.all((tgt >= 0) & (tgt < np.asarray(nb)), -1)
    flat = np.ravel_multi_index(tuple(np.moveaxis(np.clip(tgt, 0, np.asarray(nb) - 1), -1, 0)), nb)
    return np.where(ok, flat, math.prod(nb)).astype(np.int32)


def _side_summary(ch: jax.Array, pad) -> jax.Array:
    """(C, *bs) bool -> (C, 3^ndim): per displacement delta, whether a True cell lies in
    the layer of width ``pad`` facing delta along every axis where delta != 0."""
    ndim = ch.ndim - 1
    x = ch
    for a in range(ndim):
        ax = 1 + a  # axes before it are already of length 3
        p = pad[a]
        n = x.shape[ax]
        lo = (
            jnp.any(lax.slice_in_dim(x, 0, p, axis=ax), axis=ax) if p else jnp.zeros_like(x.any(ax))
        )
        hi = (
            jnp.any(lax.slice_in_dim(x, n - p, n, axis=ax), axis=ax)
            if p
            else jnp.zeros_like(x.any(ax))
        )
        x = jnp.stack([lo, jnp.any(x, axis=ax), hi], axis=ax)
    return x.reshape(ch.shape[0], -1)


def _tiles(D: jax.Array, starts: jax.Array, tshape) -> jax.Array:
    """(C, *tshape) windows of D at the (C, ndim) int32 starts (a gather)."""
    ndim = D.ndim
    dnums = lax.GatherDimensionNumbers(
        offset_dims=tuple(range(1, ndim + 1)),
        collapsed_slice_dims=(),
        start_index_map=tuple(range(ndim)),
    )
    return lax.gather(
        D,
        starts,
        dnums,
        tuple(tshape),
        indices_are_sorted=True,
        mode=lax.GatherScatterMode.PROMISE_IN_BOUNDS,
    )


def _put(D: jax.Array, starts: jax.Array, upd: jax.Array) -> jax.Array:
    """Write the (C, *bs) blocks ``upd`` into D at the (C, ndim) starts (a scatter)."""
    ndim = D.ndim
    dnums = lax.ScatterDimensionNumbers(
        update_window_dims=tuple(range(1, ndim + 1)),
        inserted_window_dims=(),
        scatter_dims_to_operand_dims=tuple(range(ndim)),
    )
    return lax.scatter(
        D,
        starts,
        upd,
        dnums,
        indices_are_sorted=True,
        unique_indices=False,
        mode=lax.GatherScatterMode.PROMISE_IN_BOUNDS,
    )


def _block_min(tiles, cost, interior, wins):
    """(old labels, min(old, min_k tiles[wins[k]] + cost[k])), both (C, *bs)."""
    old = tiles[interior]
    best = old
    for k, w in enumerate(wins):
        best = jnp.minimum(best, tiles[w] + cost[k])
    return old, best


def relax_blocks(
    cost_p: jax.Array,
    h_p: jax.Array,
    start: jax.Array,
    goal: jax.Array,
    shape,
    offsets,
    block: int,
    chunk: int,
    valid_start: jax.Array,
):
    """Block-sparse label correcting for one problem (see the module docstring).

    Arguments:
        cost_p: (K, *padded) outgoing costs padded with inf by :func:`pad_grid`.
        h_p: () or (*padded) heuristic padded by :func:`pad_grid` (only used to prune
            activity).
        start, goal: (ndim,) int32 grid points (inside the grid).
        shape: static grid shape; offsets: static moves; block, chunk: static sizes.
        valid_start: () bool; False leaves every label inf.

    Returns:
        (labels (*shape), steps run () int32, tight predecessors (*shape) int8/int32
        with -1 where no finite candidate exists).
    """
    pad, bs, nb = block_geometry(shape, offsets, block)
    NB = math.prod(nb)
    C = max(1, min(int(chunk), NB))
    n_chunks = -(-NB // C)
    N = math.prod(shape)
    dtype = cost_p.dtype
    K = len(offsets)
    tshape = tuple(b + 2 * p for b, p in zip(bs, pad, strict=True))
    Dshape = tuple(m * b + 2 * p for m, b, p in zip(nb, bs, pad, strict=True))
    nbr = jnp.asarray(_neighbour_table(nb))
    bcoords = np.stack(np.unravel_index(np.arange(NB), nb), -1)
    origins = jnp.asarray(bcoords * np.asarray(bs), jnp.int32)  # tile starts in D
    pad_a = jnp.asarray(pad, jnp.int32)
    # the incoming cost of v by move k is the outgoing cost at v - o_k: in the padded
    # array, the block at tile start s reads its move-k costs at s + pad - o_k
    shift = [pad_a - jnp.asarray(o, jnp.int32) for o in offsets]
    goal_p = tuple(jnp.asarray(goal, jnp.int32) + pad_a)
    start = jnp.asarray(start, jnp.int32)

    D0 = jnp.full(Dshape, jnp.inf, dtype)
    D0 = D0.at[tuple(start + pad_a)].set(jnp.where(valid_start, 0.0, jnp.inf).astype(dtype))
    start_block = jnp.ravel_multi_index(tuple(start // jnp.asarray(bs, jnp.int32)), nb, mode="clip")
    active0 = (
        jnp.zeros(NB + 1, bool).at[nbr[start_block]].set(valid_start)[:NB]
    )  # the start's label "changed" at step 0: its block and all neighbours

    # static windows of a gathered tile: its block, and the sources of each move
    interior = (slice(None),) + tuple(slice(p, p + b) for p, b in zip(pad, bs, strict=True))
    wins = [(slice(None),) + w for w in windows(offsets, pad, bs)]

    def relax_chunk(at, carry, ids, ub, C):
        D, nxt = carry
        cid = lax.dynamic_slice_in_dim(ids, at, C)
        starts = origins[cid]
        tiles = _tiles(D, starts, tshape)
        # one gather per move (each fuses into the relaxation; one (K, C, ...) gather
        # would be materialized first, doubling the traffic of the costs)
        cost = [_tiles(cost_p[k], starts + shift[k], bs) for k in range(K)]
        old, new = _block_min(tiles, cost, interior, wins)
        hb = h_p if h_p.ndim == 0 else _tiles(h_p, starts + pad_a, bs)
        ch = (new < old) & (new + hb < ub)
        D = _put(D, starts + pad_a, new)
        marks = _side_summary(ch, pad)  # (C, 3^ndim)
        tgt = jnp.where(marks, nbr[cid], NB)  # NB: a spare slot for unmarked / outside
        nxt = nxt.at[tgt.reshape(-1)].set(True)
        return D, nxt

    # the remainder of a step's list (< C blocks) runs in chunks of Cs (less padding)
    Cs = max(1, C // 8)
    L = n_chunks * C + Cs

    def step(D, active, steps):
        A = jnp.sum(active, dtype=jnp.int32)
        ids = jnp.nonzero(active, size=L, fill_value=0)[0].astype(jnp.int32)
        # pad the list with its last member (same block, same values: harmless)
        ids = jnp.where(jnp.arange(L) < A, ids, ids[jnp.maximum(A - 1, 0)])
        ub = D[goal_p]
        carry = (D, jnp.zeros(NB + 1, bool))
        if n_chunks == 1:  # one gather for all active blocks, no loop
            D, nxt = relax_chunk(0, carry, ids, ub, C)
        else:
            full = A // C
            carry = lax.fori_loop(0, full, lambda i, c: relax_chunk(i * C, c, ids, ub, C), carry)
            base = full * C
            D, nxt = lax.fori_loop(
                0,
                (A - base + Cs - 1) // Cs,
                lambda i, c: relax_chunk(base + i * Cs, c, ids, ub, Cs),
                carry,
            )
        return D, nxt[:NB] & (A > 0), steps + (A > 0).astype(jnp.int32)

    def body(state):
        return step(*state)

    def cond(state):
        return jnp.any(state[1]) & (state[2] < N + 1)

    D, _, steps = lax.while_loop(cond, body, (D0, active0, jnp.int32(0)))

    # tight predecessors, block by block over the whole grid (one pass)
    tiles = _tiles(D, origins, tshape)
    cands = (tiles[w] + _tiles(cost_p[k], origins + shift[k], bs) for k, w in enumerate(wins))
    arg = first_argmin(cands, (NB,) + bs, dtype, K)
    pred = from_blocks(arg, bs, nb, shape)
    labels = D[tuple(slice(p, p + n) for p, n in zip(pad, shape, strict=True))]
    return labels, steps, pred
