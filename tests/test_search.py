"""ojax.shortest_path against scipy's Dijkstra, brute force and its own contract."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

import ojax


def csr_graph(cost, offsets):
    """Independent reference: the same graph as a scipy CSR matrix (NumPy float64)."""
    shape = cost.shape[1:]
    N = int(np.prod(shape))
    idx = np.arange(N).reshape(shape)
    rows, cols, vals = [], [], []
    for k, o in enumerate(np.asarray(offsets)):
        for u in itertools.product(*[range(n) for n in shape]):
            v = tuple(np.add(u, o))
            c = cost[k][u]
            if all(0 <= vi < n for vi, n in zip(v, shape, strict=True)) and np.isfinite(c):
                rows.append(idx[u])
                cols.append(idx[v])
                vals.append(c)
    g = sp.coo_matrix((vals, (rows, cols)), shape=(N, N)).tocsr()
    return g, idx


def scipy_cost(cost, offsets, start, goal):
    g, idx = csr_graph(cost, offsets)
    return dijkstra(g, indices=idx[tuple(start)])[idx[tuple(goal)]]


def path_cost(cost, offsets, path, length):
    """Sum of edge costs along the returned path; asserts every step is a move."""
    offs = [tuple(o) for o in np.asarray(offsets)]
    total = 0.0
    for a, b in zip(path[: length - 1], path[1:length], strict=True):
        step = tuple(int(x) for x in np.subtract(b, a))
        assert step in offs, f"step {step} is not one of the offsets"
        total += cost[offs.index(step)][tuple(a)]
    return total


@st.composite
def grid_problem(draw):
    ndim = draw(st.sampled_from([2, 3]))
    conn = draw(st.sampled_from([4, 8] if ndim == 2 else [6, 18, 26]))
    # a few shapes only: each (shape, offsets) pair is one XLA compilation
    shape = draw(st.sampled_from([(3, 5), (6, 4)] if ndim == 2 else [(3, 4, 2), (4, 3, 4)]))
    seed = draw(st.integers(0, 2**31 - 1))
    p_inf = draw(st.sampled_from([0.0, 0.3, 0.6]))
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(ndim, conn)
    cost = rng.uniform(0.1, 2.0, (len(offsets),) + shape)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    start = tuple(int(rng.integers(0, n)) for n in shape)
    goal = tuple(int(rng.integers(0, n)) for n in shape)
    return cost, offsets, np.array(start), np.array(goal)


@settings(max_examples=25, deadline=None)
@given(grid_problem())
def test_matches_scipy_dijkstra(problem):
    cost, offsets, start, goal = problem
    ref = scipy_cost(cost, offsets, start, goal)
    r = ojax.shortest_path(cost, offsets, start, goal)
    assert_optimal(r, ref, cost, offsets, start, goal)


def assert_optimal(r, ref, cost, offsets, start, goal):
    """``r`` has scipy's optimum ``ref`` and a valid path of that cost (or is not found)."""
    assert bool(r.found) == np.isfinite(ref)
    if np.isfinite(ref):
        np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
        L = int(r.length)
        path = np.asarray(r.path)
        assert tuple(path[0]) == tuple(start) and tuple(path[L - 1]) == tuple(goal)
        np.testing.assert_allclose(path_cost(cost, offsets, path, L), ref, rtol=1e-12)
        assert not bool(r.truncated)
    else:
        assert np.isinf(float(r.cost)) and int(r.length) == 0


def octile(coords, goal):
    """Admissible for costs >= step length: cheapest 26-move cover of the displacement."""
    a = jnp.sort(jnp.abs(coords - goal), axis=-1).astype(float)
    if a.shape[-1] == 2:
        return a[..., 1] - a[..., 0] + jnp.sqrt(2.0) * a[..., 0]
    return (
        a[..., 2] - a[..., 1] + jnp.sqrt(2.0) * (a[..., 1] - a[..., 0]) + jnp.sqrt(3.0) * a[..., 0]
    )


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([2, 3]))
def test_heuristic_keeps_optimum(seed, ndim):
    rng = np.random.default_rng(seed)
    shape = (7, 6) if ndim == 2 else (5, 4, 5)
    offsets = ojax.grid_offsets(ndim)
    lengths = np.linalg.norm(offsets, axis=1).reshape((-1,) + (1,) * ndim)
    cost = lengths * rng.uniform(1.0, 2.0, (len(offsets),) + shape)
    start = np.zeros(ndim, int)
    goal = np.array(shape) - 1 - rng.integers(0, 2, ndim)
    plain = ojax.shortest_path(cost, offsets, start, goal)
    astar = ojax.shortest_path(cost, offsets, start, goal, octile)
    h_arr = octile(jnp.stack(jnp.meshgrid(*map(jnp.arange, shape), indexing="ij"), -1), goal)
    astar_arr = ojax.shortest_path(cost, offsets, start, goal, h_arr)
    ref = scipy_cost(cost, offsets, start, goal)
    for r in (plain, astar, astar_arr):
        np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
        np.testing.assert_allclose(
            path_cost(cost, offsets, np.asarray(r.path), int(r.length)), ref, rtol=1e-12
        )


