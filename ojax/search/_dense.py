"""Dense label correcting: Jacobi steps over the whole grid or over growing boxes.

The engine of :func:`ojax.shortest_path` with ``engine="dense"``, for batches of start/goal
pairs that share the costs off the CPU (a trailing batch axis: each step reads every cost
once for all members). The method and its exactness: :mod:`ojax.search`.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import lax

from ojax.search._grid import first_argmin, shift, windows

__all__ = ["INNER", "incoming", "relax_dense"]

#: dense steps per convergence check (a search overshoots its converged state by fewer)
INNER = 8


def incoming(edge_cost, offsets):
    """cin[k][v] = edge_cost[k][v - o_k]: the cost of entering v by move k (inf if none).

    Built once per search, so that every relaxation step reads the costs aligned with its
    output (no per-move shifted windows of the (K, *grid) array).
    """
    return jnp.stack([shift(edge_cost[k], o, jnp.inf) for k, o in enumerate(offsets)])


def relax_dense(cin, h, d0, goal_flat, offsets, inner, batched: bool, start=None):
    """Dense label correcting, for one problem or a batch with a trailing batch axis.

    Arguments:
        cin: (K, *grid) incoming costs (:func:`incoming`), shared by the batch.
        h: () or (*grid, B) / (*grid, 1) heuristic (only used by the convergence test).
        d0: (*grid, B) initial labels (0 at each start, inf elsewhere).
        goal_flat: (B,) int32 flat index of each goal in the grid.
        offsets: static moves; inner: static steps per convergence check.
        batched: static; False: no batch axis anywhere (d0 (*grid), goal_flat (),
            h () or (*grid)): a trailing unit axis would defeat vectorization on CPU.
        start: (ndim,) int start point of the growing boxes of an unbatched problem, which
            are relaxed first (default: the argmin of d0).

    Each step is one fused pass ``d[v] = min(d[v], min_k d[v - o_k] + cin_k[v])`` over
    the inf-padded labels (every cost read once per step, for all B members at once:
    the batch axis is the fastest varying one). A member stops at the first check where
    no label that can still improve its goal (``d + h < d[goal]``) or its goal changed;
    its labels are then frozen, so a member's result does not depend on the batch.

    Returns:
        (labels (*grid, B), steps run per member (B,) int32, tight predecessors (*grid, B)).
    """
    tail = (slice(None),) if batched else ()
    shape = d0.shape[: d0.ndim - len(tail)]
    N = math.prod(shape)
    ndim = len(shape)
    pad = tuple(max(abs(o[a]) for o in offsets) for a in range(ndim))
    spec = [(p, p) for p in pad] + [(0, 0)] * len(tail)
    dp0 = jnp.pad(d0, spec, constant_values=jnp.inf)
    hp = h if h.ndim == 0 else jnp.pad(h, spec)
    interior = tuple(slice(p, p + n) for p, n in zip(pad, shape, strict=True))
    wins = windows(offsets, pad, shape)
    cb = cin[..., None] if batched else cin
    pshape = dp0.shape[:ndim]
    goal_p = jnp.stack(jnp.unravel_index(goal_flat, shape), -1) + jnp.asarray(pad, jnp.int32)
    goal_pf = jnp.ravel_multi_index(tuple(jnp.moveaxis(goal_p, -1, 0)), pshape, mode="clip")
    if batched:
        members = jnp.arange(d0.shape[-1])

        def goal_labels(dp):
            return dp.reshape(-1, dp.shape[-1])[goal_pf, members]
    else:

        def goal_labels(dp):
            return dp.reshape(-1)[goal_pf]

    def step(carry, box=None):
        """One Jacobi step, on the whole grid or (box = (extent, origin)) on a box."""
        dp, spare, run = carry
        if box is None:
            old = dp[interior]
            best = old
            for k, w in enumerate(wins):
                best = jnp.minimum(best, dp[w] + cb[k])
            at = pad + (0,) * len(tail)
        else:
            ext, org = box
            org = org.astype(jnp.int32)
            at = tuple(org[a] + jnp.int32(pad[a]) for a in range(ndim))
            old = lax.dynamic_slice(dp, at, ext)
            cw = lax.dynamic_slice(
                cb, (jnp.int32(0), *(org[a] for a in range(ndim))), (len(offsets), *ext)
            )
            best = old
            for k, o in enumerate(offsets):
                src = tuple(a - oi for a, oi in zip(at, o, strict=True))
                best = jnp.minimum(best, lax.dynamic_slice(dp, src, ext) + cw[k])
        if batched:  # converged members are frozen
            best = jnp.where(run, best, old)
        # ping-pong: write into the spare buffer (its inf padding stays), in place; an
        # in-place update of dp itself would make XLA copy every shifted window first
        return lax.dynamic_update_slice(spare, best, at), dp, run

    def make_body(box_of_state):
        def body(state):
            dp, run, r, it = state
            box = box_of_state(it)
            # steps in pairs, so that the two buffers return to their places (no copies)
            carry = lax.fori_loop(
                0, inner // 2, lambda i, c: step(step(c, box), box), (dp, dp, run)
            )
            dp_new = step(carry, box)[0] if inner % 2 else carry[0]
            ub_old, ub = goal_labels(dp), goal_labels(dp_new)
            # a label change matters if the node can still improve the goal, or is the goal
            matters = dp_new + hp < ub
            changed = jnp.any((dp_new < dp) & matters, axis=tuple(range(ndim))) | (ub < ub_old)
            r = r + run.astype(jnp.int32)
            return dp_new, run & changed & ((it + 1) * inner < N + 1), r, it + 1

        return body

    def cond(state):
        return jnp.any(state[1]) & (state[3] * inner < N + 1)

    run0 = jnp.ones(goal_flat.shape, bool)
    state = (dp0, run0, jnp.zeros(goal_flat.shape, jnp.int32), jnp.int32(0))
    if not batched:
        # Growing boxes: after S steps only nodes within S moves of the start can have
        # finite labels, so while that region fits a box of static extent E, the steps
        # run on the box only (a dynamic origin; the rest of the grid is inf and stays).
        dims = jnp.asarray(shape, jnp.int32)
        if start is None:
            start = jnp.stack(jnp.unravel_index(jnp.argmin(d0.reshape(-1)), shape))
        s_idx = jnp.asarray(start).astype(jnp.int32)
        reach = jnp.asarray(pad, jnp.int32)
        for ext in _box_extents(shape, pad):
            E = jnp.asarray(ext, jnp.int32)

            def lo_hi(it):
                S = (it + 1) * inner  # steps done at the end of this round
                return jnp.maximum(s_idx - S * reach, 0), jnp.minimum(s_idx + S * reach, dims - 1)

            def fits(state, lo_hi=lo_hi, E=E):
                lo, hi = lo_hi(state[3])
                return cond(state) & jnp.all(hi - lo + 1 <= E)

            def box_of(it, lo_hi=lo_hi, E=E, ext=ext):
                return ext, jnp.clip(lo_hi(it)[0], 0, dims - E)

            state = lax.while_loop(fits, make_body(box_of), state)
    dp, _, rounds, _ = lax.while_loop(cond, make_body(lambda it: None), state)
    pred = _tight_pred(dp, cb, wins, pad)
    return dp[interior], rounds * inner, pred


def _box_extents(shape, pad, fracs=(0.3, 0.55, 0.8)):
    """Static extents of the growing boxes of :func:`relax_dense` (each < 70 % of the grid)."""
    out = []
    for f in fracs:
        ext = tuple(
            min(n, max(2 * p + 1, math.ceil(f * n))) for n, p in zip(shape, pad, strict=True)
        )
        if math.prod(ext) <= 0.7 * math.prod(shape) and ext not in out and max(shape) >= 8:
            out.append(ext)
    return out


def _tight_pred(dp, cb, wins, pad):
    """pred[v] = argmin_k d[v - o_k] + cin_k[v] (first k on ties), int8/int32.

    ``dp`` are the inf-padded labels (*padded grid[, B]), ``cb`` the incoming costs
    (K, *grid[, 1]); unreachable nodes get -1.
    """
    ndim = len(pad)
    shape = tuple(n - 2 * p for n, p in zip(dp.shape[:ndim], pad, strict=True)) + dp.shape[ndim:]
    return first_argmin((dp[w] + cb[k] for k, w in enumerate(wins)), shape, dp.dtype, len(wins))
