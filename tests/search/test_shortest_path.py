"""ojax.shortest_path, the public call (on the CPU: the block-sparse engine and the XLA walk),
against scipy's Dijkstra, brute force, central differences and its own contract."""

import ast
import inspect
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
import ojax.search
from tests.search.search_reference import (
    KNIGHT,
    SHAPE2,
    SHAPE3,
    assert_optimal,
    assert_same,
    octile,
    path_cost,
    random_costs,
    random_point,
    scipy_cost,
    vmap_problems,
    zero_cost_wall,
)

CONNECTIVITY = {2: (4, 8), 3: (6, 26)}  # 18-connected: test_blocks.py


@st.composite
def grid_problem(draw):
    """Random costs on the file's two grids (one compilation per connectivity), inf edges,
    any start and goal."""
    ndim = draw(st.sampled_from([2, 3]))
    conn = draw(st.sampled_from(CONNECTIVITY[ndim]))
    shape = SHAPE2 if ndim == 2 else SHAPE3
    seed = draw(st.integers(0, 2**31 - 1))
    p_inf = draw(st.sampled_from([0.0, 0.3, 0.6]))
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(ndim, conn)
    cost = rng.uniform(0.1, 2.0, (len(offsets),) + shape)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    return cost, offsets, random_point(rng, shape), random_point(rng, shape)


@settings(max_examples=25, deadline=None)
@given(grid_problem())
def test_matches_scipy_dijkstra(problem):
    cost, offsets, start, goal = problem
    ref = scipy_cost(cost, offsets, start, goal)
    r = ojax.shortest_path(cost, offsets, start, goal)
    assert_optimal(r, ref, cost, offsets, start, goal)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000))
def test_heuristic_keeps_optimum(seed):
    """A callable and an array heuristic (admissible) give scipy's optimum and an
    optimal path, as the zero heuristic does (2-D: test_blocks.py)."""
    rng = np.random.default_rng(seed)
    ndim, shape = 3, SHAPE3
    offsets = ojax.grid_offsets(ndim)
    cost = random_costs(rng, offsets, shape)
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
    cost, offsets, s, g = zero_cost_wall()
    r = ojax.shortest_path(cost, offsets, s, g)
    assert bool(r.found) and float(r.cost) == 0.0
    L = int(r.length)
    assert path_cost(cost, offsets, np.asarray(r.path), L) == 0.0
    assert tuple(np.asarray(r.path)[0]) == (0, 4) and tuple(np.asarray(r.path)[L - 1]) == (5, 4)


def test_unreachable_and_trivial():
    offsets = ojax.grid_offsets(2, 4)
    cost = np.ones((4,) + SHAPE2)
    cost[:, :, 1] = np.inf  # nothing leaves column 1 ...
    cost[2, :, 0] = np.inf  # ... and nothing enters it from column 0 (move (0, 1))
    r = ojax.shortest_path(cost, offsets, np.array([0, 0]), np.array([5, 4]))
    assert not bool(r.found) and np.isinf(float(r.cost)) and int(r.length) == 0
    np.testing.assert_array_equal(np.asarray(r.path), 0)  # all rows are the start
    r = ojax.shortest_path(cost, offsets, np.array([2, 3]), np.array([2, 3]))
    assert bool(r.found) and float(r.cost) == 0.0 and int(r.length) == 1
    no_moves = (np.ones((0,) + SHAPE2), np.zeros((0, 2), int))  # K = 0: only start == goal
    r = ojax.shortest_path(*no_moves, np.array([0, 0]), np.array([2, 2]))
    assert not bool(r.found) and np.isinf(float(r.cost))
    r = ojax.shortest_path(*no_moves, np.array([1, 1]), np.array([1, 1]))
    assert bool(r.found) and float(r.cost) == 0.0 and int(r.length) == 1


def test_one_dimensional_and_truncation():
    """A 1-D grid; a path of more than ``max_len`` nodes keeps its last ``max_len``."""
    offsets = np.array([[1], [-1]])
    cost = np.ones((2, 12))
    r = ojax.shortest_path(cost, offsets, np.array([0]), np.array([8]), max_len=9)
    assert float(r.cost) == 8.0 and int(r.length) == 9 and r.path.shape == (9, 1)
    assert not bool(r.truncated)
    np.testing.assert_array_equal(np.asarray(r.path)[:, 0], np.arange(9))
    r = ojax.shortest_path(cost, offsets, np.array([0]), np.array([11]), max_len=9)
    assert float(r.cost) == 11.0 and bool(r.truncated) and int(r.length) == 9
    np.testing.assert_array_equal(np.asarray(r.path)[:, 0], np.arange(3, 12))


