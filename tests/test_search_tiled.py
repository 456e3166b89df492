"""The tiled GPU engine of ojax.shortest_path (one Pallas kernel per round): its side flags
and activity spread against NumPy brute force, whole searches against scipy's Dijkstra.

On the CPU the kernel runs in Pallas's interpreter (each new shape is one slow compile:
few examples); on a GPU (``pytest tests/test_search_tiled.py`` on the device) the compiled
Triton kernel runs, where the tiles of one round really run concurrently, with more
examples.
"""

import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_search import assert_optimal, octile, scipy_cost
from test_search_blocks import random_cost_batch

import ojax
from ojax import _tiled
from ojax._backtrack import _backtrack_kernel, _backtrack_labels

ON_GPU = jax.default_backend() == "gpu"
SIDES = list(itertools.product((-1, 0, 1), repeat=3))


def test_side_flags_and_spread_brute_force():
    """_reduce_sides (and its packed-count form): a changed cell in the layer facing each
    displacement (the whole tile along axes where it is 0); _spread: tile t is active iff a flagged side of a tile
    t - delta faces it."""
    rng = np.random.default_rng(0)
    for ts in [(4, 2, 8)] * 4 + [(1, 8, 4), (3, 5, 2), (2, 8, 32)]:  # 1, 2 and >= 3 cells
        ch = (rng.random(ts) < 0.03).astype(np.int32)
        sides = jax.jit(_tiled._reduce_sides, static_argnums=1)
        got = [int(v) for v in sides(jnp.asarray(ch), ts)]
        packed_sides = jax.jit(_tiled._reduce_sides_packed, static_argnums=1)
        packed = [int(v) for v in packed_sides(jnp.asarray(ch), ts)]
        assert packed == got
        for s, delta in enumerate(SIDES):
            want = any(
                all(
                    d == 0 or (d < 0 and u[a] == 0) or (d > 0 and u[a] == ts[a] - 1)
                    for a, d in enumerate(delta)
                )  # fmt: skip
                for u in zip(*np.nonzero(ch), strict=True)
            )
            assert got[s] == want, delta
    nt = (3, 4, 2)
    F = (rng.random(nt + (27,)) < 0.05).astype(np.int32)
    act = np.asarray(_tiled._spread(jnp.asarray(F)))
    for t in itertools.product(*map(range, nt)):
        want = any(
            F[tuple(np.subtract(t, d))][s]
            for s, d in enumerate(SIDES)
            if all(0 <= t[a] - d[a] < nt[a] for a in range(3))
        )
        assert act[t] == want, t


def test_tile_geometry_covers_the_grid():
    ts, nt, Dshape = _tiled.tile_geometry((100, 3, 17), (8, 8, 16))
    assert ts == (8, 4, 16) and nt == (13, 1, 2) and Dshape == (106, 6, 34)
    x = np.random.default_rng(1).random((2, 100, 3, 17))
    xp = np.asarray(_tiled._pad(jnp.asarray(x), (100, 3, 17), ts, nt, np.inf))
    np.testing.assert_array_equal(xp[:, 1:101, 1:4, 1:18], x)
    assert xp.shape == (2,) + Dshape and np.isinf(xp).sum() == xp.size - x.size


@st.composite
def tiled_problem(draw):
    """3-D grids of several tiles (tiles of 2-8 cells, shapes not multiples of them), 6-,
    18- and 26-connected, inf edges, any start and goal."""
    conn = draw(st.sampled_from([6, 18, 26]))
    shape = draw(st.sampled_from([(7, 5, 9), (4, 9, 6)] if not ON_GPU else
                                 [(7, 5, 9), (4, 9, 6), (13, 11, 17), (30, 9, 21)]))  # fmt: skip
    tile = draw(st.sampled_from([(2, 2, 4), (4, 4, 8)] if not ON_GPU else [(2, 2, 4), (8, 8, 16)]))
    local = draw(st.sampled_from([1, 2, 4]))
    seed = draw(st.integers(0, 2**31 - 1))
    p_inf = draw(st.sampled_from([0.0, 0.3, 0.6]))
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(3, conn)
    lengths = np.linalg.norm(offsets, axis=1).reshape(-1, 1, 1, 1)
    cost = lengths * rng.uniform(1.0, 2.0, (len(offsets),) + shape)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    start = np.array([int(rng.integers(0, n)) for n in shape])
    goal = np.array([int(rng.integers(0, n)) for n in shape])
    return cost, offsets, start, goal, tile, local


