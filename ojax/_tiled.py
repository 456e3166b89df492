"""Tiled label correcting in one GPU kernel per round (Pallas/Triton): the accelerator
engine of :func:`ojax.shortest_path` for one problem on a 3-D grid with unit moves.

The grid is cut into tiles of ``tile`` cells (powers of two). A *round* is one kernel
launch over all tiles; a tile that is not active returns at once, an active one loads its
incoming costs once (``cin_k[v] = cost_k[v - o_k]``, K windows of the padded outgoing
costs) and runs ``local`` Gauss-Seidel sweeps over its cells,

    d[v] <- min(d[v], min_k d[v - o_k] + cin_k[v]),

reading the labels where they are (its own, written by the previous sweep after a block
barrier, and its neighbours', which other tiles may be writing during the same round).
So the costs travel from memory once per round and tile, not once per step, and the
labels of a sweep come from the on-chip caches.

Exactness. Every label ever written is ``min`` of labels that are path costs, so labels
stay upper bounds that only decrease (a cell is written by its own tile only, and only
where it decreases). A round writes, per tile, one flag per side (the 3^3 displacements
delta): whether a label changed (and still matters, below) in the layer of the tile that
faces delta. The next round's active tiles are those that a flagged side faces (and the
flagged tiles themselves). Invariant: at the end of a round every edge into a tile that
the next round leaves inactive is satisfied (``d[v] <= d[u] + c``), for the edges that
matter. If the tile ran, nothing changed in it or its neighbours during the round, so its
last sweep read final values; if it did not run, the invariant held before and no label
that enters it changed. With an admissible heuristic ``h`` and ``UB = d[goal]`` a change
counts only where ``d + h < UB`` (the A* pruning argument of :mod:`ojax._blocks`). So a
round in which no tile changed ends at the optimum at the goal. Rounds are bounded by the
node count (a round does at least the work of one Jacobi step).

Only for unit moves (``|o| <= 1`` per axis) in 3-D, float32 or float64; other problems
use :mod:`ojax._blocks` or :mod:`ojax._dense`. On the CPU the kernel runs in Pallas's
interpreter (tests only: slow).
"""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
from jax import lax
from jax.experimental import pallas as pl

from ojax._dense import _first_argmin, _shift, _windows
from ojax.design import Array

__all__ = ["relax_tiled", "supports_tiled", "tile_geometry"]

_SIDES = list(itertools.product((-1, 0, 1), repeat=3))  # displacement of each side flag


def supports_tiled(shape, offsets) -> bool:
    """Whether :func:`relax_tiled` handles this grid: 3-D and every move within one cell."""
    return len(shape) == 3 and all(max(abs(int(v)) for v in o) <= 1 for o in offsets)


def _pow2_at_most(t: int, n: int) -> int:
    """The tile length along an axis of n cells: t, or the power of two >= n if smaller."""
    return min(int(t), 1 << max(0, math.ceil(math.log2(max(n, 1)))))


