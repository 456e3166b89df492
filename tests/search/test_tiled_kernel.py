"""The pieces of the tiled GPU engine: side flags, activity spread and work lists against
NumPy brute force, the tile layout, and the compiled (not interpreted) kernels and path
walks lowering to Triton for a CUDA GPU from this machine."""

import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.search import _backtrack, _tiled, _tiled_flags
from tests.search.search_reference import random_costs, scipy_cost

SIDES = list(itertools.product((-1, 0, 1), repeat=3))


def test_side_flags_brute_force():
    """reduce_sides (packed class counts): a changed cell in the layer facing each
    displacement (the whole tile along axes where it is 0), for tiles of 1, 2 and >= 3
    cells per axis."""
    assert _tiled_flags.SIDES == SIDES
    rng = np.random.default_rng(0)
    sides = jax.jit(_tiled_flags.reduce_sides, static_argnums=1)
    for ts in [(4, 2, 8)] * 4 + [(1, 8, 4), (3, 5, 2), (2, 8, 32)]:
        ch = (rng.random(ts) < 0.03).astype(np.int32)
        got = [int(v) for v in sides(jnp.asarray(ch), ts)]
        for s, delta in enumerate(SIDES):
            want = any(
                all(
                    d == 0 or (d < 0 and u[a] == 0) or (d > 0 and u[a] == ts[a] - 1)
                    for a, d in enumerate(delta)
                )  # fmt: skip
                for u in zip(*np.nonzero(ch), strict=True)
            )
            assert got[s] == want, (ts, delta)


def test_spread_and_work_list_brute_force():
    """spread_masks: tile t is active iff a flagged side s of a tile t - delta_s faces it
    (bit s of the bordered mask buffer); work_list: the active (tile, member) items,
    tile-major, then their count."""
    rng = np.random.default_rng(1)
    nt, B = (3, 4, 2), 2
    F = (rng.random((B,) + nt + (27,)) < 0.05).astype(np.int64)
    masks = (F << np.arange(27)).sum(-1)
    Fw = np.zeros((B,) + tuple(m + 2 for m in nt), np.int32)
    Fw[:, 1:-1, 1:-1, 1:-1] = masks
    act = np.asarray(_tiled_flags.spread_masks(jnp.asarray(Fw), nt))
    for b in range(B):
        for t in itertools.product(*map(range, nt)):
            want = any(
                F[(b,) + tuple(np.subtract(t, d))][s]
                for s, d in enumerate(SIDES)
                if all(0 <= t[a] - d[a] < nt[a] for a in range(3))
            )
            assert act[(b,) + t] == want, (b, t)
    count, work = map(np.asarray, _tiled_flags.work_list(jnp.asarray(act)))
    items = [
        q
        for q, (t, b) in enumerate(itertools.product(range(int(np.prod(nt))), range(B)))
        if act.reshape(B, -1)[b, t]
    ]
    assert int(count[0]) == len(items) and work[: len(items)].tolist() == items


def test_tile_geometry_covers_the_grid():
    ts, nt, Dshape = _tiled.tile_geometry((100, 3, 17), (8, 8, 16))
    assert ts == (8, 4, 16) and nt == (13, 1, 2) and Dshape == (106, 6, 34)
    x = np.random.default_rng(1).random((2, 100, 3, 17))
    xp = np.asarray(_tiled._pad(jnp.asarray(x), (100, 3, 17), ts, nt, np.inf))
    np.testing.assert_array_equal(xp[:, 1:101, 1:4, 1:18], x)
    assert xp.shape == (2,) + Dshape and np.isinf(xp).sum() == xp.size - x.size