@settings(max_examples=10 if ON_GPU else 4, deadline=None)
@given(tiled_problem(), st.booleans())
def test_tiled_matches_scipy(problem, use_heuristic):
    """Optimum and a valid optimal path, with and without the (admissible: cost >= step
    length) octile heuristic, for tiles of several sizes and 1-4 sweeps per round."""
    cost, offsets, start, goal, tile, local = problem
    h = octile if (use_heuristic and len(offsets) == 26) else None
    ref = scipy_cost(cost, offsets, start, goal)
    r = ojax.shortest_path(cost, offsets, start, goal, h, engine="tiled", tile=tile, local=local)
    assert_optimal(r, ref, cost, offsets, start, goal)


def test_tiled_unreachable_float32_and_vmap():
    """A walled-off goal is not found (bounded); float32 == float64 to float32; vmap over
    cost arrays == one at a time (rounds too)."""
    offsets, costs, s, g = random_cost_batch(2)

    def solve(c):
        return ojax.shortest_path(c, offsets, s, g, engine="tiled", tile=(2, 4, 4), max_len=40)

    one = [solve(c) for c in costs]
    batch = jax.vmap(solve)(jnp.asarray(costs))
    for i, r in enumerate(one):
        np.testing.assert_allclose(float(r.cost), scipy_cost(costs[i], offsets, s, g), rtol=1e-12)
        assert float(batch.cost[i]) == float(r.cost)
        np.testing.assert_array_equal(np.asarray(batch.path[i]), np.asarray(r.path))
        # on a GPU the tiles of a round race (labels are read while being lowered), so
        # the round count may differ from run to run; the interpreter is sequential
        assert ON_GPU or int(batch.rounds[i]) == int(r.rounds)
    # pairs sharing the costs: one kernel for all members (costs loaded once per tile)
    S = jnp.array([[0, 6, 0], [5, 0, 4], [2, 3, 1]])
    G = jnp.array([[5, 0, 4], [0, 0, 0], [2, 3, 1]])

    def pair(s, g, h=None):
        return ojax.shortest_path(costs[1], offsets, s, g, h, engine="tiled", tile=(2, 4, 4))

    pb = jax.vmap(lambda s, g: pair(s, g, octile))(S, G)  # a heuristic per member
    for i in range(len(S)):
        ref = scipy_cost(costs[1], offsets, np.asarray(S[i]), np.asarray(G[i]))
        r = pair(S[i], G[i], octile)
        assert float(pb.cost[i]) == float(r.cost)
        np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
        np.testing.assert_array_equal(np.asarray(pb.path[i]), np.asarray(r.path))
    r32 = solve(jnp.asarray(costs[0], jnp.float32))
    assert r32.cost.dtype == jnp.float32
    np.testing.assert_allclose(float(r32.cost), float(one[0].cost), rtol=1e-6)
    walled = costs[0].copy()
    walled[:, 4:, :, :] = np.inf  # no move starts at x >= 4, so none enters x = 5 either
    walled[:, 3] = np.inf
    r = solve(walled)
    assert not bool(r.found) and np.isinf(float(r.cost)) and int(r.length) == 0


