"""The public call: :func:`shortest_path`, its result :class:`ShortestPath` and
:func:`grid_offsets`; input checks, the choice of engine and read-back, the path
assembly and the custom VJP around the relaxation of :mod:`ojax.search._engines`."""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ojax.search._backtrack import tight_hops, walk_doubling, walk_kernel, walk_labels, walk_loop
from ojax.search._engines import fixed_point
from ojax.search._grid import no_nan
from ojax.search._inputs import (
    NEGATIVE_COST,
    check_flags,
    concrete,
    count,
    grid_point_meta,
    out_of_grid,
    outside_host,
)
from ojax.search._tiled import TiledOptions, supports_tiled

__all__ = ["ShortestPath", "grid_offsets", "shortest_path"]

ENGINES = ("auto", "blocks", "tiled", "dense")
# the zero-cost-tie fallback walks a predecessor array: the walk of each read-back's kind
_FALLBACK_WALK = {"loop": walk_loop, "doubling": walk_doubling, "labels": walk_kernel}


@functools.lru_cache(maxsize=256)
def _moves(raw: bytes, dtype: str, shape: tuple):
    """Static plan of the moves (cached: the offsets of a call are its static part, and
    recomputing this in Python on every call is not free): whether the tiled engine applies,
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
        rounds: () int32 relaxation work run (a diagnostic): block-sparse steps, dense
            steps (a multiple of 8) or tiled kernel rounds, plus the breadth-first steps of
            the zero-cost-tie fallback when it ran.
    """

    cost: jax.Array
    path: jax.Array
    length: jax.Array
    found: jax.Array
    truncated: jax.Array
    rounds: jax.Array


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


# ----------------------------------------------------------------------------- the search


