"""The block-sparse engine of ojax.shortest_path (the CPU default): layout helpers against
NumPy brute force, whole searches with many small blocks against scipy's Dijkstra."""

import itertools

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.search import _api, _blocks
from tests.search.search_reference import (
    KNIGHT,
    assert_optimal,
    octile,
    random_costs,
    random_point,
    scipy_cost,
)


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


# (grid, connectivity, block, chunk, octile heuristic): blocks of 2-3 cells; chunks of 1
# (blocks one after the other), 3 (chunks padded with repeats) and 64 (all at once); the
# 18-connected and 2-D heuristic cases of the public tests
BLOCKY = [
    ((9, 7), 8, 2, 1, True),
    ((5, 11), 4, 3, 3, False),
    ((7, 5, 6), 26, 2, 3, True),
    ((4, 6, 5), 18, 3, 64, False),
]


@pytest.mark.parametrize("shape,conn,block,chunk,use_h", BLOCKY)
@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), p_inf=st.sampled_from([0.0, 0.3, 0.6]))
def test_many_blocks_match_scipy(shape, conn, block, chunk, use_h, seed, p_inf):
    """Optimum and a valid optimal path on grids of many blocks, with and without the
    (admissible: cost >= step length) octile heuristic, any start and goal."""
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(len(shape), conn)
    cost = random_costs(rng, offsets, shape, p_inf)
    start, goal = random_point(rng, shape), random_point(rng, shape)
    ref = scipy_cost(cost, offsets, start, goal)
    h = octile if use_h else None
    r = _api._search(cost, offsets, start, goal, h, engine="blocks", block=block, chunk=chunk)
    assert_optimal(r, ref, cost, offsets, start, goal)


def test_long_moves_need_thick_blocks():
    """Knight moves (reach 2): a block is never thinner than the longest move, so an
    edge only reaches the adjacent block; block=1 still gives the optimum."""
    assert _blocks.block_geometry((9, 10), KNIGHT, 1)[1] == (2, 2)
    cost = np.random.default_rng(3).uniform(0.5, 1.5, (len(KNIGHT), 9, 10))
    start, goal = np.array([0, 0]), np.array([8, 9])
    r = _api._search(cost, KNIGHT, start, goal, engine="blocks", block=1)
    assert_optimal(r, scipy_cost(cost, KNIGHT, start, goal), cost, KNIGHT, start, goal)