@pytest.mark.parametrize("engine", ["tiled", "tiled_masked", "blocks", "dense"])
def test_nan_costs_are_no_edge_under_jit(engine):
    """Under jit (where NaN is not rejected) a NaN cost is no edge, the same as inf, in
    every engine; the tiled kernel replaces NaN where it reads the costs (padded copy or
    masked gather), not in a stored cleaned copy."""
    offsets, costs, s, g = random_cost_batch(1, seed=7)
    holes = np.random.default_rng(8).random(costs[0].shape) < 0.3
    c_nan, c_inf = np.where(holes, np.nan, costs[0]), np.where(holes, np.inf, costs[0])
    ref = scipy_cost(c_inf, offsets, np.asarray(s), np.asarray(g))
    if engine == "tiled_masked":
        offs = tuple(tuple(int(v) for v in o) for o in offsets)
        h0, ok = jnp.zeros(()), jnp.asarray(True)

        def relax(c):
            return _tiled.relax_tiled(c, h0, s, g, c.shape[1:], offs, ok, (2, 2, 4), 2, masked=True)

        d_nan, _, p_nan = jax.jit(relax)(jnp.asarray(c_nan))
        d_inf, _, p_inf = jax.jit(relax)(jnp.asarray(c_inf))
        np.testing.assert_array_equal(np.asarray(d_nan), np.asarray(d_inf))
        np.testing.assert_array_equal(np.asarray(p_nan), np.asarray(p_inf))
        np.testing.assert_allclose(float(d_nan[tuple(np.asarray(g))]), ref, rtol=1e-12)
        return
    kw = {"tile": (2, 4, 4)} if engine == "tiled" else {"block": 3} if engine == "blocks" else {}

    def solve(c):
        return ojax.shortest_path(c, offsets, s, g, engine=engine, max_len=60, **kw)

    r = jax.jit(solve)(jnp.asarray(c_nan))
    assert_optimal(r, ref, c_inf, offsets, np.asarray(s), np.asarray(g))
    assert float(r.cost) == float(jax.jit(solve)(jnp.asarray(c_inf)).cost)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"tile": (8, 6, 16)}, "tile"),
        ({"local": 0}, "local"),
        ({"offsets": ojax.grid_offsets(2, 8), "shape": (5, 5)}, "3-D"),
        ({"offsets": np.array([[2, 0, 0], [0, 1, 0]]), "shape": (5, 5, 5)}, "3-D"),
    ],
)
def test_tiled_bad_input_raises(kwargs, field):
    kwargs = dict(kwargs)
    offsets = kwargs.pop("offsets", ojax.grid_offsets(3, 6))
    shape = kwargs.pop("shape", (4, 4, 4))
    cost = np.ones((len(offsets),) + shape)
    z = np.zeros(len(shape), int)
    with pytest.raises(ValueError, match=field):
        ojax.shortest_path(cost, offsets, z, z + 1, engine="tiled", **kwargs)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_kernel_lowers_to_triton_for_cuda(dtype):
    """The compiled (not interpreted) kernel lowers to Triton for a CUDA GPU, from this
    machine: one problem, and 3 pairs sharing the costs with a heuristic per member (also
    with unfused bit masks), the kernel variants and both path walks."""
    n = 10
    offsets = tuple(tuple(int(v) for v in o) for o in ojax.grid_offsets(3, 26))
    c = jnp.ones((26, n, n, n), dtype)

    def one(c, s, g):
        h = jnp.zeros((), dtype)
        return _tiled.relax_tiled(c, h, s, g, (n,) * 3, offsets, jnp.asarray(True), interpret=False)

    def pairs(c, S, G, h, bitmasks=True):
        return _tiled.relax_tiled(
            c, h, S, G, (n,) * 3, offsets, jnp.ones(3, bool), interpret=False, bitmasks=bitmasks
        )  # fmt: skip

    def cuda_text(f, *args, static=()):  # the module lowered for CUDA, as text
        lowered = jax.jit(f, static_argnums=static).trace(*args)
        return lowered.lower(lowering_platforms=("cuda",)).as_text()

    z = jnp.zeros(3, jnp.int32)
    S3 = jnp.zeros((3, 3), jnp.int32)
    pair_args = (c, S3, S3 + 1, jnp.zeros((3, n, n, n), dtype))
    for f, args in ((one, (c, z, z + 5)), (pairs, pair_args)):
        text = cuda_text(f, *args)
        assert "xla.gpu.triton" in text and "ojax_relax_tiles" in text
    pairs_text = text  # the default unfused flag layout
    h0 = jnp.zeros((), dtype)
    grid = ((n,) * 3, offsets)
    # the fused round (its own activity, atomics)
    fused = functools.partial(
        _tiled.relax_tiled, fused=True, reload=True, packed=True, interpret=False
    )
    args = (c, h0, z, z + 5, *grid, jnp.asarray(True))
    assert "ojax_relax_tiles" in cuda_text(fused, *args, static=(4, 5))
    # cost arrays per member (the public cost-batch layout): one program per tile and member
    own = functools.partial(_tiled.relax_tiled, packed=True, interpret=False)
    args = (jnp.ones((3, 26) + (n,) * 3, dtype), h0, S3, S3 + 5, *grid, jnp.ones(3, bool))
    assert "ojax_relax_tiles" in cuda_text(own, *args, static=(4, 5))
    # costs gathered unpadded at clamped indices, one search (fused) and cost arrays
    masked = functools.partial(fused, masked=True)
    args1 = (c, h0, z, z + 5, *grid, jnp.asarray(True))
    assert "ojax_relax_tiles" in cuda_text(masked, *args1, static=(4, 5))
    assert "ojax_relax_tiles" in cuda_text(
        functools.partial(own, masked=True), *args, static=(4, 5)
    )
    # the list of active (tile, member) items, strided over 2 programs
    work = functools.partial(own, worklist=True, programs=2)
    assert "ojax_relax_tiles" in cuda_text(work, *args, static=(4, 5))
    # the one-program path walk
    walk = functools.partial(_backtrack_kernel, max_len=50, interpret=False)
    pred, off = jnp.zeros((n,) * 3, jnp.int8), jnp.asarray(offsets, jnp.int32)
    assert "ojax_backtrack" in cuda_text(walk, pred, off, z, z + 5, True)
    # the walk that finds each hop's predecessor from the labels and the costs
    labels = jnp.zeros((n,) * 3, dtype)

    def walk_labels(d, c, s, g):
        return _backtrack_labels(d, c, offsets, s, g, True, 50, interpret=False)

    assert "ojax_backtrack_labels" in cuda_text(walk_labels, labels, c, z, z + 5)
    # unfused rounds with 27 int32 flags per tile and member (the default: one bit mask per
    # tile into a zeroed buffer)
    text = cuda_text(functools.partial(pairs, bitmasks=False), *pair_args)
    assert "ojax_relax_tiles" in text and text != pairs_text


