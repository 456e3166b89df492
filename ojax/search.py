"""Exact single-pair shortest paths on dense grid graphs, vectorized for XLA.

The graph is implicit: a node is an integer point of ``grid_shape`` and move ``k`` goes
from ``u`` to ``u + offsets[k]`` at cost ``edge_cost[k][u]`` (``inf`` = no edge). The
engine is a label-correcting method (Bellman-Ford family) written for dense arrays:
the labels and the costs are padded with ``inf`` once, and one Jacobi step computes
``d[u] = min(d[u], min_k d[u - off_k] + cost_k[u - off_k])`` with one static window per
move (gather-by-shift, no scatter): a single vectorized fused loop over the grid. Steps
run in a ``lax.while_loop`` that checks convergence every ``inner`` steps and stops at
the first check where no label that can still matter changed, so the step count is the
hop depth of the shortest-path tree around the goal, not the node count; it is bounded
by the node count (after r steps every node whose shortest path has <= r hops is exact).

A*-style pruning keeps exactness: with an admissible heuristic ``h`` (a lower bound of
the remaining cost) and ``UB = d[goal]``, only nodes with ``d[u] + h[u] < UB`` relax
their out-edges. At a fixed point of this pruned relaxation ``d[goal]`` is the optimum:
on an optimal path the first node with a wrong label would have an exact, active
predecessor (``d + h <= optimum < UB``) whose edge was relaxed. The zero heuristic
already prunes every node farther than the goal.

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

from ojax.design import Array

__all__ = ["ShortestPath", "grid_offsets", "shortest_path"]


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
        rounds: () int32 Jacobi steps run (diagnostic; a multiple of ``inner``, plus the
            steps of the zero-cost-tie fallback when it ran).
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


def _shift(a: Array, r: tuple[int, ...], fill) -> Array:
    """out[y] = a[y - r] (``fill`` where y - r leaves the array); static r."""
    if not any(r):
        return a
    pads = [(max(ri, 0), max(-ri, 0)) for ri in r]
    p = jnp.pad(a, pads, constant_values=fill)
    idx = tuple(slice(max(-ri, 0), max(-ri, 0) + n) for ri, n in zip(r, a.shape, strict=True))
    return p[idx]


def _active(d, h, ub):
    """Source labels that may still improve the goal (A* pruning), else inf."""
    return jnp.where(d + h < ub, d, jnp.inf)


def _jacobi(dp, cost_pad, hp, goal_flat, offsets, pad, inner: int):
    """``inner`` dense Jacobi steps on inf-padded labels ``dp`` (gather-by-shift).

    Every move is a static window of the padded labels and of the padded costs, so one
    step is one vectorized fused loop over the grid (no scatter) and an in-place update.
    """
    shape = tuple(n - 2 * p for n, p in zip(dp.shape, pad, strict=True))
    interior = tuple(slice(p, p + n) for p, n in zip(pad, shape, strict=True))

    def step(_, dp):
        ub = dp.reshape(-1)[goal_flat]
        src = _active(dp, hp, ub)
        best = dp[interior]
        for k, o in enumerate(offsets):
            w = tuple(slice(p - oi, p - oi + n) for p, oi, n in zip(pad, o, shape, strict=True))
            best = jnp.minimum(best, src[w] + cost_pad[k][w])
        return lax.dynamic_update_slice(dp, best, pad)

    return lax.fori_loop(0, inner, step, dp)


def _fixed_point(edge_cost, h, d0, goal, offsets, inner):
    """Relax until no label that can still improve the goal changes (<= N + 1 rounds).

    Returns the labels (upper bounds everywhere, exact at the goal) and the rounds run.
    """
    shape = d0.shape
    N = math.prod(shape)
    ndim = len(shape)
    pad = tuple(max(abs(o[a]) for o in offsets) for a in range(ndim))
    spec = [(p, p) for p in pad]
    cost_pad = jnp.pad(edge_cost, [(0, 0)] + spec, constant_values=jnp.inf)
    dp0 = jnp.pad(d0, spec, constant_values=jnp.inf)
    hp = jnp.pad(jnp.broadcast_to(h, shape), spec)
    pshape = dp0.shape
    goal_flat = jnp.ravel_multi_index(tuple(goal + jnp.asarray(pad)), pshape, mode="clip")
    is_goal = (jnp.arange(math.prod(pshape)) == goal_flat).reshape(pshape)

    def cond(state):
        return state[1] & (state[2] * inner < N + 1)

    def body(state):
        dp, _, r = state
        dp_new = _jacobi(dp, cost_pad, hp, goal_flat, offsets, pad, inner)
        ub = dp_new.reshape(-1)[goal_flat]
        # a label change matters if the node can still improve the goal, or is the goal
        matters = (dp_new + hp < ub) | is_goal
        changed = jnp.any((dp_new < dp) & matters)
        return dp_new, changed, r + 1

    dp, _, rounds = lax.while_loop(cond, body, (dp0, jnp.asarray(True), jnp.int32(0)))
    interior = tuple(slice(p, p + n) for p, n in zip(pad, shape, strict=True))
    pred = _tight_pred(dp, cost_pad, offsets, pad)
    return dp[interior], rounds * inner, pred


def _tight_pred(dp, cost_pad, offsets, pad):
    """pred[u] = argmin_k d[u - off_k] + cost_k[u - off_k] (first k on ties), int8/int32.

    ``dp`` and ``cost_pad`` are the inf-padded labels and costs (static windows, as in
    :func:`_jacobi`); unreachable nodes get -1.
    """
    shape = tuple(n - 2 * p for n, p in zip(dp.shape, pad, strict=True))
    best = jnp.full(shape, jnp.inf, dp.dtype)
    arg = jnp.full(shape, -1, jnp.int8 if len(offsets) < 127 else jnp.int32)
    for k, o in enumerate(offsets):
        w = tuple(slice(p - oi, p - oi + n) for p, oi, n in zip(pad, o, shape, strict=True))
        cand = dp[w] + cost_pad[k][w]
        better = cand < best
        best = jnp.where(better, cand, best)
        arg = jnp.where(better, jnp.asarray(k, arg.dtype), arg)
    return arg


def _backtrack(pred, off, start, goal, found, max_len):
    """Follow ``pred`` from the goal: (hops, buffer goal-first, reached start)."""
    N = pred.size
    buf0 = jnp.broadcast_to(goal, (max_len, goal.shape[0])).astype(jnp.int32)

    def cond(s):
        node, steps, _ = s
        return found & jnp.any(node != start) & (steps < N)

    def body(s):
        node, steps, buf = s
        k = pred[tuple(node)].astype(jnp.int32)
        node = jnp.clip(node - off[jnp.maximum(k, 0)], 0, jnp.asarray(pred.shape, jnp.int32) - 1)
        buf = lax.cond(
            steps + 1 < max_len,
            lambda b: lax.dynamic_update_index_in_dim(b, node, steps + 1, 0),
            lambda b: b,
            buf,
        )
        return node, steps + 1, buf

    node, hops, buf = lax.while_loop(cond, body, (goal, jnp.int32(0), buf0))
    return hops, buf, jnp.all(node == start)


def _backtrack_doubling(pred, off, start, goal, found, max_len):
    """:func:`_backtrack` without a sequential loop (pointer doubling), for accelerators.

    P[u] = predecessor of u (the start and nodes without one point to themselves, so the
    start absorbs). Squaring P log2(N) times gives P^(2^j); the i-th node from the goal is
    P^i(goal), assembled from the binary digits of i for all i < max_len at once.
    """
    shape = pred.shape
    N = pred.size
    ndim = len(shape)
    dims = jnp.asarray(shape, jnp.int32)
    coords = jnp.stack(jnp.unravel_index(jnp.arange(N, dtype=jnp.int32), shape), -1)
    k = pred.reshape(-1).astype(jnp.int32)
    prev = jnp.clip(coords - off[jnp.maximum(k, 0)], 0, dims - 1)
    P = jnp.ravel_multi_index(tuple(prev.T), shape, mode="clip").astype(jnp.int32)
    start_f = jnp.ravel_multi_index(tuple(start), shape, mode="clip").astype(jnp.int32)
    goal_f = jnp.ravel_multi_index(tuple(goal), shape, mode="clip").astype(jnp.int32)
    P = jnp.where(k < 0, jnp.arange(N, dtype=jnp.int32), P).at[start_f].set(start_f)
    i = jnp.arange(max_len, dtype=jnp.int32)
    node = jnp.full(max_len, goal_f, jnp.int32)
    levels = max(int(np.ceil(np.log2(max(N, max_len, 2)))), 1)
    for j in range(levels + 1):  # 2^levels >= N: enough to reach the start if it can be
        if (1 << j) < max_len:
            node = jnp.where((i >> j) & 1 == 1, P[node], node)
        P = P[P]
    reached = P[goal_f] == start_f
    at_start = node == start_f
    hops = jnp.where(at_start[-1], jnp.sum(~at_start), max_len).astype(jnp.int32)
    buf = jnp.stack(jnp.unravel_index(node, shape), -1).astype(jnp.int32).reshape(max_len, ndim)
    return hops, buf, reached & found


@functools.partial(jax.jit, static_argnames=("offsets", "max_len", "inner", "extract"))
def _shortest_path_jit(edge_cost, start, goal, h, *, offsets, max_len, inner, extract):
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
    edge_cost = jnp.where(jnp.isnan(edge_cost), jnp.inf, edge_cost)
    h = jnp.where(jnp.isnan(h), jnp.inf, h.astype(dtype))
    d0 = jnp.full(N, jnp.inf, dtype).at[start_flat].set(jnp.where(inside, 0.0, jnp.inf))
    d0 = d0.reshape(shape)

    d, rounds, pred = _fixed_point(edge_cost, h, d0, goal, offsets, inner)
    cost = d.reshape(-1)[goal_flat]
    found = jnp.isfinite(cost) & inside
    off = jnp.asarray(np.asarray(offsets, np.int32).reshape(len(offsets), ndim))
    # Fast path: tight predecessors of the final labels. Their chain has non-increasing
    # labels and cost <= d[goal] (so it is optimal); it can only fail to reach the start
    # by cycling through zero-cost ties. Then (rarely; a while loop, so it costs nothing
    # otherwise) find a fewest-hops path inside the tight subgraph, which contains the
    # acyclic history of the relaxation from start to goal: its hop labels strictly
    # decrease along tight predecessors.
    backtrack = _backtrack if extract == "loop" else _backtrack_doubling
    hops, buf, reached = backtrack(pred, off, start, goal, found, max_len)

    def redo(state):
        # The labels travel in the carry and are (formally) changed by the body: otherwise XLA
        # hoists this loop-invariant work out of the loop and runs it even for 0 iterations.
        d, _, _, _, r = state
        # tight edge u -> v = u + o: d[v] >= fl(d[u] + cost), evaluated at the destination v
        tight = [d >= _shift(d + edge_cost[k], o, jnp.inf) for k, o in enumerate(offsets)]
        # unit cost on tight edges u -> u + o (written at the source u)
        unit = jnp.stack(
            [_shift(t, tuple(-v for v in o), False) for t, o in zip(tight, offsets, strict=True)]
        )
        unit = jnp.where(unit & jnp.isfinite(edge_cost), jnp.asarray(1, dtype), jnp.inf)
        _, r2, hop_pred = _fixed_point(unit, jnp.zeros((), dtype), d0, goal, offsets, inner)
        hops, buf, _ = backtrack(hop_pred, off, start, goal, found, max_len)
        # ``+ 0 * r`` keeps d loop-variant in XLA's eyes (x * 0.0 is not folded for floats)
        return d + jnp.zeros((), d.dtype) * r.astype(d.dtype), hops, buf, jnp.asarray(True), r + r2

    _, hops, buf, _, rounds = lax.while_loop(
        lambda s: ~s[3], redo, (d, hops, buf, reached | ~found, rounds)
    )

    n_nodes = hops + 1
    length = jnp.where(found, jnp.minimum(n_nodes, max_len), 0).astype(jnp.int32)
    rows = jnp.arange(max_len)
    src_row = jnp.clip(length - 1 - rows, 0, max_len - 1)
    path = jnp.where((rows < length)[:, None], buf[src_row], goal)
    path = jnp.where(found, path, start).astype(jnp.int32)
    cost = jnp.where(found, cost, jnp.inf)
    return ShortestPath(cost, path, length, found, found & (n_nodes > max_len), rounds)


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def _shortest_path_vjp(edge_cost, start, goal, h, static):
    offsets, max_len, inner, extract = static
    return _shortest_path_jit(
        edge_cost, start, goal, h, offsets=offsets, max_len=max_len, inner=inner, extract=extract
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


def _concrete(x) -> np.ndarray | None:
    """NumPy value of ``x`` when it is concrete (not traced), else None."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x)
    except Exception:  # noqa: BLE001 - any non-materialisable value is "traced"
        return None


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
        inner: relaxation steps per convergence check (static, default 8); the search
            overshoots the converged state by fewer than ``inner`` steps.
        extract: path read-back (static): ``"loop"`` (a sequential walk, one step per
            hop; best on CPU), ``"doubling"`` (pointer doubling, log2(N) vectorized
            gathers, no per-hop loop; best on accelerators) or ``"auto"`` (loop on CPU).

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
    c_np = _concrete(edge_cost)
    if c_np is not None and (np.any(c_np < 0) or np.any(np.isnan(c_np))):
        raise ValueError("edge_cost must be >= 0 or inf (valid range [0, inf]); got negative/NaN")
    for name, p in (("start", start), ("goal", goal)):
        p_np = _concrete(p)
        if p_np is not None:
            if p_np.shape != (ndim,) or not np.issubdtype(p_np.dtype, np.integer):
                raise ValueError(f"{name} must be an int array of shape ({ndim},), got {p_np!r}")
            if np.any(p_np < 0) or np.any(p_np >= np.asarray(shape)):
                raise ValueError(f"{name} must lie in the grid [0, {shape}), got {p_np}")
    if extract == "auto":
        extract = "loop" if jax.default_backend() == "cpu" else "doubling"
    if extract not in ("loop", "doubling"):
        raise ValueError(f"extract must be 'auto', 'loop' or 'doubling', got {extract!r}")
    if int(inner) < 1:
        raise ValueError(f"inner must be >= 1, got {inner}")
    N = math.prod(shape)
    max_len = N if max_len is None else int(max_len)
    if max_len < 1:
        raise ValueError(f"max_len must be >= 1, got {max_len}")
    # internally ndim >= 2 (a trailing unit axis for 1-D grids), and no zero moves
    keep = np.any(offs_np != 0, axis=1)
    cost_in, offs_in = edge_cost, offs_np
    if ndim == 1:
        cost_in = edge_cost[..., None]
        offs_in = np.concatenate([offs_np, np.zeros((len(offs_np), 1), offs_np.dtype)], 1)
    if not np.all(keep):
        cost_in, offs_in = cost_in[np.flatnonzero(keep)], offs_in[keep]
    if heuristic is None:
        h = jnp.zeros((), cost_in.dtype)
    elif callable(heuristic):
        coords = jnp.stack(jnp.meshgrid(*[jnp.arange(n) for n in shape], indexing="ij"), -1)
        h = jnp.asarray(heuristic(coords, jnp.asarray(goal)))
    else:
        h = jnp.asarray(heuristic)
    if h.ndim and h.shape != shape:
        raise ValueError(f"heuristic must have the grid shape {shape}, got {h.shape}")
    h_np = _concrete(h)
    if h_np is not None and np.any(np.isnan(h_np)):
        raise ValueError("heuristic must not be NaN (valid range [-inf, inf])")
    if ndim == 1:
        h = h[..., None] if h.ndim else h
    start = jnp.concatenate([jnp.asarray(start), jnp.zeros(1, jnp.int32)]) if ndim == 1 else start
    goal = jnp.concatenate([jnp.asarray(goal), jnp.zeros(1, jnp.int32)]) if ndim == 1 else goal
    if offs_in.shape[0] == 0:  # no moves at all: only start == goal is reachable
        cost_in = jnp.full((1,) + cost_in.shape[1:], jnp.inf, cost_in.dtype)
        offs_in = np.zeros((1, offs_in.shape[1]), np.int64)
        offs_in[0, 0] = 1
    static = (tuple(tuple(int(v) for v in o) for o in offs_in), max_len, int(inner), extract)
    res = _shortest_path_vjp(cost_in, jnp.asarray(start), jnp.asarray(goal), h, static)
    if ndim == 1:
        res = res._replace(path=res.path[:, :1])
    return res
