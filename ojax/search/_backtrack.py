"""Path read-back from the final labels: a bounded walk along tight predecessors (an XLA
loop, or one Pallas program that finds each hop's predecessor from the labels and the
costs, or follows a predecessor array) or pointer doubling, and the fewest-hops
predecessors of the tight subgraph for the rare walk that cycles through zero-cost ties."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ojax.search._grid import first_argmin, no_nan, windows

__all__ = ["tight_hops", "walk_doubling", "walk_kernel", "walk_labels", "walk_loop"]


def walk_loop(pred, off, start, goal, found, max_len):
    """Follow ``pred`` from the goal, one hop per loop trip (the CPU's read-back: a trip
    costs little there): (hops, buffer goal-first, reached start)."""
    N = pred.size
    dims = jnp.asarray(pred.shape, jnp.int32)
    # one spare row at the end takes the writes past max_len (no copy of the buffer)
    buf0 = jnp.broadcast_to(goal, (max_len + 1, goal.shape[0])).astype(jnp.int32)

    def cond(s):
        node, steps, _ = s
        return found & jnp.any(node != start) & (steps < N)

    def body(s):
        node, steps, buf = s
        k = pred[tuple(node)].astype(jnp.int32)
        node = jnp.clip(node - off[jnp.maximum(k, 0)], 0, dims - 1)
        steps = steps + 1
        buf = lax.dynamic_update_index_in_dim(buf, node, jnp.minimum(steps, max_len), 0)
        return node, steps, buf

    node, hops, buf = lax.while_loop(cond, body, (goal, jnp.int32(0), buf0))
    return hops, buf[:max_len], jnp.all(node == start)


def walk_doubling(pred, off, start, goal, found, max_len):
    """:func:`walk_loop` without a sequential loop (pointer doubling), for accelerators.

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


def _walk_in_kernel(pred_of, inputs, shape, start, goal, found, max_len, name, interpret):
    """The bounded walk from the goal inside one Pallas program (Triton on a GPU, the
    interpreter on the CPU), shared by :func:`walk_kernel` and
    :func:`walk_labels`.

    ``pred_of(refs, node) -> (k, predecessor)`` gives the move (-1: none) and the flat
    predecessor of flat ``node`` from the kernel refs of ``inputs``. Zero-cost ties can make
    the chain cycle; Brent's cycle detection (a checkpoint renewed at powers of two) stops
    such a walk after at most about twice its cycle's entry plus length, so that the
    fallback takes over early. Returns (hops, (max_len, ndim) buffer goal first, reached).
    """
    from jax.experimental import pallas as pl

    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    N = int(np.prod(shape))
    flat = [
        jnp.ravel_multi_index(tuple(p), shape, mode="clip").astype(jnp.int32) for p in (start, goal)
    ]
    args = jnp.stack(flat + [jnp.asarray(found, jnp.int32)])
    n = len(inputs)

    def kernel(*refs):
        arg_ref, buf_ref, out_ref = refs[n], refs[n + 2], refs[n + 3]  # n + 1: aliased buf
        start_f, goal_f, ok = arg_ref[0], arg_ref[1], arg_ref[2] != 0

        def cond(c):
            node, steps, _, _, _, cyc = c
            return ok & (node != start_f) & (steps < N) & ~cyc

        def body(c):
            node, steps, mark, power, lam, _ = c
            k, nxt = pred_of(refs[:n], node)
            buf_ref[jnp.minimum(steps + 1, max_len)] = nxt
            renew = lam == power  # Brent: move the checkpoint, double the window
            mark = jnp.where(renew, node, mark)
            power = jnp.where(renew, power * 2, power)
            lam = jnp.where(renew, 1, lam + 1)
            return nxt, steps + 1, mark, power, lam, (nxt == mark) | (k < 0)

        one, zero = jnp.int32(1), jnp.int32(0)
        c0 = (goal_f, zero, jnp.int32(-1), one, one, jnp.bool_(False))
        node, steps, *_ = lax.while_loop(cond, body, c0)
        out_ref[0] = steps
        out_ref[1] = (ok & (node == start_f)).astype(jnp.int32)

    extra = {}
    if not interpret:
        from jax.experimental.pallas import triton as plt

        extra["compiler_params"] = plt.CompilerParams(num_warps=1, num_stages=1)
    buf0 = jnp.broadcast_to(flat[1], (max_len + 1,))
    buf, out = pl.pallas_call(
        kernel,
        out_shape=(
            jax.ShapeDtypeStruct((max_len + 1,), jnp.int32),
            jax.ShapeDtypeStruct((2,), jnp.int32),
        ),
        input_output_aliases={n + 1: 0},
        interpret=interpret,
        name=name,
        **extra,
    )(*inputs, args, buf0)
    coords = jnp.stack(jnp.unravel_index(buf[:max_len], shape), -1).astype(jnp.int32)
    return out[0], coords, out[1] != 0