def test_zero_cost_ties_give_a_valid_path():
    # all-zero costs: tight predecessors tie everywhere (cycles); the fallback must cope
    offsets = ojax.grid_offsets(2, 8)
    cost = np.zeros((8, 5, 6))
    cost[:, 2, 1:] = np.inf  # a wall with a gap at column 0
    r = ojax.shortest_path(cost, offsets, np.array([0, 5]), np.array([4, 5]))
    assert bool(r.found) and float(r.cost) == 0.0
    L = int(r.length)
    assert path_cost(cost, offsets, np.asarray(r.path), L) == 0.0
    assert tuple(np.asarray(r.path)[0]) == (0, 5) and tuple(np.asarray(r.path)[L - 1]) == (4, 5)


def test_unreachable_and_trivial():
    offsets = ojax.grid_offsets(2, 4)
    cost = np.ones((4, 4, 4))
    cost[:, :, 1] = np.inf  # nothing leaves column 1 ...
    cost[2, :, 0] = np.inf  # ... and nothing enters it from column 0 (move (0, 1))
    r = ojax.shortest_path(cost, offsets, np.array([0, 0]), np.array([3, 3]))
    assert not bool(r.found) and np.isinf(float(r.cost)) and int(r.length) == 0
    r = ojax.shortest_path(cost, offsets, np.array([2, 3]), np.array([2, 3]))
    assert bool(r.found) and float(r.cost) == 0.0 and int(r.length) == 1
    no_moves = (np.ones((0, 3, 3)), np.zeros((0, 2), int))  # K = 0: only start == goal
    r = ojax.shortest_path(*no_moves, np.array([0, 0]), np.array([2, 2]))
    assert not bool(r.found) and np.isinf(float(r.cost))
    r = ojax.shortest_path(*no_moves, np.array([1, 1]), np.array([1, 1]))
    assert bool(r.found) and float(r.cost) == 0.0 and int(r.length) == 1


def test_one_dimensional_and_truncation():
    offsets = np.array([[1], [-1]])
    cost = np.ones((2, 9))
    r = ojax.shortest_path(cost, offsets, np.array([0]), np.array([8]))
    assert float(r.cost) == 8.0 and int(r.length) == 9
    np.testing.assert_array_equal(np.asarray(r.path)[:, 0], np.arange(9))
    r = ojax.shortest_path(cost, offsets, np.array([0]), np.array([8]), max_len=4)
    assert bool(r.truncated) and int(r.length) == 4
    np.testing.assert_array_equal(np.asarray(r.path)[:, 0], [5, 6, 7, 8])


def test_long_moves_knight_graph():
    # offsets with |component| > 1: knight moves on a 2-D board, unit costs
    offsets = np.array(
        [p for p in itertools.permutations([1, 2, -1, -2], 2) if abs(p[0]) != abs(p[1])]
    )
    cost = np.ones((len(offsets), 6, 6))
    r = ojax.shortest_path(cost, offsets, np.array([0, 0]), np.array([5, 5]))
    assert float(r.cost) == scipy_cost(cost, offsets, [0, 0], [5, 5]) == 4.0


