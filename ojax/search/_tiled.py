"""Tiled label correcting in one GPU kernel per round (Pallas/Triton): the accelerator
engine of :func:`ojax.shortest_path` on 3-D grids with unit moves.

The grid is cut into tiles of ``tile`` cells (powers of two). A *round* is one kernel
launch over all tiles; a tile that is not active returns at once, an active one loads its
incoming costs once (``cin_k[v] = cost_k[v - o_k]``, gathered from the unpadded outgoing
costs at clamped indices, ``inf`` where ``v - o_k`` leaves the grid or the cost is NaN or
negative) and runs ``local`` Gauss-Seidel sweeps over its cells,

    d[v] <- min(d[v], min_k d[v - o_k] + cin_k[v]),

reading the labels where they are (its own, written by the previous sweep after a block
barrier, and its neighbours', which other tiles may be writing during the same round).
So the costs travel from memory once per round and tile, not once per step, and the
labels of a sweep come from the on-chip caches.

Exactness. Every label ever written is ``min`` of labels that are path costs, so labels
stay upper bounds that only decrease (a cell is written by its own tile only, and only
where it decreases). A round writes, per tile, one flag per side (the 3^3 displacements
delta, one int32 bit mask per tile): whether a label changed (and still matters, below)
in the layer of the tile that faces delta. The next round's active tiles are those that a
flagged side faces (and the flagged tiles themselves). Invariant: at the end of a round
every edge into a tile that the next round leaves inactive is satisfied (``d[v] <= d[u] +
c``), for the edges that matter. If the tile ran, nothing changed in it or its neighbours
during the round, so its last sweep read final values; if it did not run, the invariant
held before and no label that enters it changed. With an admissible heuristic ``h`` and
``UB = d[goal]`` a change counts only where ``d + h < UB`` (the A* pruning argument of
:mod:`ojax.search._blocks`). So a round in which no tile changed ends at the optimum at
the goal. Rounds are bounded by the node count (a round does at least the work of one
Jacobi step).

Launch layouts, chosen by the inputs of :func:`relax_tiled`:

* one search: *fused* rounds. Each program derives its tile's activity from the previous
  round's flags itself (ping-pong flag buffers), so a round is one kernel launch, and
  ``unroll`` rounds run per loop trip (one host synchronisation per trip).
* start/goal pairs sharing the costs: one program per tile loads the tile's costs once
  and loops over the members active in it; between rounds XLA spreads the flags (written
  into a zeroed buffer: idle tiles write nothing) into the next activity.
* cost arrays of their own: a *work list* of the active (tile, member) items, built by
  XLA between rounds and run by ``programs`` programs that stride over it.

The side flags and the activity they give live in :mod:`ojax.search._tiled_flags`.

Only for unit moves (``|o| <= 1`` per axis) in 3-D, float32 or float64; other problems
use :mod:`ojax.search._blocks` or :mod:`ojax.search._dense`. On the CPU the kernel runs in
Pallas's interpreter (for tests: slow).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.experimental import pallas as pl

from ojax.search._grid import first_argmin, no_nan, windows
from ojax.search._tiled_flags import SIDES, reduce_sides, spread_masks, work_list

__all__ = ["TiledOptions", "relax_tiled", "supports_tiled", "tile_geometry"]


@dataclasses.dataclass(frozen=True)
class TiledOptions:
    """Static options of the tiled engine; the defaults are those of :func:`ojax.shortest_path`.

    Attributes:
        tile: cells per axis of a tile (powers of two; clipped to the grid).
        local: Gauss-Seidel sweeps of an active tile per round.
        unroll: rounds per loop trip of one search (one host synchronisation per trip on a
            GPU; a round with no active tile only launches the kernel).
        batch_unroll: rounds per loop trip of a batch.
        num_warps: Triton warps per tile program.
        programs: programs of a work-list round (batches of cost arrays).
        interpret_unroll: at most this many rounds per loop trip in Pallas's interpreter
            (each is an inlined copy of the interpreted kernel to compile).
    """

    tile: tuple[int, int, int] = (2, 8, 32)
    local: int = 4
    unroll: int = 12
    batch_unroll: int = 2
    num_warps: int = 4
    programs: int = 1024
    interpret_unroll: int = 4

    def __post_init__(self):
        tile = tuple(int(t) for t in np.broadcast_to(np.asarray(self.tile), (3,)))
        if any(t < 1 or t & (t - 1) for t in tile):
            raise ValueError(f"tile must be powers of two >= 1 per axis, got {tile}")
        object.__setattr__(self, "tile", tile)
        for name in ("local", "unroll", "batch_unroll", "num_warps", "programs"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if int(self.interpret_unroll) < 1:
            raise ValueError(f"interpret_unroll must be >= 1, got {self.interpret_unroll}")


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


def _pad(x: jax.Array, shape, ts, nt, fill) -> jax.Array:
    """(*lead, *shape) -> (*lead, *Dshape): one cell of ``fill`` before each axis, the
    tile remainder and one cell after it."""
    lead = x.ndim - 3
    widths = [(0, 0)] * lead + [(1, m * t - n + 1) for n, t, m in zip(shape, ts, nt, strict=True)]
    return jnp.pad(x, widths, constant_values=fill)


def _tight_predecessors(D: jax.Array, cost_p: jax.Array, shape, offsets) -> jax.Array:
    """(B, *Dshape) padded labels, (B or 1, K, *Dshape) padded costs -> (B, *shape) int8
    first move k minimizing ``D[v - o_k] + cost_k[v - o_k]`` (-1 where all are inf)."""
    wins = [(slice(None),) + w for w in windows(offsets, (1, 1, 1), shape)]
    cands = (D[w] + cost_p[:, k][w] for k, w in enumerate(wins))
    return first_argmin(cands, (D.shape[0],) + tuple(shape), D.dtype, len(offsets))


def _round_kernel(offsets, ts, shape, nt, local, has_h, barrier, B, h_per_member, layout):
    """The kernel of one round (see the module docstring), for static moves and tiles and
    B members. ``layout``: ``"fused"`` (one search; the program derives its activity from
    the previous round's flags and records the round in a counter), ``"pairs"`` (members
    sharing the costs: a tile's costs loaded once, a loop over its active members) or
    ``"worklist"`` (members with costs of their own: program p runs items p, p + P, ... of
    the list of active (tile, member) items). The flags are one bit mask per tile (bit s:
    side s), into a zeroed buffer except in fused rounds (idle tiles write zeros there).
    """
    from jax.experimental.pallas import triton as plt  # masked store, block barrier, atomics

    TX, TY, TZ = ts
    X, Y, Z = shape
    fused = layout == "fused"
    own_costs = layout == "worklist"

    def kernel(*refs):
        refs = list(refs)
        if fused:
            Fa = refs.pop(0)
        elif own_costs:
            count_ref, work_ref = refs.pop(0), refs.pop(0)
        else:
            any_ref, act_ref = refs.pop(0), refs.pop(0)
        goal_ref, cost_ref = refs.pop(0), refs.pop(0)
        h_ref = refs.pop(0) if has_h else None
        n_in = 3 if fused else 2  # aliased inputs, then the outputs
        D, F = refs[n_in], refs[n_in + 1]
        R = refs[n_in + 2] if fused else None
        # fused: the round's index, in a plane of the flag buffer past its border (written
        # by program 0 into the next round's buffer: no XLA op between rounds)
        r_at = (0, nt[0] + 2, 0, 0) if fused else None

        def tile(i, j, l):  # the helpers of tile (i, j, l), for traced tile indices
            x0, y0, z0 = i * TX, j * TY, l * TZ  # tile origin (grid coordinates)

            def win(ref, lead, dx, dy, dz):  # the tile's window shifted by (dx, dy, dz)
                at = lead + (
                    pl.ds(x0 + 1 + dx, TX), pl.ds(y0 + 1 + dy, TY), pl.ds(z0 + 1 + dz, TZ)
                )  # fmt: skip
                return ref[at]

            def cost_win(b, k, o):  # incoming cost of v by move k: outgoing cost at v - o_k
                bb = b if own_costs else 0
                src = [u - d for u, d in zip(grid_at, o, strict=True)]  # source cells
                ok = (src[0] >= 0) & (src[0] < X) & (src[1] >= 0) & (src[1] < Y)
                ok = ok & (src[2] >= 0) & (src[2] < Z)
                at = [jnp.clip(u, 0, n - 1) for u, n in zip(src, shape, strict=True)]
                val = cost_ref[bb, k, at[0], at[1], at[2]]
                ok = ok & (val >= 0)  # NaN or negative: no edge
                return jnp.where(ok, val, jnp.asarray(jnp.inf, val.dtype))

            def load_cin(b):
                return [cost_win(b, k, o) for k, o in enumerate(offsets)]

            def active(b):
                if not fused:
                    return act_ref[b, i, j, l]
                a = jnp.int32(0)
                for s, (dx, dy, dz) in enumerate(SIDES):  # OR_s bit s of Fa[t - delta_s]
                    a = jnp.maximum(a, (Fa[b, i + 1 - dx, j + 1 - dy, l + 1 - dz] >> s) & 1)
                return a

            def put_flags(b, vals):  # one int32 per tile: bit s = flag of side s
                F[b, i + 1, j + 1, l + 1] = sum(v << s for s, v in enumerate(vals))

            xs = x0 + lax.broadcasted_iota(jnp.int32, ts, 0)
            ys = y0 + lax.broadcasted_iota(jnp.int32, ts, 1)
            zs = z0 + lax.broadcasted_iota(jnp.int32, ts, 2)
            grid_at = (xs, ys, zs)
            inside = (xs < X) & (ys < Y) & (zs < Z)

            def run(b, cin):  # the sweeps of member b in this tile, its flags
                c = load_cin(b) if cin is None else cin
                hb = (b,) if h_per_member else (0,)
                hh = win(h_ref, hb, 0, 0, 0) if has_h else 0
                ub = D[b, goal_ref[b, 0], goal_ref[b, 1], goal_ref[b, 2]]
                ch = jnp.zeros(ts, jnp.int32)
                for _ in range(local):
                    old = win(D, (b,), 0, 0, 0)
                    best = old
                    for k, o in enumerate(offsets):  # source v - o_k of move k into v
                        best = jnp.minimum(best, win(D, (b,), -o[0], -o[1], -o[2]) + c[k])
                    dec = inside & (best < old)
                    at = (b, pl.ds(x0 + 1, TX), pl.ds(y0 + 1, TY), pl.ds(z0 + 1, TZ))
                    plt.store(D.at[at], best, mask=dec)
                    ch = jnp.maximum(ch, (dec & (best + hh < ub)).astype(jnp.int32))
                    if barrier:  # the next sweep reads this one's labels (whole tile)
                        plt.debug_barrier()
                put_flags(b, reduce_sides(ch, ts))
                if fused:
                    plt.atomic_max(R, (b,), Fa[r_at] + 1)

            def member(b, cin, act):
                b = jnp.asarray(b, jnp.int32)  # a traced index (the store's view needs one)

                @pl.when(act != 0)
                def _run():
                    run(b, cin)

                if fused:  # the ping-pong buffer holds the flags of two rounds ago

                    @pl.when(act == 0)
                    def _idle():
                        put_flags(b, [jnp.int32(0)] * len(SIDES))

            return member, load_cin, active, run

        if own_costs:  # program p: items p, p + P, ... of the list
            p, P = pl.program_id(0), pl.num_programs(0)
            ny, nz = nt[1], nt[2]

            def item(k, carry):
                q = work_ref[p + k * P]
                t, b = q // B, q % B
                run = tile(t // (ny * nz), (t // nz) % ny, t % nz)[3]
                run(b, None)
                return carry

            trips = jnp.maximum(count_ref[0] - p + P - 1, 0) // P
            lax.fori_loop(0, trips, item, 0)
            return

        i, j, l = pl.program_id(0), pl.program_id(1), pl.program_id(2)
        member, load_cin, active, _ = tile(i, j, l)
        if B == 1:  # one member (costs loaded inside, if active)
            member(0, None, active(0))
            if fused:

                @pl.when((i == 0) & (j == 0) & (l == 0))
                def _count():
                    F[r_at] = Fa[r_at] + 1

            return

        @pl.when(any_ref[i, j, l] != 0)
        def _tile():
            cin = load_cin(0)  # loaded once for all members
            lax.fori_loop(0, B, lambda b, c: (member(b, cin, active(b)), c)[1], 0)

    return kernel


def _peel(body, init, interpret):
    """The loop's first trip, run before the loop on a GPU (so that its test before that
    trip, always true for a valid start, costs no host synchronisation); an invalid start
    then runs one trip of idle rounds. Not in the interpreter: a loop test costs nothing
    there, and the peeled trip would be a second inlined copy of every round to compile."""
    return init if interpret else body(init)


def relax_tiled(
    cost: jax.Array,
    h: jax.Array,
    start: jax.Array,
    goal: jax.Array,
    shape,
    offsets,
    valid_start: jax.Array,
    options: TiledOptions | None = None,
    interpret: bool | None = None,
):
    """Tiled label correcting for one problem, or B problems sharing the costs or with
    costs of their own (see the module docstring).

    Arguments:
        cost: (K, X, Y, Z) outgoing costs (inf, NaN or negative = no edge; moves leaving
            the grid are ignored), or (B, K, X, Y, Z) one array per member.
        h: () or (X, Y, Z) admissible heuristic, or (B, X, Y, Z) one per member (only
            used to prune activity).
        start, goal: (3,) int32 grid points (inside the grid), or (B, 3) for B members.
        shape: static grid shape; offsets: static unit moves (:func:`supports_tiled`).
        valid_start: () or (B,) bool; False leaves every label of the member inf.
        options: static :class:`TiledOptions` (default: its defaults). A single search
            runs fused rounds,
            ``options.unroll`` per loop trip; a batch unfused ones, ``options.batch_unroll``
            per trip. The first trip runs before the loop (:func:`_peel`) on a GPU.
        interpret: run the kernel in Pallas's interpreter (default: on the CPU), with at
            most ``options.interpret_unroll`` rounds per loop trip.

    Returns:
        (labels ([B,] X, Y, Z), rounds run ([B],) int32, tight predecessors ([B,] X, Y, Z)
        int8 with -1 where no finite candidate exists); the B axis only for batched
        ``start``.
    """
    if options is None:
        options = TiledOptions()
    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    batched = jnp.ndim(start) == 2
    unroll = int(options.batch_unroll if batched else options.unroll)
    if interpret:
        unroll = min(unroll, int(options.interpret_unroll))
    start = jnp.asarray(start, jnp.int32).reshape(-1, 3)
    goal = jnp.asarray(goal, jnp.int32).reshape(-1, 3)
    B = start.shape[0]
    own_costs = cost.ndim == 5  # (B, K, X, Y, Z)
    if own_costs and cost.shape[0] != B:
        raise ValueError(f"cost has {cost.shape[0]} members, start/goal {B}")
    if h.ndim == 4 and h.shape[0] not in (1, B):
        raise ValueError(f"h has {h.shape[0]} members, start/goal {B}")
    layout = "worklist" if own_costs else "pairs" if batched else "fused"
    valid_start = jnp.broadcast_to(jnp.asarray(valid_start), (B,))
    ts, nt, Dshape = tile_geometry(shape, options.tile)
    dtype = cost.dtype
    cap = jnp.int32(math.prod(shape) + 1)
    has_h = h.ndim > 0
    cost_b = cost if own_costs else cost[None]  # (B or 1, K, X, Y, Z), read by the kernel
    # the predecessors read the costs through a fused pad, NaN and negative costs replaced
    # (no stored copy)
    cost_p = _pad(no_nan(cost_b), shape, ts, nt, jnp.inf)
    h_p = _pad(h.astype(dtype).reshape((-1,) + tuple(shape)), shape, ts, nt, 0) if has_h else None

    members = jnp.arange(B)
    D0 = jnp.full((B,) + Dshape, jnp.inf, dtype)
    at = (members,) + tuple((start + 1).T)
    D0 = D0.at[at].set(jnp.where(valid_start, 0.0, jnp.inf).astype(dtype))
    # the start's label "changed" before round 0: its tile and all tiles around it
    start_tile = tuple((start // jnp.asarray(ts, jnp.int32)).T)
    seed = jnp.zeros((B,) + nt, jnp.int32).at[(members,) + start_tile].set(valid_start)

    hpm = has_h and h_p.shape[0] > 1
    kernel = _round_kernel(
        offsets, ts, shape, nt, int(options.local), has_h, not interpret, B, hpm, layout
    )
    extra = {}
    if not interpret:
        from jax.experimental.pallas import triton as plt

        extra["compiler_params"] = plt.CompilerParams(
            num_warps=int(options.num_warps), num_stages=1
        )
    W = B * math.prod(nt)  # (tile, member) items
    grid = (min(int(options.programs), W),) if own_costs else nt
    consts = (goal + 1, cost_b) + ((h_p,) if has_h else ())
    n_sides = len(SIDES)
    labels_out = jax.ShapeDtypeStruct((B,) + Dshape, dtype)
    Fshape = (B,) + tuple(m + 2 for m in nt)  # flag bit masks with a border of zeros
    inner_at = (slice(None),) + tuple(slice(1, 1 + m) for m in nt)
    seed_masks = seed * ((1 << n_sides) - 1)  # every side of the start's tile flagged
    if layout == "fused":
        # one more plane along the first tile axis, for the round index (never read as
        # flags: a tile's neighbours reach the border only); flag words and round
        # counters aliased, after the labels (after the flags in and the consts)
        Fshape_r = (B, nt[0] + 3) + Fshape[2:]
        d_index = 1 + len(consts)
        out_shape = (
            labels_out,
            jax.ShapeDtypeStruct(Fshape_r, jnp.int32),
            jax.ShapeDtypeStruct((B,), jnp.int32),
        )
        aliases = {d_index: 0, d_index + 1: 1, d_index + 2: 2}
    else:  # flag words, aliased to a zeroed input
        d_index = 2 + len(consts)
        out_shape = (labels_out, jax.ShapeDtypeStruct(Fshape, jnp.int32))
        aliases = {d_index: 0, d_index + 1: 1}
    call = pl.pallas_call(
        kernel,
        out_shape=out_shape,
        grid=grid,
        input_output_aliases=aliases,
        interpret=interpret,
        name="ojax_relax_tiles",
        **extra,
    )
    if layout == "fused":
        Fa0 = jnp.zeros(Fshape_r, jnp.int32).at[inner_at].set(seed_masks)

        def body(state):  # ping-pong flag buffers; the kernel advances the round index
            D, Fa, Fb, R = state
            for _ in range(unroll):
                D, Fb, R = call(Fa, *consts, D, Fb, R)
                Fa, Fb = Fb, Fa
            return D, Fa, Fb, R

        def cond(state):
            Fa = state[1]
            return jnp.any(Fa[:, : nt[0] + 2] != 0) & (Fa[(0, nt[0] + 2, 0, 0)] < cap)

        init = (D0, Fa0, jnp.zeros(Fshape_r, jnp.int32), jnp.zeros(B, jnp.int32))
        D, _, _, rounds = lax.while_loop(cond, body, _peel(body, init, interpret))
    else:  # unfused: XLA derives each round's activity from the kernel's flags
        act0 = spread_masks(jnp.zeros(Fshape, jnp.int32).at[inner_at].set(seed_masks), nt)
        no_any = jnp.zeros((1, 1, 1), jnp.int32)  # per-program activity: not read

        def one_round(D, act):  # -> labels, next activity
            if own_costs:  # the active items
                flags_in = work_list(act)
            else:  # per tile and per member
                flags_in = (no_any if B == 1 else jnp.max(act, axis=0), act)
            D, Fw = call(*flags_in, *consts, D, jnp.zeros(Fshape, jnp.int32))
            return D, spread_masks(Fw, nt)

        def body(state):
            D, act, rounds = state
            for _ in range(unroll):
                rounds = rounds + jnp.any(act != 0, axis=(1, 2, 3)).astype(jnp.int32)
                D, act = one_round(D, act)
            return D, act, rounds

        def cond(state):
            return jnp.any(state[1] != 0) & jnp.all(state[2] < cap)

        init = (D0, act0, jnp.zeros(B, jnp.int32))
        D, _, rounds = lax.while_loop(cond, body, _peel(body, init, interpret))
    pred = _tight_predecessors(D, cost_p, shape, offsets)
    labels = D[(slice(None),) + tuple(slice(1, 1 + n) for n in shape)]
    if not batched:
        return labels[0], rounds[0], pred[0]
    return labels, rounds, pred
