"""Exact single-pair shortest paths on dense grid graphs, vectorized for XLA.

The graph is implicit: a node is an integer point of ``grid_shape`` and move ``k`` goes
from ``u`` to ``u + offsets[k]`` at cost ``edge_cost[k][u]`` (``inf`` = no edge). The
method is label correcting (Bellman-Ford family) written for dense arrays: labels padded
with ``inf``, and one Jacobi step ``d[v] = min(d[v], min_k d[v - o_k] + cin_k[v])`` with
the incoming costs ``cin[k][v] = cost_k[v - o_k]`` (one static window per move,
gather-by-shift, no scatter). Steps run in a ``lax.while_loop`` until no label that can
still matter changed, so the step count is the hop depth of the shortest-path tree
around the goal, not the node count; it is bounded by the node count (after r steps
every node whose shortest path has <= r hops is exact). Three engines relax one problem:

* ``engine="blocks"`` (CPU default, :mod:`ojax._blocks`): a step relaxes only the
  8^3-cell blocks that an edge from a changed label enters (about 13 full-grid passes of
  work for a corner-to-corner search on a random 64^3 grid instead of 78).
* ``engine="tiled"`` (GPU default for 3-D grids with unit moves, :mod:`ojax._tiled`): one
  Pallas/Triton kernel per round; an active tile loads its costs once and runs several
  Gauss-Seidel sweeps on its cells (51 rounds of (2, 8, 32) tiles instead of 128 dense
  steps on 100^3).
* ``engine="dense"`` (:mod:`ojax._dense`; the default elsewhere): every cell of a growing
  box around the start per step (the box holds every node within S moves after S
  steps), checked every ``inner`` steps; the steps write into a second label buffer.

A*-style pruning keeps exactness: with an admissible heuristic ``h`` (a lower bound of
the remaining cost) and ``UB = d[goal]``, only label changes at nodes with
``d[u] + h[u] < UB`` (and at the goal) count as progress. At a state where none of those
changed during the last step(s), ``d[goal]`` is the optimum: on an optimal path
the first node with a wrong label would have an exact predecessor with
``d + h <= optimum < UB`` that did not change during the last step, whose edge was
therefore relaxed with its final label. (Relaxing the edges of the other nodes too is
harmless: labels stay upper bounds.) The zero heuristic already ignores every node
farther than the goal.

Batches: on the CPU, block-sparse members run one after the other (``lax.map``). The
tiled engine runs every batch (start/goal pairs, cost arrays) in one kernel per round
(pairs sharing the costs: a tile's costs loaded once for all of them). Under ``vmap``
over start/goal pairs with shared costs, the other engines off the CPU (and
``engine="dense"``) make the members a trailing (fastest varying) axis of dense labels, so each step reads every cost once for the whole batch; a member's labels
freeze at its own convergence, so its result equals the one-at-a-time result. Other
batchings use the ordinary ``vmap``.

The path is read back from the final labels: each node's tight predecessor (argmin of
``d[p] + cost``) has a label no larger, so the chain from the goal costs at most
``d[goal]``, i.e. it is optimal. Only zero-cost ties can make that chain cycle; that is
detected and then a fewest-hops path inside the tight subgraph is used (see MODEL.md,
"Gait planning").
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ojax._backtrack import (
    _backtrack,
    _backtrack_doubling,
    _backtrack_kernel,
    _backtrack_labels,
)
from ojax._dense import _shift
from ojax._engines import _fixed_point
from ojax._inputs import (
    _NEGATIVE_COST,
    _check_flags,
    _concrete,
    _out_of_grid,
    _outside_host,
)
from ojax._tiled import _no_nan, supports_tiled
from ojax.design import Array

__all__ = ["ShortestPath", "grid_offsets", "shortest_path"]

# tiled engine defaults after (tile, local): unroll 12 (rounds per host sync; on H100s one
# 100^3 search took 1.95 ms against 2.12 ms with 8 and 2.08 with 16 in one run, 2.05 against
# 2.18 (8) and 2.09 (16) in another; 8 had beaten 4 by 2.31 to 1.99 ms), 4 warps, no reload, no
# grid_members, fused, no cg, packed, batch_fused off, batch_worklist None (cost arrays
# only), 1024 programs, masked (cost windows gathered from the unpadded costs), bit masks
# (unfused flags), 2 rounds per host sync for batches
_TILED_DEFAULTS = (12, 4, False, False, True, False, True, False, None, 1024, True, True, 2)


@functools.lru_cache(maxsize=256)
def _moves(raw: bytes, dtype: str, shape: tuple):
    """Static plan of the moves (cached: the offsets of a call are its static part, and
    recomputing this in Python cost about 0.1 ms per call): whether the tiled engine applies,
    which moves are kept (non-zero), and the moves the engines run, as a tuple of tuples (a
    second axis of one cell for 1-D grids; one move for none, with inf costs)."""
    offs = np.frombuffer(raw, dtype).reshape(shape).astype(np.int64)
    ndim = shape[1]
    unit3 = supports_tiled((1,) * ndim, offs)
    keep = tuple(bool(k) for k in np.any(offs != 0, axis=1))
    if ndim == 1:
        offs = np.concatenate([offs, np.zeros((len(offs), 1), np.int64)], 1)
    offs = offs[np.asarray(keep, bool).reshape(-1)]
    if offs.shape[0] == 0:
        offs = np.zeros((1, offs.shape[1]), np.int64)
        offs[0, 0] = 1
    return unit3, keep, tuple(tuple(int(v) for v in o) for o in offs)


class ShortestPath(NamedTuple):
    """Result of :func:`shortest_path` (a pytree; batched under ``vmap``).

    Attributes:
        cost: () optimal path cost (``inf`` if the goal is unreachable).
        path: (max_len, ndim) int32 grid points, start first, goal at row ``length - 1``;
            rows past ``length`` repeat the goal (all rows are the start when not found).
        length: () int32 number of valid rows of ``path`` (0 when not found).
        found: () bool, the goal is reachable (``cost`` finite).
        truncated: () bool, the optimal path has more than ``max_len`` nodes; ``path``
            then holds its last ``max_len`` nodes (ending at the goal).
        rounds: () int32 relaxation steps run (diagnostic: block-sparse steps, or dense
            steps, a multiple of ``inner``; plus the steps of the zero-cost-tie fallback
            when it ran).
    """

    cost: Array
    path: Array
    length: Array
    found: Array
    truncated: Array
    rounds: Array


def grid_offsets(ndim: int, connectivity: int | None = None) -> np.ndarray:
    """Neighbour offsets of a grid: (K, ndim) int array in lexicographic order.

    Arguments:
        ndim: grid dimension (>= 1).
        connectivity: number of neighbours: ``2 ndim`` (faces), ``3^ndim - 1`` (all
            cells sharing a vertex) or, in 3-D, 18 (faces and edges). Default: all.

    Returns:
        (K, ndim) int64 array; K == connectivity.

    Example:
        >>> import ojax
        >>> ojax.grid_offsets(3, 26).shape
        (26, 3)
    """
    if ndim < 1:
        raise ValueError(f"ndim must be >= 1, got {ndim}")
    full = 3**ndim - 1
    if connectivity is None:
        connectivity = full
    grid = np.stack(np.meshgrid(*([np.arange(-1, 2)] * ndim), indexing="ij"), -1).reshape(-1, ndim)
    nnz = np.count_nonzero(grid, axis=1)
    for max_nnz in range(1, ndim + 1):
        offs = grid[(nnz >= 1) & (nnz <= max_nnz)]
        if len(offs) == connectivity:
            return offs
    raise ValueError(
        f"connectivity must be one of "
        f"{sorted({int(np.sum((nnz >= 1) & (nnz <= m))) for m in range(1, ndim + 1)})} "
        f"for ndim={ndim}, got {connectivity}"
    )


# ----------------------------------------------------------------------------- helpers


@functools.partial(jax.jit, static_argnames=("offsets", "max_len", "inner", "extract", "engine"))
def _shortest_path_jit(
    edge_cost, start, goal, h, *, offsets, max_len, inner, extract, engine=("dense",)
):
    shape = edge_cost.shape[1:]
    ndim = len(shape)
    N = math.prod(shape)
    dtype = edge_cost.dtype
    start = jnp.asarray(start, jnp.int32)
    goal = jnp.asarray(goal, jnp.int32)
    dims = jnp.asarray(shape, jnp.int32)
    inside = jnp.all((start >= 0) & (start < dims)) & jnp.all((goal >= 0) & (goal < dims))
    start = jnp.clip(start, 0, dims - 1)
    goal = jnp.clip(goal, 0, dims - 1)
    goal_flat = jnp.ravel_multi_index(tuple(goal), shape, mode="clip")
    start_flat = jnp.ravel_multi_index(tuple(start), shape, mode="clip")
    # NaN costs (only possible under jit) are no edge; negative ones are rejected eagerly.
    # The tiled engine replaces them where it reads the costs (no cleaned copy of the
    # costs in memory: for 64 cost arrays of 100^3 cells that copy is 13 GB of traffic);
    # the other engines get a cleaned copy.
    tiled = engine[0] == "tiled"
    h = jnp.where(jnp.isnan(h), jnp.inf, h.astype(dtype))
    d0 = jnp.full(N, jnp.inf, dtype).at[start_flat].set(jnp.where(inside, 0.0, jnp.inf))
    d0 = d0.reshape(shape)

    d, rounds, pred = _fixed_point(
        edge_cost if tiled else _no_nan(edge_cost),
        h,
        d0,
        goal,
        offsets,
        inner,
        start=start,
        engine=engine,
    )
    cost = d.reshape(-1)[goal_flat]
    found = jnp.isfinite(cost) & inside
    off = jnp.asarray(np.asarray(offsets, np.int32).reshape(len(offsets), ndim))
    # Fast path: tight predecessors of the final labels. Their chain has non-increasing
    # labels and cost <= d[goal] (so it is optimal); it can only fail to reach the start
    # by cycling through zero-cost ties. Then (rarely; a while loop, so it costs nothing
    # otherwise) find a fewest-hops path inside the tight subgraph, which contains the
    # acyclic history of the relaxation from start to goal: its hop labels strictly
    # decrease along tight predecessors.
    walks = {"loop": _backtrack, "doubling": _backtrack_doubling, "kernel": _backtrack_kernel}
    backtrack = walks.get(extract, _backtrack_kernel)  # "labels": the kernel walk in redo
    if extract == "labels":  # no predecessor array (XLA drops the engine's)
        hops, buf, reached = _backtrack_labels(d, edge_cost, offsets, start, goal, found, max_len)
    else:
        hops, buf, reached = backtrack(pred, off, start, goal, found, max_len)

    def finish(hops, buf):  # (path, length, truncated) of a walk of hops + 1 nodes
        n_nodes = hops + 1
        length = jnp.where(found, jnp.minimum(n_nodes, max_len), 0).astype(jnp.int32)
        rows = jnp.arange(max_len)
        src_row = jnp.clip(length - 1 - rows, 0, max_len - 1)
        path = jnp.where((rows < length)[:, None], buf[src_row], goal)
        path = jnp.where(found, path, start).astype(jnp.int32)
        return path, length, found & (n_nodes > max_len)

    def redo(state):
        # The labels travel in the carry and are (formally) changed by the body: otherwise XLA
        # hoists this loop-invariant work out of the loop and runs it even for 0 iterations.
        d, _, _, _, _, r = state
        # the cleaned costs depend on r, so that XLA keeps them in this (rare) loop body
        clean = jnp.where(jnp.isnan(edge_cost) | (r < 0), jnp.inf, edge_cost)
        # tight edge u -> v = u + o: d[v] >= fl(d[u] + cost), evaluated at the destination v
        tight = [d >= _shift(d + clean[k], o, jnp.inf) for k, o in enumerate(offsets)]
        # unit cost on tight edges u -> u + o (written at the source u)
        unit = jnp.stack(
            [_shift(t, tuple(-v for v in o), False) for t, o in zip(tight, offsets, strict=True)]
        )
        unit = jnp.where(unit & jnp.isfinite(clean), jnp.asarray(1, dtype), jnp.inf)
        _, r2, hop_pred = _fixed_point(
            unit, jnp.zeros((), dtype), d0, goal, offsets, inner, boxes=False
        )
        hops, buf, _ = backtrack(hop_pred, off, start, goal, found, max_len)
        # ``+ 0 * r`` keeps d loop-variant in XLA's eyes (x * 0.0 is not folded for floats)
        d = d + jnp.zeros((), d.dtype) * r.astype(d.dtype)
        return (d, *finish(hops, buf), jnp.asarray(True), r + r2)

    # the result is assembled before the fallback's loop (whose test is a host sync), so
    # that nothing is left to launch after it
    init = (d, *finish(hops, buf), reached | ~found, rounds)
    _, path, length, truncated, _, rounds = lax.while_loop(lambda s: ~s[4], redo, init)
    cost = jnp.where(found, cost, jnp.inf)
    return ShortestPath(cost, path, length, found, truncated, rounds)


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def _shortest_path_vjp(edge_cost, start, goal, h, static):
    offsets, max_len, inner, extract, engine = static
    return _shortest_path_jit(
        edge_cost,
        start,
        goal,
        h,
        offsets=offsets,
        max_len=max_len,
        inner=inner,
        extract=extract,
        engine=engine,
    )


def _sp_fwd(edge_cost, start, goal, h, static):
    res = _shortest_path_vjp(edge_cost, start, goal, h, static)
    return res, (res, edge_cost, start, goal, h)


def _sp_bwd(static, saved, g):
    """d cost / d edge_cost[k][u] = 1 on each edge of the returned path (the optimum is
    piecewise linear in the costs; at ties this is one valid subgradient). Edges missing
    from a truncated path get no gradient."""
    res, edge_cost, start, goal, h = saved
    shape, dtype = edge_cost.shape, edge_cost.dtype
    offsets = jnp.asarray(static[0], jnp.int32)
    steps = res.path[1:] - res.path[:-1]  # (max_len - 1, ndim)
    k = jnp.argmax(jnp.all(steps[:, None, :] == offsets[None], axis=-1), axis=-1)
    valid = (jnp.arange(steps.shape[0]) < res.length - 1) & res.found
    gc = jnp.where(valid, g.cost, 0).astype(dtype)
    src = tuple(res.path[:-1].T)
    grad = jnp.zeros(shape, dtype).at[(k,) + src].add(gc)
    f0 = jax.dtypes.float0
    return grad, np.zeros(start.shape, f0), np.zeros(goal.shape, f0), jnp.zeros_like(h)


_shortest_path_vjp.defvjp(_sp_fwd, _sp_bwd)
# called eagerly, a custom_vjp function is re-traced on every call (about 1 ms of Python);
# under jit the call is one cached dispatch, and grad still sees the custom rule
_solve = jax.jit(_shortest_path_vjp, static_argnums=4)


# The public call's checks: True, one executable before the search whose flags are copied
# to the host while the search runs; False, inside the search's executable (read after it).
_CHECKS_FIRST = True


@functools.partial(jax.jit, static_argnums=(4, 5))
def _solve_checked(edge_cost, start, goal, h, static, kinds, operands):
    """:data:`_solve` and the public call's input checks in one executable (one dispatch,
    one read-back): (result, (len(kinds),) bool flags)."""
    return _shortest_path_vjp(edge_cost, start, goal, h, static), _check_flags(kinds, operands)


@functools.partial(jax.jit, static_argnums=(0, 1))
def _eval_heuristic(heuristic, shape, goal):
    """heuristic(coords, goal) as one compiled computation (not op by op)."""
    coords = jnp.stack(jnp.meshgrid(*[jnp.arange(n) for n in shape], indexing="ij"), -1)
    return jnp.asarray(heuristic(coords, goal))


def shortest_path(
    edge_cost: Array,
    offsets: Array,
    start: Array,
    goal: Array,
    heuristic=None,
    *,
    max_len: int | None = None,
    inner: int = 8,
    extract: str = "auto",
    engine: str = "auto",
    block: int = 8,
    chunk: int | None = None,
    tile=(2, 8, 32),
    local: int = 4,
) -> ShortestPath:
    """Exact shortest path between two grid points (Dijkstra optimum, A*-style pruning).

    Arguments:
        edge_cost: (K, *grid_shape) float; ``edge_cost[k][u]`` is the cost of the move
            ``u -> u + offsets[k]``; ``inf`` = no edge; moves leaving the grid are
            ignored. Must be >= 0 (checked when concrete; NaN counts as no edge under jit).
        offsets: (K, ndim) int, concrete (static): the moves.
        start: (ndim,) int grid point.
        goal: (ndim,) int grid point.
        heuristic: None (zero), a grid_shape array, or a callable
            ``heuristic(coords, goal) -> grid_shape array`` with ``coords`` the
            (*grid_shape, ndim) int32 grid points. Must be admissible (a lower bound of
            the remaining cost to ``goal``) for the result to be optimal.
        max_len: rows of ``path`` (static). Default ``prod(grid_shape)``, the most
            nodes a shortest path (a simple path) can have, so never truncated; pass a
            smaller bound to save memory in large batches (``truncated`` flags overflow).
        inner: dense steps per convergence check (static, default 8); a dense search
            overshoots the converged state by fewer than ``inner`` steps.
        engine: relaxation of one problem (static): ``"blocks"`` (block-sparse: only
            the blocks an edge from a changed label enters are relaxed, see
            :mod:`ojax._blocks`), ``"dense"`` (every cell of a growing box per step),
            ``"tiled"`` (one GPU kernel per round over tiles of ``tile`` cells, each
            active tile running ``local`` sweeps on its cells, :mod:`ojax._tiled`; 3-D
            grids with unit moves only; on the CPU it runs interpreted, for tests) or
            ``"auto"``: blocks on the CPU, tiled on a GPU where it applies, dense
            otherwise. Batches of start/goal pairs sharing the costs run in one tiled
            kernel (tiled engine) or as a trailing axis of dense steps (costs read once
            per step; blocks and dense engines off the CPU).
        block: cells per axis of a block (static, ``engine="blocks"``; default 8).
        chunk: blocks relaxed per gather (static; the rest of a step's list, fewer than
            ``chunk``, runs in gathers of ``chunk // 8``); default on CPU half the
            blocks, clipped to [16, 256]; 512 elsewhere.
        tile: cells per axis of a tile (static, ``engine="tiled"``; powers of two,
            default (2, 8, 32), the fastest measured on an H100 and an H200). The
            tiled engine runs one search in fused rounds (each tile program reads the
            previous round's side flags itself: one kernel launch per round, 12 rounds
            per host synchronisation) and a batch in unfused rounds (pairs: a member
            loop in each tile's program; cost arrays: a work list of the active (tile,
            member) items on 1 024 programs; 2 rounds per synchronisation), the faster
            layouts measured on an H100.
        local: Gauss-Seidel sweeps of an active tile per round (static,
            ``engine="tiled"``; default 4).
        extract: path read-back (static): ``"loop"`` (a sequential walk, 8 hops per
            loop iteration; best on CPU), ``"doubling"`` (pointer doubling, log2(N)
            vectorized gathers for each of the ``max_len`` rows, no per-hop loop),
            ``"kernel"`` (the walk inside one Pallas program: no host synchronisation
            per hop; interpreted on the CPU), ``"labels"`` (that walk finding each
            hop's tight predecessor from the labels and the costs: no pass over the
            grid for predecessors; needs K * prod(grid_shape) < 2**31) or ``"auto"``
            (loop on CPU, labels elsewhere: 64 vmapped 100^3 searches about 4 ms
            faster than with doubling on an H200, 26.9 against 30.9 ms for pairs and
            27.6 against 32.2 ms for cost arrays; one search within noise).

    Returns:
        :class:`ShortestPath` (``cost``, ``path``, ``length``, ``found``, ...).

    Example:
        >>> import jax.numpy as jnp, ojax
        >>> offs = ojax.grid_offsets(2, 4)
        >>> cost = jnp.ones((4, 3, 3))
        >>> r = ojax.shortest_path(cost, offs, jnp.array([0, 0]), jnp.array([2, 2]))
        >>> float(r.cost), int(r.length)
        (4.0, 5)
    """
    offs_np = _concrete(offsets)
    if offs_np is None:
        raise ValueError("offsets must be concrete (static), not traced")
    offs_np = np.asarray(offs_np)
    edge_cost = jnp.asarray(edge_cost)
    if not jnp.issubdtype(edge_cost.dtype, jnp.floating):
        edge_cost = edge_cost.astype(jnp.result_type(float))
    if edge_cost.ndim < 2:
        raise ValueError(f"edge_cost must have shape (K, *grid_shape), got {edge_cost.shape}")
    shape = edge_cost.shape[1:]
    ndim = len(shape)
    if offs_np.shape != (edge_cost.shape[0], ndim) or not np.issubdtype(offs_np.dtype, np.integer):
        raise ValueError(
            f"offsets must be an int array of shape (K, ndim) = ({edge_cost.shape[0]}, {ndim}),"
            f" got {offs_np.dtype} {offs_np.shape}"
        )
    # Checks of device values run on the device (no copy of the costs to the host), in
    # one executable dispatched before the search, and are read back in one transfer that
    # overlaps the search (see _CHECKS_FIRST): on an H200 each eager dispatch cost
    # 0.2-0.9 ms and each read-back 0.5-1.1 ms (the public call had 1.3-1.9 ms of fixed
    # overhead with separate checks, 13 Dec 2026). Host values are checked at once.
    checks = []  # (static kind, device operand, message maker)
    if not isinstance(edge_cost, jax.core.Tracer):
        checks.append(("cost", edge_cost, lambda: _NEGATIVE_COST))
    for name, p in (("start", start), ("goal", goal)):
        if isinstance(p, jax.core.Tracer):
            continue
        if isinstance(p, jax.Array):  # metadata now, the range with the search
            if p.shape != (ndim,) or not jnp.issubdtype(p.dtype, jnp.integer):
                raise ValueError(
                    f"{name} must be an int array of shape ({ndim},), got {p.dtype} {p.shape}"
                )
            checks.append((("outside", tuple(shape)), p, _out_of_grid(name, p, shape)))
            continue
        p_np = np.asarray(p)
        if p_np.shape != (ndim,) or not np.issubdtype(p_np.dtype, np.integer):
            raise ValueError(f"{name} must be an int array of shape ({ndim},), got {p_np!r}")
        if _outside_host(p_np, shape):
            raise ValueError(_out_of_grid(name, p_np, shape)())
    if extract not in ("auto", "loop", "doubling", "kernel", "labels"):
        raise ValueError(
            f"extract must be 'auto', 'loop', 'doubling', 'kernel' or 'labels', got {extract!r}"
        )
    if int(inner) < 1:
        raise ValueError(f"inner must be >= 1, got {inner}")
    unit3, keep, offs_t = _moves(offs_np.tobytes(), offs_np.dtype.str, offs_np.shape)
    if engine == "auto":  # measured: MODEL.md "The engine", BENCHMARKS.md "Gait planning"
        backend = jax.default_backend()
        engine = (
            "blocks" if backend == "cpu" else "tiled" if backend == "gpu" and unit3 else "dense"
        )
    if engine not in ("blocks", "dense", "tiled"):
        raise ValueError(f"engine must be 'auto', 'blocks', 'dense' or 'tiled', got {engine!r}")
    if engine == "tiled" and not unit3:
        raise ValueError(
            "engine='tiled' needs a 3-D grid and moves of at most one cell per axis, got "
            f"grid {tuple(shape)} and offsets with reach {int(np.abs(offs_np).max(initial=0))}"
        )
    tile = tuple(int(t) for t in np.broadcast_to(np.asarray(tile), (3,)))
    if any(t < 1 or t & (t - 1) for t in tile):
        raise ValueError(f"tile must be powers of two >= 1 per axis, got {tile}")
    if int(local) < 1:
        raise ValueError(f"local must be >= 1, got {local}")
    if int(block) < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    if chunk is None:  # CPU: half the blocks, 16 to 256 (measured, MODEL.md "The engine")
        nblk = math.prod(-(-n // int(block)) for n in shape)
        chunk = max(16, min(256, nblk // 2)) if jax.default_backend() == "cpu" else 512
    if int(chunk) < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    eng = {
        "blocks": ("blocks", int(block), int(chunk), 1, 1),
        # fused rounds, packed flags, batches unfused (cost arrays on a work list of active
        # items), unpadded costs: the options of ojax._tiled.tiled_options after the tile
        "tiled": ("tiled", tile, int(local)) + _TILED_DEFAULTS,
        "dense": ("dense",),
    }[engine]
    N = math.prod(shape)
    max_len = N if max_len is None else int(max_len)
    if max_len < 1:
        raise ValueError(f"max_len must be >= 1, got {max_len}")
    # the labels walk indexes the costs with int32 flat indices
    small = edge_cost.shape[0] * N < 2**31
    if extract == "auto":  # measured: BENCHMARKS.md "Gait planning" (fifth session)
        extract = "loop" if jax.default_backend() == "cpu" else "labels" if small else "doubling"
    if extract == "labels" and not small:
        raise ValueError(
            f"extract='labels' needs K * prod(grid_shape) < 2**31, got {edge_cost.shape[0] * N}"
        )
    # internally ndim >= 2 (a trailing unit axis for 1-D grids), and no zero moves
    cost_in = edge_cost
    if ndim == 1:  # a second axis of one cell (the engines are written for ndim >= 2)
        cost_in = edge_cost[..., None]
    if not all(keep):  # zero moves are dropped
        cost_in = cost_in[np.flatnonzero(keep)]
    if heuristic is None:  # a host zero (no eager device op)
        h = np.zeros((), cost_in.dtype)
    elif callable(heuristic):
        h = _eval_heuristic(heuristic, tuple(shape), jnp.asarray(goal))
    else:
        h = jnp.asarray(heuristic)
    if h.ndim and h.shape != shape:
        raise ValueError(f"heuristic must have the grid shape {shape}, got {h.shape}")
    if heuristic is not None and not isinstance(h, jax.core.Tracer):
        checks.append(("nan", h, lambda: "heuristic must not be NaN (valid range [-inf, inf])"))
    if ndim == 1:
        h = h[..., None] if h.ndim else h
    start = jnp.concatenate([jnp.asarray(start), jnp.zeros(1, jnp.int32)]) if ndim == 1 else start
    goal = jnp.concatenate([jnp.asarray(goal), jnp.zeros(1, jnp.int32)]) if ndim == 1 else goal
    if not any(keep):  # no moves at all: only start == goal is reachable (one inf move)
        cost_in = jnp.full((1,) + cost_in.shape[1:], jnp.inf, cost_in.dtype)
    static = (offs_t, max_len, int(inner), extract, eng)
    start, goal = (p if isinstance(p, jax.Array) else np.asarray(p) for p in (start, goal))
    if not checks:
        res = _solve(cost_in, start, goal, h, static)
    else:
        kinds, operands = tuple(k for k, _, _ in checks), tuple(x for _, x, _ in checks)
        if _CHECKS_FIRST:  # the flags travel to the host while the search runs
            flags = _check_flags(kinds, operands)
            if not isinstance(flags, jax.core.Tracer):
                flags.copy_to_host_async()
            res = _solve(cost_in, start, goal, h, static)
        else:
            res, flags = _solve_checked(cost_in, start, goal, h, static, kinds, operands)
        if not isinstance(flags, jax.core.Tracer):
            for bad, (_, _, message) in zip(np.asarray(flags), checks, strict=True):
                if bad:
                    raise ValueError(message())
        else:  # under an outer trace: concrete grid points are read on the host, once
            for kind, p, message in checks:  # (a closed-over constant's cost is not)
                p_np = _concrete(p) if kind[0] == "outside" else None
                if p_np is not None and _outside_host(p_np, shape):
                    raise ValueError(message())
    if ndim == 1:
        res = res._replace(path=res.path[:, :1])
    return res