@pytest.mark.parametrize("engine", ["blocks", "dense"])
def test_vmap_over_pairs_and_costs_equals_loop(engine):
    """vmap over pairs (dense: the pairs as a trailing axis; blocks on CPU: lax.map) and
    over cost arrays equals the loop."""
    rng = np.random.default_rng(1)
    offsets = ojax.grid_offsets(3, 26)
    shape = (4, 4, 3)
    costs = rng.uniform(0.5, 1.5, (3, 26) + shape)
    costs[rng.random(costs.shape) < 0.2] = np.inf
    starts = np.array([[0, 0, 0], [3, 3, 2], [1, 2, 0]])
    goals = np.array([[3, 3, 2], [0, 1, 0], [2, 0, 2]])

    def solve(c, s, g):
        return ojax.shortest_path(c, offsets, s, g, max_len=20, engine=engine)

    pairs = jax.vmap(solve, in_axes=(None, 0, 0))(jnp.asarray(costs[0]), starts, goals)
    batch = jax.vmap(solve, in_axes=(0, None, None))(jnp.asarray(costs), starts[0], goals[0])
    jitted = jax.jit(solve)(jnp.asarray(costs[1]), starts[0], goals[0])
    for i in range(3):
        a = solve(costs[0], starts[i], goals[i])
        b = solve(costs[i], starts[0], goals[0])
        for got, ref in ((pairs, a), (batch, b)):
            np.testing.assert_array_equal(np.asarray(got.cost[i]), np.asarray(ref.cost))
            np.testing.assert_array_equal(np.asarray(got.path[i]), np.asarray(ref.path))
            assert int(got.length[i]) == int(ref.length)
            np.testing.assert_allclose(
                float(ref.cost),
                scipy_cost(
                    costs[0] if got is pairs else costs[i],
                    offsets,
                    starts[i] if got is pairs else starts[0],
                    goals[i] if got is pairs else goals[0],
                ),
                rtol=1e-12,
            )
    eager = solve(costs[1], starts[0], goals[0])
    np.testing.assert_array_equal(np.asarray(jitted.path), np.asarray(eager.path))
    assert float(jitted.cost) == float(eager.cost)


def test_float32_default():
    offsets = ojax.grid_offsets(2, 8)
    cost = np.random.default_rng(3).uniform(1, 2, (8, 6, 6)).astype(np.float32)
    r = ojax.shortest_path(cost, offsets, np.array([0, 0]), np.array([5, 5]))
    assert r.cost.dtype == jnp.float32
    np.testing.assert_allclose(
        float(r.cost), scipy_cost(cost.astype(float), offsets, [0, 0], [5, 5]), rtol=1e-5
    )


def test_device_start_checked_under_jit():
    """A concrete device start outside the grid raises also while an outer jit traces the
    call (it is read on the host then); a valid one gives the optimum."""
    offsets = ojax.grid_offsets(2, 4)
    bad = jnp.array([-1, 0])
    with pytest.raises(ValueError, match="start"):
        jax.jit(lambda c: ojax.shortest_path(c, offsets, bad, jnp.array([2, 2])))(
            jnp.ones((4, 3, 3))
        )
    r = jax.jit(lambda c: ojax.shortest_path(c, offsets, jnp.array([0, 0]), jnp.array([2, 2])))(
        jnp.ones((4, 3, 3))
    )
    assert float(r.cost) == 4.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(edge_cost=-np.ones((4, 3, 3))), "edge_cost"),
        (dict(edge_cost=np.full((4, 3, 3), np.nan)), "edge_cost"),
        (dict(start=np.array([0, 3])), "start"),
        (dict(start=jnp.array([-1, 0])), "start"),  # a device array: checked on the device
        (dict(goal=jnp.array([0, 1, 2])), "goal"),
        (dict(goal=jnp.array([1.0, 1.0])), "goal"),
        (dict(edge_cost=jnp.full((4, 3, 3), -1.0)), "edge_cost"),
        (dict(heuristic=jnp.full((3, 3), jnp.nan)), "heuristic"),
        (dict(goal=np.array([0.0, 1.0])), "goal"),
        (dict(offsets=np.ones((3, 2), int)), "offsets"),
        (dict(heuristic=np.zeros((2, 2))), "heuristic"),
        (dict(max_len=0), "max_len"),
        (dict(extract="bfs"), "extract"),
    ],
)
def test_bad_input_raises(kwargs, field):
    args = dict(
        edge_cost=np.ones((4, 3, 3)),
        offsets=ojax.grid_offsets(2, 4),
        start=np.array([0, 0]),
        goal=np.array([2, 2]),
    )
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        ojax.shortest_path(**args)


def test_grid_offsets():
    for ndim, conns in ((2, (4, 8)), (3, (6, 18, 26))):
        for conn in conns:
            offs = ojax.grid_offsets(ndim, conn)
            assert offs.shape == (conn, ndim) and len({tuple(o) for o in offs}) == conn
            assert np.all(np.abs(offs).max(1) == 1)
    with pytest.raises(ValueError, match="connectivity"):
        ojax.grid_offsets(3, 10)


