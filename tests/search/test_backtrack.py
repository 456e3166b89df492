"""The path read-back of ojax.shortest_path: the XLA walk (the CPU's), the one-program walks
(the accelerators': from the labels, and along a predecessor array in the zero-cost-tie
fallback; Pallas's interpreter here) and pointer doubling (accelerators, grids too large
for int32 flat cost indices), against one another, through the whole search and under
vmap."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.search import _api, _backtrack
from ojax.search._engines import fixed_point
from ojax.search._grid import no_nan
from tests.search.search_reference import (
    assert_same,
    path_cost,
    random_point,
    scipy_cost,
    tight_hop_labels,
    vmap_problems,
    zero_cost_wall,
)

OFFSETS = ojax.grid_offsets(3, 26)
MOVES = tuple(tuple(int(v) for v in o) for o in OFFSETS)
SHAPE = (5, 4, 3)


@jax.jit
def labels_and_predecessors(cost, start, goal):
    d0 = jnp.full(SHAPE, jnp.inf, cost.dtype).at[tuple(start)].set(0.0)
    h0 = jnp.zeros((), cost.dtype)
    d, _, pred = fixed_point(no_nan(cost), h0, d0, goal, MOVES, start=start, engine=("dense",))
    return d, pred


@functools.partial(jax.jit, static_argnames=("walk", "max_len"))
def read_back(d, pred, cost, start, goal, *, walk, max_len):
    found = jnp.isfinite(d[tuple(goal)])
    if walk == "labels":
        return _backtrack.walk_labels(d, cost, MOVES, start, goal, found, max_len)
    fn = {"loop": _backtrack.walk_loop, "doubling": _backtrack.walk_doubling,
          "kernel": _backtrack.walk_kernel}[walk]  # fmt: skip
    return fn(pred, jnp.asarray(OFFSETS, jnp.int32), start, goal, found, max_len)


def test_walks_equal_the_loop():
    """Pointer doubling, the one-program walk along the predecessors and the one that
    finds each hop's predecessor from the labels (and NaN/inf costs as no edge) read back
    the hops, the rows and the reached flag of the XLA walk, for paths that fit
    ``max_len`` rows and paths that do not; the walk's path has scipy's optimum."""
    max_len = 4
    rng = np.random.default_rng(7)
    ends = [((0, 0, 0), (4, 3, 2)), ((1, 1, 1), (2, 2, 1)), ((4, 0, 2), (0, 3, 0)), None, None]
    truncated = []
    for trial, ends_t in enumerate(ends):
        cost = rng.uniform(0.1, 2.0, (26,) + SHAPE)
        cost[rng.random(cost.shape) < 0.4] = np.inf
        if trial == 2:
            cost[rng.random(cost.shape) < 0.1] = np.nan
        if ends_t is None:
            ends_t = (random_point(rng, SHAPE), random_point(rng, SHAPE))
        s, g = (jnp.asarray(p, jnp.int32) for p in ends_t)
        d, pred = labels_and_predecessors(jnp.asarray(cost), s, g)
        found = bool(jnp.isfinite(d[tuple(g)]))
        hops, buf, reached = read_back(d, pred, cost, s, g, walk="loop", max_len=max_len)
        ref = scipy_cost(np.where(np.isnan(cost), np.inf, cost), OFFSETS, s, g)
        assert found == bool(reached) == np.isfinite(ref)
        if found:
            np.testing.assert_allclose(float(d[tuple(g)]), ref, rtol=1e-12)
        if found and max_len > int(hops):
            rows = np.asarray(buf)[: int(hops) + 1][::-1]  # start first
            np.testing.assert_allclose(path_cost(cost, OFFSETS, rows, len(rows)), ref, rtol=1e-12)
        truncated.append(found and int(hops) + 1 > max_len)

        def kept(h):  # (rows of the path, truncated) that a walk of h hops gives
            return min(int(h) + 1, max_len), int(h) + 1 > max_len

        for walk in ("doubling", "kernel", "labels"):
            h2, b2, r2 = read_back(d, pred, cost, s, g, walk=walk, max_len=max_len)
            assert bool(r2) == bool(reached), walk
            if not found:
                continue
            assert kept(h2) == kept(hops), walk
            if walk != "doubling":  # doubling counts at most max_len hops
                assert int(h2) == int(hops), walk
            n = kept(hops)[0]
            np.testing.assert_array_equal(np.asarray(b2)[:n], np.asarray(buf)[:n], walk)
    assert any(truncated) and not all(truncated)


@jax.jit
def _tight_hops(d, cost, start, goal):
    return _backtrack.tight_hops(d, cost, MOVES, start, goal)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_tight_hops_are_fewest_hops(seed):
    """The fallback's predecessors against a node-by-node breadth-first search of the tight
    subgraph (NumPy): labels and costs on a few integer values (ties, zero-cost edges, no
    edge, NaN and negative costs); where the goal is reached, the walk along them takes
    exactly its fewest hops, every hop a tight edge, and each node's move is the first one
    of least hops."""
    rng = np.random.default_rng(seed)
    d = rng.choice([0.0, 1.0, 2.0, 3.0, np.inf], SHAPE, p=[0.3, 0.25, 0.2, 0.15, 0.1])
    cost = rng.choice(
        [0.0, 1.0, np.inf, np.nan, -1.0], (26,) + SHAPE, p=[0.5, 0.3, 0.1, 0.05, 0.05]
    )
    s, g = random_point(rng, SHAPE), random_point(rng, SHAPE)
    ref = tight_hop_labels(d, cost, OFFSETS, s)
    pred, steps = _tight_hops(jnp.asarray(d), jnp.asarray(cost), s, g)
    pred = np.asarray(pred)
    if np.isinf(ref[tuple(g)]):
        return
    assert int(steps) == int(ref[tuple(g)])
    node, hops = tuple(g), 0
    while node != tuple(s):
        k = int(pred[node])
        assert k >= 0
        u = tuple(np.asarray(node) - OFFSETS[k])
        assert d[node] >= d[u] + cost[k][u] and cost[k][u] >= 0  # a tight edge
        assert ref[u] == ref[node] - 1
        cand = [
            ref[w] + 1
            if all(0 <= a < n for a, n in zip(w, SHAPE, strict=True))
            and cost[j][w] >= 0
            and np.isfinite(cost[j][w])
            and d[node] >= d[w] + cost[j][w]
            else np.inf
            for j in range(26)
            for w in [tuple(np.asarray(node) - OFFSETS[j])]
        ]
        assert k == int(np.argmin(cand))  # the first move of least hops
        node, hops = u, hops + 1
    assert hops == int(ref[tuple(g)])


@pytest.mark.parametrize("walk", ["labels", "doubling"])
def test_zero_cost_ties_fall_back_to_fewest_hops(walk):
    """All-zero costs (tight predecessors that cycle): the accelerators' read-backs fall
    back to a fewest-hops path of cost 0 inside the tight subgraph (walked by the
    one-program walk along predecessors, or by doubling), as the CPU's does."""
    cost, offsets, s, g = zero_cost_wall()
    r = _api._search(cost, offsets, s, g, walk=walk)
    ref = ojax.shortest_path(cost, offsets, s, g)
    assert bool(r.found) and float(r.cost) == 0.0
    assert path_cost(cost, offsets, np.asarray(r.path), int(r.length)) == 0.0
    assert_same(r, ref, ("cost", "length", "found", "truncated"))
    assert tuple(np.asarray(r.path)[0]) == tuple(s)
    assert tuple(np.asarray(r.path)[int(r.length) - 1]) == tuple(g)


