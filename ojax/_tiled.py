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

Variants (static options of :func:`relax_tiled`; the public defaults, measured fastest for
one search on H100s and an H200, are fused rounds with packed flags): *fused* rounds, where
each program derives its activity from the previous round's flags (one int32 bit mask per
tile, ping-pong buffers), so a round is one launch and the activity is the same function of
the flags; *packed* side flags (:func:`_reduce_sides_packed`, a few sum reductions instead
of 39 max reductions, the same flags); one program per tile and member, or a member loop in
a tile's program (pairs sharing the costs); members with costs of their own; a *work
list* of the active (tile, member) items on a fixed number of programs (batches); cost
windows gathered from the unpadded costs (*masked*).

The side flags and the activity they give live in :mod:`ojax._tiled_flags`.

Only for unit moves (``|o| <= 1`` per axis) in 3-D, float32 or float64; other problems
use :mod:`ojax._blocks` or :mod:`ojax._dense`. On the CPU the kernel runs in Pallas's
interpreter (tests only: slow).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax import lax
from jax.experimental import pallas as pl

from ojax._dense import _first_argmin, _windows
from ojax._tiled_flags import (
    _SIDES,
    _reduce_sides,
    _reduce_sides_packed,
    _spread,
    _spread_masks,
    _work_list,
)
from ojax.design import Array

__all__ = ["relax_tiled", "supports_tiled", "tile_geometry", "tiled_options"]


_OPTIONS = (
    "tile", "local", "unroll", "num_warps", "reload", "grid_members", "fused", "cg", "packed",
    "batch_fused", "batch_worklist", "batch_programs", "masked", "bitmasks", "batch_unroll",
)  # fmt: skip
# the value each entry takes when an engine tuple stops before it: relax_tiled's defaults,
# and for the batch_* entries those of ojax._engines._fixed_point (a test checks both)
_OPTION_DEFAULTS = (
    (4, 8, 32), 4, 2, 4, False, False, False, False, False, False, None, 1024, False, True, 2,
)  # fmt: skip


def tiled_options(engine) -> dict:
    """Keyword arguments of :func:`relax_tiled` from an engine tuple ``("tiled", tile,
    local, unroll, num_warps[, reload, grid_members, fused, cg, packed, batch_fused,
    batch_worklist, batch_programs, masked, bitmasks, batch_unroll])``. The ``batch_*``
    entries are not arguments of :func:`relax_tiled` (pop them): batches run in fused rounds
    (``batch_fused``), or unfused with a list of active items on ``batch_programs`` programs
    (``batch_worklist``), or else unfused, ``batch_unroll`` rounds per host sync (see
    :func:`ojax._engines._fixed_point`). Every option is part of the static engine tuple, so
    two settings are two traces (a module flag read at trace time would be cached away)."""
    if len(engine) - 1 > len(_OPTIONS):
        raise ValueError(f"a tiled engine tuple has at most {len(_OPTIONS) + 1} entries")
    return dict(zip(_OPTIONS, engine[1:], strict=False))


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


def _no_nan(x: Array) -> Array:
    """NaN (no edge) as +inf."""
    return jnp.where(jnp.isnan(x), jnp.asarray(jnp.inf, x.dtype), x)


def _tight_predecessors(D: Array, cost_p: Array, shape, offsets) -> Array:
    """(B, *Dshape) padded labels, (B or 1, K, *Dshape) padded costs -> (B, *shape) int8
    first move k minimizing ``D[v - o_k] + cost_k[v - o_k]`` (-1 where all are inf)."""
    wins = [(slice(None),) + w for w in _windows(offsets, (1, 1, 1), shape)]
    cands = (D[w] + cost_p[:, k][w] for k, w in enumerate(wins))
    return _first_argmin(cands, (D.shape[0],) + tuple(shape), D.dtype, len(offsets))