def test_work_list_strided_over_few_programs():
    """Cost arrays of their own (NaN: no edge) on a work list that 3 programs stride over
    (each runs items p, p + 3, ...; on a GPU the list is much longer than the programs),
    with a heuristic per member and a member whose start is invalid: scipy's optimum at
    every valid member's goal (inf for the other), and the tight predecessors (brute
    force: the first move minimizing the source's label plus its cost)."""
    shape, conn = (6, 7, 5), 6
    offsets = ojax.grid_offsets(3, conn)
    rng = np.random.default_rng(4)
    costs = random_costs(rng, offsets, shape, p_inf=0.2, batch=3)
    costs[rng.random(costs.shape) < 0.1] = np.nan
    clean = np.where(np.isnan(costs), np.inf, costs)
    S = np.array([[0, 6, 0], [5, 0, 4], [2, 3, 1]])
    G = np.array([[5, 0, 4], [0, 0, 0], [4, 1, 3]])
    ok = np.array([True, True, False])
    grid = np.stack(np.meshgrid(*map(np.arange, shape), indexing="ij"), -1)
    h = np.abs(grid[None] - G[:, None, None, None]).sum(-1).astype(float)  # cost >= 1 a move
    opts = _tiled.TiledOptions(tile=(2, 2, 4), local=2, programs=3)
    moves = tuple(tuple(int(v) for v in o) for o in offsets)
    d, rounds, pred = jax.jit(
        lambda c, h, S, G, ok: _tiled.relax_tiled(c, h, S, G, shape, moves, ok, opts)
    )(jnp.asarray(costs), jnp.asarray(h), jnp.asarray(S, jnp.int32), jnp.asarray(G, jnp.int32), ok)
    d, pred = np.asarray(d), np.asarray(pred)
    for b in range(3):
        ref = scipy_cost(clean[b], offsets, S[b], G[b]) if ok[b] else np.inf
        np.testing.assert_allclose(d[(b,) + tuple(G[b])], ref, rtol=1e-12)
        for v in itertools.product(*map(range, shape)):
            best, arg = np.inf, -1
            for k, o in enumerate(offsets):
                u = tuple(np.subtract(v, o))
                if all(0 <= x < n for x, n in zip(u, shape, strict=True)):
                    cand = d[(b,) + u] + clean[(b, k) + u]
                    if cand < best:
                        best, arg = cand, k
            assert pred[(b,) + v] == arg, (b, v)
    assert int(rounds[2]) == 0 and int(rounds[0]) > 0


def cuda_text(f, *args):
    """The module of ``jax.jit(f)(*args)`` lowered for CUDA, as text."""
    return jax.jit(f).trace(*args).lower(lowering_platforms=("cuda",)).as_text()


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_kernel_lowers_to_triton_for_cuda(dtype):
    """The compiled kernel lowers to Triton for a CUDA GPU in its three launch layouts
    (one search: fused rounds; 3 pairs sharing the costs, a heuristic per member; 3 cost
    arrays: a work list), and so do both one-program path walks (float64: one search)."""
    n = 10
    offsets = tuple(tuple(int(v) for v in o) for o in ojax.grid_offsets(3, 26))
    grid = ((n,) * 3, offsets)
    relax = functools.partial(_tiled.relax_tiled, interpret=False)
    c = jnp.ones((26,) + grid[0], dtype)
    z = jnp.zeros(3, jnp.int32)
    S3 = jnp.zeros((3, 3), jnp.int32)
    h0, h3 = jnp.zeros((), dtype), jnp.zeros((3,) + grid[0], dtype)
    cases = [
        lambda c, s, h: relax(c, h, s, s + 5, *grid, jnp.asarray(True)),
        lambda c, S, h: relax(c, h, S, S + 1, *grid, jnp.ones(3, bool)),
        lambda c, S, h: relax(c, h, S, S + 5, *grid, jnp.ones(3, bool)),
    ]
    args = [(c, z, h0), (c, S3, h3), (jnp.ones((3,) + c.shape, dtype), S3, h0)]
    texts = []
    for f, a in list(zip(cases, args, strict=True))[: 1 if dtype == jnp.float64 else 3]:
        text = cuda_text(f, *a)
        assert "xla.gpu.triton" in text and "ojax_relax_tiles" in text
        texts.append(text)
    assert len(set(texts)) == len(texts)
    if dtype == jnp.float64:
        return
    # the walk along a predecessor array (the zero-cost-tie fallback)
    walk = functools.partial(_backtrack.walk_kernel, max_len=50, interpret=False)
    pred, off = jnp.zeros(grid[0], jnp.int8), jnp.asarray(offsets, jnp.int32)
    assert "ojax_backtrack" in cuda_text(lambda p: walk(p, off, z, z + 5, True), pred)

    # the walk that finds each hop's predecessor from the labels and the costs
    def walk_labels(d, c, s, g):
        return _backtrack.walk_labels(d, c, offsets, s, g, True, 50, interpret=False)

    labels = jnp.zeros(grid[0], dtype)
    assert "ojax_backtrack_labels" in cuda_text(walk_labels, labels, c, z, z + 5)