def test_labels_walk_under_vmap():
    """The accelerators' read-back under vmap over start/goal pairs (a batched Pallas
    program) gives each member the one-at-a-time result of the CPU's walk, for paths that
    fit ``max_len`` rows and paths that do not."""
    offsets, costs, starts, goals = vmap_problems()
    max_len = 12

    def solve(s, g, walk=None):
        return _api._search(costs[0], offsets, s, g, walk=walk, max_len=max_len)

    batch = jax.vmap(lambda s, g: solve(s, g, "labels"))(starts, goals)
    for i in range(len(starts)):
        ref = solve(starts[i], goals[i])
        assert_same(jax.tree.map(lambda x, i=i: x[i], batch), ref)
        c = costs[0]
        np.testing.assert_allclose(
            float(ref.cost), scipy_cost(c, offsets, starts[i], goals[i]), rtol=1e-12
        )
    assert bool(jnp.any(batch.truncated)) and not bool(jnp.all(batch.truncated))


def test_walk_choice_of_each_backend():
    """The read-back each backend uses by default."""
    assert _api._walk_for("cpu", True) == "loop" and _api._walk_for("cpu", False) == "loop"
    assert _api._walk_for("gpu", True) == "labels"
    assert _api._walk_for("gpu", False) == "doubling"
    with pytest.raises(ValueError, match="walk"):
        _api._search(np.ones((4, 3, 3)), ojax.grid_offsets(2, 4), [0, 0], [2, 2], walk="bfs")
