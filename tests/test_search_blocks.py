"""The block-sparse engine of ojax.shortest_path: layout helpers against NumPy brute force,
and whole searches with many small blocks against scipy's Dijkstra."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_search import assert_optimal, octile, scipy_cost

import ojax
from ojax import _blocks


@pytest.mark.parametrize("shape,block", [((7, 5, 6), 3), ((9, 4), (4, 2)), ((2, 3, 8), 8)])
def test_block_layout_brute_force(shape, block):
    """pad_grid's layout and from_blocks (the predecessors' read-back) cell by cell."""
    offsets = ojax.grid_offsets(len(shape))
    pad, bs, nb = _blocks.block_geometry(shape, offsets, block)
    assert all(m * b >= n > (m - 1) * b for m, b, n in zip(nb, bs, shape, strict=True))
    xb = np.random.default_rng(0).random((int(np.prod(nb)),) + bs)
    grid = np.asarray(_blocks.from_blocks(jnp.asarray(xb), bs, nb, shape))
    assert grid.shape == shape
    for j, jc in enumerate(itertools.product(*map(range, nb))):
        for loc in itertools.product(*map(range, bs)):
            cell = tuple(c * b + q for c, b, q in zip(jc, bs, loc, strict=True))
            if all(c < n for c, n in zip(cell, shape, strict=True)):
                assert grid[cell] == xb[(j,) + loc]
    x = np.random.default_rng(1).random((2,) + shape)
    xp = np.asarray(_blocks.pad_grid(jnp.asarray(x), shape, offsets, block, np.inf))
    inner = (slice(None),) + tuple(slice(p, p + n) for p, n in zip(pad, shape, strict=True))
    np.testing.assert_array_equal(xp[inner], x)
    assert np.isinf(xp).sum() == xp.size - x.size
    assert xp.shape[1:] == tuple(m * b + 2 * p for m, b, p in zip(nb, bs, pad, strict=True))


def test_neighbour_table_and_side_summary_brute_force():
    nb, bs, pad = (3, 2, 4), (4, 3, 5), (1, 1, 2)
    table = _blocks._neighbour_table(nb)
    deltas = list(itertools.product((-1, 0, 1), repeat=3))
    blocks = list(itertools.product(*map(range, nb)))
    for j, jc in enumerate(blocks):
        for d, delta in enumerate(deltas):
            tgt = tuple(a + b for a, b in zip(jc, delta, strict=True))
            ok = all(0 <= t < m for t, m in zip(tgt, nb, strict=True))
            assert table[j, d] == (blocks.index(tgt) if ok else len(blocks))
    ch = np.random.default_rng(1).random((6,) + bs) < 0.02
    got = np.asarray(_blocks._side_summary(jnp.asarray(ch), pad))
    for c in range(ch.shape[0]):
        for d, delta in enumerate(deltas):
            # some changed cell lies in the layer facing delta along every axis with delta != 0
            want = any(
                all(
                    (dl == 0) or (dl < 0 and u[a] < pad[a]) or (dl > 0 and u[a] >= bs[a] - pad[a])
                    for a, dl in enumerate(delta)
                )
                for u in zip(*np.nonzero(ch[c]), strict=True)
            )
            assert got[c, d] == want, (c, delta)


@st.composite
def blocky_problem(draw):
    """Grids of many small blocks (2-3 cells), inf edges, any start and goal."""
    ndim = draw(st.sampled_from([2, 3]))
    conn = draw(st.sampled_from([4, 8] if ndim == 2 else [6, 26]))
    shape = draw(st.sampled_from([(9, 7), (5, 11)] if ndim == 2 else [(7, 5, 6), (4, 6, 5)]))
    block = draw(st.sampled_from([2, 3]))
    chunk = draw(st.sampled_from([1, 3, 64]))
    seed = draw(st.integers(0, 2**31 - 1))
    p_inf = draw(st.sampled_from([0.0, 0.3, 0.6]))
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(ndim, conn)
    lengths = np.linalg.norm(offsets, axis=1).reshape((-1,) + (1,) * ndim)
    cost = lengths * rng.uniform(1.0, 2.0, (len(offsets),) + shape)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    start = np.array([int(rng.integers(0, n)) for n in shape])
    goal = np.array([int(rng.integers(0, n)) for n in shape])
    return cost, offsets, start, goal, block, chunk


@settings(max_examples=12, deadline=None)
@given(blocky_problem(), st.booleans())
def test_many_blocks_match_scipy(problem, use_heuristic):
    """Optimum and a valid optimal path on grids of many blocks, with and without the
    (admissible: cost >= step length) octile heuristic, for every chunk size (1: blocks
    one after the other; 3: chunks padded with repeats; 64: all at once)."""
    cost, offsets, start, goal, block, chunk = problem
    conn = len(offsets)
    h = octile if (use_heuristic and conn == 3 ** len(start) - 1) else None
    ref = scipy_cost(cost, offsets, start, goal)
    r = ojax.shortest_path(cost, offsets, start, goal, h, engine="blocks", block=block, chunk=chunk)
    assert_optimal(r, ref, cost, offsets, start, goal)


def test_long_moves_need_thick_blocks():
    """Knight moves (reach 2): a block is never thinner than the longest move, so an
    edge only reaches the adjacent block; block=1 still gives the optimum."""
    offsets = np.array([(a, b) for a in (-2, -1, 1, 2) for b in (-2, -1, 1, 2) if abs(a) != abs(b)])
    assert _blocks.block_geometry((9, 10), offsets, 1)[1] == (2, 2)
    cost = np.random.default_rng(3).uniform(0.5, 1.5, (len(offsets), 9, 10))
    start, goal = np.array([0, 0]), np.array([8, 9])
    ref = scipy_cost(cost, offsets, start, goal)
    for block in (1, 3):
        r = ojax.shortest_path(cost, offsets, start, goal, engine="blocks", block=block)
        np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)


def random_cost_batch(batch, seed=5):
    """(offsets, costs (batch, 26, 6, 7, 5), start, goal): random 26-connected 3-D grids
    with costs = step length x U[1, 2], and a start/goal pair across the grid."""
    offsets = ojax.grid_offsets(3, 26)
    lengths = np.linalg.norm(offsets, axis=1).reshape(-1, 1, 1, 1)
    costs = lengths * np.random.default_rng(seed).uniform(1.0, 2.0, (batch, 26, 6, 7, 5))
    return offsets, costs, jnp.array([0, 6, 0]), jnp.array([5, 0, 4])


def test_jit_vmap_and_float32_agree():
    """jit == eager, vmap over cost arrays == loop, float32 == float64 (to float32)."""
    offsets, costs, s, g = random_cost_batch(3)

    def solve(c):
        return ojax.shortest_path(c, offsets, s, g, engine="blocks", block=3, max_len=40)

    eager = [solve(c) for c in costs]
    jitted = jax.jit(solve)(costs[0])
    batch = jax.vmap(solve)(jnp.asarray(costs))
    np.testing.assert_array_equal(np.asarray(jitted.path), np.asarray(eager[0].path))
    assert float(jitted.cost) == float(eager[0].cost)
    for i, r in enumerate(eager):
        assert float(batch.cost[i]) == float(r.cost)
        np.testing.assert_array_equal(np.asarray(batch.path[i]), np.asarray(r.path))
        assert int(batch.rounds[i]) == int(r.rounds)
        np.testing.assert_allclose(float(r.cost), scipy_cost(costs[i], offsets, s, g), rtol=1e-12)
    r32 = solve(jnp.asarray(costs[0], jnp.float32))
    assert r32.cost.dtype == jnp.float32
    np.testing.assert_allclose(float(r32.cost), float(eager[0].cost), rtol=1e-6)