def _variant_cases():
    """(costs, starts, goals, valid starts, scipy optima): one problem, 3 pairs sharing the
    costs (the last with an invalid start), 2 members with costs of their own; 6-connected
    (a smaller kernel: faster to interpret; the variants do not depend on the moves)."""
    offsets = ojax.grid_offsets(3, 6)
    costs = np.random.default_rng(5).uniform(1.0, 2.0, (2, 6, 6, 7, 5))
    costs[:, :, 2, 1:, :] = np.inf  # a wall with gaps: paths bend
    s, g = np.array([0, 6, 0]), np.array([5, 0, 4])
    S = np.array([[0, 6, 0], [5, 0, 4], [2, 3, 1]])
    G = np.array([[5, 0, 4], [0, 0, 0], [2, 3, 1]])
    ok = np.array([True, True, False])
    cases = [(costs[0], s, g, None, [scipy_cost(costs[0], offsets, s, g)])]
    ref = [scipy_cost(costs[1], offsets, S[i], G[i]) if ok[i] else np.inf for i in range(3)]
    cases.append((costs[1], S, G, ok, ref))
    cases.append(
        (costs, S[:2], G[:2], None, [scipy_cost(costs[i], offsets, S[i], G[i]) for i in range(2)])
    )
    return offsets, cases


def _relax_variant(offsets, c, S, G, ok, **kw):
    """relax_tiled with a per-member Manhattan heuristic (admissible: costs >= 1 per move)."""
    shape = c.shape[-3:]
    offs = tuple(tuple(int(v) for v in o) for o in offsets)
    if np.ndim(S) == 2:
        valid = jnp.asarray(np.ones(len(S), bool) if ok is None else ok)
    else:
        valid = jnp.asarray(True)
    grid = np.stack(np.meshgrid(*map(np.arange, shape), indexing="ij"), -1)
    h = np.abs(grid[None] - np.reshape(G, (-1, 1, 1, 1, 3))).sum(-1).astype(float)
    h = jnp.asarray(h if np.ndim(S) == 2 else h[0])
    S, G = jnp.asarray(S, jnp.int32), jnp.asarray(G, jnp.int32)
    return _tiled.relax_tiled(jnp.asarray(c), h, S, G, shape, offs, valid, (2, 2, 4), 2, **kw)