def tile_geometry(shape, tile):
    """(tile shape, tiles per axis, padded label shape) of :func:`relax_tiled`."""
    ts = tuple(_pow2_at_most(t, n) for t, n in zip(tile, shape, strict=True))
    nt = tuple(-(-n // t) for n, t in zip(shape, ts, strict=True))
    Dshape = tuple(m * t + 2 for m, t in zip(nt, ts, strict=True))
    return ts, nt, Dshape


def _pad(x: Array, shape, ts, nt, fill) -> Array:
    """(*lead, *shape) -> (*lead, *Dshape): one cell of ``fill`` before each axis, the
    tile remainder and one cell after it."""
    lead = x.ndim - 3
    widths = [(0, 0)] * lead + [(1, m * t - n + 1) for n, t, m in zip(shape, ts, nt, strict=True)]
    return jnp.pad(x, widths, constant_values=fill)


def _reduce_sides(ch: Array, ts) -> list:
    """27 int32 scalars: max of ``ch`` (TX, TY, TZ) over the layer facing each side of
    :data:`_SIDES` (the whole tile along axes where the displacement is 0)."""

    def three(x, a):  # (lo layer, all, hi layer) reductions over the leading axis
        i = lax.broadcasted_iota(jnp.int32, x.shape, 0)
        zero = jnp.zeros_like(x)
        return (
            jnp.max(jnp.where(i == 0, x, zero), axis=0),
            jnp.max(x, axis=0),
            jnp.max(jnp.where(i == ts[a] - 1, x, zero), axis=0),
        )

    out = []
    for rx in three(ch, 0):
        for ry in three(rx, 1):
            out.extend(three(ry, 2))
    return out  # C order over (dx, dy, dz) in (-1, 0, 1)^3, as _SIDES


def _round_kernel(offsets, ts, shape, local, has_h, barrier, B, h_per_member=False):
    """The kernel of one round (see the module docstring), for static moves and tiles, and
    B members (start/goal pairs) that share the costs: a tile's costs are loaded once,
    then each member active in the tile runs its sweeps."""
    from jax.experimental.pallas import triton as plt  # masked store, block barrier

    TX, TY, TZ = ts
    X, Y, Z = shape

    def each_member(fn):  # fn(b) for b < B (a loop inside the kernel when B > 1)
        if B == 1:
            fn(0)
        else:
            lax.fori_loop(0, B, lambda b, c: (fn(b), c)[1], 0)

    def kernel(*refs):
        if has_h:
            any_ref, act_ref, goal_ref, cost_ref, h_ref, _, D, F = refs
        else:
            any_ref, act_ref, goal_ref, cost_ref, _, D, F = refs
        i, j, l = pl.program_id(0), pl.program_id(1), pl.program_id(2)
        x0, y0, z0 = i * TX, j * TY, l * TZ  # tile origin (grid coordinates)

        def win(ref, lead, dx, dy, dz):  # the tile's window shifted by (dx, dy, dz)
            return ref[
                lead + (pl.ds(x0 + 1 + dx, TX), pl.ds(y0 + 1 + dy, TY), pl.ds(z0 + 1 + dz, TZ))
            ]

        def zero_flags(b):
            for s in range(len(_SIDES)):
                F[b, i, j, l, s] = jnp.int32(0)

        def member(b, cin, inside):
            b = jnp.asarray(b, jnp.int32)  # a traced index (the store's view needs one)

            @pl.when(act_ref[b, i, j, l] != 0)
            def _run():
                hb = (b,) if h_per_member else (0,)
                hh = win(h_ref, hb, 0, 0, 0) if has_h else 0
                ub = D[b, goal_ref[b, 0], goal_ref[b, 1], goal_ref[b, 2]]
                ch = jnp.zeros(ts, jnp.int32)
                for _ in range(local):
                    old = win(D, (b,), 0, 0, 0)
                    best = old
                    for k, o in enumerate(offsets):  # source v - o_k of move k into v
                        best = jnp.minimum(best, win(D, (b,), -o[0], -o[1], -o[2]) + cin[k])
                    dec = inside & (best < old)
                    at = (b, pl.ds(x0 + 1, TX), pl.ds(y0 + 1, TY), pl.ds(z0 + 1, TZ))
                    plt.store(D.at[at], best, mask=dec)
                    ch = jnp.maximum(ch, (dec & (best + hh < ub)).astype(jnp.int32))
                    if barrier:  # the next sweep reads this one's labels (whole tile)
                        plt.debug_barrier()
                for s, v in enumerate(_reduce_sides(ch, ts)):
                    F[b, i, j, l, s] = v

            @pl.when(act_ref[b, i, j, l] == 0)
            def _idle():
                zero_flags(b)

        @pl.when(any_ref[i, j, l] != 0)
        def _tile():
            xs = x0 + lax.broadcasted_iota(jnp.int32, ts, 0)
            ys = y0 + lax.broadcasted_iota(jnp.int32, ts, 1)
            zs = z0 + lax.broadcasted_iota(jnp.int32, ts, 2)
            inside = (xs < X) & (ys < Y) & (zs < Z)
            # incoming cost of v by move k: the outgoing cost at v - o_k, loaded once
            cin = [win(cost_ref, (k,), -o[0], -o[1], -o[2]) for k, o in enumerate(offsets)]
            each_member(lambda b: member(b, cin, inside))

        @pl.when(any_ref[i, j, l] == 0)
        def _skip():
            each_member(zero_flags)

    return kernel


def _spread(F: Array) -> Array:
    """([B,] nx, ny, nz, 27) side flags -> ([B,] nx, ny, nz) int32 activity of the next
    round: act[t] = OR over sides s of F[t - delta_s, s]."""
    lead = (0,) * (F.ndim - 4)
    act = jnp.zeros(F.shape[:-1], jnp.int32)
    for s, delta in enumerate(_SIDES):
        act = jnp.maximum(act, _shift(F[..., s], lead + delta, 0))
    return act


def relax_tiled(
    cost: Array,
    h: Array,
    start: Array,
    goal: Array,
    shape,
    offsets,
    valid_start: Array,
    tile=(4, 8, 32),
    local: int = 4,
    unroll: int = 2,
    num_warps: int = 4,
    interpret: bool | None = None,
):
    """Tiled label correcting for one problem, or B problems sharing the costs (see the
    module docstring).

    Arguments:
        cost: (K, X, Y, Z) outgoing costs (inf = no edge; moves leaving the grid are
            ignored).
        h: () or (X, Y, Z) admissible heuristic, or (B, X, Y, Z) one per member (only
            used to prune activity).
        start, goal: (3,) int32 grid points (inside the grid), or (B, 3) for B members.
        shape: static grid shape; offsets: static unit moves (:func:`supports_tiled`).
        valid_start: () or (B,) bool; False leaves every label of the member inf.
        tile: static tile shape (powers of two; clipped to the grid).
        local: static Gauss-Seidel sweeps per active tile and round.
        unroll: static rounds per loop iteration (one host sync each on a GPU; a round
            with no active tile only launches the kernel).
        num_warps: static Triton warps per tile.
        interpret: run the kernel in Pallas's interpreter (default: on the CPU).

    Returns:
        (labels ([B,] X, Y, Z), rounds run ([B],) int32, tight predecessors ([B,] X, Y, Z)
        int8 with -1 where no finite candidate exists); the B axis only for batched
        ``start``.
    """
    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    batched = jnp.ndim(start) == 2
    start = jnp.asarray(start, jnp.int32).reshape(-1, 3)
    goal = jnp.asarray(goal, jnp.int32).reshape(-1, 3)
    B = start.shape[0]
    valid_start = jnp.broadcast_to(jnp.asarray(valid_start), (B,))
    ts, nt, Dshape = tile_geometry(shape, tile)
    dtype = cost.dtype
    N = math.prod(shape)
    has_h = h.ndim > 0
    cost_p = _pad(cost, shape, ts, nt, jnp.inf)
    h_p = _pad(h.astype(dtype).reshape((-1,) + tuple(shape)), shape, ts, nt, 0) if has_h else None

    members = jnp.arange(B)
    D0 = jnp.full((B,) + Dshape, jnp.inf, dtype)
    at = (members,) + tuple((start + 1).T)
    D0 = D0.at[at].set(jnp.where(valid_start, 0.0, jnp.inf).astype(dtype))
    # the start's label "changed" before round 0: its tile and all tiles around it
    seed = jnp.zeros((B,) + nt, jnp.int32)
    seed = seed.at[(members,) + tuple((start // jnp.asarray(ts, jnp.int32)).T)].set(
        valid_start.astype(jnp.int32)
    )
    act0 = _spread(jnp.broadcast_to(seed[..., None], seed.shape + (len(_SIDES),)))

    hpm = has_h and h_p.shape[0] > 1
    kernel = _round_kernel(offsets, ts, shape, int(local), has_h, not interpret, B, hpm)
    extra = {}
    if not interpret:
        from jax.experimental.pallas import triton as plt

        extra["compiler_params"] = plt.CompilerParams(num_warps=int(num_warps), num_stages=1)
    d_index = 5 if has_h else 4
    call = pl.pallas_call(
        kernel,
        out_shape=(
            jax.ShapeDtypeStruct((B,) + Dshape, dtype),
            jax.ShapeDtypeStruct((B,) + nt + (len(_SIDES),), jnp.int32),
        ),
        grid=nt,
        input_output_aliases={d_index: 0},
        interpret=interpret,
        name="ojax_relax_tiles",
        **extra,
    )
    consts = (goal + 1, cost_p) + ((h_p,) if has_h else ())

    def body(state):
        D, act, rounds = state
        for _ in range(unroll):
            ran = jnp.any(act != 0, axis=(1, 2, 3))
            D, F = call(jnp.max(act, axis=0), act, *consts, D)
            rounds = rounds + ran.astype(jnp.int32)
            act = _spread(F)
        return D, act, rounds

    def cond(state):
        return jnp.any(state[1] != 0) & jnp.all(state[2] < N + 1)

    D, _, rounds = lax.while_loop(cond, body, (D0, act0, jnp.zeros(B, jnp.int32)))
    wins = [(slice(None),) + w for w in _windows(offsets, (1, 1, 1), shape)]
    cands = (D[w] + cost_p[k][w[1:]] for k, w in enumerate(wins))
    pred = _first_argmin(cands, (B,) + tuple(shape), dtype, len(offsets))
    labels = D[(slice(None),) + tuple(slice(1, 1 + n) for n in shape)]
    if not batched:
        return labels[0], rounds[0], pred[0]
    return labels, rounds, pred