@functools.partial(jax.jit, static_argnames=("offsets", "max_len", "walk", "engine"))
def _shortest_path_jit(edge_cost, start, goal, h, *, offsets, max_len, walk, engine):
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
    # NaN and negative costs (only possible under a trace; rejected eagerly) are no edge.
    # The tiled engine replaces them where it reads the costs (no cleaned copy of the
    # costs in memory); the other engines get a cleaned copy, and every read-back treats
    # them the same way, so the returned cost is the cost of the returned path.
    tiled = engine[0] == "tiled"
    h = jnp.where(jnp.isnan(h), jnp.inf, h.astype(dtype))
    d0 = jnp.full(N, jnp.inf, dtype).at[start_flat].set(jnp.where(inside, 0.0, jnp.inf))
    d0 = d0.reshape(shape)

    d, rounds, pred = fixed_point(
        edge_cost if tiled else no_nan(edge_cost), h, d0, goal, offsets, start=start, engine=engine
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
    backtrack = _FALLBACK_WALK[walk]
    if walk == "labels":  # no predecessor array (XLA drops the engine's)
        hops, buf, reached = walk_labels(d, edge_cost, offsets, start, goal, found, max_len)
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
        # the cleaned costs depend on r, so that XLA keeps them (and the padded copy of them
        # that tight_hops makes) in this rare loop body instead of hoisting them before it
        clean = jnp.where((edge_cost >= 0) & (r >= 0), edge_cost, jnp.inf)
        hop_pred, steps = tight_hops(d, clean, offsets, start, goal)
        hops, buf, _ = backtrack(hop_pred, off, start, goal, found, max_len)
        # ``+ 0 * r`` keeps d loop-variant in XLA's eyes (x * 0.0 is not folded for floats)
        d = d + jnp.zeros((), d.dtype) * r.astype(d.dtype)
        return (d, *finish(hops, buf), jnp.asarray(True), r + steps)

    # the result is assembled before the fallback's loop (whose test is a host sync), so
    # that nothing is left to launch after it
    init = (d, *finish(hops, buf), reached | ~found, rounds)
    _, path, length, truncated, _, rounds = lax.while_loop(lambda s: ~s[4], redo, init)
    cost = jnp.where(found, cost, jnp.inf)
    return ShortestPath(cost, path, length, found, truncated, rounds)


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def _shortest_path_vjp(edge_cost, start, goal, h, static):
    offsets, max_len, walk, engine = static
    return _shortest_path_jit(
        edge_cost, start, goal, h, offsets=offsets, max_len=max_len, walk=walk, engine=engine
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
# called eagerly, a custom_vjp function is re-traced on every call (Python work each time);
# under jit the call is one cached dispatch, and grad still sees the custom rule
_solve = jax.jit(_shortest_path_vjp, static_argnums=4)


@functools.partial(jax.jit, static_argnums=(0, 1))
def _eval_heuristic(heuristic, shape, goal):
    """heuristic(coords, goal) as one compiled computation (not op by op)."""
    coords = jnp.stack(jnp.meshgrid(*[jnp.arange(n) for n in shape], indexing="ij"), -1)
    return jnp.asarray(heuristic(coords, goal))


def shortest_path(
    edge_cost: jax.Array,
    offsets: jax.Array,
    start: jax.Array,
    goal: jax.Array,
    heuristic=None,
    *,
    max_len: int | None = None,
    engine: str = "auto",
) -> ShortestPath:
    """Exact shortest path between two points of a grid graph (the Dijkstra optimum).

    The graph is implicit: a node is an integer point of ``grid_shape`` and move ``k``
    goes from ``u`` to ``u + offsets[k]`` at cost ``edge_cost[k][u]``. The method,
    its exactness and the engines: :mod:`ojax.search`.

    Arguments:
        edge_cost: (K, *grid_shape) float; ``edge_cost[k][u]`` is the cost of the move
            ``u -> u + offsets[k]``; ``inf`` = no edge; moves leaving the grid are
            ignored; the grid must not be empty. Valid range [0, inf]: checked when
            concrete (a ValueError naming ``edge_cost``); under a transformation (``jit``,
            ``vmap``, ``grad``) a NaN or negative cost is not rejected and counts as no
            edge, the same as ``inf``. Integer costs are converted to the default float
            dtype; bool and complex costs are rejected.
        offsets: (K, ndim) int, concrete (static): the moves. Any reach; zero moves are
            ignored.
        start: (ndim,) int grid point (an integer dtype also when traced: a float or
            bool start is rejected, never rounded; a traced one outside the grid, e.g.
            under ``vmap``, gives ``found=False``).
        goal: (ndim,) int grid point (likewise).
        heuristic: None (zero), a grid_shape array, or a callable
            ``heuristic(coords, goal) -> grid_shape array`` with ``coords`` the
            (*grid_shape, ndim) int32 grid points. Must be admissible (a lower bound of
            the remaining cost to ``goal``) for the result to be optimal; an admissible
            heuristic only prunes work (A*-style).
        max_len: rows of ``path`` (static): an integer >= 1 (Python or NumPy int; bools
            and floats, even integral ones, are rejected). Default ``prod(grid_shape)``,
            the most nodes a shortest path (a simple path) can have, so never truncated;
            pass a smaller bound to save memory in large batches (``truncated`` flags
            overflow).
        engine: the relaxation (static): ``"blocks"`` (block-sparse steps), ``"tiled"``
            (one Pallas/Triton GPU kernel per round; 3-D grids with moves of at most one
            cell per axis only; on the CPU it runs in Pallas's interpreter, for tests),
            ``"dense"`` (every cell of a growing box per step) or ``"auto"``: blocks on
            the CPU, tiled on a GPU where it applies and the grid has at least
            ``TILED_MIN_CELLS`` (20^3) cells, dense otherwise. Every engine gives
            the same optimum (and path, unless several paths are optimal).

    Returns:
        :class:`ShortestPath` with ``cost`` () (``inf`` when not found), ``path``
        (max_len, ndim) int32 (start first, the goal at row ``length - 1`` and in the
        rows after it; every row the start when not found), ``length`` () int32 (0 when
        not found), ``found`` () bool (the goal is reachable), ``truncated`` () bool
        (the optimal path has more than ``max_len`` nodes: ``path`` then holds its last
        ``max_len``) and ``rounds`` () int32 (relaxation steps or rounds run, a
        diagnostic). Under ``vmap`` every field gets a leading batch axis. When found
        and not truncated, ``cost`` is the sum of ``edge_cost`` over the edges of the
        returned path (every engine), the costs read as above (NaN or negative: no
        edge, never on the path).

    Raises:
        ValueError: naming the argument, for inputs of the wrong shape or dtype (also
            when traced: shapes and dtypes are static), a ``max_len`` that is not an
            integer >= 1, negative or NaN costs, a NaN heuristic or a start or goal
            outside the grid (checked where the values are concrete: also under an
            outer ``jit`` for concrete start and goal), an unknown ``engine``, or
            ``engine="tiled"`` on a grid it does not handle.

    Differentiation: ``jax.grad`` of ``cost`` with respect to ``edge_cost`` is 1 on each
    edge of the returned path and 0 elsewhere (a custom VJP: the optimum is piecewise
    linear in the costs; at ties this is one valid subgradient; edges missing from a
    truncated path get none). ``start``, ``goal`` and ``heuristic`` get zero gradients.

    Transformations: ``jit`` and ``vmap`` apply (over start/goal pairs, heuristics, cost
    arrays or several of them). Each member of a ``vmap`` gets the ``cost``, ``path``,
    ``length``, ``found`` and ``truncated`` of the one-at-a-time call. On the CPU the
    members run one after the other; on accelerators members that share the costs run
    in one relaxation that reads the costs once per step, and the tiled engine runs
    every batch in one kernel per round.

    Example:
        >>> import jax.numpy as jnp, ojax
        >>> offs = ojax.grid_offsets(2, 4)
        >>> cost = jnp.ones((4, 3, 3))
        >>> r = ojax.shortest_path(cost, offs, jnp.array([0, 0]), jnp.array([2, 2]))
        >>> float(r.cost), int(r.length), bool(r.found)
        (4.0, 5, True)
        >>> r.path[0].tolist(), r.path[int(r.length) - 1].tolist()
        ([0, 0], [2, 2])
    """
    return _search(edge_cost, offsets, start, goal, heuristic, max_len=max_len, engine=engine)


#: Fewest grid cells for which ``engine="auto"`` takes the tiled kernel on a GPU. Below it
#: the dense engine: on small grids its rounds cost about as little, and it compiles in about
#: half the time (an H100, 4096 designs' gaits on 12^3 grids: compile 10.6 s and run 0.14 s
#: against 19.0 s and 0.10 s; BENCHMARKS.md).
TILED_MIN_CELLS = 20**3


def _engine_config(engine, backend, unit3, shape, block=8, chunk=None, tiled=None) -> tuple:
    """The static engine tuple of a call: ``("blocks", block, chunk)``, ``("tiled",
    options)`` or ``("dense",)``. ``"auto"``: blocks on the CPU, tiled on a GPU where it
    applies (``unit3``) to grids of at least :data:`TILED_MIN_CELLS` cells, dense
    otherwise."""
    if engine == "auto":
        big = math.prod(shape) >= TILED_MIN_CELLS
        engine = (
            "blocks"
            if backend == "cpu"
            else "tiled"
            if backend == "gpu" and unit3 and big
            else "dense"
        )
    if engine == "tiled":
        return ("tiled", TiledOptions() if tiled is None else tiled)
    if engine == "dense":
        return ("dense",)
    if int(block) < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    if chunk is None:  # on the CPU half the blocks, 16 to 256
        nblk = math.prod(-(-n // int(block)) for n in shape)
        chunk = max(16, min(256, nblk // 2)) if backend == "cpu" else 512
    if int(chunk) < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    return ("blocks", int(block), int(chunk))


def _walk_for(backend: str, small: bool) -> str:
    """The path read-back of a backend: the XLA walk on the CPU; elsewhere the one-program
    walk from the labels, or pointer doubling where flat cost indices overflow int32."""
    return "loop" if backend == "cpu" else "labels" if small else "doubling"


def _search(
    edge_cost,
    offsets,
    start,
    goal,
    heuristic=None,
    *,
    max_len=None,
    engine="auto",
    walk=None,
    block=8,
    chunk=None,
    tiled=None,
) -> ShortestPath:
    """:func:`shortest_path` with its internal settings exposed (for tests): ``walk``
    (the path read-back, ``"loop"``, ``"labels"`` or ``"doubling"``; default the
    backend's, :func:`_walk_for`), ``block`` and ``chunk`` (cells per axis of a block
    and blocks per gather of the block-sparse engine; default chunk on the CPU half the
    blocks, clipped to [16, 256], else 512) and ``tiled`` (:class:`TiledOptions`)."""
    offs_np = concrete(offsets)
    if offs_np is None:
        raise ValueError("offsets must be concrete (static), not traced")
    offs_np = np.asarray(offs_np)
    if not isinstance(engine, str) or engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}; got {engine!r}")
    try:
        edge_cost = jnp.asarray(edge_cost)
    except (TypeError, ValueError) as e:
        raise ValueError(f"edge_cost must be a float array (K, *grid_shape): {e}") from None
    if jnp.issubdtype(edge_cost.dtype, jnp.integer):
        edge_cost = edge_cost.astype(jnp.result_type(float))
    elif not jnp.issubdtype(edge_cost.dtype, jnp.floating):
        raise ValueError(
            f"edge_cost must be a real (float or int) array, got dtype {edge_cost.dtype}"
        )
    if edge_cost.ndim < 2 or 0 in edge_cost.shape[1:]:
        raise ValueError(
            "edge_cost must have shape (K, *grid_shape) with a non-empty grid, got "
            f"{edge_cost.shape}"
        )
    shape = edge_cost.shape[1:]
    ndim = len(shape)
    if offs_np.shape != (edge_cost.shape[0], ndim) or not np.issubdtype(offs_np.dtype, np.integer):
        raise ValueError(
            f"offsets must be an int array of shape (K, ndim) = ({edge_cost.shape[0]}, {ndim}),"
            f" got {offs_np.dtype} {offs_np.shape}"
        )
    # Checks of device values run on the device (no copy of the costs to the host), in
    # one executable dispatched before the search, and are read back in one transfer that
    # overlaps the search. Host values are checked at once.
    checks = []  # (static kind, device operand, message maker)
    if not isinstance(edge_cost, jax.core.Tracer):
        checks.append(("cost", edge_cost, lambda: NEGATIVE_COST))
    for name, p in (("start", start), ("goal", goal)):
        if isinstance(p, jax.Array):  # traced or on the device: shape and dtype now
            grid_point_meta(name, p.shape, p.dtype, ndim)
            if not isinstance(p, jax.core.Tracer):  # the range with the search
                checks.append((("outside", tuple(shape)), p, out_of_grid(name, p, shape)))
            continue
        try:
            p_np = np.asarray(p)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name} must be an int array of shape ({ndim},): {e}") from None
        grid_point_meta(name, p_np.shape, p_np.dtype, ndim)
        if outside_host(p_np, shape):
            raise ValueError(out_of_grid(name, p_np, shape)())
    unit3, keep, offs_t = _moves(offs_np.tobytes(), offs_np.dtype.str, offs_np.shape)
    backend = jax.default_backend()
    if engine == "tiled" and not unit3:
        raise ValueError(
            "engine='tiled' needs a 3-D grid and moves of at most one cell per axis, got "
            f"grid {tuple(shape)} and offsets with reach {int(np.abs(offs_np).max(initial=0))}"
        )
    eng = _engine_config(engine, backend, unit3, shape, block, chunk, tiled)
    N = math.prod(shape)
    max_len = N if max_len is None else count("max_len", max_len, 1)
    # the labels walk indexes the costs with int32 flat indices
    small = edge_cost.shape[0] * N < 2**31
    walk = _walk_for(backend, small) if walk is None else walk
    if walk not in _FALLBACK_WALK:
        raise ValueError(f"walk must be one of {sorted(_FALLBACK_WALK)}, got {walk!r}")
    if walk == "labels" and not small:
        raise ValueError(
            f"walk='labels' needs K * prod(grid_shape) < 2**31, got {edge_cost.shape[0] * N}"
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
    if not (jnp.issubdtype(h.dtype, jnp.floating) or jnp.issubdtype(h.dtype, jnp.integer)):
        raise ValueError(f"heuristic must be a real (float or int) array, got dtype {h.dtype}")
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
    static = (offs_t, max_len, walk, eng)
    start, goal = (p if isinstance(p, jax.Array) else np.asarray(p) for p in (start, goal))
    if not checks:
        res = _solve(cost_in, start, goal, h, static)
    else:
        kinds, operands = tuple(k for k, _, _ in checks), tuple(x for _, x, _ in checks)
        flags = check_flags(kinds, operands)  # travels to the host while the search runs
        if not isinstance(flags, jax.core.Tracer):
            flags.copy_to_host_async()
        res = _solve(cost_in, start, goal, h, static)
        if not isinstance(flags, jax.core.Tracer):
            for bad, (_, _, message) in zip(np.asarray(flags), checks, strict=True):
                if bad:
                    raise ValueError(message())
        else:  # under an outer trace: concrete grid points are read on the host, once
            for kind, p, message in checks:  # (a closed-over constant's cost is not)
                p_np = concrete(p) if kind[0] == "outside" else None
                if p_np is not None and outside_host(p_np, shape):
                    raise ValueError(message())
    if ndim == 1:
        res = res._replace(path=res.path[:, :1])
    return res