@pytest.fixture(scope="module")
def variant_reference():
    """The cases and the default kernel's labels and round counts on them."""
    offsets, cases = _variant_cases()
    return offsets, cases, [_relax_variant(offsets, c, S, G, ok)[:2] for c, S, G, ok, _ in cases]


@pytest.mark.parametrize(
    "kw",
    [
        {"reload": True, "packed": True, "grid_members": True},
        {"fused": True},
        {"fused": True, "reload": True, "unroll": 3, "packed": True},
        {"worklist": True},
        {"masked": True, "fused": True, "packed": True},
        {"worklist": True, "programs": 3, "packed": True, "unroll": 1},
    ],
)
def test_tiled_variants_match_scipy(kw, variant_reference):
    """Each kernel variant (costs re-read per sweep, packed side flags, activity read by
    the kernel itself, one program per tile and member, a list of the active tile and
    member items) for one problem, 3 pairs sharing the costs (one with an invalid start)
    and 2 members with costs of their own, with a heuristic per member: the optimum
    (scipy) at every goal; in the sequential interpreter, where each member's tiles run in
    the same order, the default kernel's labels everywhere and its round counts (3
    programs striding over the list run a member's tiles in another order)."""
    offsets, cases, refs = variant_reference
    for (c, S, G, ok, opt), (d0, rounds0) in zip(cases, refs, strict=True):
        d, rounds, _ = _relax_variant(offsets, c, S, G, ok, **kw)
        d = np.asarray(d).reshape((-1,) + c.shape[-3:])
        d0 = np.asarray(d0).reshape(d.shape)
        for b, ref in enumerate(opt):
            gb = tuple(np.reshape(G, (-1, 3))[b])
            np.testing.assert_allclose(d[b][gb], ref, rtol=1e-12)
            assert d0[b][gb] == d[b][gb]
        if not ON_GPU and "programs" not in kw:  # sequential tiles: same labels, rounds
            np.testing.assert_array_equal(d, d0)
            np.testing.assert_array_equal(np.asarray(rounds), np.asarray(rounds0))


@pytest.mark.parametrize("grid_members", [False, True])
def test_unfused_bit_masks_equal_flag_arrays(grid_members, variant_reference):
    """Unfused rounds with one flag bit mask per tile into a zeroed buffer (idle items
    write nothing) give the labels and round counts of the 27-flag layout (the
    interpreter runs the tiles in the same order; on a GPU: the same optima)."""
    offsets, cases, _ = variant_reference
    for c, S, G, ok, _ in cases:
        runs = []
        for masks in (True, False):
            kw = {"grid_members": grid_members, "bitmasks": masks}
            runs.append(_relax_variant(offsets, c, S, G, ok, **kw)[:2])
        (d1, r1), (d0, r0) = runs
        if ON_GPU:  # each member's label at its own goal
            at = tuple(np.reshape(G, (-1, 3)).T)
            g = ((np.arange(len(S)),) if np.ndim(S) == 2 else ()) + at
            np.testing.assert_array_equal(np.asarray(d1)[g], np.asarray(d0)[g])
        else:
            np.testing.assert_array_equal(np.asarray(d1), np.asarray(d0))
            np.testing.assert_array_equal(np.asarray(r1), np.asarray(r0))


def test_engine_option_defaults_match_relax_tiled():
    """An engine tuple that stops early leaves the rest at relax_tiled's defaults; the
    table that pads such tuples (diagnostics) and gives the batch_* defaults agrees."""
    import inspect

    params = inspect.signature(_tiled.relax_tiled).parameters
    assert len(_tiled._OPTIONS) == len(_tiled._OPTION_DEFAULTS)
    for name, value in zip(_tiled._OPTIONS, _tiled._OPTION_DEFAULTS, strict=True):
        if not name.startswith("batch_"):
            assert params[name].default == value, name
    # the public defaults name every option
    assert len(ojax.search._TILED_DEFAULTS) + 2 == len(_tiled._OPTIONS)