def _round_kernel(
    offsets, ts, shape, local, has_h, barrier, B, h_per_member=False, *, reload=False,
    grid_members=False, fused=False, own_costs=False, cg=False, packed=False, nt=None,
    worklist=False, masked=False, bitmasks=False,
):  # fmt: skip
    """The kernel of one round (see the module docstring), for static moves and tiles, and
    B members (start/goal pairs) that share the costs.

    ``grid_members``: one program per (tile, member), the members of a tile adjacent in
    launch order (so their cost windows come from L2); else a tile's costs are loaded
    once and its program loops over the members active in it. ``reload``: the cost
    windows are read again in every sweep (from the caches) instead of being held in
    registers for the round. ``fused``: the program derives its activity from the
    previous round's side flags itself (no separate spread between rounds; needs
    ``grid_members`` or B == 1) and records the round in a per-member counter.
    ``own_costs``: member b reads cost array b (else all read array 0). ``cg``: labels
    are read with volatile loads (not from the SM's L1 cache), so that a tile sees the
    labels that other tiles write during the same round sooner. ``worklist``: a fixed
    number of programs, program p running items p, p + P, ... of a list of the active
    (tile, member) items (tile-major, so the members of a tile are adjacent); the flags
    are bit masks as in fused rounds, written only by the items that ran (the buffer
    comes in zeroed). ``masked``: the costs come unpadded, (B or 1, K, X, Y, Z), and a
    tile gathers its cost windows at clamped indices, +inf where the source cell v - o_k
    lies outside the grid (no padded copy of the costs per search).
    """
    from jax.experimental.pallas import triton as plt  # masked store, block barrier, atomics

    TX, TY, TZ = ts
    X, Y, Z = shape
    per_program = grid_members or B == 1
    masks = fused or worklist or bitmasks  # flags as one bit mask per tile (bordered buffer)
    zeroed = worklist or bitmasks  # the mask buffer comes zeroed: idle items write nothing

    def each_member(fn):  # fn(b) for b < B (a loop inside the kernel when B > 1)
        if B == 1:
            fn(0)
        else:
            lax.fori_loop(0, B, lambda b, c: (fn(b), c)[1], 0)

    def kernel(*refs):
        refs = list(refs)
        if fused:
            Fa = refs.pop(0)
            any_ref = act_ref = None
        elif worklist:
            count_ref, work_ref = refs.pop(0), refs.pop(0)
        else:
            any_ref, act_ref = refs.pop(0), refs.pop(0)
        goal_ref, cost_ref = refs.pop(0), refs.pop(0)
        h_ref = refs.pop(0) if has_h else None
        n_in = 3 if fused else 2 if zeroed else 1  # aliased inputs, then the outputs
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
                if cg and ref is D and barrier:  # compiled kernel (the interpreter has no L1)
                    return plt.load(D.at[at], volatile=True)
                return ref[at]

            def cost_win(b, k, o):  # incoming cost of v by move k: outgoing cost at v - o_k
                bb = b if own_costs else 0
                if not masked:
                    return win(cost_ref, (bb, k), -o[0], -o[1], -o[2])
                src = [u - d for u, d in zip(grid_at, o, strict=True)]  # source cells
                ok = (src[0] >= 0) & (src[0] < X) & (src[1] >= 0) & (src[1] < Y)
                ok = ok & (src[2] >= 0) & (src[2] < Z)
                at = [jnp.clip(u, 0, n - 1) for u, n in zip(src, shape, strict=True)]
                val = cost_ref[bb, k, at[0], at[1], at[2]]
                ok = ok & (val == val)  # NaN: no edge
                return jnp.where(ok, val, jnp.asarray(jnp.inf, val.dtype))

            def load_cin(b):
                return [cost_win(b, k, o) for k, o in enumerate(offsets)]

            def active(b):
                if not fused:
                    return act_ref[b, i, j, l]
                a = jnp.int32(0)
                for s, (dx, dy, dz) in enumerate(_SIDES):  # OR_s bit s of Fa[t - delta_s]
                    a = jnp.maximum(a, (Fa[b, i + 1 - dx, j + 1 - dy, l + 1 - dz] >> s) & 1)
                return a

            def put_flags(b, vals):
                if masks:  # one int32 per tile: bit s = flag of side s
                    F[b, i + 1, j + 1, l + 1] = sum(v << s for s, v in enumerate(vals))
                    return
                for s, v in enumerate(vals):
                    F[b, i, j, l, s] = v

            def zero_flags(b):
                if not zeroed:
                    put_flags(b, [jnp.int32(0)] * len(_SIDES))

            xs = x0 + lax.broadcasted_iota(jnp.int32, ts, 0)
            ys = y0 + lax.broadcasted_iota(jnp.int32, ts, 1)
            zs = z0 + lax.broadcasted_iota(jnp.int32, ts, 2)
            grid_at = (xs, ys, zs)
            inside = (xs < X) & (ys < Y) & (zs < Z)

            def run(b, cin):  # the sweeps of member b in this tile, its flags
                c = load_cin(b) if cin is None and not reload else cin
                hb = (b,) if h_per_member else (0,)
                hh = win(h_ref, hb, 0, 0, 0) if has_h else 0
                ub = D[b, goal_ref[b, 0], goal_ref[b, 1], goal_ref[b, 2]]
                ch = jnp.zeros(ts, jnp.int32)
                for _ in range(local):
                    old = win(D, (b,), 0, 0, 0)
                    best = old
                    for k, o in enumerate(offsets):  # source v - o_k of move k into v
                        ck = cost_win(b, k, o) if reload else c[k]
                        best = jnp.minimum(best, win(D, (b,), -o[0], -o[1], -o[2]) + ck)
                    dec = inside & (best < old)
                    at = (b, pl.ds(x0 + 1, TX), pl.ds(y0 + 1, TY), pl.ds(z0 + 1, TZ))
                    plt.store(D.at[at], best, mask=dec)
                    ch = jnp.maximum(ch, (dec & (best + hh < ub)).astype(jnp.int32))
                    if barrier:  # the next sweep reads this one's labels (whole tile)
                        plt.debug_barrier()
                put_flags(b, (_reduce_sides_packed if packed else _reduce_sides)(ch, ts))
                if fused:
                    plt.atomic_max(R, (b,), Fa[r_at] + 1)

            def member(b, cin, act):
                b = jnp.asarray(b, jnp.int32)  # a traced index (the store's view needs one)

                @pl.when(act != 0)
                def _run():
                    run(b, cin)

                @pl.when(act == 0)
                def _idle():
                    zero_flags(b)

            return member, load_cin, active, zero_flags, run

        if worklist:  # program p: items p, p + P, ... of the list
            p, P = pl.program_id(0), pl.num_programs(0)
            ny, nz = nt[1], nt[2]

            def item(k, carry):
                q = work_ref[p + k * P]
                t, b = q // B, q % B
                run = tile(t // (ny * nz), (t // nz) % ny, t % nz)[4]
                run(b, None)
                return carry

            trips = jnp.maximum(count_ref[0] - p + P - 1, 0) // P
            lax.fori_loop(0, trips, item, 0)
            return

        p0, j, l = pl.program_id(0), pl.program_id(1), pl.program_id(2)
        i = p0 // B if grid_members else p0
        member, load_cin, active, zero_flags, _ = tile(i, j, l)
        if per_program:  # one member per program (costs loaded inside, if active)
            b = p0 % B if grid_members else 0
            member(b, None, active(b))
            if fused:

                @pl.when((p0 == 0) & (j == 0) & (l == 0))
                def _count():
                    F[r_at] = Fa[r_at] + 1

            return

        @pl.when(any_ref[i, j, l] != 0)
        def _tile():
            cin = None if reload else load_cin(0)  # loaded once for all members
            each_member(lambda b: member(b, cin, active(b)))

        @pl.when(any_ref[i, j, l] == 0)
        def _skip():
            each_member(zero_flags)

    return kernel


def _peel(body, init, max_rounds, interpret):
    """The loop's first trip, run before the loop (so its test before that trip, always
    true for a valid start, costs no host sync: about 33-42 us on an H100) when the rounds
    are not capped, on a GPU. An invalid start then runs ``unroll`` idle rounds (nothing is
    active). Not in the interpreter: a loop test costs nothing there, and the peeled trip
    would be a second inlined copy of every unrolled round to compile."""
    return body(init) if max_rounds is None and not interpret else init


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
    *,
    reload: bool = False,
    grid_members: bool = False,
    fused: bool = False,
    cg: bool = False,
    packed: bool = False,
    worklist: bool = False,
    programs: int = 1024,
    masked: bool = False,
    bitmasks: bool = True,
    max_rounds: Array | None = None,
):
    """Tiled label correcting for one problem, or B problems sharing the costs or with
    costs of their own (see the module docstring).

    Arguments:
        cost: (K, X, Y, Z) outgoing costs (inf or NaN = no edge; moves leaving the grid
            are ignored), or (B, K, X, Y, Z) one array per member.
        h: () or (X, Y, Z) admissible heuristic, or (B, X, Y, Z) one per member (only
            used to prune activity).
        start, goal: (3,) int32 grid points (inside the grid), or (B, 3) for B members.
        shape: static grid shape; offsets: static unit moves (:func:`supports_tiled`).
        valid_start: () or (B,) bool; False leaves every label of the member inf.
        tile: static tile shape (powers of two; clipped to the grid).
        local: static Gauss-Seidel sweeps per active tile and round.
        unroll: static rounds per loop iteration (one host sync each on a GPU; a round
            with no active tile only launches the kernel). The first iteration runs
            before the loop (:func:`_peel`), so at least ``unroll`` rounds run. At most 4
            in the interpreter (the CPU, tests: compile time grows with it).
        num_warps: static Triton warps per tile.
        interpret: run the kernel in Pallas's interpreter (default: on the CPU).
        reload: static; read the cost windows in every sweep (from the caches) instead
            of holding them in registers for the round.
        grid_members: static; one program per tile and member (members of a tile
            adjacent in launch order) instead of a loop over the members in a tile's
            program. Always on for per-member costs.
        fused: static; each program reads the previous round's side flags itself, so a
            round is one kernel launch (implies ``grid_members`` for B > 1).
        cg: static; read labels with volatile loads (see :func:`_round_kernel`).
        packed: static; side flags from a few sum reductions of packed class counts
            (:func:`_reduce_sides_packed`) instead of 39 max reductions.
        worklist: static; each round runs a list of the active (tile, member) items on
            ``programs`` programs (:func:`_round_kernel`), built by XLA between rounds
            (for batches: no program per idle tile and member, no member loop in series).
        programs: static; programs of a ``worklist`` round.
        masked: static; the kernel gathers the cost windows from the unpadded costs at
            clamped indices (+inf outside the grid) instead of a padded copy made per
            search (the predecessors then read the costs through a fused pad).
        bitmasks: static; unfused rounds without a work list (one search unfused, the
            member loop of pairs) write each tile's side flags as one bit mask into a
            zeroed buffer, so idle tiles and members write nothing, instead of 27 int32
            flags per tile and member, zeros included (18 MB per round for 64 members of a
            100^3 grid). Fused and work-list rounds always use bit masks. H100: 64 pairs
            21.1 ms with bit masks against 27.3 ms with 27 flags (two runs on the same
            problems; BENCHMARKS.md).
        max_rounds: () int, traced; stop after this many rounds (rounded up to a multiple
            of ``unroll``) even if tiles are still active (diagnostics: the labels are then
            upper bounds, not optima). Default: the node count + 1 (never reached).

    Returns:
        (labels ([B,] X, Y, Z), rounds run ([B],) int32, tight predecessors ([B,] X, Y, Z)
        int8 with -1 where no finite candidate exists); the B axis only for batched
        ``start``.
    """
    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    if interpret:  # tests: each unrolled round is an inlined copy of the interpreted kernel
        unroll = min(int(unroll), 4)  # (to compile); host syncs cost nothing on the CPU
    batched = jnp.ndim(start) == 2
    start = jnp.asarray(start, jnp.int32).reshape(-1, 3)
    goal = jnp.asarray(goal, jnp.int32).reshape(-1, 3)
    B = start.shape[0]
    own_costs = cost.ndim == 5  # (B, K, X, Y, Z)
    if own_costs and cost.shape[0] != B:
        raise ValueError(f"cost has {cost.shape[0]} members, start/goal {B}")
    if h.ndim == 4 and h.shape[0] not in (1, B):
        raise ValueError(f"h has {h.shape[0]} members, start/goal {B}")
    if worklist and fused:
        raise ValueError("worklist rounds are unfused: pass fused=False")
    bitmasks = bool(bitmasks) and not (fused or worklist)
    zeroed = worklist or bitmasks  # flag masks into a zeroed buffer (as in _round_kernel)
    grid_members = (grid_members or fused or own_costs) and B > 1 and not worklist
    valid_start = jnp.broadcast_to(jnp.asarray(valid_start), (B,))
    ts, nt, Dshape = tile_geometry(shape, tile)
    dtype = cost.dtype
    N = math.prod(shape)
    cap = jnp.int32(N + 1) if max_rounds is None else jnp.asarray(max_rounds, jnp.int32)
    has_h = h.ndim > 0
    # NaN costs are no edge: replaced where they are read (the padded copy, or the kernel's
    # gather and the predecessors' fused pad), so no cleaned copy of the costs is stored
    cost_p = _pad(_no_nan(cost if own_costs else cost[None]), shape, ts, nt, jnp.inf)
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
        offsets, ts, shape, int(local), has_h, not interpret, B, hpm,
        reload=reload, grid_members=grid_members, fused=fused, own_costs=own_costs, cg=cg,
        packed=packed, nt=nt, worklist=worklist, masked=masked, bitmasks=bitmasks,
    )  # fmt: skip
    extra = {}
    if not interpret:
        from jax.experimental.pallas import triton as plt

        extra["compiler_params"] = plt.CompilerParams(num_warps=int(num_warps), num_stages=1)
    W = B * math.prod(nt)  # (tile, member) items
    grid = (min(int(programs), W),) if worklist else (nt[0] * B,) + nt[1:] if grid_members else nt
    cost_k = (cost if own_costs else cost[None]) if masked else cost_p  # read by the kernel
    consts = (goal + 1, cost_k) + ((h_p,) if has_h else ())
    n_sides = len(_SIDES)
    # the labels (aliased), after the flags in (fused: one buffer) and the consts
    d_index = (1 if fused else 2) + len(consts)
    labels_out = jax.ShapeDtypeStruct((B,) + Dshape, dtype)
    Fshape = (B,) + tuple(m + 2 for m in nt)  # flag bit masks with a border of zeros
    # fused: one more plane along the first tile axis, for the round index (never read as
    # flags: a tile's neighbours reach the border only)
    Fshape_r = (B, nt[0] + 3) + Fshape[2:]
    if fused:  # flag words and round counters, aliased too
        out_shape = (
            labels_out,
            jax.ShapeDtypeStruct(Fshape_r, jnp.int32),
            jax.ShapeDtypeStruct((B,), jnp.int32),
        )
        aliases = {d_index: 0, d_index + 1: 1, d_index + 2: 2}
    elif zeroed:  # flag words, aliased to a zeroed input
        out_shape = (labels_out, jax.ShapeDtypeStruct(Fshape, jnp.int32))
        aliases = {d_index: 0, d_index + 1: 1}
    else:
        out_shape = (labels_out, jax.ShapeDtypeStruct((B,) + nt + (n_sides,), jnp.int32))
        aliases = {d_index: 0}
    call = pl.pallas_call(
        kernel,
        out_shape=out_shape,
        grid=grid,
        input_output_aliases=aliases,
        interpret=interpret,
        name="ojax_relax_tiles",
        **extra,
    )
    if fused:
        inner_at = (slice(None),) + tuple(slice(1, 1 + m) for m in nt)
        Fa0 = jnp.zeros(Fshape_r, jnp.int32).at[inner_at].set(seed * ((1 << n_sides) - 1))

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
        D, _, _, rounds = lax.while_loop(cond, body, _peel(body, init, max_rounds, interpret))
    else:  # unfused: XLA derives each round's activity from the kernel's flags
        act0 = _spread(jnp.broadcast_to(seed[..., None], seed.shape + (n_sides,)))
        no_any = jnp.zeros((1, 1, 1), jnp.int32)  # per-program activity: not read

        def one_round(D, act):  # -> labels, next activity
            if worklist:  # the active items
                flags_in = _work_list(act)
            else:  # per tile (and per member)
                flags_in = (no_any if grid_members or B == 1 else jnp.max(act, axis=0), act)
            if zeroed:  # flag masks into a zeroed buffer
                D, Fw = call(*flags_in, *consts, D, jnp.zeros(Fshape, jnp.int32))
                return D, _spread_masks(Fw, nt)
            D, F = call(*flags_in, *consts, D)
            return D, _spread(F)

        def body(state):
            D, act, rounds = state
            for _ in range(unroll):
                rounds = rounds + jnp.any(act != 0, axis=(1, 2, 3)).astype(jnp.int32)
                D, act = one_round(D, act)
            return D, act, rounds

        def cond(state):
            return jnp.any(state[1] != 0) & jnp.all(state[2] < cap)

        init = (D0, act0, jnp.zeros(B, jnp.int32))
        D, _, rounds = lax.while_loop(cond, body, _peel(body, init, max_rounds, interpret))
    pred = _tight_predecessors(D, cost_p, shape, offsets)
    labels = D[(slice(None),) + tuple(slice(1, 1 + n) for n in shape)]
    if not batched:
        return labels[0], rounds[0], pred[0]
    return labels, rounds, pred