def test_long_moves_knight_graph():
    """Offsets with |component| > 1: knight moves on a 2-D board (two blocks per axis),
    unit and random costs."""
    cost = np.ones((len(KNIGHT), 9, 10))
    r = ojax.shortest_path(cost, KNIGHT, np.array([0, 0]), np.array([5, 5]))
    assert float(r.cost) == scipy_cost(cost, KNIGHT, [0, 0], [5, 5]) == 4.0
    cost = np.random.default_rng(3).uniform(0.5, 1.5, cost.shape)
    s, g = np.array([0, 0]), np.array([8, 9])
    r = ojax.shortest_path(cost, KNIGHT, s, g)
    assert_optimal(r, scipy_cost(cost, KNIGHT, s, g), cost, KNIGHT, s, g)


def test_vmap_over_pairs_and_costs_equals_loop():
    """vmap over start/goal pairs and over cost arrays (on the CPU: one member after the
    other) equals the loop, steps included; every member has scipy's optimum."""
    offsets, costs, starts, goals = vmap_problems()

    def solve(c, s, g):
        return ojax.shortest_path(c, offsets, s, g)

    pairs = jax.vmap(solve, in_axes=(None, 0, 0))(jnp.asarray(costs[0]), starts, goals)
    batch = jax.vmap(solve, in_axes=(0, None, None))(jnp.asarray(costs), starts[0], goals[0])
    for i in range(3):
        for got, (c, s, g) in ((pairs, (costs[0], starts[i], goals[i])),
                               (batch, (costs[i], starts[0], goals[0]))):  # fmt: skip
            ref = solve(c, s, g)
            member = jax.tree.map(lambda x, i=i: x[i], got)
            assert_same(member, ref, ("cost", "path", "length", "found", "truncated", "rounds"))
            assert_optimal(ref, scipy_cost(c, offsets, s, g), c, offsets, s, g)


def test_float32():
    """float32 costs give a float32 result: the float64 optimum to float32 precision, and
    scipy's on the float32 values."""
    offsets, costs, starts, goals = vmap_problems(seed=3, batch=1)
    c32 = costs[0].astype(np.float32)
    r = ojax.shortest_path(c32, offsets, starts[0], goals[0])
    assert r.cost.dtype == jnp.float32
    r64 = ojax.shortest_path(c32.astype(float), offsets, starts[0], goals[0])
    np.testing.assert_allclose(float(r.cost), float(r64.cost), rtol=1e-6)
    ref = scipy_cost(c32.astype(float), offsets, starts[0], goals[0])
    np.testing.assert_allclose(float(r.cost), ref, rtol=1e-5)


def test_under_jit_device_start_checked_and_nan_costs():
    """A concrete device start outside the grid raises also while an outer jit traces the
    call (it is read on the host then); a valid one gives the eager result; NaN costs
    are no edge there."""
    offsets = ojax.grid_offsets(2, 4)
    cost = np.random.default_rng(2).uniform(0.5, 1.5, (4,) + SHAPE2)
    bad = jnp.array([-1, 0])
    with pytest.raises(ValueError, match="start"):
        jax.jit(lambda c: ojax.shortest_path(c, offsets, bad, jnp.array([2, 2])))(cost)
    s, g = jnp.array([0, 0]), jnp.array([5, 2])
    solve = jax.jit(lambda c: ojax.shortest_path(c, offsets, s, g))
    r = solve(cost)
    assert_same(r, ojax.shortest_path(cost, offsets, s, g))
    assert_optimal(r, scipy_cost(cost, offsets, s, g), cost, offsets, s, g)
    # under jit (where NaN is not rejected) a NaN cost is no edge, the same as inf
    holes = np.random.default_rng(8).random(cost.shape) < 0.3
    c_nan, c_inf = np.where(holes, np.nan, cost), np.where(holes, np.inf, cost)
    r = solve(c_nan)
    assert_optimal(r, scipy_cost(c_inf, offsets, s, g), c_inf, offsets, s, g)
    assert_same(r, ojax.shortest_path(c_inf, offsets, s, g))