def walk_kernel(pred, off, start, goal, found, max_len, interpret=None):
    """:func:`walk_loop` as one sequential walk inside a single Pallas program (Triton on
    a GPU, the interpreter on the CPU): no host sync per hop, no pass over the grid.

    Flat indices: a tight predecessor is inside the grid (its candidate was finite), so
    ``u - o_k`` needs no wrap check (the walk: :func:`_walk_in_kernel`).
    """
    shape = pred.shape
    strides = np.cumprod((1,) + shape[:0:-1])[::-1].astype(np.int64)
    off_flat = (off.astype(jnp.int32) @ jnp.asarray(strides, jnp.int32)).astype(jnp.int32)

    def pred_of(refs, node):
        pred_ref, off_ref = refs
        k = pred_ref[node].astype(jnp.int32)
        return k, jnp.where(k < 0, node, node - off_ref[jnp.maximum(k, 0)])

    inputs = (pred.reshape(-1), off_flat)
    return _walk_in_kernel(
        pred_of, inputs, shape, start, goal, found, max_len, "ojax_backtrack", interpret
    )


def walk_labels(d, cost, offsets, start, goal, found, max_len, interpret=None):
    """The walk of :func:`walk_kernel` without a predecessor array: each hop finds
    the tight predecessor of its node from the final labels and the costs, so neither the
    predecessors nor anything else is computed over the whole grid (for a batch of 64
    searches on 100^3 grids that pass reads every member's costs once more).

    At node v the predecessor is the first move k minimizing ``d[v - o_k] +
    cost_k[v - o_k]`` over the moves whose source lies inside the grid, NaN and negative
    costs being no edge (none if all are inf): the same floating-point sums and tie rule as
    the predecessors of the whole grid (``ojax.search._grid.first_argmin``), so the same
    path.
    The K moves are the lanes of one vector (a power of two >= K): one gather of the
    labels and one of the costs per hop.

    Arguments:
        d: (*shape) final labels; cost: (K, *shape) outgoing costs (inf, NaN or negative:
        no edge);
        offsets: static (K, ndim) moves; start, goal: (ndim,) int32; found: () bool;
        max_len: static rows of the buffer.

    Returns:
        (hops, (max_len, ndim) int32 buffer goal first, reached the start).
    """
    shape = d.shape
    ndim, N, K = len(shape), d.size, len(offsets)
    lanes = max(32, 1 << (K - 1).bit_length())
    strides = np.cumprod((1,) + shape[:0:-1])[::-1].astype(np.int64)
    off = np.zeros((lanes, ndim), np.int64)
    off[:K] = np.asarray(offsets, np.int64).reshape(K, ndim)
    # per lane: the move's offset along each axis, then its flat offset and its cost base
    table = np.concatenate([off.T, [off @ strides], [np.minimum(np.arange(lanes), K - 1) * N]])
    inf = np.inf

    def pred_of(refs, node):  # the tight predecessor's move (-1: none) and the predecessor
        d_ref, c_ref, t_ref = refs
        lane = lax.broadcasted_iota(jnp.int32, (lanes,), 0)
        o_flat, base = t_ref[ndim, :], t_ref[ndim + 1, :]
        inside = lane < K
        for a in range(ndim):  # the source's coordinate along axis a inside the grid
            u = (node // int(strides[a])) % shape[a] - t_ref[a, :]
            inside = inside & (u >= 0) & (u < shape[a])
        src = jnp.where(inside, node - o_flat, node)
        c = c_ref[base + src]
        cand = jnp.where(inside & (c >= 0), d_ref[src] + c, jnp.asarray(inf, c.dtype))
        best = jnp.min(cand)
        k = jnp.min(jnp.where(cand == best, lane, lanes))
        k = jnp.where(best < inf, k, -1)
        step = jnp.sum(jnp.where(lane == k, o_flat, 0), dtype=jnp.int32)
        return k.astype(jnp.int32), node - step

    inputs = (d.reshape(-1), cost.reshape(-1), jnp.asarray(table, jnp.int32))
    return _walk_in_kernel(
        pred_of, inputs, shape, start, goal, found, max_len, "ojax_backtrack_labels", interpret
    )


def tight_hops(d, cost, offsets, start, goal):
    """Predecessors of a fewest-hops path inside the tight subgraph of the labels ``d``.

    The tight subgraph has the edges u -> v = u + o_k with a finite cost and
    ``d[v] >= fl(d[u] + cost_k[u])``. It holds the relaxation's acyclic history from the
    start, so it reaches the goal whenever the labels do, and every path in it from the
    start costs at most ``d[goal]``: optimal. Hop labels (0 at the start) take Jacobi steps
    of breadth-first search until the goal's is finite (after as many steps as its fewest
    hops, at most N), so they are exact wherever they are below the goal's. The
    predecessor of v is the first move k minimizing ``hops[v - o_k] + 1`` over tight edges
    (-1: none), so the walk along them strictly decreases the hop labels and ends at the
    start.

    Arguments:
        d: (*shape) final labels; cost: (K, *shape) outgoing costs (inf, NaN or negative:
            no edge); offsets: static (K, ndim) moves; start, goal: (ndim,) int32.

    Returns:
        (predecessors (*shape) int8 (int32 for K >= 127), Jacobi steps run () int32).
    """
    shape, dtype, N = d.shape, d.dtype, d.size
    ndim = len(shape)
    inf = jnp.asarray(jnp.inf, dtype)
    # one inf-padded copy and static windows (dp[w_k][v] = x[v - o_k]); a padded copy per
    # move would put a conditional into each candidate, which XLA's CPU emitter then
    # generates anew for every use (the candidates of an argmin use each other twice)
    pad = tuple(max(abs(o[a]) for o in offsets) for a in range(ndim))
    wins = windows(offsets, pad, shape)

    def padded(x):
        return jnp.pad(x, [(p, p) for p in pad], constant_values=jnp.inf)

    dp = padded(d)
    cp = jnp.pad(no_nan(cost), [(0, 0)] + [(p, p) for p in pad], constant_values=jnp.inf)
    # tight[k][v]: the edge v - o_k -> v exists and is tight (at its destination v)
    tight = [(cp[k][w] < inf) & (d >= dp[w] + cp[k][w]) for k, w in enumerate(wins)]
    infs, ones = jnp.full(shape, inf, dtype), jnp.ones(shape, dtype)

    def cands(hops):  # hops[v - o_k] + 1 over the tight edges into v
        hp = padded(hops)
        return (lax.select(t, hp[w] + ones, infs) for t, w in zip(tight, wins, strict=True))

    def cond(s):
        hops, steps, changed = s
        return changed & ~jnp.isfinite(hops[tuple(goal)]) & (steps < N)

    def body(s):
        hops, steps, _ = s
        new = hops
        for c in cands(hops):
            new = jnp.minimum(new, c)
        return new, steps + 1, jnp.any(new < hops)

    hops0 = jnp.full(shape, jnp.inf, dtype).at[tuple(start)].set(0)
    hops, steps, _ = lax.while_loop(cond, body, (hops0, jnp.int32(0), jnp.asarray(True)))
    return first_argmin(cands(hops), shape, dtype, len(offsets)), steps