@pytest.mark.parametrize(
    "max_len,extract",
    [(None, "doubling"), (3, "doubling"), (3, "kernel"), (None, "labels"), (3, "labels")],
)
def test_doubling_and_kernel_extraction_equal_loop(max_len, extract):
    """Pointer doubling, the one-program walk (Pallas; interpreted here) and that walk
    deriving each hop's predecessor from the labels read back the same path as the XLA
    walk, also truncated and (labels) under vmap over pairs; all zero costs (tight
    predecessors that cycle) fall back to a fewest-hops path of cost 0."""
    rng = np.random.default_rng(7)
    offsets = ojax.grid_offsets(3, 26)
    for _ in range(4):
        cost = rng.uniform(0.1, 2.0, (26, 5, 4, 3))
        cost[rng.random(cost.shape) < 0.4] = np.inf
        s, g = rng.integers(0, 3, 3), rng.integers(0, 3, 3)
        a = ojax.shortest_path(cost, offsets, s, g, max_len=max_len, extract="loop")
        b = ojax.shortest_path(cost, offsets, s, g, max_len=max_len, extract=extract)
        for f in ("cost", "path", "length", "found", "truncated"):
            np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
    if extract == "labels":
        S, G = rng.integers(0, 3, (3, 3)), rng.integers(0, 3, (3, 3))

        def batch(e):
            return jax.vmap(
                lambda s, g: ojax.shortest_path(cost, offsets, s, g, max_len=max_len, extract=e)
            )(S, G)

        a, b = batch("loop"), batch("labels")
        for f in ("cost", "path", "length", "found", "truncated"):
            np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
    zero = np.zeros((8, 5, 6))
    zero[:, 2, 1:] = np.inf
    r = ojax.shortest_path(
        zero, ojax.grid_offsets(2, 8), np.array([0, 5]), np.array([4, 5]), extract=extract
    )
    assert bool(r.found) and path_cost(zero, ojax.grid_offsets(2, 8), np.asarray(r.path),
                                       int(r.length)) == 0.0  # fmt: skip


def test_gradient_of_cost_matches_central_differences():
    rng = np.random.default_rng(11)
    offsets = ojax.grid_offsets(2, 8)
    cost = rng.uniform(0.5, 1.5, (8, 5, 5))
    s, g = np.array([0, 0]), np.array([4, 3])

    def f(c):
        return ojax.shortest_path(c, offsets, s, g).cost

    grad = np.asarray(jax.grad(f)(jnp.asarray(cost)))
    r = ojax.shortest_path(cost, offsets, s, g)
    assert grad.sum() == int(r.length) - 1 and set(np.unique(grad)) <= {0.0, 1.0}
    eps = 1e-6
    on = np.argwhere(grad == 1.0)[:3]
    off = np.argwhere(grad == 0.0)[rng.choice(int((grad == 0).sum()), 5, replace=False)]
    for idx in map(tuple, np.concatenate([on, off])):
        cp, cm = cost.copy(), cost.copy()
        cp[idx] += eps
        cm[idx] -= eps
        fd = (float(f(cp)) - float(f(cm))) / (2 * eps)
        np.testing.assert_allclose(grad[idx], fd, atol=1e-6)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000))
def test_growing_boxes_on_larger_grids(seed):
    """Grids with a side >= 8 relax on growing boxes around the start while the reachable
    region fits one; same optimum as scipy, and the same result (cost, path, steps) as the
    batched relaxation (which always works on the whole grid)."""
    rng = np.random.default_rng(seed)
    shape = (12, 9, 10)
    offsets = ojax.grid_offsets(3, 6)
    cost = rng.uniform(0.1, 2.0, (6,) + shape)
    cost[rng.random(cost.shape) < 0.15] = np.inf
    starts = np.stack([rng.integers(0, n, 3) for n in shape], -1)
    starts[0] = 0  # a corner start: the boxes grow from one side
    goals = np.stack([rng.integers(0, n, 3) for n in shape], -1)

    def solve(s, g, engine="auto"):
        return ojax.shortest_path(cost, offsets, s, g, max_len=64, engine=engine)

    batch = jax.vmap(lambda s, g: solve(s, g, "dense"))(starts, goals)
    batch_b = jax.vmap(solve)(starts, goals)  # block-sparse (in sequence on CPU)
    for i in range(3):
        r = solve(starts[i], goals[i], "dense")
        rb = solve(starts[i], goals[i], "blocks")
        # block-sparse steps: same optimum and path (continuous costs: no ties)
        assert float(rb.cost) == float(r.cost)
        np.testing.assert_array_equal(np.asarray(rb.path), np.asarray(r.path))
        assert float(batch_b.cost[i]) == float(rb.cost)
        assert int(batch_b.rounds[i]) == int(rb.rounds)
        ref = scipy_cost(cost, offsets, starts[i], goals[i])
        assert bool(r.found) == np.isfinite(ref)
        if np.isfinite(ref):
            np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
            L = int(r.length)
            np.testing.assert_allclose(path_cost(cost, offsets, r.path, L), ref, rtol=1e-12)
        np.testing.assert_array_equal(np.asarray(batch.path[i]), np.asarray(r.path))
        assert float(batch.cost[i]) == float(r.cost) and int(batch.rounds[i]) == int(r.rounds)