# the grid, moves and ends of test_heuristic_keeps_optimum (its array-heuristic compilation)
MOVES26 = dict(
    edge_cost=np.ones((26,) + SHAPE3),
    offsets=ojax.grid_offsets(3, 26),
    start=np.zeros(3, int),
    goal=np.array([2, 2, 2]),
)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(edge_cost=-np.ones((4,) + SHAPE2)), "edge_cost"),
        (dict(edge_cost=np.full((4,) + SHAPE2, np.nan)), "edge_cost"),
        (dict(edge_cost=np.ones(4)), "edge_cost"),
        (dict(start=np.array([0, 5])), "start"),
        (dict(start=jnp.array([-1, 0])), "start"),  # a device array: checked on the device
        (dict(goal=jnp.array([0, 1, 2])), "goal"),
        (dict(goal=jnp.array([1.0, 1.0])), "goal"),
        (dict(edge_cost=jnp.asarray(np.full((4,) + SHAPE2, -1.0))), "edge_cost"),
        (dict(heuristic=jnp.asarray(np.full(SHAPE3, np.nan)), **MOVES26), "heuristic"),
        (dict(goal=np.array([0.0, 1.0])), "goal"),
        (dict(offsets=np.ones((3, 2), int)), "offsets"),
        (dict(heuristic=np.zeros((2, 2))), "heuristic"),
        (dict(max_len=0), "max_len"),
        (dict(engine="bfs"), "engine must be one of 'auto', 'blocks', 'tiled', 'dense'"),
    ],
)
def test_bad_input_raises(kwargs, field):
    args = dict(
        edge_cost=np.ones((4,) + SHAPE2),
        offsets=ojax.grid_offsets(2, 4),
        start=np.array([0, 0]),
        goal=np.array([2, 2]),
    )
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        ojax.shortest_path(**args)


def test_signature_and_namespace():
    """The public signature, and the same objects from ojax and ojax.search."""
    params = inspect.signature(ojax.shortest_path).parameters
    assert list(params) == [
        "edge_cost", "offsets", "start", "goal", "heuristic", "max_len", "engine",
    ]  # fmt: skip
    assert [p.name for p in params.values() if p.kind is p.KEYWORD_ONLY] == ["max_len", "engine"]
    assert params["heuristic"].default is None and params["max_len"].default is None
    assert params["engine"].default == "auto"
    assert ojax.search.shortest_path is ojax.shortest_path
    assert ojax.search.grid_offsets is ojax.grid_offsets
    assert ojax.search.ShortestPath is ojax.ShortestPath
    assert ojax.ShortestPath._fields == ("cost", "path", "length", "found", "truncated", "rounds")


def test_search_package_imports_only_itself():
    """ojax.search imports nothing of ojax outside ojax.search, at module level only."""
    root = Path(ojax.search.__file__).parent
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text())
        top = set(map(id, tree.body))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                if name == "ojax" or name.startswith("ojax."):
                    assert name.startswith("ojax.search"), (path.name, name)
                    assert id(node) in top, (path.name, name, "function-level import")


def test_grid_offsets():
    for ndim, conns in ((2, (4, 8)), (3, (6, 18, 26))):
        for conn in conns:
            offs = ojax.grid_offsets(ndim, conn)
            assert offs.shape == (conn, ndim) and len({tuple(o) for o in offs}) == conn
            assert np.all(np.abs(offs).max(1) == 1)
    assert ojax.grid_offsets(1).tolist() == [[-1], [1]]
    with pytest.raises(ValueError, match="connectivity"):
        ojax.grid_offsets(3, 10)
    with pytest.raises(ValueError, match="ndim"):
        ojax.grid_offsets(0)


def test_gradient_of_cost_matches_central_differences():
    rng = np.random.default_rng(11)
    offsets = ojax.grid_offsets(2, 8)
    cost = rng.uniform(0.5, 1.5, (8,) + SHAPE2)
    s, g = np.array([0, 0]), np.array([5, 3])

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
