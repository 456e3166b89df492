"""The dense engine of ojax.shortest_path (growing boxes for one search; a trailing batch
axis for start/goal pairs that share the costs) against scipy's Dijkstra, the
block-sparse engine and the one-at-a-time search."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from tests.search.search_reference import assert_optimal, assert_same, path_cost, scipy_cost

SHAPE = (12, 9, 10)  # a side >= 8: the dense steps run on growing boxes first
OFFSETS = ojax.grid_offsets(3, 6)
MAX_LEN = 64


def problems(seed, p_inf=0.15):
    """(costs (3, 6, *SHAPE) with inf edges, starts (3, 3) (the first a corner), goals)."""
    rng = np.random.default_rng(seed)
    cost = rng.uniform(0.1, 2.0, (3, 6) + SHAPE)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    starts = np.stack([rng.integers(0, n, 3) for n in SHAPE], -1)
    starts[0] = 0  # a corner start: the boxes grow from one side
    goals = np.stack([rng.integers(0, n, 3) for n in SHAPE], -1)
    return cost, starts, goals


def solve(c, s, g, engine="dense"):
    return ojax.shortest_path(c, OFFSETS, s, g, max_len=MAX_LEN, engine=engine)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000))
def test_growing_boxes_on_larger_grids(seed):
    """Grids with a side >= 8 relax on growing boxes around the start while the reachable
    region fits one; same optimum as scipy, and the same result (cost, path, steps) as the
    batched relaxation (which always works on the whole grid); the block-sparse engine
    finds the same optimum and path."""
    costs, starts, goals = problems(seed)
    cost = costs[0]
    batch = jax.vmap(lambda s, g: solve(cost, s, g))(starts, goals)
    for i in range(3):
        r = solve(cost, starts[i], goals[i])
        rb = solve(cost, starts[i], goals[i], "blocks")
        # block-sparse steps: same optimum and path (continuous costs: no ties)
        assert float(rb.cost) == float(r.cost)
        np.testing.assert_array_equal(np.asarray(rb.path), np.asarray(r.path))
        ref = scipy_cost(cost, OFFSETS, starts[i], goals[i])
        assert bool(r.found) == np.isfinite(ref)
        if np.isfinite(ref):
            np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
            L = int(r.length)
            np.testing.assert_allclose(path_cost(cost, OFFSETS, r.path, L), ref, rtol=1e-12)
        np.testing.assert_array_equal(np.asarray(batch.path[i]), np.asarray(r.path))
        assert float(batch.cost[i]) == float(r.cost) and int(batch.rounds[i]) == int(r.rounds)


def test_vmap_over_costs_jit_and_nan_costs():
    """vmap over cost arrays (the ordinary vmap of the one-problem search) and jit give the
    one-at-a-time results; each member has scipy's optimum; under jit (where NaN is not
    rejected) a NaN cost is no edge, the same as inf."""
    costs, starts, goals = problems(1, p_inf=0.2)
    s, g = starts[0], goals[0]
    batch = jax.vmap(lambda c: solve(c, s, g))(jnp.asarray(costs))
    for i in range(3):
        ref = solve(costs[i], s, g)
        assert_same(jax.tree.map(lambda x, i=i: x[i], batch), ref)
        assert_optimal(ref, scipy_cost(costs[i], OFFSETS, s, g), costs[i], OFFSETS, s, g)
    jitted = jax.jit(solve)
    assert_same(jitted(jnp.asarray(costs[1]), s, g), solve(costs[1], s, g))
    holes = np.random.default_rng(8).random(costs[2].shape) < 0.3
    c_nan, c_inf = np.where(holes, np.nan, costs[2]), np.where(holes, np.inf, costs[2])
    r = jitted(jnp.asarray(c_nan), s, g)
    assert_optimal(r, scipy_cost(c_inf, OFFSETS, s, g), c_inf, OFFSETS, s, g)
    assert_same(r, solve(c_inf, s, g))
